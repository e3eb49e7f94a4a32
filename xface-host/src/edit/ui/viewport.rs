//! The editor's 3D view: the face drawn by the renderer offscreen and shown as an image,
//! an orbiting camera, vertex picking and feature-point markers.

use eframe::egui;
use glam::{Mat4, Vec3, Vec4Swizzles};

use crate::face::{Face, Pose};
use crate::render::{Camera, Offscreen, View};

/// Pixels of the rendered image (square); the view scales it to fit.
pub(crate) const IMAGE_SIZE: u32 = 560;

/// A camera turning about a point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Orbit {
    /// Turn about +y, radians (0: from the front, +z).
    pub yaw: f32,
    /// Tilt, radians (positive: from above).
    pub pitch: f32,
    /// Distance from the target.
    pub distance: f32,
    /// The point looked at.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Orbit {
    /// The orbit through a camera (the renderer's framing of the face).
    pub(crate) fn from_camera(camera: Camera) -> Orbit {
        let offset = camera.eye - camera.target;
        let distance = offset.length().max(1e-6);
        Orbit {
            yaw: offset.x.atan2(offset.z),
            pitch: (offset.y / distance).asin(),
            distance,
            target: camera.target,
            fov_y: camera.fov_y,
        }
    }

    /// The camera on the orbit.
    pub(crate) fn camera(&self) -> Camera {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        Camera {
            eye: self.target + self.distance * Vec3::new(cp * sy, sp, cp * cy),
            target: self.target,
            fov_y: self.fov_y,
        }
    }

    /// Turns by a mouse drag of `delta` pixels.
    pub(crate) fn rotate(&mut self, delta: egui::Vec2) {
        self.yaw -= delta.x * 0.01;
        self.pitch = (self.pitch + delta.y * 0.01).clamp(-1.5, 1.5);
    }

    /// Moves the target with a drag of `delta` pixels in a view `height` pixels high.
    pub(crate) fn pan(&mut self, delta: egui::Vec2, height: f32) {
        let camera = self.camera();
        let forward = (camera.target - camera.eye).normalize_or_zero();
        let right = forward.cross(Vec3::Y).normalize_or_zero();
        let up = right.cross(forward);
        let per_pixel = 2.0 * self.distance * (0.5 * self.fov_y).tan() / height.max(1.0);
        self.target += (-delta.x * right + delta.y * up) * per_pixel;
    }

    /// Moves closer (`steps` > 0) or away.
    pub(crate) fn zoom(&mut self, steps: f32) {
        self.distance *= (-steps * 0.0015).exp();
    }
}

/// The view's renderer and what it shows.
pub(crate) struct Viewport {
    offscreen: Option<Offscreen>,
    /// Why there is no picture (no GPU adapter), when there is none.
    pub error: Option<String>,
    /// The camera.
    pub orbit: Orbit,
    home: Orbit,
    texture: Option<egui::TextureHandle>,
    /// The view-projection of the last picture.
    view_projection: Mat4,
    /// The pixels of the last picture (RGBA8), for snapshots.
    pub pixels: Vec<u8>,
    /// Pictures drawn so far.
    pub renders: u64,
}

impl Viewport {
    /// A view of `face` (any face of the same meshes as the ones shown later).
    pub(crate) fn new(face: &Face) -> Viewport {
        let view = View {
            width: IMAGE_SIZE,
            height: IMAGE_SIZE,
            background: [0.2, 0.21, 0.23],
            ..View::default()
        };
        match Offscreen::new(face, view) {
            Ok(offscreen) => {
                let orbit = Orbit::from_camera(offscreen.camera());
                Viewport {
                    view_projection: offscreen.view_projection(),
                    offscreen: Some(offscreen),
                    error: None,
                    orbit,
                    home: orbit,
                    texture: None,
                    pixels: Vec::new(),
                    renders: 0,
                }
            }
            Err(e) => {
                let orbit =
                    Orbit::from_camera(Camera::framing((Vec3::splat(-1.0), Vec3::splat(1.0)), 1.0));
                Viewport {
                    offscreen: None,
                    error: Some(format!("no 3D view: {e}")),
                    orbit,
                    home: orbit,
                    texture: None,
                    view_projection: Mat4::IDENTITY,
                    pixels: Vec::new(),
                    renders: 0,
                }
            }
        }
    }

    /// Back to the first framing.
    pub(crate) fn reset_camera(&mut self) {
        self.orbit = self.home;
    }

