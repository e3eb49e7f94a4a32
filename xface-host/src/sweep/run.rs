//! Running the tasks of a plan: one (`xface sweep run STUDY --task K`, what a Slurm array task
//! does), or every unfinished one on this machine (`--local`).
//!
//! **Invariant:** `STUDY/tasks/K/` exists only for a finished task, whole: a run writes into a
//! private folder and renames it into place, so a task killed midway leaves nothing that looks
//! finished. A task that fails writes `STUDY/tasks/K.failed.log` instead, removed when it
//! succeeds.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::SweepError;
use super::file::SweepInput;
use super::plan::{Plan, PlannedTask, face_hash, input_hash};
use crate::animation::inputs::{AnimationSpec, Inputs, Spoken};
use crate::animation::sampling::{Recorded, Timing};
use crate::compare::CompareError;
use crate::compare::report::{Summary, write_csv};
use crate::compare::study::{Measured, Study};
use crate::compare::truth::{TruthStudy, TruthSummary};
use crate::config::ConfigFile;
use crate::limits::MAX_SWEEP_JOBS;
use crate::play::export::write_obj_frames;
use crate::play::playback::Playback;
use crate::plugins::Registry;
use crate::render::video::{self, VideoOptions, VideoOutput};
use crate::render::{View, config_camera};

/// The folder of the tasks' results in a study.
pub(crate) const TASKS_FOLDER: &str = "tasks";
/// A finished task's summary, in its folder.
pub(crate) const RESULT_FILE: &str = "result.json";
/// A finished task's metrics, in its folder.
pub(crate) const METRICS_FILE: &str = "metrics.csv";

/// Where task `id`'s results are.
pub(crate) fn task_folder(study: &Path, id: u32) -> PathBuf {
    study.join(TASKS_FOLDER).join(id.to_string())
}

/// Where task `id`'s failure is told.
pub fn failure_log(study: &Path, id: u32) -> PathBuf {
    study.join(TASKS_FOLDER).join(format!("{id}.failed.log"))
}

/// Where a Slurm array task's output goes.
pub fn slurm_log(study: &Path, id: u32) -> PathBuf {
    study.join("logs").join(format!("task-{id}.out"))
}

/// How far a task is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TaskState {
    /// Its results are in place.
    Finished,
    /// Its last run failed (the log says why).
    Failed,
    /// Not run, or killed before it ended.
    Missing,
}

/// The state of task `id`.
pub(crate) fn task_state(study: &Path, id: u32) -> TaskState {
    if task_folder(study, id).join(RESULT_FILE).exists() {
        TaskState::Finished
    } else if failure_log(study, id).exists() {
        TaskState::Failed
    } else {
        TaskState::Missing
    }
}

/// Every task's state, in plan order.
pub fn status(study: &Path, plan: &Plan) -> Vec<(u32, TaskState)> {
    plan.tasks
        .iter()
        .map(|t| (t.id, task_state(study, t.id)))
        .collect()
}

/// A finished task's `result.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskResult {
    /// The task's number.
    pub task: u32,
    /// The face's name.
    pub face: String,
    /// The input's name.
    pub input: String,
    /// The comparison's summary: inputs with hashes, frames, every setting's metrics (of a
    /// truth task: its inputs and no metrics).
    pub summary: Summary,
    /// A truth task's scores against its target shapes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<TruthSummary>,
    /// Where the time went, ms.
    pub timings: TaskTimings,
    /// What the animation fell back on.
    pub notices: Vec<String>,
}

/// Where a task's time went, in milliseconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskTimings {
    /// Loading, sampling, binding and measuring every setting.
    pub measure_ms: f64,
    /// Writing OBJ frames and videos.
    pub outputs_ms: f64,
    /// The whole task.
    pub total_ms: f64,
}

/// What running a task did.
#[derive(Clone, Debug, PartialEq)]
pub enum Ran {
    /// It had finished before; nothing was run.
    AlreadyFinished,
    /// It ran and finished.
    Finished(Box<TaskResult>),
}

