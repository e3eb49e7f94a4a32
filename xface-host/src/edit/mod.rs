//! Editing a face config, XfaceEd's job: feature points, FAPU, zones, regions and their
//! deformers, morph targets.
//!
//! - [`ops`]: the operations, each a function of the config and its loaded meshes; the
//!   editor's buttons and `xface fdp auto-zones|fapu|mirror` call the same ones.
//! - [`session`]: a config being edited, with undo/redo and saving that never loses what the
//!   file had (atomic writes; unknown fields and comments guarded).
//! - [`ui`] (feature `editor`): the desktop editor (`xface edit`), egui on wgpu.

pub mod ops;
pub mod session;
#[cfg(feature = "editor")]
pub mod ui;

pub use ops::EditError;
pub use session::{EditSession, SessionError};
