//! The contact sheet of a comparison: the same frames under each deformer, then the difference
//! from the reference as heat maps, in one PNG.

use std::path::Path;

use glam::Vec3;
use xface_plugin_api::FaceState;

use crate::face::{Face, Pose};
use crate::render::scene::srgb_to_linear;
use crate::render::{Offscreen, RenderError, View};

/// Where along the sequence the sheet's columns are, as fractions of its length.
const COLUMNS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

/// Heat-map colours from dark blue (no difference) to yellow (the largest), linear.
pub fn heat(t: f32) -> [f32; 3] {
    const STOPS: [[f32; 3]; 5] = [
        [0.27, 0.00, 0.33],
        [0.23, 0.32, 0.55],
        [0.13, 0.57, 0.55],
        [0.37, 0.79, 0.38],
        [0.99, 0.91, 0.14],
    ];
    let t = t.clamp(0.0, 1.0) * 4.0;
    let i = (t.floor() as usize).min(3);
    let f = t - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| srgb_to_linear(a[k] + (b[k] - a[k]) * f))
}

fn distance(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    Vec3::from(*a).distance(Vec3::from(*b))
}

/// Five frames of `states` under each face (rows), then the difference from the face at
/// `reference` of each other face as a heat map (rows), `size` pixels a picture, into `path`.
pub fn contact_sheet(
    faces: &[&Face],
    states: &[FaceState],
    reference: usize,
    size: u32,
    path: &Path,
) -> Result<(), RenderError> {
    let columns: Vec<usize> = COLUMNS
        .iter()
        .map(|f| ((states.len() as f64 - 1.0) * f).round() as usize)
        .collect();
    let view = View {
        width: size,
        height: size,
        ..View::default()
    };
    // The default framing: the face from brows to chin fills each picture.
    let mut offscreen = Offscreen::new(faces[reference], view)?;
    let poses: Vec<Vec<Pose>> = faces
        .iter()
        .map(|face| {
            columns
                .iter()
                .map(|&k| {
                    let mut pose = face.rest_pose();
                    face.deform_state(&states[k], &mut pose);
                    pose
                })
                .collect()
        })
        .collect();
    let others: Vec<usize> = (0..faces.len()).filter(|&i| i != reference).collect();
    let largest = others
        .iter()
        .flat_map(|&i| poses[i].iter().zip(&poses[reference]))
        .flat_map(|(a, b)| {
            a.positions
                .iter()
                .zip(&b.positions)
                .map(|(p, q)| distance(p, q))
        })
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let rows = faces.len() + others.len();
    let mut sheet = image::RgbaImage::new(size * columns.len() as u32, size * rows as u32);
    let mut paste = |row: usize, column: usize, pixels: &[u8]| {
        for y in 0..size {
            for x in 0..size {
                let i = ((y * size + x) * 4) as usize;
                let pixel = image::Rgba([pixels[i], pixels[i + 1], pixels[i + 2], 255]);
                sheet.put_pixel(column as u32 * size + x, row as u32 * size + y, pixel);
            }
        }
    };
    for (row, face_poses) in poses.iter().enumerate() {
        for (column, pose) in face_poses.iter().enumerate() {
            paste(row, column, offscreen.render(pose)?);
        }
    }
    for (n, &i) in others.iter().enumerate() {
        for (column, (pose, reference_pose)) in poses[i].iter().zip(&poses[reference]).enumerate() {
            let colors: Vec<[f32; 3]> = pose
                .positions
                .iter()
                .zip(&reference_pose.positions)
                .map(|(p, q)| heat(distance(p, q) / largest))
                .collect();
            offscreen.set_colors(Some(&colors));
            paste(faces.len() + n, column, offscreen.render(pose)?);
        }
    }
    offscreen.set_colors(None);
    sheet
        .save(path)
        .map_err(|e| RenderError::Readback(format!("{}: {e}", path.display())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_heat_map_runs_from_dark_blue_to_yellow() {
        let cold = heat(0.0);
        let hot = heat(1.0);
        assert!(cold[2] > cold[1] && cold[2] > 0.05, "{cold:?}");
        assert!(hot[0] > 0.9 && hot[1] > 0.7 && hot[2] < 0.05, "{hot:?}");
        assert_eq!(heat(-1.0), cold, "clamped below");
        assert_eq!(heat(2.0), hot, "clamped above");
    }
}