/// Runs task `id` of `plan` into `study` under every setting; a finished task is left alone
/// unless `force`. On failure the error is also written to the task's failure log.
pub fn run_task(
    study: &Path,
    plan: &Plan,
    id: u32,
    registry: &Registry,
    force: bool,
) -> Result<Ran, SweepError> {
    let task = plan.task(id)?;
    if !force && task_state(study, id) == TaskState::Finished {
        return Ok(Ran::AlreadyFinished);
    }
    let tasks = study.join(TASKS_FOLDER);
    std::fs::create_dir_all(&tasks).map_err(|e| SweepError::io(&tasks, &e))?;
    remove_killed_runs(&tasks, id);
    let partial = tasks.join(format!(".{id}.partial-{}", std::process::id()));
    let outcome = run_into(&partial, plan, task, registry).and_then(|result| {
        put_in_place(&partial, &task_folder(study, id))?;
        Ok(result)
    });
    let log = failure_log(study, id);
    match outcome {
        Ok(result) => {
            if log.exists() {
                std::fs::remove_file(&log).map_err(|e| SweepError::io(&log, &e))?;
            }
            Ok(Ran::Finished(Box::new(result)))
        }
        Err(error) => {
            let _ = std::fs::remove_dir_all(&partial);
            let text = format!(
                "task {id} ({} × {}) failed:\n{error}\n",
                task.face_name(),
                task.input_name()
            );
            crate::files::write_atomic(&log, text.as_bytes(), true)
                .map_err(|e| SweepError::io(&log, &e))?;
            Err(error)
        }
    }
}

