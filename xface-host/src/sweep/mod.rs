//! Deformer studies over a corpus: every face × every animation, each run under every deformer
//! setting of a grid, on this machine or as a Slurm job array — what `xface sweep` does.
//!
//! A study is a folder. [`plan::plan`] expands a [sweep file](file::SweepFile) into numbered
//! tasks, one per (face, input) pair, in `STUDY/plan.json` with the hashes of their inputs; the
//! plan is deterministic. [`run::run_task`] runs one task under every setting (the face bound
//! once per setting, the animation sampled once) and moves its results into `STUDY/tasks/K/`
//! in one rename, so a task is finished or not, never half; [`run::run_local`] runs every
//! unfinished task on this machine. [`slurm`] writes and submits a job array over the
//! unfinished tasks instead — Slurm schedules, we do not. [`merge::merge`] makes one report
//! over the finished tasks, identical (timings aside) however they ran.

pub mod file;
pub mod merge;
pub mod plan;
pub mod run;
pub mod slurm;

use std::path::PathBuf;

use crate::compare::CompareError;

/// Why a sweep could not be planned, run or merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The sweep file, or what it names, is wrong (the message says where).
    #[error("{0}")]
    Invalid(String),
    /// A file could not be read or written.
    #[error("{}: {reason}", .path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The study folder has no plan.
    #[error("{} has no plan.json: run `xface sweep plan SWEEP.ron -o {}` first", .0.display(), .0.display())]
    NoPlan(PathBuf),
    /// The study folder holds the plan of another sweep.
    #[error("{} holds the plan of another sweep (or of this one before it changed); give a new folder, or --force to replace the plan and drop its results", .0.display())]
    PlanExists(PathBuf),
    /// A task number the plan does not have.
    #[error("the plan has tasks 0 to {}, not {task}", .count.saturating_sub(1))]
    NoTask {
        /// The number asked for.
        task: u32,
        /// How many tasks there are.
        count: usize,
    },
    /// A planned file changed since the plan was made.
    #[error("{} changed since the plan was made (its SHA-256 was {planned}, is {now}); plan the sweep again", .path.display())]
    Changed {
        /// The file.
        path: PathBuf,
        /// Its hash in the plan.
        planned: String,
        /// Its hash now.
        now: String,
    },
    /// The comparison of a task failed.
    #[error(transparent)]
    Compare(#[from] CompareError),
    /// Writing a task's OBJ frames or video failed.
    #[error("{0}")]
    Output(String),
    /// Slurm is not there, or refused the job.
    #[error("{0}")]
    Slurm(String),
}

impl SweepError {
    fn io(path: &std::path::Path, error: &dyn std::fmt::Display) -> SweepError {
        SweepError::Io {
            path: path.to_owned(),
            reason: error.to_string(),
        }
    }
}
