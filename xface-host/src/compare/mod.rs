//! Several deformers on the same animation, measured against each other: what `xface compare`
//! reports.
//!
//! Every contender is a face loaded with one deformer for every chosen region (the others keep
//! the config's own). All play exactly the same [`FaceState`] sequence, sampled once. The
//! contenders play in step, frame by frame, so memory does not grow with the animation's
//! length; the metrics of each frame ([`metrics::FrameMetrics`]) are computed in parallel
//! (rayon), one contender per task; the cost columns come from a second, sequential pass, so contenders do
//! not slow each other down. Everything but the cost columns is deterministic.

pub mod metrics;
pub mod report;
pub mod sheet;
pub mod side_by_side;
pub mod study;
pub mod truth;
pub mod viewer;

use std::time::Instant;

use rayon::prelude::*;
use xface_plugin_api::FaceState;

use crate::config::{ConfigFile, DeformerChoice};
use crate::face::{Face, LoadOptions, Pose, load_face};
use crate::play::playback::{FrameError, Step, play_state};
use crate::plugins::Registry;
use metrics::{FrameMetrics, RestGeometry};

/// One deformer to compare.
#[derive(Clone, Debug, PartialEq)]
pub struct Contender {
    /// A label for tables and plots (the deformer name, with params when given).
    pub label: String,
    /// The deformer and its params.
    pub choice: DeformerChoice,
}

/// What a comparison found for one contender.
pub struct Result {
    /// The contender.
    pub contender: Contender,
    /// Its deformer's version.
    pub version: String,
    /// Where its deformer comes from (`built-in` or a library path).
    pub origin: String,
    /// Time to load the face with it (binding every region), milliseconds.
    pub bind_ms: f64,
    /// One row per frame.
    pub frames: Vec<FrameMetrics>,
    /// Its face.
    pub face: Face,
}

/// A contender loaded: it, its face, and the time the face took to load (ms).
pub(crate) type Loaded = (Contender, Face, f64);

/// Why a comparison could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// The face config could not be read.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// The animation could not be made.
    #[error(transparent)]
    Input(#[from] crate::animation::inputs::InputError),
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] xface_plugin_api::SourceError),
    /// Params for a contender that do not parse, or name no contender.
    #[error("params {spec}: {reason}")]
    Params {
        /// The `NAME:RON` spec.
        spec: String,
        /// What is wrong.
        reason: String,
    },
    /// A deformer named twice.
    #[error("deformer {0} is given twice")]
    Twice(String),
    /// The reference names no contender.
    #[error("the reference {0} is not one of the deformers compared")]
    Reference(String),
    /// The report folder holds a report, and replacing it was not asked for.
    #[error("{} holds a report already; pass --force to replace it", .0.display())]
    ReportExists(std::path::PathBuf),
    /// A file of the report could not be written.
    #[error("cannot write {}: {reason}", .path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        reason: String,
    },
    /// `metrics.csv` does not read back.
    #[error("{0}")]
    Readback(String),
    /// A contender's face does not load.
    #[error("deformer `{label}` does not load on this face:\n{problems}")]
    Load {
        /// The contender.
        label: String,
        /// The problems, one per line.
        problems: String,
    },
    /// Nothing to compare.
    #[error("give at least one deformer")]
    NoContenders,
    /// A contender's deformer failed on a frame: its region would be measured at rest.
    #[error("deformer `{label}`: {error}")]
    Frame {
        /// The contender.
        label: String,
        /// The frame and the region (in the message: not a `source`, so it is said once).
        error: FrameError,
    },
    /// A truth folder with more targets than a comparison holds.
    #[error("{}: holds {found} target OBJs, over {} (limits::MAX_TRUTH_TARGETS): each is held whole while every deformer is scored", .folder.display(), crate::limits::MAX_TRUTH_TARGETS)]
    TooManyTargets {
        /// The folder.
        folder: std::path::PathBuf,
        /// How many OBJs it holds.
        found: usize,
    },
}

/// Loads one face per contender (`regions`: only those regions switch).
pub fn load_contenders(
    file: &ConfigFile,
    registry: &Registry,
    contenders: &[Contender],
    regions: Option<&[String]>,
) -> std::result::Result<Vec<Loaded>, CompareError> {
    if contenders.is_empty() {
        return Err(CompareError::NoContenders);
    }
    contenders
        .iter()
        .map(|contender| {
            let options = LoadOptions {
                deformer: Some(contender.choice.clone()),
                regions: regions.map(<[String]>::to_vec),
                ..LoadOptions::default()
            };
            let started = Instant::now();
            let (check, face) = load_face(file, registry, &options);
            let bind_ms = started.elapsed().as_secs_f64() * 1000.0;
            let face = face.ok_or_else(|| CompareError::Load {
                label: contender.label.clone(),
                problems: check
                    .problems
                    .iter()
                    .map(|p| format!("  {p}"))
                    .collect::<Vec<_>>()
                    .join("\n"),
            })?;
            Ok((contender.clone(), face, bind_ms))
        })
        .collect()
}

