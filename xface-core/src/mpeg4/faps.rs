//! The 68 MPEG-4 facial animation parameters, as one table.
//!
//! Each row transcribes ISO/IEC 14496-2 Annex C (FAP number, name, unit, uni- or
//! bidirectional, direction of positive motion, group, feature point moved), followed by what the
//! original Xface does with that FAP (its scaling unit and direction vector, from
//! `DeformableGeometry.cpp` and `FapFile.cpp`; see `docs/xface-reference.md` §1 and §10).
//! Columns are compared with both sources by the tests at the bottom of this file.

use xface_plugin_api::{FapFrame, FapId};

use super::fapu::FapUnit;
use super::feature_points::FeaturePointId;

/// Whether a FAP may take negative values (ISO/IEC 14496-2: "U" or "B").
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Directionality {
    /// Only positive values are meaningful (e.g. `open_jaw`).
    Unidirectional,
    /// Positive and negative values are meaningful.
    Bidirectional,
}

/// The standard's words for the direction of positive motion.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum PositiveMotion {
    /// Toward −y.
    Down,
    /// Toward +y.
    Up,
    /// Toward the face's own left, +x.
    Left,
    /// Toward the face's own right, −x.
    Right,
    /// Toward the viewer, +z.
    Forward,
    /// Pupil dilation.
    Growing,
    /// Tongue roll: the sides of the tongue rise into a U shape.
    ConcaveUpward,
    /// FAP 1 and FAP 2 select visemes and expressions; they have no direction.
    NotApplicable,
}

/// How a FAP moves the face, in the MPEG-4 face frame (+x the face's left, +y up, +z toward
/// the viewer).
#[derive(Clone, Copy, PartialEq, Debug)]
pub enum FapMotion {
    /// The feature point translates along this unit vector for a positive value.
    Translation([f32; 3]),
    /// A positive value rotates about this axis by the right-hand rule (angles in AU,
    /// 1e-5 rad). Tongue roll turns its two borders in opposite senses about +z (the left border
    /// 6.3 counter-clockwise, seen from the front, the right border 6.4 clockwise).
    Rotation([f32; 3]),
    /// The pupil scales about its centre.
    Dilation,
    /// FAP 1 and FAP 2.
    HighLevel,
}

/// One row of the FAP table.
#[derive(Clone, Copy, Debug)]
pub struct FapInfo {
    /// FAP number, 1-based.
    pub number: u8,
    /// The standard's name, e.g. `open_jaw`.
    pub name: &'static str,
    /// Unit of the value (`None` for FAP 1 and FAP 2).
    pub unit: Option<FapUnit>,
    /// Uni- or bidirectional.
    pub directionality: Directionality,
    /// Direction of positive motion, in the standard's words.
    pub positive_motion: PositiveMotion,
    /// FAP group (1 visemes/expressions, 2 jaw/chin/inner lips, 3 eyes, 4 eyebrows, 5 cheeks,
    /// 6 tongue, 7 head, 8 outer lips, 9 nose, 10 ears).
    pub group: u8,
    /// The feature points the FAP moves (the pupil for eyeball rotations, 7.1 for the head).
    pub feature_points: &'static [FeaturePointId],
    /// The unit Xface scales this FAP by. It differs from [`FapInfo::unit`] only for FAP 19
    /// (Xface uses MNS, a bug that imported `.fdp` weights were tuned with).
    pub xface_unit: Option<FapUnit>,
    /// Xface's direction vector for this FAP (`m_FAPDirection`), used by raised-cosine
    /// influences in Xface compatibility mode.
    pub xface_direction: [f32; 3],
}

impl FapInfo {
    /// The FAP's id.
    pub fn id(&self) -> FapId {
        FapId::new(u32::from(self.number)).expect("table rows are numbered 1..=68")
    }

