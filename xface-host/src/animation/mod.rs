//! Animation sources: what makes a face move over time.
//!
//! Everything that animates is an [`AnimationSource`] (time in, [`FaceState`] out), built-in
//! or loaded from a plugin, listed by the registry:
//! - `fap` ([`fap_stream`]): MPEG-4 FAP files and streams, held or interpolated;
//! - `anim` and `phonemes` ([`speech`]): Xface `.anim` scripts and phoneme timings in the
//!   keyframe blender ([`keyframes`]) with lip sync ([`lipsync`]);
//! - `arkit` ([`arkit`]): ARKit blendshape takes from CSV;
//! - text to speech ([`tts`]) gives the phonemes and the WAV for `xface say`.
//!
//! [`layers`] stacks sources with an explicit rule; [`inputs`] builds the stack a user names
//! (files, speech, SMIL, plugin layers). A face turns a state into geometry with
//! [`crate::face::Face::deform_state`], whose blend rule is in [`crate::face::morph`].
//! [`sampling`] samples a source at a frame rate (timing checked once, then clear → sample);
//! [`crate::play`] puts a face under it.

pub mod arkit;
pub mod fap_stream;
pub mod inputs;
pub mod keyframes;
pub mod layers;
pub mod lipsync;
pub mod retarget;
pub mod sampling;
pub mod smil;
pub mod speech;
pub mod track;
pub mod tts;

use std::sync::Arc;

pub use xface_plugin_api::{AnimationSource, FaceState, SourceContext, SourceFactory};

use xface_plugin_api::Deformer;

use crate::config::FaceConfig;
use crate::plugins::Registry;

/// The built-in source factories: `fap`, `anim`, `phonemes`, `arkit`.
fn builtin_sources() -> [Arc<dyn SourceFactory>; 4] {
    [
        Arc::new(fap_stream::FapSourceFactory),
        Arc::new(speech::AnimSourceFactory),
        Arc::new(speech::PhonemeSourceFactory),
        Arc::new(arkit::ArkitSourceFactory),
    ]
}

/// The built-in deformers: `raised-cosine` (Xface's), `rbf`, `ffd`.
fn builtin_deformers() -> [Arc<dyn Deformer>; 3] {
    [
        Arc::new(xface_raised_cosine::RaisedCosine),
        Arc::new(xface_rbf::Rbf),
        Arc::new(xface_ffd::Ffd),
    ]
}

// The built-in plugins are registered as a group here, a floor above the registry, which is a
// plain container and knows no source or deformer (bevy's `DefaultPlugins`).
impl Registry {
    /// The built-in deformers (`raised-cosine`, `rbf`, `ffd`) and sources (`fap`, `anim`,
    /// `phonemes`, `arkit`).
    pub fn with_builtins() -> Registry {
        let mut registry = Registry::empty();
        builtin_deformers()
            .into_iter()
            .for_each(|d| registry.push_builtin_deformer(d));
        builtin_sources()
            .into_iter()
            .for_each(|s| registry.push_builtin_source(s));
        registry
    }
}

/// What a face config offers sources: its morph target names and phoneme maps.
pub fn context_of(config: &FaceConfig) -> SourceContext {
    SourceContext {
        morph_targets: config
            .morph_targets
            .iter()
            .map(|t| t.name.clone())
            .collect(),
        phoneme_maps: config
            .phoneme_maps
            .iter()
            .map(|m| xface_plugin_api::PhonemeMap {
                language: m.language.clone(),
                phoneme_set: m.phoneme_set.clone(),
                visemes: m
                    .visemes
                    .iter()
                    .map(|(p, v)| (p.clone(), v.clone()))
                    .collect(),
            })
            .collect(),
    }
}
