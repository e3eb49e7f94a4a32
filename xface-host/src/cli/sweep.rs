//! `xface sweep`: deformer studies over a corpus, run here or as a Slurm job array.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use xface_host::limits::MAX_SWEEP_JOBS;
use xface_host::plugins::Registry;
use xface_host::sweep::merge::merge;
use xface_host::sweep::plan::{Plan, plan};
use xface_host::sweep::run::{Ran, TaskState, failure_log, run_local, run_task, slurm_log, status};
use xface_host::sweep::slurm::{SlurmOptions, submit, write_job};

use super::Bar;

#[derive(clap::Subcommand, Debug)]
pub enum SweepCommand {
    /// Expand a sweep file into numbered tasks, one per (face, input), in STUDY/plan.json.
    Plan {
        /// The sweep file (.sweep.ron).
        sweep: PathBuf,
        /// The study folder.
        #[arg(short, long, value_name = "STUDY")]
        output: PathBuf,
        /// Replace a different plan there, and drop its tasks' results.
        #[arg(long)]
        force: bool,
    },
    /// Run one task (what each Slurm array task does), or every unfinished one here.
    Run {
        /// The study folder.
        study: PathBuf,
        /// The task's number.
        #[arg(long, required_unless_present = "local", conflicts_with = "local")]
        task: Option<u32>,
        /// Run every unfinished task on this machine, in parallel.
        #[arg(long)]
        local: bool,
        /// Threads for --local (default: every core; at most 1024, limits::MAX_SWEEP_JOBS).
        #[arg(long, requires = "local", value_parser = jobs_in_range)]
        jobs: Option<usize>,
        /// Run finished tasks again.
        #[arg(long)]
        force: bool,
    },
    /// Write STUDY/sweep.sbatch, a job array over the unfinished tasks; submit it with --submit.
    Slurm {
        /// The study folder.
        study: PathBuf,
        /// The partition to run in.
        #[arg(long)]
        partition: Option<String>,
        /// Time limit per task, as Slurm takes it (e.g. 00:30:00).
        #[arg(long)]
        time: Option<String>,
        /// Memory per task, as Slurm takes it (e.g. 2G).
        #[arg(long)]
        mem: Option<String>,
        /// At most this many tasks at once.
        #[arg(long)]
        max_parallel: Option<u32>,
        /// CPUs per task (default 1).
        #[arg(long)]
        cpus_per_task: Option<u32>,
        /// Submit the job with sbatch and print its id.
        #[arg(long)]
        submit: bool,
        /// Wait until every task has ended, then list those that failed.
        #[arg(long, requires = "submit")]
        wait: bool,
    },
    /// One report over every finished task: metrics.csv, summary.json, box plots, index.html.
    Merge {
        /// The study folder.
        study: PathBuf,
        /// The report folder (default STUDY/report).
        #[arg(short, long)]
        output: Option<PathBuf>,
    },
    /// Count finished, failed and missing tasks (exit 1 unless every task finished).
    Status {
        /// The study folder.
        study: PathBuf,
    },
}

