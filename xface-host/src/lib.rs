//! The Xface-rs host runtime.
//!
//! It reads what a researcher brings — a face mesh (OBJ), its RON face config, the original
//! Xface's `.fap`, `.fdp` and `.pho` files — into one model of an MPEG-4 face, and reports
//! every problem with the file, line and column where it is.
//!
//! Code map:
//! - [`animation`]: animation sources (FAP streams, keyframes, lip sync, TTS, ARKit, layers).
//! - [`builtin`]: the built-in head, generated.
//! - [`compare`]: several deformers on one animation, measured (`xface compare`).
//! - [`mpeg4`]: the standard's tables (FAPs, feature points, FAPU).
//! - [`formats`]: readers and writers of the Xface file formats and of phoneme timings.
//! - [`mesh`]: OBJ meshes, with vertices numbered in file order.
//! - [`config`]: the RON face config (schema v1), its validation, and `.fdp` import/export.
//! - [`plugins`]: the deformer registry, built-in and dynamic.
//! - [`placement`]: feature points placed on a mesh by rules (from its blendshapes).
//! - [`face`]: a loaded face and its per-frame pipeline (controls, deformers, rigid parts,
//!   normals).
//! - [`render`]: wgpu rendering, offscreen and windowed.
//! - [`edit`]: editing a face config (`xface edit`, `xface fdp auto-zones|fapu|mirror`).
//! - [`files`]: atomic writes that never replace a file unasked.
//! - [`diag`]: located errors shared by every reader.

pub mod animation;
pub mod builtin;
#[cfg(feature = "compare")]
pub mod compare;
pub mod config;
pub mod diag;
pub mod edit;
pub mod face;
pub mod files;
pub mod formats;
pub mod mesh;
pub mod mpeg4;
#[cfg(feature = "net")]
pub mod net;
pub mod placement;
pub mod plugins;
#[cfg(feature = "render")]
pub mod render;

pub use xface_plugin_api as plugin_api;
