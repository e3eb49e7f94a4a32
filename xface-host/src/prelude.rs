//! The types a researcher embedding Xface-rs reaches for first, in one `use`:
//!
//! ```
//! use xface_host::prelude::*;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let registry = Registry::with_builtins();
//! let face = open_face(None, &registry, &LoadOptions::default())?.face;
//! let fap = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/examples/hello.fap");
//! let mut playback = Playback::new(face, Sampler::of(open_fap(fap, Sampling::Hold)?, None, None)?);
//! assert_eq!(playback.frame(40)?.index, 40);
//! # Ok(())
//! # }
//! ```
//!
//! A face and its config, the registry, an animation sampled and played, and what a deformer
//! plugin implements. Everything else is in its room (see the crate's code map).

pub use crate::animation::fap_stream::{Sampling, open_fap};
pub use crate::animation::inputs::{AnimationSpec, Inputs, Spoken};
pub use crate::animation::sampling::{Progress, Sampler, Timing};
pub use crate::config::{ConfigFile, DeformerChoice, FaceConfig};
pub use crate::face::{Face, LoadOptions, Pose, open_face};
pub use crate::play::playback::{Frame, Playback};
pub use crate::plugins::{Origin, Registry};
pub use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, FaceState, LinearDeformer, PluginInfo, Region,
    SparseWeights,
};
