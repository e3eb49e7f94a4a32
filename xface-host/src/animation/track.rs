//! FAPs from a video of a face: MediaPipe's face mesh, run by the tracker module this crate
//! carries (`assets/track/mediapipe_face.py`), as a Python animation source.
//!
//! **API boundary:** a video's path and [`TrackOptions`] in, an [`AnimationSource`] out
//! ([`open_video`]); [`track_video`] samples it into a FAP file. The module is loaded through
//! the Python bridge like any `.py` plugin: it needs the bridge, and `mediapipe==0.10.14` in
//! the bridge's Python (the last release whose wheel carries the face model offline).
//!
//! **Invariant:** the tracker's FAP directions and units are the host's own: the module is
//! written with `FAP_TABLE` generated from [`crate::mpeg4::FAP_TABLE`] above it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use xface_plugin_api::{AnimationSource, FaceState, SourceContext, SourceError};

use super::sampling::{Progress, Timing, TimingError};
use crate::formats::fap::{FapHeader, FapRecord, FapWriteError, FapWriter};
use crate::mpeg4::{FAP_TABLE, FapMotion, FapUnit};
use crate::plugins::{PluginError, Registry, UnknownName};

/// The tracker's source name, as the module registers it.
const TRACKER_SOURCE: &str = "mediapipe-face";

const TRACKER_MODULE: &str = include_str!("../../assets/track/mediapipe_face.py");

/// How a video is tracked; the defaults are the module's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackOptions {
    /// When the neutral face is, in seconds from the start.
    pub neutral: f64,
    /// How long the neutral face is averaged over, in seconds.
    pub neutral_window: f64,
    /// The One-Euro filter's cutoff at rest, in Hz (0: no filter).
    pub min_cutoff: f64,
    /// How much the filter's cutoff rises with speed.
    pub beta: f64,
}

impl Default for TrackOptions {
    fn default() -> Self {
        TrackOptions {
            neutral: 0.0,
            neutral_window: 0.2,
            min_cutoff: 5.0,
            beta: 0.002,
        }
    }
}

impl TrackOptions {
    /// The source's params for `video`, in RON.
    fn params(&self, video: &Path) -> String {
        format!(
            "(input: {:?}, neutral: {:?}, neutral_window: {:?}, min_cutoff: {:?}, beta: {:?})",
            video.to_string_lossy(),
            self.neutral,
            self.neutral_window,
            self.min_cutoff,
            self.beta
        )
    }
}

