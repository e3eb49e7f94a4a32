//! The Xface-rs host runtime: MPEG-4 talking heads as a library.
//!
//! It reads what a researcher brings — a face mesh (OBJ), its RON face config, the original
//! Xface's `.fap`, `.fdp` and `.pho` files — into one model of an MPEG-4 face, deforms it with a
//! deformer per region (built-in or a plugin's), and plays animation on it frame by frame;
//! every problem is reported with the file, line and column where it is. Everything the `xface`
//! command does is here, behind cargo features (all on by default):
//!
//! | feature   | adds                                                            |
//! |-----------|-----------------------------------------------------------------|
//! | (core)    | tables, formats, configs, meshes, faces, animation, plugins     |
//! | `render`  | [`render`]: offscreen wgpu rendering, video output              |
//! | `window`  | [`render::window`]: `xface play`, `xface serve --window`        |
//! | `editor`  | [`edit::ui`]: the face editor                                   |
//! | `compare` | [`compare`]: deformers measured against each other, the report  |
//! | `gltf`    | [`gltf`]: a face and its animation as glTF 2.0 (`xface export`)  |
//! | `net`     | [`net::server`]: the player as a server (the protocol and the client are core) |
//! | `cli`     | the `xface` binary                                              |
//!
//! `default-features = false` gives the core alone, without wgpu, winit, eframe, plotters,
//! clap or indicatif.
//!
//! # Example
//!
//! The built-in head plays the project's own FAP file; the jaw opens at frame 40:
//!
//! ```
//! use xface_host::animation::fap_stream::{Sampling, open_fap};
//! use xface_host::animation::sampling::Sampler;
//! use xface_host::play::playback::Playback;
//! use xface_host::face::{LoadOptions, open_face};
//! use xface_host::plugins::Registry;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let registry = Registry::with_builtins();
//! let face = open_face(None, &registry, &LoadOptions::default())?.face;
//! let fap = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/examples/hello.fap");
//! let sampler = Sampler::of(open_fap(fap, Sampling::Hold)?, None, None)?;
//! let mut playback = Playback::new(face, sampler);
//! assert_eq!(playback.timing().frame_count(), 100);
//!
//! let rest = playback.face().rest_positions().to_vec();
//! let frame = playback.frame(40)?;
//! let moved = frame
//!     .pose
//!     .positions
//!     .iter()
//!     .zip(&rest)
//!     .filter(|(p, r)| p != r)
//!     .count();
//! assert!(moved > 100, "{moved} vertices moved at {} s", frame.time);
//! # Ok(())
//! # }
//! ```
//!
//! Code map (ARCHITECTURE.md at the repository's root has the invariants of each), from the
//! ground up; a room imports only rooms below its own (a test keeps it so):
//! - [`mpeg4`], [`formats`], [`mesh`], [`diag`], [`limits`], [`files`]: the ground floor, the
//!   crate `xface_core` re-exported (the standard's tables; the Xface file formats and phoneme
//!   timings; OBJ meshes; located errors; every limit; atomic writes).
//! - [`plugins`]: the registry of deformers and animation sources, built-in and dynamic.
//! - [`builtin`]: the built-in faces, generated.
//! - [`config`]: the RON face config (schema v1), its validation, and `.fdp` import/export.
//! - [`face`], [`placement`]: a loaded face and its per-frame pipeline (controls, deformers,
//!   rigid parts, normals); feature points placed on a mesh by rules.
//! - [`animation`]: animation sources, the inputs a user names, sampling at a frame rate.
//! - [`play`]: a face played: the playback loop, the clock, baking, OBJ frames.
//! - [`fit`], [`render`]: FAP values fitted to target shapes (`xface fit`); wgpu rendering,
//!   offscreen, to video and in a window.
//! - [`gltf`], [`edit`]: a face as glTF 2.0 (`xface export`); editing a face config.
//! - [`compare`], [`net`]: deformers measured against each other and against real target
//!   shapes (`xface compare`, `--truth`); remote
//!   control over Xface's protocol (`xface serve`, `xface client`).
//! - [`sweep`]: studies over faces, inputs and deformer settings, here or on Slurm.
//! - `demo` (feature `cli`): the project's main job, `xface demo`.
//!
//! [`prelude`] has the types an embedding program uses most, in one `use`.

pub mod animation;
pub mod builtin;
#[cfg(feature = "compare")]
pub mod compare;
pub mod config;
#[cfg(feature = "cli")]
pub mod demo;
pub mod edit;
pub mod face;
pub mod fit;
#[cfg(feature = "gltf")]
pub mod gltf;
pub mod net;
pub mod placement;
pub mod play;
pub mod plugins;
pub mod prelude;
#[cfg(feature = "render")]
pub mod render;
#[cfg(feature = "sweep")]
pub mod sweep;

pub use xface_core::{diag, files, formats, limits, mesh, mpeg4};
pub use xface_plugin_api as plugin_api;
