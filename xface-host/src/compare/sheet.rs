//! The contact sheet of a comparison: the same frames under each deformer, then the difference
//! from the reference as heat maps, in one PNG.

use std::path::Path;

use glam::Vec3;
use xface_plugin_api::FaceState;

use crate::face::{Face, Pose};
use crate::render::gpu::check_image_size;
use crate::render::scene::srgb_to_linear;
use crate::render::{Offscreen, RenderError, View};

/// Where along the sequence the sheet's columns are, as fractions of its length.
const COLUMNS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

/// Heat-map colours from dark blue (no difference) to yellow (the largest), linear.
pub(crate) fn heat(t: f32) -> [f32; 3] {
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

/// What the pictures of a comparison show: each contender's face, labelled, playing the same
/// states, in square pictures framed as the reference's face is by default (brows to chin).
pub(crate) struct Pictures<'a> {
    /// One face per contender.
    pub faces: Vec<&'a Face>,
    /// Their labels, in the same order.
    pub labels: Vec<&'a str>,
    /// The states every face plays, one per frame.
    pub states: &'a [FaceState],
    /// Their frame rate.
    pub fps: f64,
    /// The face the others are measured against, an index into `faces`.
    pub reference: usize,
    /// Width and height of each picture, in pixels.
    pub size: u32,
}

impl Pictures<'_> {
    /// A renderer of the pictures.
    pub(super) fn offscreen(&self) -> Result<Offscreen, RenderError> {
        let view = View {
            width: self.size,
            height: self.size,
            ..View::default()
        };
        Offscreen::new(self.faces[self.reference], view)
    }
}