/// Why a video could not be tracked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrackError {
    /// The tracker module could not be loaded (no Python bridge, a Python without numpy).
    #[error(transparent)]
    Plugin(#[from] PluginError),
    /// The module registered no tracker.
    #[error(transparent)]
    Unknown(#[from] UnknownName),
    /// The video could not be opened or tracked; the message says why (no face, no
    /// mediapipe, not a video).
    #[error("tracking {video}: {error}")]
    Source {
        /// The video.
        video: PathBuf,
        /// Why (said in the message, so not a `source` too).
        error: SourceError,
    },
    /// The tracker module could not be written where the bridge loads it from.
    #[error("cannot write the tracker module {path}: {error}")]
    Module {
        /// Where.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// The FAP file could not be written.
    #[error(transparent)]
    Write(#[from] FapWriteError),
    /// The frame rate is out of range.
    #[error(transparent)]
    Timing(#[from] TimingError),
}

/// The tracker module as the bridge loads it: the FAP table, then the module.
pub fn tracker_module() -> String {
    let mut table = String::from(
        "# Written by xface from xface_core::mpeg4::FAP_TABLE: FAP -> (feature point, axis, sign, unit).\nFAP_TABLE = {\n",
    );
    for info in FAP_TABLE.iter() {
        let (Some(unit), Some(point)) = (info.unit, info.feature_points.first()) else {
            continue;
        };
        let (axis, sign) = match info.motion() {
            FapMotion::Translation(direction) | FapMotion::Rotation(direction) => {
                let axis = direction.iter().position(|c| *c != 0.0).unwrap_or(0);
                (axis, direction[axis])
            }
            _ => continue,
        };
        let _ = writeln!(
            table,
            "    {}: ({:?}, {axis}, {sign:?}, {:?}),",
            info.number,
            point.to_string(),
            unit_name(unit)
        );
    }
    table.push_str("}\n\n");
    table + TRACKER_MODULE
}

fn unit_name(unit: FapUnit) -> &'static str {
    match unit {
        FapUnit::Es => "ES",
        FapUnit::Irisd => "IRISD",
        FapUnit::Ens => "ENS",
        FapUnit::Mns => "MNS",
        FapUnit::Mw => "MW",
        FapUnit::Au => "AU",
    }
}

/// Writes the tracker module into a folder of its own under the temporary folder (named by
/// its contents, so runs of one version share it) and gives its path.
fn written_module() -> Result<PathBuf, TrackError> {
    let text = tracker_module();
    let digest = text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    let folder = std::env::temp_dir().join(format!("xface-tracker-{digest:016x}"));
    let path = folder.join("mediapipe_face.py");
    if std::fs::read_to_string(&path).is_ok_and(|found| found == text) {
        return Ok(path);
    }
    let failed = |error| TrackError::Module {
        path: path.clone(),
        error,
    };
    std::fs::create_dir_all(&folder).map_err(failed)?;
    // Written beside and renamed: a run that reads it meanwhile sees all of it or none.
    let partial = folder.join(format!("mediapipe_face.{}.partial", std::process::id()));
    let written = std::fs::write(&partial, &text).and_then(|()| std::fs::rename(&partial, &path));
    if let Err(error) = written {
        let _ = std::fs::remove_file(&partial); // a full disk leaves nothing half-written
        return Err(failed(error));
    }
    Ok(path)
}

/// The video at `video` as an animation source: its FAPs tracked as it is sampled.
pub fn open_video(
    video: &Path,
    options: &TrackOptions,
) -> Result<Box<dyn AnimationSource>, TrackError> {
    let module = written_module()?;
    let mut registry = Registry::empty();
    registry.load_library(&module)?;
    registry
        .source(TRACKER_SOURCE)?
        .factory
        .create(Some(&options.params(video)), &SourceContext::default())
        .map_err(|error| TrackError::Source {
            video: video.to_owned(),
            error,
        })
}

/// A video tracked into a FAP file.
#[derive(Clone, Debug, PartialEq)]
pub struct Tracked {
    /// The FAP file's bytes.
    pub bytes: Vec<u8>,
    /// Its frames.
    pub frames: u32,
    /// Its frame rate.
    pub fps: f64,
    /// Seconds spent tracking.
    pub seconds: f64,
    /// What the tracker said: frames without a face and the values it held.
    pub notices: Vec<String>,
}

impl Tracked {
    /// Frames tracked a second.
    pub fn speed(&self) -> f64 {
        f64::from(self.frames) / self.seconds.max(1e-9)
    }
}

/// Tracks `video` into a FAP file at `fps` (default: the video's rate), its header named
/// `name`, telling `progress` of each frame.
pub fn track_video(
    video: &Path,
    options: &TrackOptions,
    fps: Option<f64>,
    name: &str,
    progress: &mut dyn Progress,
) -> Result<Tracked, TrackError> {
    let started = Instant::now();
    let mut source = open_video(video, options)?;
    let timing = source.timing();
    let rate = fps.or(timing.frame_rate).unwrap_or(25.0);
    let timing = Timing::new(rate, timing.duration.unwrap_or(0.0))?;
    let header = FapHeader {
        version: "2.1".to_owned(),
        name: name.replace(char::is_whitespace, "_"),
        fps: timing.fps(),
        frame_count: timing.frame_count(),
    };
    let mut writer = FapWriter::new(Vec::new(), &header)?;
    let mut notices = Vec::new();
    let mut state = FaceState::new();
    progress.start(timing.frame_count());
    for index in timing.frames() {
        state.clear();
        source
            .sample(timing.time_of(index), &mut state)
            .map_err(|error| TrackError::Source {
                video: video.to_owned(),
                error,
            })?;
        for notice in source.notices() {
            progress.notice(&notice);
            notices.push(notice);
        }
        writer.write(&FapRecord {
            index,
            frame: state.faps.clone(),
        })?;
        progress.tick();
    }
    progress.finish();
    Ok(Tracked {
        bytes: writer.finish()?,
        frames: timing.frame_count(),
        fps: timing.fps(),
        seconds: started.elapsed().as_secs_f64(),
        notices,
    })
}
