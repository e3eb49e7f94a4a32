//! Rendering a face with wgpu: offscreen for `xface render` and tests, into a window for
//! `xface play`, from the same pipeline ([`gpu::FaceRenderer`]).
//!
//! - [`scene`]: the face prepared for drawing (corners, colours, materials, camera).
//! - [`gpu`]: the adapter, the pipeline, offscreen targets and read-back.
//! - [`video`]: a playback written out as PNG, PNG frames, GIF or MP4 (ffmpeg, with audio).
//! - [`stage`]: what a live player shows, shared with the window that draws it.
//! - [`window`] (feature `window`): a face in a window — `xface play`, `xface serve --window`.
//!
//! Without a GPU, wgpu renders on the CPU through Mesa's lavapipe (`mesa-vulkan-drivers`).

pub mod gpu;
pub mod scene;
pub mod stage;
pub mod video;
#[cfg(feature = "window")]
pub mod window;

pub use gpu::{FaceRenderer, Gpu, Offscreen, PixelRect, RenderError, Targets, View};
pub use scene::{Camera, Scene};

/// The background of renders and windows when none is chosen: `#26282e`.
pub(crate) const DEFAULT_BACKGROUND: [f32; 3] = [38.0 / 255.0, 40.0 / 255.0, 46.0 / 255.0];

/// The camera a face config names, if it names one.
pub fn config_camera(config: &crate::config::FaceConfig) -> Option<Camera> {
    config.camera.as_ref().map(|c| Camera {
        eye: c.eye.into(),
        target: c.target.into(),
        fov_y: c.fov_degrees.to_radians(),
    })
}
