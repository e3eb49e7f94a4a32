//! Rigid parts: the eyeballs and the whole head turn about pivots.
//!
//! Angles are FAP values in AU (1e-5 rad). In the face frame (+x the face's left, +y up, +z
//! toward the viewer), by the right-hand rule: a positive pitch (FAPs 25, 26, 48) turns about
//! +x, so the gaze or the nose goes down; a positive yaw (23, 24, 49) turns about +y, toward the
//! face's left; a positive head roll (50) turns about +z, the top of the head toward the face's
//! right. These are the standard's senses. Xface differs: it reads the eye angles as degrees
//! (2686 AU turns its eyes by 0.027°), swaps the eye axes, makes head angles 1.75 times too
//! large and rolls the other way (xface-reference §3.4–3.5); compatibility mode does not copy
//! that.

use glam::Mat3;
use multiversion::multiversion;
use xface_plugin_api::{FapFrame, FapId, Vec3};

use crate::mpeg4::ANGLE_UNIT;

/// An eyeball turned by its yaw and pitch FAPs.
#[derive(Clone, Debug, PartialEq)]
pub struct Eye {
    /// Its face vertices.
    pub vertices: Vec<u32>,
    /// Centre of rotation.
    pub pivot: Vec3,
    /// FAP 23 (left eye) or 24 (right eye).
    pub yaw: FapId,
    /// FAP 25 (left eye) or 26 (right eye).
    pub pitch: FapId,
}

/// The whole head, turned by FAPs 48 (pitch), 49 (yaw) and 50 (roll).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Head {
    /// Centre of rotation (feature point 7.1, the top of the spine).
    pub pivot: Vec3,
}

fn angle(frame: &FapFrame, fap: u32) -> f32 {
    FapId::new(fap).map_or(0.0, |f| frame.value_or_zero(f) * ANGLE_UNIT)
}

/// Turns `vertices` of `positions` by `rotation` about `pivot`, a run of
/// consecutive vertices at a time so that the compiler vectorises the turn (an eyeball's
/// vertices are one run): a fifth fewer instructions than turning them one by one in SIMD
/// registers (12.1k against 15.6k a frame on the default face), the same products summed in
/// the same order.
#[multiversion(targets("x86_64+avx2", "x86_64+sse4.1", "aarch64+neon"))]
fn rotate_about(pivot: Vec3, rotation: Mat3, positions: &mut [Vec3], vertices: &[u32]) {
    let pivot = glam::Vec3::from(pivot);
    for run in vertices.chunk_by(|a, b| *b == a + 1) {
        let (first, last) = (run[0] as usize, run[run.len() - 1] as usize);
        for p in &mut positions[first..=last] {
            *p = turned(pivot, rotation, *p);
        }
    }
}

/// `p` turned by `rotation` about `pivot`: what the eyes and the head's turn into the world
/// both do.
#[inline]
pub(super) fn turned(pivot: glam::Vec3, rotation: Mat3, p: Vec3) -> Vec3 {
    (pivot + rotation * (glam::Vec3::from(p) - pivot)).to_array()
}

impl Eye {
    /// The rotation for a frame: pitch first, then yaw.
    pub(crate) fn rotation(&self, frame: &FapFrame) -> Mat3 {
        let (yaw, pitch) = (
            frame.value_or_zero(self.yaw) * ANGLE_UNIT,
            frame.value_or_zero(self.pitch) * ANGLE_UNIT,
        );
        Mat3::from_rotation_y(yaw) * Mat3::from_rotation_x(pitch)
    }

    /// Turns the eye's vertices.
    pub(crate) fn apply(&self, frame: &FapFrame, positions: &mut [Vec3]) {
        let rotation = self.rotation(frame);
        if rotation != Mat3::IDENTITY {
            rotate_about(self.pivot, rotation, positions, &self.vertices);
        }
    }
}

impl Head {
    /// The rotation for a frame: roll first, then pitch, then yaw.
    pub(crate) fn rotation(frame: &FapFrame) -> Mat3 {
        Mat3::from_rotation_y(angle(frame, 49))
            * Mat3::from_rotation_x(angle(frame, 48))
            * Mat3::from_rotation_z(angle(frame, 50))
    }

    /// Turns every vertex (the tests' reference for the face's own turn).
    #[cfg(test)]
    fn apply(&self, frame: &FapFrame, positions: &mut [Vec3]) {
        let rotation = Head::rotation(frame);
        if rotation != Mat3::IDENTITY {
            let every: Vec<u32> = (0..positions.len() as u32).collect();
            rotate_about(self.pivot, rotation, positions, &every);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::test_frame as frame;

    fn close(a: Vec3, b: Vec3) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() < 1e-5)
    }

    /// A quarter turn is π/2 rad = 157080 AU.
    const QUARTER: f32 = std::f32::consts::FRAC_PI_2 / 1e-5;

    #[test]
    fn head_angles_follow_the_standard() {
        let head = Head {
            pivot: [0.0, -10.0, 0.0],
        };
        // The nose, in front of the pivot.
        let nose = [0.0, -10.0, 1.0];
        let turned = |faps: &[(u32, f32)]| {
            let mut p = [nose];
            head.apply(&frame(faps), &mut p);
            p[0]
        };
        assert!(
            close(turned(&[(48, QUARTER)]), [0.0, -11.0, 0.0]),
            "pitch: the nose goes down"
        );
        assert!(
            close(turned(&[(49, QUARTER)]), [1.0, -10.0, 0.0]),
            "yaw: toward the face's left"
        );
        let mut top = [[0.0, -9.0, 0.0]];
        head.apply(&frame(&[(50, QUARTER)]), &mut top);
        assert!(
            close(top[0], [-1.0, -10.0, 0.0]),
            "roll: the top goes to the face's right"
        );
    }

    #[test]
    fn eyes_turn_about_their_own_pivot() {
        let eye = Eye {
            vertices: vec![1],
            pivot: [30.0, 30.0, 20.0],
            yaw: FapId::new(23).unwrap(),
            pitch: FapId::new(25).unwrap(),
        };
        let mut positions = [[0.0; 3], [30.0, 30.0, 25.0]];
        eye.apply(&frame(&[(25, QUARTER)]), &mut positions);
        assert!(
            close(positions[1], [30.0, 25.0, 20.0]),
            "{:?}",
            positions[1]
        );
        assert_eq!(positions[0], [0.0; 3], "other vertices stay");
        let mut positions = [[0.0; 3], [30.0, 30.0, 25.0]];
        eye.apply(&frame(&[(24, QUARTER), (26, QUARTER)]), &mut positions);
        assert_eq!(
            positions[1],
            [30.0, 30.0, 25.0],
            "the right eye's FAPs do not move the left eye"
        );
    }
}