    /// Draws `pose` with per-vertex `colors` and keeps the picture for [`Viewport::show`].
    pub(crate) fn render(&mut self, ctx: &egui::Context, pose: &Pose, colors: &[[f32; 3]]) {
        let Some(offscreen) = &mut self.offscreen else {
            return;
        };
        offscreen.set_camera(self.orbit.camera());
        offscreen.set_colors(Some(colors));
        match offscreen.render(pose) {
            Ok(pixels) => {
                self.pixels = pixels.to_vec();
                let size = [IMAGE_SIZE as usize, IMAGE_SIZE as usize];
                let image = egui::ColorImage::from_rgba_unmultiplied(size, pixels);
                match &mut self.texture {
                    Some(texture) => texture.set(image, egui::TextureOptions::LINEAR),
                    None => {
                        self.texture =
                            Some(ctx.load_texture("face", image, egui::TextureOptions::LINEAR));
                    }
                }
                self.view_projection = offscreen.view_projection();
                self.renders += 1;
            }
            Err(e) => self.error = Some(format!("drawing failed: {e}")),
        }
    }

    /// Shows the picture in the space left; returns the response (drags, clicks) and the
    /// rectangle the image fills.
    pub(crate) fn show(&mut self, ui: &mut egui::Ui) -> (egui::Response, egui::Rect) {
        let available = ui.available_size();
        let side = available.x.min(available.y).max(64.0);
        let (rect, response) = ui.allocate_exact_size(
            egui::vec2(available.x.max(side), available.y.max(side)),
            egui::Sense::click_and_drag(),
        );
        let image_rect = egui::Rect::from_center_size(rect.center(), egui::vec2(side, side));
        match (&self.texture, &self.error) {
            (Some(texture), _) => {
                ui.painter().image(
                    texture.id(),
                    image_rect,
                    egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                    egui::Color32::WHITE,
                );
            }
            (None, error) => {
                let text = error.as_deref().unwrap_or("drawing…");
                ui.painter().text(
                    rect.center(),
                    egui::Align2::CENTER_CENTER,
                    text,
                    egui::FontId::proportional(14.0),
                    egui::Color32::LIGHT_RED,
                );
            }
        }
        response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Canvas, true, "3D view"));
        (response.on_hover_text_at_pointer(HELP), image_rect)
    }

    /// Where a face-space point falls in the image rectangle, and whether it is in front of
    /// the camera.
    pub(crate) fn project(&self, point: Vec3, image_rect: egui::Rect) -> Option<egui::Pos2> {
        let clip = self.view_projection * point.extend(1.0);
        if clip.w <= 0.0 {
            return None;
        }
        let ndc = clip.xyz() / clip.w;
        Some(egui::pos2(
            image_rect.left() + (ndc.x * 0.5 + 0.5) * image_rect.width(),
            image_rect.top() + (0.5 - ndc.y * 0.5) * image_rect.height(),
        ))
    }

    /// The ray from the camera through a point of the image rectangle.
    pub(crate) fn ray(&self, at: egui::Pos2, image_rect: egui::Rect) -> Option<(Vec3, Vec3)> {
        let x = (at.x - image_rect.left()) / image_rect.width() * 2.0 - 1.0;
        let y = 1.0 - (at.y - image_rect.top()) / image_rect.height() * 2.0;
        let inverse = self.view_projection.inverse();
        let near = inverse.project_point3(Vec3::new(x, y, 0.0));
        let far = inverse.project_point3(Vec3::new(x, y, 1.0));
        let direction = (far - near).normalize_or_zero();
        (direction != Vec3::ZERO).then_some((near, direction))
    }
}

const HELP: &str = "drag: turn · right-drag or shift-drag: pan · scroll: zoom · click: the tool";

/// The nearest triangle a ray hits: its index and the distance along the ray
/// (Möller–Trumbore, both sides).
pub(crate) fn hit_triangle(
    origin: Vec3,
    direction: Vec3,
    positions: &[Vec3],
    triangles: impl Iterator<Item = [u32; 3]>,
) -> Option<(usize, f32)> {
    let mut best: Option<(usize, f32)> = None;
    for (i, [a, b, c]) in triangles.enumerate() {
        let (Some(&a), Some(&b), Some(&c)) = (
            positions.get(a as usize),
            positions.get(b as usize),
            positions.get(c as usize),
        ) else {
            continue;
        };
        let (e1, e2) = (b - a, c - a);
        let p = direction.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-12 {
            continue;
        }
        let inv = 1.0 / det;
        let s = origin - a;
        let u = s.dot(p) * inv;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(e1);
        let v = direction.dot(q) * inv;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = e2.dot(q) * inv;
        if t > 0.0 && best.is_none_or(|(_, bt)| t < bt) {
            best = Some((i, t));
        }
    }
    best
}
