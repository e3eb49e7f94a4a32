//! What to animate, as a user names it: files, text to speak, an SMIL-Agent script, plugin
//! layers — turned into one layered source and its timing.
//!
//! **API boundary:** plain data in ([`Inputs`], [`AnimationSpec`]), a [`Sampler`] out. The
//! command line fills these from its flags; a program fills them itself.

use std::path::{Path, PathBuf};

use xface_plugin_api::{AnimationSource, SourceContext, SourceError};

use super::arkit::ArkitSource;
use super::fap_stream::{Sampling, open_fap};
use super::keyframes::Timeline;
use super::layers::{LayerMode, Layered};
use super::lipsync::LipSyncOptions;
use super::retarget::Retarget;
use super::sampling::{Sampler, TimingError};
use super::smil::{self, SmilError};
use super::speech::{FormatChoice, anim_timeline, lipsync_timeline, read_phoneme_file};
use super::track::{TrackError, TrackOptions, open_video};
use super::tts::{TtsEngine, TtsError, synthesise};
use crate::config::split_choice;
use crate::formats::phonemes::{PhonemeFormat, PhonemeTimeline};
use crate::plugins::{Registry, UnknownName};

/// The frame rate an ARKit take's `HH:MM:SS:FF` timecodes count frames at, unless told.
const ARKIT_FRAME_RATE: f64 = 60.0;

