//! A face played: an animation's samples turned into poses, frame after frame, for whatever
//! consumes them. The floor above [`crate::face`] and [`crate::animation`], which know nothing
//! of each other's loop.
//!
//! - [`playback`]: [`playback::Playback`], a sampler and a face (clear → sample → deform), the
//!   pose reused, and the audio that goes with it; [`playback::Frames`], its frames in order,
//!   and [`playback::play_state`], the one frame step every loop over frames runs.
//! - `batch`: [`crate::face::Face::deform_frames`], many frames' positions in one array.
//! - [`export`]: poses as OBJ files in the input's vertex order (`xface deform`).
//! - [`bake`]: animation sampled into a FAP file (`xface bake`, `xface say`).
//! - [`clock`]: the wall clock and soundtrack of real-time players (the window, the server).

pub mod bake;
mod batch;
pub mod clock;
pub mod export;
pub mod playback;