    /// How a positive value moves the face, in the MPEG-4 face frame.
    pub fn motion(&self) -> FapMotion {
        use PositiveMotion::*;
        let rotation = self.unit == Some(FapUnit::Au);
        match self.positive_motion {
            NotApplicable => FapMotion::HighLevel,
            Growing => FapMotion::Dilation,
            ConcaveUpward => FapMotion::Rotation([0.0, 0.0, 1.0]),
            // Pitch: the front of the face goes down, a positive turn about +x.
            Down if rotation => FapMotion::Rotation([1.0, 0.0, 0.0]),
            // Yaw: the front turns toward the face's left, a positive turn about +y.
            Left if rotation => FapMotion::Rotation([0.0, 1.0, 0.0]),
            // Roll: the top of the head goes toward the face's right, a positive turn about +z.
            Right if rotation => FapMotion::Rotation([0.0, 0.0, 1.0]),
            Down => FapMotion::Translation([0.0, -1.0, 0.0]),
            Up => FapMotion::Translation([0.0, 1.0, 0.0]),
            Left => FapMotion::Translation([1.0, 0.0, 0.0]),
            Right => FapMotion::Translation([-1.0, 0.0, 0.0]),
            Forward => FapMotion::Translation([0.0, 0.0, 1.0]),
        }
    }
}

/// The values a FAP takes: the bounds the fitter keeps each FAP within, and the span a
/// tolerance "of its range" is a share of ([`FapInfo::range`]).
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct FapRange {
    /// The smallest value (0 for a unidirectional FAP).
    pub min: f32,
    /// The largest value.
    pub max: f32,
}

impl FapRange {
    /// `max − min`.
    pub fn span(&self) -> f32 {
        self.max - self.min
    }
}

/// How far a translating FAP goes each way, in its unit: 3 FAPU. The largest value in Xface's
/// six FAP files is 870 (0.85 MNS, `raise_b_midlip`); fitted to the MakeHuman head's 52 ARKit
/// blendshapes, the outer lip corners (FAPs 59–60) reach 2,682 for `mouthFrown…` and the bound
/// for `jawOpen`, whose backward chin no FAP makes (`thrust_jaw` is unidirectional).
const TRANSLATION_REACH: f32 = 3.0 * 1024.0;
/// How far the head turns each way (FAPs 48–50), in AU: a quarter turn.
const HEAD_REACH: f32 = std::f32::consts::FRAC_PI_2 / super::fapu::ANGLE_UNIT;
/// How far an eyeball turns each way (FAPs 23–26), in AU: 45°, past the eye's mechanical
/// limit of about 40° from straight ahead.
const EYE_REACH: f32 = std::f32::consts::FRAC_PI_4 / super::fapu::ANGLE_UNIT;

impl FapInfo {
    /// The values the FAP takes, `None` for FAP 1 and FAP 2 (viseme and expression numbers).
    ///
    /// The standard's units are chosen so that about one unit of the face's own measures
    /// spans a FAP's motion on a real face; the reach is 3 FAPU (3,072) for every FAP that
    /// translates or dilates, 45° for the eyeballs' turns and 90° for the head's (the tongue's
    /// roll as the head's), and a unidirectional FAP (`open_jaw`) starts at 0.
    pub fn range(&self) -> Option<FapRange> {
        let reach = match self.motion() {
            FapMotion::HighLevel => return None,
            FapMotion::Translation(_) | FapMotion::Dilation => TRANSLATION_REACH,
            FapMotion::Rotation(_) if self.group == 3 => EYE_REACH,
            FapMotion::Rotation(_) => HEAD_REACH,
        };
        let min = match self.directionality {
            Directionality::Unidirectional => 0.0,
            Directionality::Bidirectional => -reach,
        };
        Some(FapRange { min, max: reach })
    }
}

/// The row for a FAP.
pub fn fap_info(fap: FapId) -> &'static FapInfo {
    &FAP_TABLE[fap.index()]
}

/// The FAP that does on the face's other side what `fap` does on its side (`raise_l_i_eyebrow`
/// ↔ `raise_r_i_eyebrow`); a FAP of the midline (`open_jaw`) is its own twin.
pub fn fap_twin(fap: FapId) -> FapId {
    let name = fap_info(fap).name;
    let swapped = if name.contains("_l_") {
        name.replacen("_l_", "_r_", 1)
    } else {
        name.replacen("_r_", "_l_", 1)
    };
    fap_by_name(&swapped).map_or(fap, FapInfo::id)
}

