//! Fitting sequences: a folder of OBJs (one frame each, by file name) or an animation played on
//! the face (a blendshape take through the face's own targets), written as a FAP file.

use std::path::{Path, PathBuf};

use xface_plugin_api::{FapFrame, SourceError};

use super::{Fit, FitError, Fitter, TargetShape};
use crate::animation::sampling::{Progress, Sampler, Timing, TimingError};
use crate::formats::fap::{FapHeader, FapRecord, FapWriteError, FapWriter};
use crate::limits::MAX_FRAMES;

/// Why a sequence could not be fitted.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SequenceError {
    /// A frame could not be fitted.
    #[error("frame {frame}: {source}")]
    Fit {
        /// The frame, from 0.
        frame: u32,
        /// Why.
        source: FitError,
    },
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The folder could not be listed.
    #[error("{folder}: {source}")]
    Folder {
        /// The folder.
        folder: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The folder holds no OBJ, or more than a FAP file may have frames.
    #[error(
        "{folder}: expected 1 to {MAX_FRAMES} `.obj` files (limits::MAX_FRAMES), found {found}"
    )]
    FrameCount {
        /// The folder.
        folder: String,
        /// How many it holds.
        found: usize,
    },
    /// The FAP file could not be written.
    #[error(transparent)]
    Write(#[from] FapWriteError),
    /// The frame rate is out of range.
    #[error(transparent)]
    Timing(#[from] TimingError),
}

/// The `.obj` files of a folder, by name: the frames of a sequence.
pub fn obj_files(folder: &Path) -> Result<Vec<PathBuf>, SequenceError> {
    let name = || folder.display().to_string();
    let entries = std::fs::read_dir(folder).map_err(|source| SequenceError::Folder {
        folder: name(),
        source,
    })?;
    let mut files = Vec::new();
    for entry in entries {
        let path = entry
            .map_err(|source| SequenceError::Folder {
                folder: name(),
                source,
            })?
            .path();
        let is_obj = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if is_obj && path.is_file() {
            files.push(path);
        }
        if files.len() > MAX_FRAMES as usize {
            break;
        }
    }
    if files.is_empty() || files.len() > MAX_FRAMES as usize {
        return Err(SequenceError::FrameCount {
            folder: name(),
            found: files.len(),
        });
    }
    files.sort();
    Ok(files)
}

/// Fits each file, in order.
pub fn fit_files(
    fitter: &Fitter<'_>,
    files: &[PathBuf],
    progress: &mut dyn Progress,
) -> Result<Vec<Fit>, SequenceError> {
    progress.start(files.len() as u32);
    let mut fits = Vec::with_capacity(files.len());
    for (frame, file) in files.iter().enumerate() {
        let fit = TargetShape::read(file, fitter.face())
            .map_err(FitError::from)
            .and_then(|target| fitter.fit(&target))
            .map_err(|source| SequenceError::Fit {
                frame: frame as u32,
                source,
            })?;
        fits.push(fit);
        progress.tick();
    }
    progress.finish();
    Ok(fits)
}

/// Fits every frame of `sampler` played on the fitter's face: the pose, the head's turn
/// applied, is the target.
pub fn fit_played(
    fitter: &Fitter<'_>,
    sampler: &mut Sampler,
    progress: &mut dyn Progress,
) -> Result<Vec<Fit>, SequenceError> {
    let face = fitter.face();
    let timing = sampler.timing();
    progress.start(timing.frame_count());
    let mut pose = face.rest_pose();
    let mut fits = Vec::with_capacity(timing.frame_count() as usize);
    for frame in timing.frames() {
        sampler.deform(timing.time_of(frame), face, &mut pose)?;
        let target = TargetShape::Vertices {
            first: 0,
            positions: face.world_positions(&pose),
        };
        let fit = fitter
            .fit(&target)
            .map_err(|source| SequenceError::Fit { frame, source })?;
        fits.push(fit);
        progress.tick();
    }
    progress.finish();
    Ok(fits)
}

/// The fits as a FAP file at `fps`, its header named `name`: values rounded to whole units, as
/// FAP streams carry them (half a unit is 1/2048 of a FAPU).
pub fn fap_file(fits: &[Fit], fps: f64, name: &str) -> Result<Vec<u8>, SequenceError> {
    Timing::new(fps, fits.len() as f64 / fps)?;
    let header = FapHeader {
        version: "2.1".to_owned(),
        name: name.replace(char::is_whitespace, "_"),
        fps,
        frame_count: fits.len() as u32,
    };
    let mut writer = FapWriter::new(Vec::new(), &header)?;
    for (index, fit) in fits.iter().enumerate() {
        let mut frame = FapFrame::new();
        for (fap, value) in fit.faps.low_level() {
            let rounded = value.round();
            if rounded != 0.0 {
                frame.set(fap, rounded);
            }
        }
        writer.write(&FapRecord {
            index: index as u32,
            frame,
        })?;
    }
    Ok(writer.finish()?)
}