/// Why an animation could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// A source could not be made or read.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// A layer could not be made.
    #[error("layer `{spec}`: {source}")]
    Layer {
        /// The layer as given, `NAME` or `NAME:PARAMS`.
        spec: String,
        /// Why.
        source: SourceError,
    },
    /// A layer names no registered source.
    #[error(transparent)]
    UnknownSource(#[from] UnknownName),
    /// No input at all.
    #[error(
        "no animation: give a FAP file, an .anim script, phonemes, an ARKit take, a video or a layer"
    )]
    Empty,
    /// The video could not be tracked.
    #[error(transparent)]
    Track(#[from] TrackError),
    /// The speech could not be synthesised.
    #[error(transparent)]
    Speech(#[from] TtsError),
    /// The SMIL-Agent script could not be read, spoken or timed.
    #[error(transparent)]
    Script(#[from] SmilError),
    /// The frame rate or length is out of range, or missing for an endless animation.
    #[error(transparent)]
    Timing(#[from] TimingError),
}

/// A source layered on the files: `NAME` or `NAME:PARAMS` (PARAMS in RON, e.g.
/// `idle:(seed: 3)`), and whether it replaces or adds to what is below.
#[derive(Clone, Debug, PartialEq)]
pub struct Layer {
    /// The source, as given.
    pub spec: String,
    /// How it combines with the layers below.
    pub mode: LayerMode,
}

/// The animation inputs, layered bottom to top in this order: `fap`, `anim`, `pho`, `arkit`,
/// `video`, then each of `layers` in turn.
#[derive(Clone, Debug)]
pub struct Inputs {
    /// A FAP file (`-` reads a FAP stream from standard input).
    pub fap: Option<String>,
    /// How to sample the FAP file between its frames.
    pub sampling: Sampling,
    /// An Xface `.anim` script.
    pub anim: Option<PathBuf>,
    /// Phoneme timings (`.pho` of Xface, MBROLA or Greta/MARY, MaryXML, Furhat JSON,
    /// Festival `.segs`) to lip-sync.
    pub pho: Option<PathBuf>,
    /// The format of `pho`; told from its contents when `None` (a file that fits several
    /// readings is then refused).
    pub pho_format: Option<PhonemeFormat>,
    /// The language of the face's phoneme map for `pho` and speech.
    pub language: String,
    /// Lip-sync options (the shortest viseme hold, …) for `pho` and speech.
    pub lipsync: LipSyncOptions,
    /// An ARKit blendshape take (CSV).
    pub arkit: Option<PathBuf>,
    /// How the take's blendshapes reach the face.
    pub retarget: Retarget,
    /// A video of a face, tracked into FAPs (`track`: MediaPipe through the Python bridge).
    pub video: Option<PathBuf>,
    /// How `video` is tracked.
    pub tracking: TrackOptions,
    /// Sources on top, bottom first.
    pub layers: Vec<Layer>,
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs {
            fap: None,
            sampling: Sampling::Hold,
            anim: None,
            pho: None,
            pho_format: None,
            language: "english".to_owned(),
            lipsync: LipSyncOptions::default(),
            arkit: None,
            retarget: Retarget::Auto,
            video: None,
            tracking: TrackOptions::default(),
            layers: Vec::new(),
        }
    }
}

impl Inputs {
    /// The FAP file, when one is given (not standard input).
    pub(crate) fn fap_file(&self) -> Option<&Path> {
        self.fap.as_deref().filter(|f| *f != "-").map(Path::new)
    }

    /// The input files by role (`fap`, `anim`, `phonemes`, `arkit`), for reports.
    pub fn files(&self) -> Vec<(&'static str, &Path)> {
        [
            ("fap", self.fap_file()),
            ("anim", self.anim.as_deref()),
            ("phonemes", self.pho.as_deref()),
            ("arkit", self.arkit.as_deref()),
            ("video", self.video.as_deref()),
        ]
        .into_iter()
        .filter_map(|(role, path)| path.map(|p| (role, p)))
        .collect()
    }

    /// How the animation is named in messages: its inputs joined by ` + `.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = Vec::new();
        parts.extend(self.fap.clone());
        for path in [&self.anim, &self.pho, &self.arkit, &self.video]
            .into_iter()
            .flatten()
        {
            parts.push(path.display().to_string());
        }
        parts.extend(self.layers.iter().map(|l| format!("layer {}", l.spec)));
        parts.join(" + ")
    }

    /// A file stem for frames of this animation: the first input file's, else `frame`.
    pub fn stem(&self) -> String {
        self.fap_file()
            .or(self.anim.as_deref())
            .or(self.pho.as_deref())
            .or(self.arkit.as_deref())
            .or(self.video.as_deref())
            .and_then(Path::file_stem)
            .map_or("frame".into(), |s| s.to_string_lossy().into_owned())
    }

    /// The layered source these inputs name, with `extra` (speech) put above the files.
    pub fn build(
        &self,
        context: &SourceContext,
        registry: &Registry,
        extra: Option<Box<dyn AnimationSource>>,
    ) -> Result<Layered, InputError> {
        let mut layers = Layered::new();
        if let Some(fap) = &self.fap {
            layers.push(open_fap(fap, self.sampling)?, LayerMode::Set);
        }
        if let Some(anim) = &self.anim {
            let timeline = anim_timeline(anim, context, self.lipsync)?;
            layers.push(Box::new(timeline), LayerMode::Set);
        }
        if let Some(pho) = &self.pho {
            let choice = self
                .pho_format
                .map_or(FormatChoice::Detected, FormatChoice::Named);
            let file = read_phoneme_file(pho, choice)?;
            layers.push(
                Box::new(self.speech(&file.timeline, file.format, context)?),
                LayerMode::Set,
            );
        }
        if let Some(arkit) = &self.arkit {
            let take =
                ArkitSource::read_retargeted(arkit, ARKIT_FRAME_RATE, context, self.retarget)?;
            layers.push(Box::new(take), LayerMode::Set);
        }
        if let Some(video) = &self.video {
            layers.push(open_video(video, &self.tracking)?, LayerMode::Set);
        }
        if let Some(extra) = extra {
            layers.push(extra, LayerMode::Set);
        }
        for layer in &self.layers {
            let (name, params) = split_choice(&layer.spec);
            let source = registry
                .source(name)?
                .factory
                .create(params, context)
                .map_err(|source| InputError::Layer {
                    spec: layer.spec.clone(),
                    source,
                })?;
            layers.push(source, layer.mode);
        }
        if layers.is_empty() {
            return Err(InputError::Empty);
        }
        Ok(layers)
    }

    /// Lip sync for phonemes, in the inputs' language and with their options.
    pub(crate) fn speech(
        &self,
        phonemes: &PhonemeTimeline,
        format: PhonemeFormat,
        context: &SourceContext,
    ) -> Result<Timeline, SourceError> {
        lipsync_timeline(phonemes, format, &self.language, context, self.lipsync)
    }
}

/// Speech an animation is made from, besides its files.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Spoken {
    /// None.
    #[default]
    Nothing,
    /// This text, synthesised and lip-synced.
    Say(String),
    /// An SMIL-Agent script: its speeches synthesised, its affects, gaze and head actions
    /// timed against them.
    Smil(PathBuf),
}