/// Xface's copies between the inner- and outer-lip FAPs (`adjustFAPs`, xface-reference §1), in
/// its order: `(from, to)` copies `from` into `to` when `to` is 0 (or absent) and `from` is not.
/// Both ways for each pair but 12 → 59 and 13 → 60, one way only.
pub const XFACE_LIP_COPIES: [(u8, u8); 18] = [
    (52, 5),
    (5, 52),
    (58, 11),
    (11, 58),
    (57, 10),
    (10, 57),
    (51, 4),
    (4, 51),
    (56, 9),
    (9, 56),
    (55, 8),
    (8, 55),
    (6, 53),
    (53, 6),
    (7, 54),
    (54, 7),
    (12, 59),
    (13, 60),
];

/// Applies [`XFACE_LIP_COPIES`] to a frame, as the original engine does to every frame it
/// plays: a stream that sets only the outer lip moves the inner lip too, and the other way.
pub fn xface_lip_copies(frame: &mut FapFrame) {
    for (from, to) in XFACE_LIP_COPIES {
        let (Some(from), Some(to)) = (FapId::new(from.into()), FapId::new(to.into())) else {
            continue;
        };
        let value = frame.value_or_zero(from);
        if value != 0.0 && frame.value_or_zero(to) == 0.0 {
            frame.set(to, value);
        }
    }
}

/// The FAP with this standard name (case-insensitive), e.g. `"open_jaw"`.
pub fn fap_by_name(name: &str) -> Option<&'static FapInfo> {
    FAP_TABLE
        .iter()
        .find(|row| row.name.eq_ignore_ascii_case(name))
}

const fn fp(group: u8, index: u8) -> FeaturePointId {
    FeaturePointId::new_unchecked(group, index)
}

#[allow(clippy::too_many_arguments)]
const fn row(
    number: u8,
    name: &'static str,
    unit: Option<FapUnit>,
    directionality: Directionality,
    positive_motion: PositiveMotion,
    group: u8,
    feature_points: &'static [FeaturePointId],
    xface_direction: [f32; 3],
) -> FapInfo {
    FapInfo {
        number,
        name,
        unit,
        directionality,
        positive_motion,
        group,
        feature_points,
        xface_unit: unit,
        xface_direction,
    }
}

use Directionality::{Bidirectional as B, Unidirectional as U};
use FapUnit::{Au, Ens, Es, Irisd, Mns, Mw};
use PositiveMotion::{ConcaveUpward, Down, Forward, Growing, Left, NotApplicable as Na, Right, Up};