/// Removes what earlier runs of task `id` that were killed left (`.K.partial-PID`).
fn remove_killed_runs(tasks: &Path, id: u32) {
    let prefix = format!(".{id}.partial-");
    let Ok(entries) = std::fs::read_dir(tasks) else {
        return;
    };
    for entry in entries.flatten() {
        if entry.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// Runs a task into `folder` (made afresh).
fn run_into(
    folder: &Path,
    plan: &Plan,
    task: &PlannedTask,
    registry: &Registry,
) -> Result<TaskResult, SweepError> {
    let started = Instant::now();
    if folder.exists() {
        std::fs::remove_dir_all(folder).map_err(|e| SweepError::io(folder, &e))?;
    }
    std::fs::create_dir_all(folder).map_err(|e| SweepError::io(folder, &e))?;
    let face = task
        .face
        .clone()
        .unwrap_or_else(|| PathBuf::from(crate::builtin::HEAD_CONFIG_NAME));
    unchanged(face, &task.face_sha256, face_hash(task.face.as_deref())?)?;
    let input = task
        .input
        .pattern()
        .map_or_else(|| PathBuf::from(task.input_name()), PathBuf::from);
    unchanged(input, &task.input_sha256, input_hash(&task.input)?)?;
    if let SweepInput::Truth(targets) = &task.input {
        return run_truth(folder, plan, task, Path::new(targets), registry, started);
    }

    let study = Study {
        face: task.face.clone(),
        animation: animation(task, plan),
        contenders: plan.contenders()?,
        regions: plan.regions.clone(),
        reference: plan.reference,
        output: folder.to_owned(),
        command: vec![format!("xface sweep run --task {}", task.id)],
        ..Study::default()
    };
    let measured = study.measure(registry, &|_, _| {})?;
    let summary = study.summarise(&measured, registry)?;
    let csv = folder.join(METRICS_FILE);
    write_csv(&csv, &measured.results).map_err(|e| SweepError::io(&csv, &e))?;
    let measure_ms = started.elapsed().as_secs_f64() * 1000.0;

    let outputs_started = Instant::now();
    let notices = measured.notices.clone();
    write_outputs(folder, plan, task, measured)?;
    let outputs_ms = outputs_started.elapsed().as_secs_f64() * 1000.0;

    let result = TaskResult {
        task: task.id,
        face: task.face_name(),
        input: task.input_name(),
        summary,
        timings: TaskTimings {
            measure_ms,
            outputs_ms,
            total_ms: started.elapsed().as_secs_f64() * 1000.0,
        },
        notices,
        truth: None,
    };
    write_result(folder, &result)?;
    Ok(result)
}

fn write_result(folder: &Path, result: &TaskResult) -> Result<(), SweepError> {
    let path = folder.join(RESULT_FILE);
    let json = serde_json::to_string_pretty(result).map_err(|e| SweepError::io(&path, &e))?;
    crate::files::write_atomic(&path, json.as_bytes(), true).map_err(|e| SweepError::io(&path, &e))
}

/// A truth task: every setting scored against the target shapes in `targets`
/// ([`TruthStudy`], without its contact sheet), into `folder`.
fn run_truth(
    folder: &Path,
    plan: &Plan,
    task: &PlannedTask,
    targets: &Path,
    registry: &Registry,
    started: Instant,
) -> Result<TaskResult, SweepError> {
    let command = vec![format!("xface sweep run --task {}", task.id)];
    let study = TruthStudy {
        face: task.face.clone(),
        truth: targets.to_owned(),
        contenders: plan.contenders()?,
        regions: plan.regions.clone(),
        output: folder.to_owned(),
        force: true,
        command: command.clone(),
        ..TruthStudy::default()
    };
    let report = study.run(registry, &|_, _| {})?;
    let csv = folder.join(METRICS_FILE);
    write_csv(&csv, &[]).map_err(|e| SweepError::io(&csv, &e))?;
    let summary = Summary {
        tool: report.summary.tool.clone(),
        inputs: std::iter::once(report.summary.face.clone())
            .chain(report.summary.targets.iter().map(|t| t.file.clone()))
            .collect(),
        command,
        fps: 0.0,
        frames: report.summary.targets.len() as u32,
        regions: plan.regions.clone(),
        reference: plan
            .settings
            .get(plan.reference)
            .map(|s| s.label.clone())
            .unwrap_or_default(),
        deformers: Vec::new(),
    };
    let measure_ms = started.elapsed().as_secs_f64() * 1000.0;
    let result = TaskResult {
        task: task.id,
        face: task.face_name(),
        input: task.input_name(),
        summary,
        timings: TaskTimings {
            measure_ms,
            outputs_ms: 0.0,
            total_ms: measure_ms,
        },
        notices: Vec::new(),
        truth: Some(report.summary),
    };
    write_result(folder, &result)?;
    Ok(result)
}

/// Refuses a planned file whose hash changed.
fn unchanged(path: PathBuf, planned: &str, now: String) -> Result<(), SweepError> {
    if now == planned {
        return Ok(());
    }
    Err(SweepError::Changed {
        path,
        planned: planned.to_owned(),
        now,
    })
}

/// The animation of a task's input, at the plan's rate and length.
fn animation(task: &PlannedTask, plan: &Plan) -> AnimationSpec {
    let mut inputs = Inputs::default();
    let mut spoken = Spoken::Nothing;
    match &task.input {
        SweepInput::Fap(path) => inputs.fap = Some(path.clone()),
        SweepInput::Anim(path) => inputs.anim = Some(path.into()),
        SweepInput::Pho(path) => {
            inputs.pho = Some(path.into());
            inputs.pho_format = plan.pho_format;
        }
        SweepInput::Arkit(path) => inputs.arkit = Some(path.into()),
        SweepInput::Video(path) => inputs.video = Some(path.into()),
        SweepInput::Smil(path) => spoken = Spoken::Smil(path.into()),
        SweepInput::Say(text) => spoken = Spoken::Say(text.clone()),
        // Run by `run_truth`: no animation.
        SweepInput::Truth(_) => {}
    }
    AnimationSpec {
        inputs,
        spoken,
        fps: plan.fps,
        duration: plan.duration,
        ..AnimationSpec::default()
    }
}

/// OBJ frames (`obj/<setting>/`) and videos (`video/<setting>.<ext>`) of every setting, as the
/// plan asks: each setting's face plays the states the comparison sampled.
fn write_outputs(
    folder: &Path,
    plan: &Plan,
    task: &PlannedTask,
    measured: Measured,
) -> Result<(), SweepError> {
    let outputs = &plan.outputs;
    if !outputs.obj_frames && outputs.video.is_none() {
        return Ok(());
    }
    let file = ConfigFile::read_or_builtin(task.face.as_deref()).map_err(CompareError::from)?;
    // `states.len()` frames at `fps`.
    let duration = measured.states.len() as f64 / measured.fps;
    let timing = Timing::new(measured.fps, duration)
        .map_err(|e| SweepError::Output(format!("the sampled animation: {e}")))?;
    for (setting, result) in plan.settings.iter().zip(measured.results) {
        let slug = slug(&setting.label);
        let sampler = Recorded::new(measured.states.clone(), timing).into_sampler();
        let mut playback = Playback::new(result.face, sampler);
        if outputs.obj_frames {
            let frames = folder.join("obj").join(&slug);
            write_obj_frames(&mut playback, &frames, "frame", true, &mut ())
                .map_err(|e| SweepError::Output(e.to_string()))?;
        }
        if let Some(extension) = &outputs.video {
            let videos = folder.join("video");
            std::fs::create_dir_all(&videos).map_err(|e| SweepError::io(&videos, &e))?;
            let name = match extension.as_str() {
                "png" => slug.clone(),
                ext => format!("{slug}.{ext}"),
            };
            let view = View {
                camera: config_camera(&file.config),
                ..View::default()
            };
            let options = VideoOptions {
                force: true,
                ..VideoOptions::default()
            };
            let output = VideoOutput::of(&videos.join(name));
            video::write(&mut playback, view, &output, options, &mut ())
                .map_err(|e| SweepError::Output(e.to_string()))?;
        }
    }
    Ok(())
}

/// A label as a file name: `rbf (support: 1.5)` → `rbf-support-1.5`.
pub(crate) fn slug(label: &str) -> String {
    let mut slug = String::new();
    for c in label.chars() {
        if c.is_ascii_alphanumeric() || c == '.' || c == '_' {
            slug.push(c);
        } else if !slug.ends_with('-') {
            slug.push('-');
        }
    }
    // Dots stay inside (`1.5`), never alone: `..` must not name a folder above the study's.
    match slug.trim_matches(['-', '.']) {
        "" => "setting".to_owned(),
        slug => slug.to_owned(),
    }
}

/// Moves a finished task's folder into place, replacing an older result.
fn put_in_place(partial: &Path, folder: &Path) -> Result<(), SweepError> {
    if folder.exists() {
        let old = folder.with_extension(format!("old-{}", std::process::id()));
        std::fs::rename(folder, &old).map_err(|e| SweepError::io(folder, &e))?;
        std::fs::rename(partial, folder).map_err(|e| SweepError::io(folder, &e))?;
        std::fs::remove_dir_all(&old).map_err(|e| SweepError::io(&old, &e))?;
    } else {
        std::fs::rename(partial, folder).map_err(|e| SweepError::io(folder, &e))?;
    }
    Ok(())
}

/// What a local run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LocalRun {
    /// Tasks run and finished now.
    pub ran: Vec<u32>,
    /// Tasks that had finished before.
    pub already: Vec<u32>,
    /// Tasks that failed, with why.
    pub failed: Vec<(u32, String)>,
}

/// Runs every unfinished task of `plan` (every task with `force`) on `jobs` threads in all,
/// tasks in parallel; `progress(done, total)` after each task. Killed, it can be run again and
/// does only what is left.
pub fn run_local(
    study: &Path,
    plan: &Plan,
    registry: &Registry,
    jobs: usize,
    force: bool,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<LocalRun, SweepError> {
    let (already, todo): (Vec<u32>, Vec<u32>) = plan
        .tasks
        .iter()
        .map(|t| t.id)
        .partition(|&id| !force && task_state(study, id) == TaskState::Finished);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.clamp(1, MAX_SWEEP_JOBS))
        .build()
        .map_err(|e| SweepError::Invalid(format!("cannot start {jobs} threads: {e}")))?;
    let total = todo.len() as u64;
    let done = AtomicU64::new(0);
    let outcomes: Vec<(u32, Result<Ran, SweepError>)> = pool.install(|| {
        todo.par_iter()
            .map(|&id| {
                let outcome = run_task(study, plan, id, registry, force);
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                (id, outcome)
            })
            .collect()
    });
    let mut run = LocalRun {
        already,
        ..LocalRun::default()
    };
    for (id, outcome) in outcomes {
        match outcome {
            Ok(_) => run.ran.push(id),
            Err(e) => run.failed.push((id, e.to_string())),
        }
    }
    Ok(run)
}
