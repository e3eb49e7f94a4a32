//! Animation sampled into a FAP file a player or renderer plays: `xface bake` and `xface say`.

use std::path::Path;
use std::time::{Duration, Instant};

use xface_plugin_api::SourceError;

use crate::animation::inputs::{InputError, Inputs};
use crate::animation::sampling::{Sampler, Timing, TimingError};
use crate::animation::tts::{Speech, TtsEngine, synthesise};
use crate::face::Face;
use crate::formats::fap::{FapHeader, FapRecord, FapWriteError, FapWriter};
use crate::plugins::Registry;

/// Why an animation could not be baked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BakeError {
    /// The animation could not be made.
    #[error(transparent)]
    Input(#[from] InputError),
    /// It could not be sampled.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The FAP file could not be written.
    #[error(transparent)]
    Write(#[from] FapWriteError),
    /// The frame rate or length is out of range.
    #[error(transparent)]
    Timing(#[from] TimingError),
}

/// A FAP file baked.
#[derive(Clone, Debug, PartialEq)]
pub struct Baked {
    /// Its bytes.
    pub bytes: Vec<u8>,
    /// Its frames.
    pub frames: u32,
    /// What the sources fell back on, once each.
    pub notices: Vec<String>,
}

/// Samples `sampler` at every frame, blends in `face`'s FAP-defined morph targets, and writes
/// the FAP file (its header named `name`, spaces made `_`).
pub fn bake_fap(face: &Face, sampler: &mut Sampler, name: &str) -> Result<Baked, BakeError> {
    let timing = sampler.timing();
    let header = FapHeader {
        version: "2.1".to_owned(),
        name: name.replace(char::is_whitespace, "_"),
        fps: timing.fps(),
        frame_count: timing.frame_count(),
    };
    let mut writer = FapWriter::new(Vec::new(), &header)?;
    for index in timing.frames() {
        let state = sampler.state_at(timing.time_of(index))?;
        let frame = face.state_faps(state);
        writer.write(&FapRecord { index, frame })?;
    }
    Ok(Baked {
        bytes: writer.finish()?,
        frames: timing.frame_count(),
        notices: sampler.notices(),
    })
}

/// Speech made and baked: what `xface say` writes and reports.
pub struct Said {
    /// The synthesis: the WAV, the phonemes and their file.
    pub speech: Speech,
    /// The lip-synced animation as a FAP file.
    pub baked: Baked,
    /// The animation's frames.
    pub timing: Timing,
    /// From the start to the first frame deformed: what a live agent waits before the face
    /// moves.
    pub first_frame: Duration,
}

impl Said {
    /// When the last phoneme ends, in seconds.
    pub fn phonemes_end(&self) -> f64 {
        self.speech.phonemes.duration()
    }
}

/// How [`say`] speaks.
#[derive(Clone, Debug)]
pub struct SayOptions {
    /// The synthesiser.
    pub engine: TtsEngine,
    /// Frames per second of the FAP file.
    pub fps: f64,
    /// The lip sync's language and options; its layers go on top of the speech.
    pub inputs: Inputs,
}

/// Speaks `text` into `stem.wav` and phonemes, lip-syncs it on `face` (whose config offers
/// `context`), and bakes the FAP file.
pub fn say(
    text: &str,
    options: &SayOptions,
    stem: &Path,
    face: &Face,
    context: &xface_plugin_api::SourceContext,
    registry: &Registry,
) -> Result<Said, BakeError> {
    let SayOptions {
        engine,
        fps,
        inputs,
    } = options;
    let fps = *fps;
    let started = Instant::now();
    let speech = synthesise(text, engine, stem).map_err(InputError::from)?;
    let timeline = inputs.speech(&speech.phonemes, speech.format, context)?;
    let source = inputs.build(context, registry, Some(Box::new(timeline)))?;
    let timing = Timing::new(fps, speech.phonemes.duration())?;
    let mut sampler = Sampler::new(Box::new(source), timing);
    let mut pose = face.rest_pose();
    sampler.deform(0.0, face, &mut pose)?;
    let first_frame = started.elapsed();
    let name = stem
        .file_stem()
        .map_or("xface-rs".into(), |s| s.to_string_lossy().into_owned());
    let baked = bake_fap(face, &mut sampler, &name)?;
    Ok(Said {
        speech,
        baked,
        timing,
        first_frame,
    })
}
