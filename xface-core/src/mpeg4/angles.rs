//! Turns of the head and the eyes as rotational FAPs: the one conversion from angles to FAP
//! values that every reader of turns uses (a capture take's head and eye columns, a script's
//! head pointing, a fitted or tracked head pose).
//!
//! A turn is in radians, by the right-hand rule about the axes of the MPEG-4 face frame: +x the
//! face's own left, +y up, +z out of the face toward the viewer (the axes of ARKit's face
//! anchor too). These are the standard's senses for FAPs 23–26 and 48–50, as
//! `xface_host::face::rigid` plays them: a positive **pitch** (about +x) turns the nose or the gaze
//! down, a positive **yaw** (about +y) turns it toward the face's left, a positive **roll**
//! (about +z) tips the top of the head toward the face's right. FAP values are in AU, 1e-5 rad.
//! MPEG-4 has no eye roll.

use xface_plugin_api::FapId;

use super::fapu::ANGLE_UNIT;

/// A turn in radians about the face frame's axes (see the module's documentation).
#[derive(Clone, Copy, PartialEq, Debug, Default)]
pub struct Turn {
    /// About +y: positive toward the face's left.
    pub yaw: f64,
    /// About +x: positive downward.
    pub pitch: f64,
    /// About +z: positive with the top toward the face's right.
    pub roll: f64,
}

/// Which eye.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Eye {
    /// The face's own left eye (FAPs 23 and 25).
    Left,
    /// The face's own right eye (FAPs 24 and 26).
    Right,
}

/// The FAP value (AU) of an angle in radians.
pub fn fap_of_radians(radians: f64) -> f32 {
    (radians / f64::from(ANGLE_UNIT)) as f32
}

/// The angle in radians of a FAP value (AU).
pub fn radians_of_fap(value: f32) -> f64 {
    f64::from(value) * f64::from(ANGLE_UNIT)
}

fn fap(number: u32) -> FapId {
    FapId::new(number).expect("rotational FAPs are numbered within 1..=68")
}

/// The head's turn as FAPs 48 (pitch), 49 (yaw) and 50 (roll).
pub fn head_faps(turn: Turn) -> [(FapId, f32); 3] {
    [
        (fap(48), fap_of_radians(turn.pitch)),
        (fap(49), fap_of_radians(turn.yaw)),
        (fap(50), fap_of_radians(turn.roll)),
    ]
}

/// An eye's yaw and pitch as FAPs 23 and 25 (left) or 24 and 26 (right); its roll has no FAP.
pub fn eye_faps(eye: Eye, yaw: f64, pitch: f64) -> [(FapId, f32); 2] {
    let (yaw_fap, pitch_fap) = match eye {
        Eye::Left => (23, 25),
        Eye::Right => (24, 26),
    };
    [
        (fap(yaw_fap), fap_of_radians(yaw)),
        (fap(pitch_fap), fap_of_radians(pitch)),
    ]
}

/// A rotation as a matrix of rows, `m[row][column]`, acting on column vectors.
pub type Rotation = [[f64; 3]; 3];

/// The head's rotation for a turn, as the face plays FAPs 48–50: roll first, then pitch, then
/// yaw (`R = Ry(yaw)·Rx(pitch)·Rz(roll)`).
pub fn rotation_of_turn(turn: Turn) -> Rotation {
    let (sy, cy) = turn.yaw.sin_cos();
    let (sp, cp) = turn.pitch.sin_cos();
    let (sr, cr) = turn.roll.sin_cos();
    [
        [cy * cr + sy * sp * sr, -cy * sr + sy * sp * cr, sy * cp],
        [cp * sr, cp * cr, -sp],
        [-sy * cr + cy * sp * sr, sy * sr + cy * sp * cr, cy * cp],
    ]
}

/// The turn whose [`rotation_of_turn`] is `rotation` (a proper rotation), with the pitch
/// within ±90°: how a fitted or tracked head pose becomes FAPs 48–50.
pub fn turn_of_rotation(rotation: &Rotation) -> Turn {
    let m = rotation;
    Turn {
        pitch: (-m[1][2]).clamp(-1.0, 1.0).asin(),
        yaw: m[0][2].atan2(m[2][2]),
        roll: m[1][0].atan2(m[1][1]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mpeg4::{FapMotion, fap_info};

    #[test]
    fn an_angle_and_its_fap_value_convert_both_ways() {
        assert!((fap_of_radians(0.1) - 10_000.0).abs() < 1e-3);
        assert!((radians_of_fap(-2_500.0) + 0.025).abs() < 1e-9);
    }

    #[test]
    fn each_turn_goes_to_the_fap_that_turns_about_its_axis() {
        let turn = Turn {
            yaw: 0.1,
            pitch: 0.2,
            roll: 0.3,
        };
        let axis = |fap: FapId| match fap_info(fap).motion() {
            FapMotion::Rotation(axis) => axis,
            other => panic!("{fap} is {other:?}"),
        };
        let faps = head_faps(turn);
        assert_eq!(faps.map(|(f, _)| f.number()), [48, 49, 50]);
        assert_eq!(
            faps.map(|(f, _)| axis(f)),
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        );
        assert_eq!(faps.map(|(_, v)| v), [20_000.0, 10_000.0, 30_000.0]);
        let left = eye_faps(Eye::Left, 0.05, -0.02);
        assert_eq!(left.map(|(f, _)| f.number()), [23, 25]);
        assert_eq!(
            left.map(|(f, _)| axis(f)),
            [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
        );
        assert_eq!(
            eye_faps(Eye::Right, 0.0, 0.0).map(|(f, _)| f.number()),
            [24, 26]
        );
    }

    #[test]
    fn a_turn_comes_back_from_its_rotation() {
        let turn = Turn {
            yaw: 0.3,
            pitch: -0.2,
            roll: 0.1,
        };
        let back = turn_of_rotation(&rotation_of_turn(turn));
        assert!((back.yaw - 0.3).abs() < 1e-12, "{back:?}");
        assert!((back.pitch + 0.2).abs() < 1e-12, "{back:?}");
        assert!((back.roll - 0.1).abs() < 1e-12, "{back:?}");
        // A positive pitch takes the nose (+z) down.
        let pitch = rotation_of_turn(Turn {
            pitch: std::f64::consts::FRAC_PI_2,
            ..Turn::default()
        });
        assert!((pitch[1][2] + 1.0).abs() < 1e-12, "{pitch:?}");
    }
}
