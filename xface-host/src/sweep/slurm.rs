//! A study's unfinished tasks as a Slurm job array: `STUDY/sweep.sbatch`, submitted with
//! `sbatch`. Slurm does the scheduling; each array task runs `xface sweep run STUDY --task
//! $SLURM_ARRAY_TASK_ID` and logs to `STUDY/logs/task-K.out`.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use super::SweepError;
use super::plan::Plan;
use super::run::{TaskState, task_state};

/// The job script's name in a study folder.
pub(crate) const SBATCH_FILE: &str = "sweep.sbatch";

/// What the job asks of Slurm, plain data.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (e.g. `00:30:00`), per array task.
    pub time: Option<String>,
    /// `--mem` (e.g. `2G`), per array task.
    pub mem: Option<String>,
    /// At most this many array tasks at once (`%N`).
    pub max_parallel: Option<u32>,
    /// `--cpus-per-task`; 1 when `None`.
    pub cpus_per_task: Option<u32>,
    /// The `xface` binary the tasks run (the running one's path, usually).
    pub binary: PathBuf,
}

/// A job script written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JobScript {
    /// The script.
    pub path: PathBuf,
    /// The tasks it runs: those missing or failed when it was written.
    pub tasks: Vec<u32>,
}

/// Writes `STUDY/sweep.sbatch` over the tasks not finished; `None` when every task is.
pub fn write_job(
    study: &Path,
    plan: &Plan,
    options: &SlurmOptions,
) -> Result<Option<JobScript>, SweepError> {
    let study = study
        .canonicalize()
        .map_err(|e| SweepError::io(study, &e))?;
    let tasks: Vec<u32> = plan
        .tasks
        .iter()
        .map(|t| t.id)
        .filter(|&id| task_state(&study, id) != TaskState::Finished)
        .collect();
    if tasks.is_empty() {
        return Ok(None);
    }
    let logs = study.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| SweepError::io(&logs, &e))?;
    let path = study.join(SBATCH_FILE);
    let text = script(&study, &tasks, options)?;
    crate::files::write_atomic(&path, text.as_bytes(), true)
        .map_err(|e| SweepError::io(&path, &e))?;
    Ok(Some(JobScript { path, tasks }))
}

/// A value for a `#SBATCH` line: sbatch reads those lines itself, without a shell's quoting,
/// so a value is refused unless every character is one of letters, digits and `_.,:+-/=`
/// (a space, `%`, a quote or a newline would break the line or run a command).
fn sbatch_value<'v>(what: &str, value: &'v str) -> Result<&'v str, SweepError> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || "_.,:+-/=".contains(c);
    match value.chars().find(|&c| !allowed(c)) {
        None if !value.is_empty() => Ok(value),
        None => Err(SweepError::Slurm(format!("{what} is empty"))),
        Some(c) => Err(SweepError::Slurm(format!(
            "{what} `{}` holds {c:?}, which a #SBATCH line cannot carry (letters, digits and _.,:+-/= only)",
            value.escape_debug()
        ))),
    }
}

/// The job script's text.
fn script(study: &Path, tasks: &[u32], options: &SlurmOptions) -> Result<String, SweepError> {
    let mut array = array_spec(tasks);
    if let Some(n) = options.max_parallel {
        array.push_str(&format!("%{n}"));
    }
    let mut lines = vec![
        "#!/bin/sh".to_owned(),
        "# Written by `xface sweep slurm`: the study's unfinished tasks as a job array.".to_owned(),
        "#SBATCH --job-name=xface-sweep".to_owned(),
        format!("#SBATCH --array={array}"),
        format!(
            "#SBATCH --output={}/logs/task-%a.out",
            sbatch_value("the study path", &study.display().to_string())?
        ),
        format!(
            "#SBATCH --cpus-per-task={}",
            options.cpus_per_task.unwrap_or(1)
        ),
    ];
    for (flag, value) in [
        ("partition", &options.partition),
        ("time", &options.time),
        ("mem", &options.mem),
    ] {
        if let Some(value) = value {
            let value = sbatch_value(&format!("--{flag}"), value)?;
            lines.push(format!("#SBATCH --{flag}={value}"));
        }
    }
    lines.push(format!(
        "exec {} sweep run {} --task \"$SLURM_ARRAY_TASK_ID\"",
        shell_quote(&options.binary.display().to_string()),
        shell_quote(&study.display().to_string())
    ));
    Ok(lines.join("\n") + "\n")
}