/// ISO/IEC 14496-2 Annex C, FAP 1 to 68, in order. Columns: number, name, unit, U/B,
/// positive motion, group, feature points, Xface direction.
pub static FAP_TABLE: [FapInfo; 68] = [
    row(1, "viseme", None, U, Na, 1, &[], [0.0, 0.0, 0.0]),
    row(2, "expression", None, U, Na, 1, &[], [0.0, 0.0, 0.0]),
    row(
        3,
        "open_jaw",
        Some(Mns),
        U,
        Down,
        2,
        &[fp(2, 1)],
        [0.0, -1.0, 0.0],
    ),
    row(
        4,
        "lower_t_midlip",
        Some(Mns),
        B,
        Down,
        2,
        &[fp(2, 2)],
        [0.0, -1.0, 0.0],
    ),
    row(
        5,
        "raise_b_midlip",
        Some(Mns),
        B,
        Up,
        2,
        &[fp(2, 3)],
        [0.0, 1.0, 0.0],
    ),
    row(
        6,
        "stretch_l_cornerlip",
        Some(Mw),
        B,
        Left,
        2,
        &[fp(2, 4)],
        [1.0, 0.0, 0.0],
    ),
    row(
        7,
        "stretch_r_cornerlip",
        Some(Mw),
        B,
        Right,
        2,
        &[fp(2, 5)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        8,
        "lower_t_lip_lm",
        Some(Mns),
        B,
        Down,
        2,
        &[fp(2, 6)],
        [0.0, -1.0, 0.0],
    ),
    row(
        9,
        "lower_t_lip_rm",
        Some(Mns),
        B,
        Down,
        2,
        &[fp(2, 7)],
        [0.0, -1.0, 0.0],
    ),
    row(
        10,
        "raise_b_lip_lm",
        Some(Mns),
        B,
        Up,
        2,
        &[fp(2, 8)],
        [0.0, 1.0, 0.0],
    ),
    row(
        11,
        "raise_b_lip_rm",
        Some(Mns),
        B,
        Up,
        2,
        &[fp(2, 9)],
        [0.0, 1.0, 0.0],
    ),
    row(
        12,
        "raise_l_cornerlip",
        Some(Mns),
        B,
        Up,
        2,
        &[fp(2, 4)],
        [0.0, 1.0, 0.0],
    ),
    row(
        13,
        "raise_r_cornerlip",
        Some(Mns),
        B,
        Up,
        2,
        &[fp(2, 5)],
        [0.0, 1.0, 0.0],
    ),
    row(
        14,
        "thrust_jaw",
        Some(Mns),
        U,
        Forward,
        2,
        &[fp(2, 1)],
        [0.0, 0.0, 1.0],
    ),
    row(
        15,
        "shift_jaw",
        Some(Mw),
        B,
        Right,
        2,
        &[fp(2, 1)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        16,
        "push_b_lip",
        Some(Mns),
        B,
        Forward,
        2,
        &[fp(2, 3)],
        [0.0, 0.0, 1.0],
    ),
    row(
        17,
        "push_t_lip",
        Some(Mns),
        B,
        Forward,
        2,
        &[fp(2, 2)],
        [0.0, 0.0, 1.0],
    ),
    row(
        18,
        "depress_chin",
        Some(Mns),
        B,
        Up,
        2,
        &[fp(2, 10)],
        [0.0, 1.0, 0.0],
    ),
    FapInfo {
        xface_unit: Some(Mns),
        ..row(
            19,
            "close_t_l_eyelid",
            Some(Irisd),
            B,
            Down,
            3,
            &[fp(3, 1)],
            [0.0, -1.0, 0.5],
        )
    },
    row(
        20,
        "close_t_r_eyelid",
        Some(Irisd),
        B,
        Down,
        3,
        &[fp(3, 2)],
        [0.0, -1.0, 0.5],
    ),
    row(
        21,
        "close_b_l_eyelid",
        Some(Irisd),
        B,
        Up,
        3,
        &[fp(3, 3)],
        [0.0, 1.0, 0.0],
    ),
    row(
        22,
        "close_b_r_eyelid",
        Some(Irisd),
        B,
        Up,
        3,
        &[fp(3, 4)],
        [0.0, 1.0, 0.0],
    ),
    row(
        23,
        "yaw_l_eyeball",
        Some(Au),
        B,
        Left,
        3,
        &[fp(3, 5)],
        [1.0, 0.0, 0.0],
    ),
    row(
        24,
        "yaw_r_eyeball",
        Some(Au),
        B,
        Left,
        3,
        &[fp(3, 6)],
        [1.0, 0.0, 0.0],
    ),
    row(
        25,
        "pitch_l_eyeball",
        Some(Au),
        B,
        Down,
        3,
        &[fp(3, 5)],
        [0.0, -1.0, 0.0],
    ),
    row(
        26,
        "pitch_r_eyeball",
        Some(Au),
        B,
        Down,
        3,
        &[fp(3, 6)],
        [0.0, -1.0, 0.0],
    ),
    row(
        27,
        "thrust_l_eyeball",
        Some(Es),
        B,
        Forward,
        3,
        &[fp(3, 5)],
        [0.0, 0.0, 1.0],
    ),
    row(
        28,
        "thrust_r_eyeball",
        Some(Es),
        B,
        Forward,
        3,
        &[fp(3, 6)],
        [0.0, 0.0, 1.0],
    ),
    row(
        29,
        "dilate_l_pupil",
        Some(Irisd),
        B,
        Growing,
        3,
        &[fp(3, 5)],
        [1.0, 1.0, 1.0],
    ),
    row(
        30,
        "dilate_r_pupil",
        Some(Irisd),
        B,
        Growing,
        3,
        &[fp(3, 6)],
        [1.0, 1.0, 1.0],
    ),
    row(
        31,
        "raise_l_i_eyebrow",
        Some(Ens),
        B,
        Up,
        4,
        &[fp(4, 1)],
        [0.0, 1.0, 0.0],
    ),
    row(
        32,
        "raise_r_i_eyebrow",
        Some(Ens),
        B,
        Up,
        4,
        &[fp(4, 2)],
        [0.0, 1.0, 0.0],
    ),
    row(
        33,
        "raise_l_m_eyebrow",
        Some(Ens),
        B,
        Up,
        4,
        &[fp(4, 3)],
        [0.0, 1.0, 0.0],
    ),
    row(
        34,
        "raise_r_m_eyebrow",
        Some(Ens),
        B,
        Up,
        4,
        &[fp(4, 4)],
        [0.0, 1.0, 0.0],
    ),
    row(
        35,
        "raise_l_o_eyebrow",
        Some(Ens),
        B,
        Up,
        4,
        &[fp(4, 5)],
        [0.0, 1.0, 0.0],
    ),
    row(
        36,
        "raise_r_o_eyebrow",
        Some(Ens),
        B,
        Up,
        4,
        &[fp(4, 6)],
        [0.0, 1.0, 0.0],
    ),
    row(
        37,
        "squeeze_l_eyebrow",
        Some(Es),
        B,
        Right,
        4,
        &[fp(4, 1)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        38,
        "squeeze_r_eyebrow",
        Some(Es),
        B,
        Left,
        4,
        &[fp(4, 2)],
        [1.0, 0.0, 0.0],
    ),
    row(
        39,
        "puff_l_cheek",
        Some(Es),
        B,
        Left,
        5,
        &[fp(5, 1)],
        [1.0, 0.0, 0.0],
    ),
    row(
        40,
        "puff_r_cheek",
        Some(Es),
        B,
        Right,
        5,
        &[fp(5, 2)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        41,
        "lift_l_cheek",
        Some(Ens),
        U,
        Up,
        5,
        &[fp(5, 3)],
        [0.0, 1.0, 0.0],
    ),
    row(
        42,
        "lift_r_cheek",
        Some(Ens),
        U,
        Up,
        5,
        &[fp(5, 4)],
        [0.0, 1.0, 0.0],
    ),
    row(
        43,
        "shift_tongue_tip",
        Some(Mw),
        B,
        Right,
        6,
        &[fp(6, 1)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        44,
        "raise_tongue_tip",
        Some(Mns),
        B,
        Up,
        6,
        &[fp(6, 1)],
        [0.0, 1.0, 0.0],
    ),
    row(
        45,
        "thrust_tongue_tip",
        Some(Mw),
        B,
        Forward,
        6,
        &[fp(6, 1)],
        [0.0, 0.0, 1.0],
    ),
    row(
        46,
        "raise_tongue",
        Some(Mns),
        B,
        Up,
        6,
        &[fp(6, 2)],
        [0.0, 1.0, 0.0],
    ),
    row(
        47,
        "tongue_roll",
        Some(Au),
        U,
        ConcaveUpward,
        6,
        &[fp(6, 3), fp(6, 4)],
        [0.0, 1.0, 1.0],
    ),
    row(
        48,
        "head_pitch",
        Some(Au),
        B,
        Down,
        7,
        &[fp(7, 1)],
        [0.0, -1.0, 0.0],
    ),
    row(
        49,
        "head_yaw",
        Some(Au),
        B,
        Left,
        7,
        &[fp(7, 1)],
        [1.0, 0.0, 0.0],
    ),
    row(
        50,
        "head_roll",
        Some(Au),
        B,
        Right,
        7,
        &[fp(7, 1)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        51,
        "lower_t_midlip_o",
        Some(Mns),
        B,
        Down,
        8,
        &[fp(8, 1)],
        [0.0, -1.0, 0.0],
    ),
    row(
        52,
        "raise_b_midlip_o",
        Some(Mns),
        B,
        Up,
        8,
        &[fp(8, 2)],
        [0.0, 1.0, 0.0],
    ),
    row(
        53,
        "stretch_l_cornerlip_o",
        Some(Mw),
        B,
        Left,
        8,
        &[fp(8, 3)],
        [1.0, 0.0, 0.0],
    ),
    row(
        54,
        "stretch_r_cornerlip_o",
        Some(Mw),
        B,
        Right,
        8,
        &[fp(8, 4)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        55,
        "lower_t_lip_lm_o",
        Some(Mns),
        B,
        Down,
        8,
        &[fp(8, 5)],
        [0.0, -1.0, 0.0],
    ),
    row(
        56,
        "lower_t_lip_rm_o",
        Some(Mns),
        B,
        Down,
        8,
        &[fp(8, 6)],
        [0.0, -1.0, 0.0],
    ),
    row(
        57,
        "raise_b_lip_lm_o",
        Some(Mns),
        B,
        Up,
        8,
        &[fp(8, 7)],
        [0.0, 1.0, 0.0],
    ),
    row(
        58,
        "raise_b_lip_rm_o",
        Some(Mns),
        B,
        Up,
        8,
        &[fp(8, 8)],
        [0.0, 1.0, 0.0],
    ),
    row(
        59,
        "raise_l_cornerlip_o",
        Some(Mns),
        B,
        Up,
        8,
        &[fp(8, 3)],
        [0.0, 1.0, 0.0],
    ),
    row(
        60,
        "raise_r_cornerlip_o",
        Some(Mns),
        B,
        Up,
        8,
        &[fp(8, 4)],
        [0.0, 1.0, 0.0],
    ),
    row(
        61,
        "stretch_l_nose",
        Some(Ens),
        B,
        Left,
        9,
        &[fp(9, 1)],
        [1.0, 0.0, 0.0],
    ),
    row(
        62,
        "stretch_r_nose",
        Some(Ens),
        B,
        Right,
        9,
        &[fp(9, 2)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        63,
        "raise_nose",
        Some(Ens),
        B,
        Up,
        9,
        &[fp(9, 3)],
        [0.0, 1.0, 0.0],
    ),
    row(
        64,
        "bend_nose",
        Some(Ens),
        B,
        Right,
        9,
        &[fp(9, 3)],
        [-1.0, 0.0, 0.0],
    ),
    row(
        65,
        "raise_l_ear",
        Some(Ens),
        B,
        Up,
        10,
        &[fp(10, 1)],
        [0.0, 1.0, 0.0],
    ),
    row(
        66,
        "raise_r_ear",
        Some(Ens),
        B,
        Up,
        10,
        &[fp(10, 2)],
        [0.0, 1.0, 0.0],
    ),
    row(
        67,
        "pull_l_ear",
        Some(Ens),
        B,
        Left,
        10,
        &[fp(10, 3)],
        [1.0, 0.0, 0.0],
    ),
    row(
        68,
        "pull_r_ear",
        Some(Ens),
        B,
        Right,
        10,
        &[fp(10, 4)],
        [-1.0, 0.0, 0.0],
    ),
];

/// The 14 MPEG-4 visemes selected by FAP 1 (`viseme_select`), with their example phonemes.
/// Index 0 is "none".
pub static VISEMES: [(&str, &str); 15] = [
    ("none", "na"),
    ("p_b_m", "put, bed, mill"),
    ("f_v", "far, voice"),
    ("T_D", "think, that"),
    ("t_d", "tip, doll"),
    ("k_g", "call, gas"),
    ("tS_dZ_S", "chair, join, she"),
    ("s_z", "sir, zeal"),
    ("n_l", "lot, not"),
    ("r", "red"),
    ("A:", "car"),
    ("e", "bed"),
    ("I", "tip"),
    ("Q", "top"),
    ("U", "book"),
];

/// The six MPEG-4 expressions selected by FAP 2 (`expression_select`). Index 0 is neutral.
pub static EXPRESSIONS: [&str; 7] = [
    "neutral", "joy", "sadness", "anger", "fear", "disgust", "surprise",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xface_copies_lip_faps_in_its_order_and_one_way_for_12_and_13() {
        let fap = |n| FapId::new(n).unwrap();
        let mut frame = FapFrame::new();
        frame.set(fap(54), 1000.0);
        frame.set(fap(5), 300.0);
        frame.set(fap(52), 0.0);
        frame.set(fap(59), 200.0);
        frame.set(fap(12), 0.0);
        frame.set(fap(13), 400.0);
        xface_lip_copies(&mut frame);
        assert_eq!(
            frame.get(fap(7)),
            Some(1000.0),
            "54 -> 7: the inner corner follows"
        );
        assert_eq!(frame.get(fap(52)), Some(300.0), "5 -> 52 where 52 is 0");
        assert_eq!(frame.get(fap(5)), Some(300.0), "kept");
        assert_eq!(
            frame.get(fap(12)),
            Some(0.0),
            "59 is not copied back into 12"
        );
        assert_eq!(frame.get(fap(60)), Some(400.0), "13 -> 60");
        assert_eq!(
            frame.get(fap(4)),
            None,
            "nothing to copy: absent stays absent"
        );
    }

    #[test]
    fn rows_are_numbered_in_order() {
        for (i, row) in FAP_TABLE.iter().enumerate() {
            assert_eq!(usize::from(row.number), i + 1, "{}", row.name);
            assert_eq!(row.id().index(), i);
        }
    }

    #[test]
    fn translation_directions_agree_with_xface_where_xface_follows_the_standard() {
        // Xface deviates on purpose for the eyelids (it adds +z) and uses placeholder vectors
        // for rotations and dilation; everywhere else its vector is the standard's direction.
        for row in &FAP_TABLE {
            if let FapMotion::Translation(dir) = row.motion()
                && !matches!(row.number, 19 | 20)
            {
                assert_eq!(dir, row.xface_direction, "FAP {}", row.number);
            }
        }
    }

    #[test]
    fn units_and_directionality_follow_the_standard() {
        let unidirectional: Vec<u8> = FAP_TABLE
            .iter()
            .filter(|r| r.directionality == U)
            .map(|r| r.number)
            .collect();
        assert_eq!(unidirectional, [1, 2, 3, 14, 41, 42, 47]);
        let by_unit = |unit| -> Vec<u8> {
            FAP_TABLE
                .iter()
                .filter(|r| r.unit == Some(unit))
                .map(|r| r.number)
                .collect()
        };
        assert_eq!(by_unit(Au), [23, 24, 25, 26, 47, 48, 49, 50]);
        assert_eq!(by_unit(Irisd), [19, 20, 21, 22, 29, 30]);
        assert_eq!(by_unit(Es), [27, 28, 37, 38, 39, 40]);
        assert_eq!(by_unit(Mw), [6, 7, 15, 43, 45, 53, 54]);
        assert_eq!(
            by_unit(Ens),
            [
                31, 32, 33, 34, 35, 36, 41, 42, 61, 62, 63, 64, 65, 66, 67, 68
            ]
        );
    }

    #[test]
    fn rotations_follow_the_right_hand_rule_in_the_face_frame() {
        let head = |n: u32| fap_info(FapId::new(n).unwrap()).motion();
        assert_eq!(head(48), FapMotion::Rotation([1.0, 0.0, 0.0]));
        assert_eq!(head(49), FapMotion::Rotation([0.0, 1.0, 0.0]));
        assert_eq!(head(50), FapMotion::Rotation([0.0, 0.0, 1.0]));
        assert_eq!(head(23), FapMotion::Rotation([0.0, 1.0, 0.0]));
        assert_eq!(head(25), FapMotion::Rotation([1.0, 0.0, 0.0]));
        assert_eq!(head(3), FapMotion::Translation([0.0, -1.0, 0.0]));
        assert_eq!(head(29), FapMotion::Dilation);
        assert_eq!(head(1), FapMotion::HighLevel);
    }

    #[test]
    fn lookup_by_name() {
        assert_eq!(fap_by_name("Open_jaw").map(|r| r.number), Some(3));
        assert!(fap_by_name("open_mouth").is_none());
    }
}
