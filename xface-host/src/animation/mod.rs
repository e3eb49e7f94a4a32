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
//! [`playback`] is the frame loop everything runs (timing checked once, sample, deform), and
//! [`clock`] the wall clock and soundtrack of real-time players.

pub mod arkit;
pub mod bake;
pub mod clock;
pub mod fap_stream;
pub mod inputs;
pub mod keyframes;
pub mod layers;
pub mod lipsync;
pub mod playback;
pub mod smil;
pub mod speech;
pub mod tts;

use std::sync::Arc;

pub use xface_plugin_api::{AnimationSource, FaceState, SourceContext, SourceFactory};

use crate::config::FaceConfig;

/// The built-in source factories: `fap`, `anim`, `phonemes`, `arkit`.
pub fn builtin_sources() -> Vec<Arc<dyn SourceFactory>> {
    vec![
        Arc::new(fap_stream::FapSourceFactory),
        Arc::new(speech::AnimSourceFactory),
        Arc::new(speech::PhonemeSourceFactory),
        Arc::new(arkit::ArkitSourceFactory),
    ]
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
