//! The animation source interface: time in, [`FaceState`] out.
//!
//! A source is made by a [`SourceFactory`] (what the registry lists and a plugin exports) from
//! its params, and then sampled: [`AnimationSource::sample`] fills a [`FaceState`] for a time
//! in seconds from the start of the animation. Sources are sampled at increasing times while
//! playing; a player that jumps calls [`AnimationSource::seek`] first.

use std::fmt;

use crate::deformer::{ParamsError, PluginInfo};
use crate::fap::FapFrame;

/// What a source says about a face at one instant: FAP values with their presence mask, and
/// morph-target weights by name. Nothing else: the host turns it into geometry.
///
/// Weights are kept by name in first-use order; [`FaceState::clear`] zeroes them but keeps the
/// names, so a source that sets the same targets every frame allocates nothing after the first.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FaceState {
    /// The FAPs this source sets (absent ones are left to other sources or to neutral).
    pub faps: FapFrame,
    weights: Vec<(String, f32)>,
}

impl From<FapFrame> for FaceState {
    /// A state of these FAPs and no morph-target weight.
    fn from(faps: FapFrame) -> FaceState {
        FaceState {
            faps,
            weights: Vec::new(),
        }
    }
}

impl FaceState {
    /// A state that sets nothing.
    pub fn new() -> FaceState {
        FaceState::default()
    }

    /// Back to setting nothing: no FAP present, every weight 0.
    pub fn clear(&mut self) {
        self.faps = FapFrame::new();
        self.weights.iter_mut().for_each(|(_, w)| *w = 0.0);
    }

    /// The weight of a morph target (0 when unset).
    pub fn weight(&self, name: &str) -> f32 {
        self.weights
            .iter()
            .find(|(n, _)| n == name)
            .map_or(0.0, |&(_, w)| w)
    }

    /// Sets the weight of a morph target.
    pub fn set_weight(&mut self, name: &str, weight: f32) {
        *self.slot(name) = weight;
    }

    /// Adds to the weight of a morph target.
    pub fn add_weight(&mut self, name: &str, weight: f32) {
        *self.slot(name) += weight;
    }

    /// The non-zero weights, in first-use order.
    pub fn weights(&self) -> impl Iterator<Item = (&str, f32)> + '_ {
        self.weights
            .iter()
            .filter(|(_, w)| *w != 0.0)
            .map(|(n, w)| (n.as_str(), *w))
    }

    fn slot(&mut self, name: &str) -> &mut f32 {
        let index = match self.weights.iter().position(|(n, _)| n == name) {
            Some(index) => index,
            None => {
                self.weights.push((name.to_owned(), 0.0));
                self.weights.len() - 1
            }
        };
        &mut self.weights[index].1
    }
}

/// What a source knows about its own timing.
#[derive(Clone, Copy, PartialEq, Debug, Default)]
pub struct SourceTiming {
    /// Length in seconds, when the source ends (a file); `None` for a live or endless source.
    pub duration: Option<f64>,
    /// The rate its data comes at, when it has one (a FAP file's fps).
    pub frame_rate: Option<f64>,
}

/// What the face offers a source when it is made: the morph targets it can drive and its
/// phoneme → viseme tables.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct SourceContext {
    /// Names of the face's morph targets.
    pub morph_targets: Vec<String>,
    /// The face's phoneme → viseme tables.
    pub phoneme_maps: Vec<PhonemeMap>,
}

/// A phoneme → viseme table of the face.
#[derive(Clone, PartialEq, Eq, Debug, Default)]
pub struct PhonemeMap {
    /// Language, e.g. `english`.
    pub language: String,
    /// Phoneme set, e.g. `festival`, `sapi`, `mbrola-it`.
    pub phoneme_set: String,
    /// Phoneme symbol → viseme morph target name.
    pub visemes: Vec<(String, String)>,
}

/// Why a source could not be made or sampled.
#[derive(Clone, PartialEq, Eq, Debug)]
#[non_exhaustive]
pub enum SourceError {
    /// The params are not valid for this source.
    Params(ParamsError),
    /// The source's input is malformed or could not be read; the message says where.
    Input(String),
    /// The source cannot do this (e.g. seek back in a stream it has already consumed).
    Unsupported(String),
    /// The source failed (a plugin panicked, an internal error).
    Failed(String),
}

impl SourceError {
    /// An invalid value for `param`.
    pub fn param(param: &str, message: impl Into<String>) -> SourceError {
        SourceError::Params(ParamsError::param(param, message))
    }
}

impl From<ParamsError> for SourceError {
    fn from(e: ParamsError) -> SourceError {
        SourceError::Params(e)
    }
}

impl fmt::Display for SourceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SourceError::Params(e) => e.fmt(f),
            SourceError::Input(message) | SourceError::Unsupported(message) => f.write_str(message),
            SourceError::Failed(message) => write!(f, "source failed: {message}"),
        }
    }
}

impl std::error::Error for SourceError {}

/// Makes sources of one kind from their params: what the registry lists by name.
pub trait SourceFactory: Send + Sync {
    /// Its name, version, description and parameters (asked once, when registered).
    fn info(&self) -> PluginInfo;
    /// A new source, at time 0.
    fn create(
        &self,
        params: Option<&str>,
        context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError>;
}

/// A stream of face states over time.
pub trait AnimationSource: Send {
    /// Duration and frame rate, when known.
    fn timing(&self) -> SourceTiming;
    /// Fills `state` (cleared by the caller) for `time` seconds from the start. Times past the
    /// end give the last state.
    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError>;
    /// Prepares to be sampled from `time` on, earlier or later than the last sample.
    fn seek(&mut self, time: f64) -> Result<(), SourceError> {
        let _ = time;
        Ok(())
    }
    /// Back to the start.
    fn reset(&mut self) -> Result<(), SourceError> {
        self.seek(0.0)
    }
    /// What the source fell back on that a user should hear about, once each (a phoneme with
    /// no viseme, a morph target the face lacks); drained by the call.
    fn notices(&mut self) -> Vec<String> {
        Vec::new()
    }
}

/// Xface's keyframe interpolation curve: `3w² − 2w³` for `w` clamped to `0..=1` (zero slope at
/// both ends, so successive transitions join without a kink).
pub fn smoothstep(w: f64) -> f64 {
    let w = w.clamp(0.0, 1.0);
    w * w * (3.0 - 2.0 * w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fap::FapId;

    #[test]
    fn clearing_keeps_names_and_zeroes_weights() {
        let mut state = FaceState::new();
        state.set_weight("blink", 0.5);
        state.add_weight("blink", 0.25);
        state.add_weight("joy", 1.0);
        state.faps.set(FapId::new(3).unwrap(), 100.0);
        assert_eq!(state.weight("blink"), 0.75);
        assert_eq!(
            state.weights().collect::<Vec<_>>(),
            [("blink", 0.75), ("joy", 1.0)]
        );
        state.clear();
        assert_eq!(state.weights().count(), 0);
        assert_eq!(state.faps.present_count(), 0);
        assert_eq!(state.weights.len(), 2, "names kept for reuse");
    }

    #[test]
    fn smoothstep_is_xfaces_cubic() {
        assert_eq!(smoothstep(0.0), 0.0);
        assert_eq!(smoothstep(1.0), 1.0);
        assert_eq!(smoothstep(0.5), 0.5);
        assert!((smoothstep(0.6) - 0.648).abs() < 1e-12);
        assert_eq!(smoothstep(-1.0), 0.0);
        assert_eq!(smoothstep(2.0), 1.0);
    }
}
