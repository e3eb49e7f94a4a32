//! The side-by-side video of a comparison: every frame under each deformer, in one row, each
//! picture labelled with its deformer and the frame with its time, in one MP4 (with the
//! soundtrack when there is one).

use std::path::Path;

use super::sheet::{BACKGROUND, Margins, Pictures, paste_picture};
use crate::face::Pose;
use crate::play::playback::{Step, play_state};
use crate::render::gpu::check_image_size;
use crate::render::video::{VideoEncoder, VideoError};

/// The frame of the video: the pictures in a row between a strip of labels on top and a strip
/// for the time below, rounded up to even sizes (what H.264's colour format needs).
struct Layout {
    margin: Margins,
    size: u32,
    width: u32,
    height: u32,
}

impl Layout {
    fn new(pictures: usize, size: u32) -> Layout {
        let margin = Margins::for_cell(size);
        let even = |n: u32| n + n % 2;
        Layout {
            width: even(size * pictures as u32),
            height: even(size + 2 * margin.top),
            margin,
            size,
        }
    }

    /// The frame with the labels written and no pictures yet.
    fn blank(&self, labels: &[&str]) -> image::RgbaImage {
        let background = image::Rgba([BACKGROUND[0], BACKGROUND[1], BACKGROUND[2], 255]);
        let mut frame = image::RgbaImage::from_pixel(self.width, self.height, background);
        for (column, label) in labels.iter().enumerate() {
            let x = column as u32 * self.size + 6;
            let middle = self.margin.top / 2;
            self.margin
                .text(&mut frame, label, x, middle, self.size.saturating_sub(12));
        }
        frame
    }

    /// Where picture `column` goes.
    fn corner(&self, column: usize) -> (u32, u32) {
        (column as u32 * self.size, self.margin.top)
    }

    /// Writes the time in the bottom strip.
    fn time(&self, frame: &mut image::RgbaImage, seconds: f64) {
        let middle = self.height - self.margin.top / 2;
        let label = format!("{seconds:.2} s");
        self.margin
            .text(frame, &label, 6, middle, self.width.saturating_sub(12));
    }
}

/// Every frame under each face, side by side in the pictures' order, into the video `path`
/// with `audio` muxed in; `progress(done, total)` counts the pictures drawn.
pub(crate) fn side_by_side(
    pictures: &Pictures,
    audio: Option<&Path>,
    path: &Path,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(), VideoError> {
    let Pictures {
        faces,
        labels,
        states,
        fps,
        size,
        ..
    } = pictures;
    let width = u64::from(*size) * faces.len() as u64;
    check_image_size("a side-by-side frame", width, u64::from(*size))?;
    let layout = Layout::new(faces.len(), *size);
    // ffmpeg starts first: it loads its libraries while the renderer is made.
    let mut encoder = VideoEncoder::start(path, (layout.width, layout.height), *fps, audio)?;
    let mut offscreen = pictures.offscreen()?;
    let blank = layout.blank(labels);
    let mut frame = blank.clone();
    let mut poses: Vec<Pose> = faces.iter().map(|face| face.rest_pose()).collect();
    let total = (states.len() * faces.len()) as u64;
    for (index, state) in (0..).zip(states.iter()) {
        frame.clone_from(&blank);
        for (column, (face, pose)) in faces.iter().zip(&mut poses).enumerate() {
            play_state(face, state, pose, index, Step::Drawn)?;
            let pixels = offscreen.render(pose)?;
            paste_picture(&mut frame, layout.corner(column), *size, pixels);
            progress(
                u64::from(index) * faces.len() as u64 + column as u64 + 1,
                total,
            );
        }
        layout.time(&mut frame, f64::from(index) / *fps);
        if !encoder.frame(frame.as_raw())? {
            break;
        }
    }
    encoder.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_holds_the_pictures_between_two_strips_at_even_sizes() {
        let layout = Layout::new(3, 47);
        // 47 + 2 · 24 = 95 pixels high, one more to be even.
        assert_eq!((layout.width, layout.height), (142, 96));
        assert_eq!(layout.corner(2), (94, 24));
        let blank = layout.blank(&["raised-cosine", "rbf", "ffd"]);
        let inked = |xs: std::ops::Range<u32>| {
            xs.flat_map(|x| (0..24).map(move |y| (x, y)))
                .filter(|&(x, y)| blank.get_pixel(x, y).0[..3] != BACKGROUND)
                .count()
        };
        for column in 0..3 {
            assert!(inked(column * 47..(column + 1) * 47) > 10, "label {column}");
        }
        let mut timed = blank.clone();
        layout.time(&mut timed, 1.25);
        let changed = timed
            .enumerate_pixels()
            .filter(|&(x, y, p)| p != blank.get_pixel(x, y))
            .map(|(_, y, _)| y)
            .collect::<Vec<_>>();
        assert!(!changed.is_empty());
        assert!(changed.iter().all(|&y| y >= 24 + 47), "the time is below");
    }
}