/// Plays `states` (one per frame, at `fps`) on every contender and measures them against the
/// contender at `reference`; `progress` is called once per contender and frame measured.
///
/// The contenders play in step, frame by frame, so a comparison holds one pose per contender
/// however long the animation is. A frame a contender's deformer fails on ends the comparison
/// with [`CompareError::Frame`] (the first contender, in order, that failed on it).
pub fn compare(
    loaded: Vec<Loaded>,
    registry: &Registry,
    states: &[FaceState],
    fps: f64,
    reference: usize,
    progress: &(dyn Fn() + Sync),
) -> std::result::Result<Vec<Result>, CompareError> {
    let reference = reference.min(loaded.len().saturating_sub(1));
    let geometries: Vec<RestGeometry> = loaded
        .par_iter()
        .map(|(_, face, _)| RestGeometry::new(face))
        .collect();
    let moving: Vec<Vec<u32>> = loaded
        .iter()
        .map(|(_, face, _)| moving_in_either(face, &loaded[reference].1))
        .collect();
    let mut poses: Vec<Pose> = loaded.iter().map(|(_, face, _)| face.rest_pose()).collect();
    let mut frames: Vec<Vec<FrameMetrics>> = vec![Vec::with_capacity(states.len()); loaded.len()];
    for (index, state) in (0..).zip(states) {
        let mut rows = loaded
            .par_iter()
            .zip(&mut poses)
            .zip(&geometries)
            .map(|(((contender, face, _), pose), geometry)| {
                let row = measure_frame(face, geometry, state, pose, index, fps);
                progress();
                row.map_err(|error| CompareError::Frame {
                    label: contender.label.clone(),
                    error,
                })
            })
            .collect::<Vec<_>>()
            .into_iter()
            // Sequentially: the first contender that failed, whatever order rayon ran them in.
            .collect::<std::result::Result<Vec<FrameMetrics>, CompareError>>()?;
        let reference_positions = &poses[reference].positions;
        rows.par_iter_mut()
            .zip(&poses)
            .zip(&geometries)
            .zip(&moving)
            .for_each(|(((row, pose), geometry), moving)| {
                geometry.compare(&pose.positions, reference_positions, moving, row);
            });
        frames.iter_mut().zip(rows).for_each(|(f, row)| f.push(row));
    }
    Ok(loaded
        .into_iter()
        .zip(frames)
        .map(|((contender, face, bind_ms), mut frames)| {
            time_frames(&face, states, &mut frames);
            let entry = registry.deformer(&contender.choice.name).ok();
            Result {
                version: entry.map(|e| e.info.version.clone()).unwrap_or_default(),
                origin: entry.map(|e| e.origin.to_string()).unwrap_or_default(),
                contender,
                bind_ms,
                frames,
                face,
            }
        })
        .collect())
}

/// The vertices either face moves: where a contender and the reference may differ.
fn moving_in_either(face: &Face, reference: &Face) -> Vec<u32> {
    let mut moving: Vec<u32> = face.moving().to_vec();
    moving.extend_from_slice(reference.moving());
    moving.sort_unstable();
    moving.dedup();
    moving
}

/// Plays one frame into `pose` and measures what needs only this deformer (positions: the
/// metrics need no normals).
fn measure_frame(
    face: &Face,
    geometry: &RestGeometry,
    state: &FaceState,
    pose: &mut Pose,
    index: u32,
    fps: f64,
) -> std::result::Result<FrameMetrics, FrameError> {
    play_state(face, state, pose, index, Step::Positions)?;
    let mut row = FrameMetrics {
        frame: index,
        time: f64::from(index) / fps,
        ..FrameMetrics::default()
    };
    let errors = face.feature_point_errors(pose);
    geometry.measure(&pose.positions, &errors, &mut row);
    Ok(row)
}

/// The cost of each frame, measured alone: the median of five runs, microseconds.
fn time_frames(face: &Face, states: &[FaceState], frames: &mut [FrameMetrics]) {
    let mut pose = face.rest_pose();
    for (state, row) in states.iter().zip(frames) {
        let mut runs = [0.0f64; 5];
        for run in &mut runs {
            let started = Instant::now();
            face.deform_state(state, &mut pose);
            *run = started.elapsed().as_secs_f64() * 1e6;
        }
        runs.sort_by(f64::total_cmp);
        row.apply_us = runs[2];
    }
}