/// Task numbers as Slurm's `--array` wants them: runs of consecutive numbers as ranges
/// (`0-3,5,7-9`).
pub(crate) fn array_spec(tasks: &[u32]) -> String {
    let mut sorted = tasks.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let mut runs: Vec<String> = Vec::new();
    let mut i = 0;
    while i < sorted.len() {
        let start = sorted[i];
        let mut end = start;
        while i + 1 < sorted.len() && sorted[i + 1] == end + 1 {
            i += 1;
            end = sorted[i];
        }
        runs.push(if start == end {
            start.to_string()
        } else {
            format!("{start}-{end}")
        });
        i += 1;
    }
    runs.join(",")
}

/// A word for `sh`, in single quotes.
fn shell_quote(word: &str) -> String {
    format!("'{}'", word.replace('\'', r"'\''"))
}

/// A job submitted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Submitted {
    /// Slurm's job id.
    pub job_id: String,
    /// With `wait`: whether every array task exited 0.
    pub succeeded: Option<bool>,
}

/// Submits a job script with `sbatch`; `submitted(job_id)` is called as soon as Slurm has the
/// job. With `wait`, returns when every array task has ended (`sbatch --wait`).
pub fn submit(
    job: &JobScript,
    wait: bool,
    submitted: &mut dyn FnMut(&str),
) -> Result<Submitted, SweepError> {
    let mut command = Command::new("sbatch");
    command.arg("--parsable");
    if wait {
        command.arg("--wait");
    }
    let mut child = command
        .arg(&job.path)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            SweepError::Slurm(format!(
                "cannot run sbatch ({e}): is Slurm installed here (Debian: slurm-wlm, slurm-client)?"
            ))
        })?;
    let mut job_id = String::new();
    if let Some(stdout) = child.stdout.take() {
        let mut first = String::new();
        let _ = BufReader::new(stdout).read_line(&mut first);
        // `--parsable` prints `id` or `id;cluster`.
        job_id = first.trim().split(';').next().unwrap_or("").to_owned();
    }
    if !job_id.is_empty() {
        submitted(&job_id);
    }
    let output = child
        .wait_with_output()
        .map_err(|e| SweepError::Slurm(format!("sbatch: {e}")))?;
    if job_id.is_empty() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        return Err(SweepError::Slurm(format!(
            "sbatch refused {}: {}",
            job.path.display(),
            stderr.trim()
        )));
    }
    Ok(Submitted {
        job_id,
        succeeded: wait.then_some(output.status.success()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrays_are_ranges_of_consecutive_tasks() {
        assert_eq!(array_spec(&[0, 1, 2, 3, 5, 7, 8, 9]), "0-3,5,7-9");
        assert_eq!(array_spec(&[4]), "4");
        assert_eq!(array_spec(&[9, 8, 8, 1]), "1,8-9");
    }

    #[test]
    fn the_script_runs_each_array_task_with_the_asked_resources() {
        let options = SlurmOptions {
            partition: Some("short".into()),
            time: Some("00:10:00".into()),
            mem: Some("2G".into()),
            max_parallel: Some(4),
            cpus_per_task: None,
            binary: PathBuf::from("/opt/it's/xface"),
        };
        let text = script(Path::new("/data/study"), &[0, 1, 2, 5], &options).unwrap();
        assert_eq!(
            text,
            "#!/bin/sh\n\
             # Written by `xface sweep slurm`: the study's unfinished tasks as a job array.\n\
             #SBATCH --job-name=xface-sweep\n\
             #SBATCH --array=0-2,5%4\n\
             #SBATCH --output=/data/study/logs/task-%a.out\n\
             #SBATCH --cpus-per-task=1\n\
             #SBATCH --partition=short\n\
             #SBATCH --time=00:10:00\n\
             #SBATCH --mem=2G\n\
             exec '/opt/it'\\''s/xface' sweep run '/data/study' --task \"$SLURM_ARRAY_TASK_ID\"\n"
        );
    }

    #[test]
    fn values_that_would_break_a_sbatch_line_are_refused() {
        let options = |partition: &str| SlurmOptions {
            partition: Some(partition.into()),
            time: None,
            mem: None,
            max_parallel: None,
            cpus_per_task: None,
            binary: PathBuf::from("/opt/xface"),
        };
        let err = script(Path::new("/data/study"), &[0], &options("short\nrm -rf ~"))
            .unwrap_err()
            .to_string();
        assert!(
            err.ends_with("--partition `short\\nrm -rf ~` holds '\\n', which a #SBATCH line cannot carry (letters, digits and _.,:+-/= only)"),
            "{err}"
        );
        let err = script(Path::new("/data/my study%j"), &[0], &options("short"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("the study path `/data/my study%j` holds ' '"),
            "{err}"
        );
    }
}