/// Five frames under each face (rows), then the difference from the reference's face of each
/// other face as a heat map (rows), into `path`.
pub(crate) fn contact_sheet(pictures: &Pictures, path: &Path) -> Result<(), RenderError> {
    let Pictures {
        faces,
        labels,
        states,
        fps,
        reference,
        size,
    } = pictures;
    let (fps, reference, size) = (*fps, *reference, *size);
    let columns: Vec<usize> = COLUMNS
        .iter()
        .map(|f| ((states.len() as f64 - 1.0) * f).round() as usize)
        .collect();
    let mut offscreen = pictures.offscreen()?;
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
    let margin = Margins::for_cell(size);
    let width = u64::from(margin.left) + u64::from(size) * columns.len() as u64;
    let height = u64::from(margin.top) + u64::from(size) * rows as u64;
    check_image_size("the contact sheet", width, height)?;
    let mut sheet = image::RgbaImage::from_pixel(
        margin.left + size * columns.len() as u32,
        margin.top + size * rows as u32,
        image::Rgba([BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 255]),
    );
    let row_labels = labels.iter().map(|l| (*l).to_owned()).chain(
        others
            .iter()
            .map(|&i| format!("{} − {}", labels[i], labels[reference])),
    );
    for (row, label) in row_labels.enumerate() {
        let middle = margin.top + row as u32 * size + size / 2;
        margin.text(&mut sheet, &label, 6, middle, margin.left.saturating_sub(8));
    }
    for (column, &k) in columns.iter().enumerate() {
        let label = format!("{:.2} s", k as f64 / fps);
        let x = margin.left + column as u32 * size + 6;
        margin.text(
            &mut sheet,
            &label,
            x,
            margin.top / 2,
            size.saturating_sub(12),
        );
    }
    let mut paste = |row: usize, column: usize, pixels: &[u8]| {
        let x = margin.left + column as u32 * size;
        paste_picture(
            &mut sheet,
            (x, margin.top + row as u32 * size),
            size,
            pixels,
        );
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
    let size = (sheet.width(), sheet.height());
    crate::render::video::save_png(path, size, sheet.as_raw())
        .map_err(|e| RenderError::Write(e.to_string()))
}

/// Copies a square RGBA picture of `size` pixels into `sheet` with its corner at `(x, y)`,
/// opaque.
pub(super) fn paste_picture(
    sheet: &mut image::RgbaImage,
    (x, y): (u32, u32),
    size: u32,
    pixels: &[u8],
) {
    for (row, line) in pixels.chunks_exact(size as usize * 4).enumerate() {
        for (column, pixel) in line.chunks_exact(4).enumerate() {
            let opaque = image::Rgba([pixel[0], pixel[1], pixel[2], 255]);
            sheet.put_pixel(x + column as u32, y + row as u32, opaque);
        }
    }
}

/// The sheet's background, behind the labels (the renderer's default background).
pub(super) const BACKGROUND: [u8; 3] = [0x26, 0x28, 0x2e];
const INK: [u8; 3] = [0xe8, 0xe8, 0xe8];

/// The strips for the labels: a column on the left for the rows' (the deformers'), a strip on
/// top for the columns' (the times), sized to the pictures.
pub(super) struct Margins {
    pub(super) left: u32,
    pub(super) top: u32,
    font: ab_glyph::FontRef<'static>,
    px: f32,
}

impl Margins {
    pub(super) fn for_cell(size: u32) -> Margins {
        let px = (size as f32 / 14.0).clamp(12.0, 28.0);
        let font = ab_glyph::FontRef::try_from_slice(epaint_default_fonts::HACK_REGULAR)
            .expect("the font the binary carries parses");
        Margins {
            left: (size as f32 * 0.9) as u32,
            top: (px * 2.0) as u32,
            font,
            px,
        }
    }

    /// Writes `text` from `x`, centred on `middle` in height, cut with "…" to `width` pixels.
    pub(super) fn text(
        &self,
        sheet: &mut image::RgbaImage,
        text: &str,
        x: u32,
        middle: u32,
        width: u32,
    ) {
        use ab_glyph::{Font, ScaleFont};
        let scaled = self.font.as_scaled(self.px);
        let advance = |c: char| scaled.h_advance(scaled.glyph_id(c));
        // One pass: the characters that fit, less room for "…" when not all of them do.
        let whole: f32 = text.chars().map(advance).sum();
        let room = if whole <= width as f32 {
            width as f32
        } else {
            width as f32 - advance('…')
        };
        let mut used = 0.0;
        let mut shown: String = text
            .chars()
            .take_while(|&c| {
                used += advance(c);
                used <= room
            })
            .collect();
        if whole > width as f32 {
            shown.push('…');
        }
        let baseline = middle as f32 + (scaled.ascent() + scaled.descent()) / 2.0;
        let mut caret = x as f32;
        for c in shown.chars() {
            let id = scaled.glyph_id(c);
            let glyph = id.with_scale_and_position(self.px, ab_glyph::point(caret, baseline));
            caret += scaled.h_advance(id);
            let Some(outlined) = self.font.outline_glyph(glyph) else {
                continue;
            };
            let bounds = outlined.px_bounds();
            outlined.draw(|gx, gy, coverage| {
                let (px, py) = (
                    bounds.min.x as i64 + i64::from(gx),
                    bounds.min.y as i64 + i64::from(gy),
                );
                if px < 0
                    || py < 0
                    || px >= i64::from(sheet.width())
                    || py >= i64::from(sheet.height())
                {
                    return;
                }
                let pixel = sheet.get_pixel_mut(px as u32, py as u32);
                for k in 0..3 {
                    let blended =
                        f32::from(pixel[k]) * (1.0 - coverage) + f32::from(INK[k]) * coverage;
                    pixel[k] = blended.round() as u8;
                }
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sheet_too_large_is_refused_before_it_is_allocated() {
        // 50 deformers at 2048² (99 rows of five pictures): 9.8 GB of RGBA.
        let (size, rows) = (2048u64, 99u64);
        let margin = Margins::for_cell(2048);
        let width = u64::from(margin.left) + size * 5;
        let height = u64::from(margin.top) + size * rows;
        let err = check_image_size("the contact sheet", width, height).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!(
                "the contact sheet of {width}×{height} pixels is over 67108864 pixels (limits::MAX_IMAGE_PIXELS); ask for smaller pictures"
            )
        );
        assert!(check_image_size("the contact sheet", 4096, 4096).is_ok());
    }

    #[test]
    fn the_heat_map_runs_from_dark_blue_to_yellow() {
        let cold = heat(0.0);
        let hot = heat(1.0);
        assert!(cold[2] > cold[1] && cold[2] > 0.05, "{cold:?}");
        assert!(hot[0] > 0.9 && hot[1] > 0.7 && hot[2] < 0.05, "{hot:?}");
        assert_eq!(heat(-1.0), cold, "clamped below");
        assert_eq!(heat(2.0), hot, "clamped above");
    }

    /// The pixels of `image` that are not the background, as (x, y).
    fn inked(image: &image::RgbaImage) -> Vec<(u32, u32)> {
        image
            .enumerate_pixels()
            .filter(|(_, _, p)| p.0[..3] != BACKGROUND)
            .map(|(x, y, _)| (x, y))
            .collect()
    }

    #[test]
    fn labels_are_written_in_their_strip_and_cut_to_its_width() {
        let margin = Margins::for_cell(128);
        let blank = image::RgbaImage::from_pixel(400, 60, image::Rgba([0x26, 0x28, 0x2e, 255]));
        let mut short = blank.clone();
        margin.text(&mut short, "rbf", 10, 30, 300);
        let ink = inked(&short);
        assert!(ink.len() > 20, "{} pixels", ink.len());
        assert!(
            ink.iter()
                .all(|&(x, y)| (10..60).contains(&x) && (15..45).contains(&y))
        );
        // Light on dark: the strokes' middles are the ink's colour.
        assert!(short.pixels().any(|p| p.0[0] > 0xc0));
        let mut long = blank.clone();
        let name = "a-deformer-with-a-very-long-name:(support: 40.0, anchors: None)";
        margin.text(&mut long, name, 10, 30, 100);
        assert!(
            inked(&long).iter().all(|&(x, _)| x < 112),
            "cut to 100 pixels"
        );
        let mut other = blank;
        margin.text(&mut other, "ffd", 10, 30, 300);
        assert_ne!(inked(&other), ink, "another label, other pixels");
    }
}