pub fn run(command: SweepCommand, plugins: &[PathBuf]) -> anyhow::Result<ExitCode> {
    match command {
        SweepCommand::Plan {
            sweep,
            output,
            force,
        } => {
            let planned = plan(&sweep, &output, force)?;
            let plan = &planned.plan;
            let verb = if planned.unchanged {
                "unchanged"
            } else {
                "wrote"
            };
            let faces: BTreeSet<_> = plan.tasks.iter().map(|t| &t.face).collect();
            outln!(
                "{verb} {}: {} tasks (faces × inputs: {} × {}), each under {} deformer settings",
                output.join(xface_host::sweep::plan::PLAN_FILE).display(),
                plan.tasks.len(),
                faces.len(),
                plan.tasks.len() / faces.len().max(1),
                plan.settings.len()
            );
            Ok(ExitCode::SUCCESS)
        }
        SweepCommand::Run {
            study,
            task,
            local,
            jobs,
            force,
        } => {
            let plan = Plan::read(&study)?;
            let registry = study_registry(&plan, plugins)?;
            match task {
                Some(id) if !local => run_one(&study, &plan, id, &registry, force),
                _ => run_all(&study, &plan, &registry, jobs, force),
            }
        }
        SweepCommand::Slurm {
            study,
            partition,
            time,
            mem,
            max_parallel,
            cpus_per_task,
            submit: submitting,
            wait,
        } => {
            let plan = Plan::read(&study)?;
            let options = SlurmOptions {
                partition,
                time,
                mem,
                max_parallel,
                cpus_per_task,
                binary: std::env::current_exe()?,
            };
            slurm(&study, &plan, &options, submitting, wait)
        }
        SweepCommand::Merge { study, output } => {
            let plan = Plan::read(&study)?;
            let output = output.unwrap_or_else(|| study.join("report"));
            let merged = merge(&study, &plan, &output)?;
            let tasks = &merged.summary.tasks;
            if let Some(reason) = &merged.no_plots {
                eprintln!("notice: no plots: {reason}");
            }
            if tasks.finished < tasks.planned {
                eprintln!(
                    "notice: {} of {} tasks merged (failed: {:?}, missing: {:?})",
                    tasks.finished, tasks.planned, tasks.failed, tasks.missing
                );
            }
            outln!(
                "wrote {}: metrics.csv ({} rows), summary.json, index.html{}",
                output.display(),
                merged.rows,
                if merged.no_plots.is_none() {
                    ", box plots (PNG, SVG)"
                } else {
                    ""
                }
            );
            Ok(ExitCode::SUCCESS)
        }
        SweepCommand::Status { study } => {
            let plan = Plan::read(&study)?;
            Ok(if print_status(&study, &plan)? {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
    }
}

/// The plugins the plan names, and those given with `--plugin`.
fn study_registry(plan: &Plan, plugins: &[PathBuf]) -> anyhow::Result<Registry> {
    let mut libraries = plan.plugins.clone();
    libraries.extend(plugins.iter().cloned());
    super::registry(&libraries)
}

fn run_one(
    study: &Path,
    plan: &Plan,
    id: u32,
    registry: &Registry,
    force: bool,
) -> anyhow::Result<ExitCode> {
    match run_task(study, plan, id, registry, force) {
        Ok(Ran::AlreadyFinished) => {
            outln!("task {id} had finished; nothing to do (--force runs it again)");
            Ok(ExitCode::SUCCESS)
        }
        Ok(Ran::Finished(result)) => {
            outln!(
                "task {id} ({} × {}) finished in {:.0} ms",
                result.face,
                result.input,
                result.timings.total_ms
            );
            Ok(ExitCode::SUCCESS)
        }
        Err(error) => {
            eprintln!("error: {error}");
            eprintln!("(written to {})", failure_log(study, id).display());
            Ok(ExitCode::from(2))
        }
    }
}

fn run_all(
    study: &Path,
    plan: &Plan,
    registry: &Registry,
    jobs: Option<usize>,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, Into::into));
    let bar = Bar::new("{bar:40} {pos}/{len} tasks {elapsed} {eta}");
    let progress = |done: u64, total: u64| bar.show(done, total);
    let run = run_local(study, plan, registry, jobs, force, &progress)?;
    bar.0.finish_and_clear();
    outln!(
        "{} tasks run on {jobs} threads; {} had finished before; {} failed",
        run.ran.len(),
        run.already.len(),
        run.failed.len()
    );
    for (id, error) in &run.failed {
        eprintln!(
            "task {id} failed: {error}\n  log: {}",
            failure_log(study, *id).display()
        );
    }
    Ok(if run.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

fn slurm(
    study: &Path,
    plan: &Plan,
    options: &SlurmOptions,
    submitting: bool,
    wait: bool,
) -> anyhow::Result<ExitCode> {
    let Some(job) = write_job(study, plan, options)? else {
        outln!("every task has finished; nothing to submit");
        return Ok(ExitCode::SUCCESS);
    };
    outln!(
        "wrote {}: a job array over {} unfinished tasks",
        job.path.display(),
        job.tasks.len()
    );
    if !submitting {
        outln!("submit it with: sbatch {}", job.path.display());
        return Ok(ExitCode::SUCCESS);
    }
    let submitted = submit(&job, wait, &mut |id| {
        // A callback cannot fail the command; the job is submitted whatever stdout does.
        let _ = super::write_stdout(format_args!("submitted job {id}\n"));
    })?;
    if !wait {
        return Ok(ExitCode::SUCCESS);
    }
    outln!("job {} ended", submitted.job_id);
    Ok(if print_status(study, plan)? {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}

/// Prints the counts, then each unfinished task with its logs; whether every task finished.
fn print_status(study: &Path, plan: &Plan) -> anyhow::Result<bool> {
    let states = status(study, plan);
    let count = |state| states.iter().filter(|(_, s)| *s == state).count();
    let mut text = format!(
        "{} tasks: {} finished, {} failed, {} missing\n",
        states.len(),
        count(TaskState::Finished),
        count(TaskState::Failed),
        count(TaskState::Missing)
    );
    for (task, (id, state)) in plan.tasks.iter().zip(&states) {
        let why = match state {
            TaskState::Finished => continue,
            TaskState::Failed => "failed",
            TaskState::Missing => "missing",
        };
        text += &format!(
            "  task {id} ({} × {}): {why}\n",
            task.face_name(),
            task.input_name()
        );
        for log in [failure_log(study, *id), slurm_log(study, *id)] {
            if let Some(last) = last_line(&log) {
                text += &format!("    {}: {last}\n", log.display());
            }
        }
    }
    super::print_bytes(text.as_bytes())?;
    Ok(count(TaskState::Finished) == states.len())
}

/// The last line of a log that says something, when the log is there.
fn last_line(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .map(str::to_owned)
}

/// `--jobs`: from 1 to [`MAX_SWEEP_JOBS`] threads.
fn jobs_in_range(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(jobs) if (1..=MAX_SWEEP_JOBS).contains(&jobs) => Ok(jobs),
        _ => Err(format!(
            "expected a number of threads from 1 to {MAX_SWEEP_JOBS} (limits::MAX_SWEEP_JOBS), found `{text}`"
        )),
    }
}