/// Everything an animation is made of: inputs, speech, audio and timing.
#[derive(Clone, Debug, Default)]
pub struct AnimationSpec {
    /// The files and layers.
    pub inputs: Inputs,
    /// Speech to make.
    pub spoken: Spoken,
    /// The synthesiser for `spoken`.
    pub tts: TtsEngine,
    /// Audio to play with the animation (with speech, the speech's WAV when `None`).
    pub wav: Option<PathBuf>,
    /// Frames per second (the animation's own rate when `None`, else 25).
    pub fps: Option<f64>,
    /// Length in seconds (the animation's own when `None`; needed when it does not end).
    pub duration: Option<f64>,
}

/// An animation made: its frames, its audio, and what its making reported.
pub struct Opened {
    /// The source at its frame rate.
    pub sampler: Sampler,
    /// The soundtrack.
    pub audio: Option<PathBuf>,
    /// Notices from the speech (an SMIL element skipped, …).
    pub notices: Vec<String>,
}

/// What an SMIL script's speech is written as, beside the output.
const SMIL_OUTPUTS: [&str; 3] = ["wav", "segs", "anim"];

impl AnimationSpec {
    /// The files making the speech writes at `speech_stem` (none without speech), so a caller
    /// can refuse to overwrite them first.
    pub fn speech_outputs(&self, speech_stem: &Path) -> Vec<PathBuf> {
        match &self.spoken {
            Spoken::Nothing => Vec::new(),
            Spoken::Say(_) => self.tts.outputs(speech_stem).to_vec(),
            Spoken::Smil(_) => SMIL_OUTPUTS
                .iter()
                .map(|e| speech_stem.with_extension(e))
                .collect(),
        }
    }

    /// Makes the animation for a face offering `context`; speech is written at
    /// `speech_stem` (`.wav`, `.segs`, …).
    pub fn open(
        &self,
        context: &SourceContext,
        registry: &Registry,
        speech_stem: &Path,
    ) -> Result<Opened, InputError> {
        let mut audio = self.wav.clone();
        let mut notices = Vec::new();
        let speech: Option<Box<dyn AnimationSource>> = match &self.spoken {
            Spoken::Nothing => None,
            Spoken::Say(text) => {
                let speech = synthesise(text, &self.tts, speech_stem)?;
                audio.get_or_insert(speech.wav.clone());
                let timeline = self
                    .inputs
                    .speech(&speech.phonemes, speech.format, context)?;
                Some(Box::new(timeline))
            }
            Spoken::Smil(path) => {
                let built = smil::speak_file(path, &self.tts, speech_stem)?;
                if let Some(wav) = &built.wav {
                    audio.get_or_insert(wav.clone());
                }
                notices.extend(built.notices);
                let timeline = anim_timeline(&built.anim, context, self.inputs.lipsync)?;
                Some(Box::new(timeline))
            }
        };
        let source = self.inputs.build(context, registry, speech)?;
        let sampler = Sampler::of(Box::new(source), self.fps, self.duration)?;
        Ok(Opened {
            sampler,
            audio,
            notices,
        })
    }
}
