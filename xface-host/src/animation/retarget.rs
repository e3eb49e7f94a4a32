//! ARKit blendshapes as FAP values: the table that lets a blendshape take drive any FAP face.
//!
//! Each of the MakeHuman head's 52 ARKit blendshapes was fitted once to the FAP values that best
//! make it (`xface fit --morph-targets`, [`crate::fit`]); FAP values are in FAPU, so the same
//! values move any face by its own proportions. A take's weight `w` of a blendshape adds
//! `w · value` to each of its FAPs: linear in the weights, as blendshapes are. The head has no
//! eyeballs, so the eye-look blendshapes turn the eyes by angle instead (FAPs 23–26, at
//! 30° sideways and 25° up or down for a weight of 1), besides what they do
//! to the lids. The table is `configs/arkit-retarget.ron`, carried in the binary.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};
use xface_plugin_api::FapId;

use crate::mpeg4::angles::{Eye, eye_faps};

/// The table's file, as the binary carries it.
const TABLE: &str = include_str!("../../../configs/arkit-retarget.ron");
/// Where [`TABLE`] is in the repository.
pub(crate) const TABLE_FILE: &str = "configs/arkit-retarget.ron";

/// How far an eye turns sideways at a weight of 1 of `eyeLookIn…`/`eyeLookOut…`: 30°.
pub(crate) const EYE_LOOK_SIDEWAYS: f64 = std::f64::consts::FRAC_PI_6;
/// How far an eye turns up or down at a weight of 1 of `eyeLookUp…`/`eyeLookDown…`: 25°.
pub(crate) const EYE_LOOK_UP_DOWN: f64 = 25.0 * std::f64::consts::PI / 180.0;

/// Whether a take's blendshapes drive the face's own morph targets or the FAP table.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Default)]
pub enum Retarget {
    /// The face's targets of the blendshapes' names where it has them, the table for the rest.
    #[default]
    Auto,
    /// The table for every blendshape it has, whatever targets the face has (to compare).
    Fap,
}

/// Blendshape names to FAP values.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename = "RetargetTable")]
pub struct RetargetTable {
    /// Where the values came from.
    pub source: String,
    /// Each blendshape's FAP values (FAP number → value in its unit) at a weight of 1.
    pub blendshapes: BTreeMap<String, BTreeMap<u32, f32>>,
}

impl RetargetTable {
    /// The table the binary carries.
    pub fn builtin() -> &'static RetargetTable {
        static BUILTIN: OnceLock<RetargetTable> = OnceLock::new();
        BUILTIN.get_or_init(|| {
            ron::from_str(TABLE).expect("configs/arkit-retarget.ron parses (a unit test reads it)")
        })
    }

    /// A blendshape's FAP values, its name matched ignoring case.
    pub fn faps(&self, blendshape: &str) -> Option<Vec<(FapId, f32)>> {
        let (_, values) = self
            .blendshapes
            .iter()
            .find(|(name, _)| name.eq_ignore_ascii_case(blendshape))?;
        Some(
            values
                .iter()
                .filter_map(|(&n, &v)| FapId::new(n).map(|f| (f, v)))
                .collect(),
        )
    }

    /// The table as RON, with a comment saying how it was made.
    pub fn to_ron(&self, command: &str) -> Result<String, ron::Error> {
        let body = ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())?;
        Ok(format!(
            "// ARKit blendshapes → MPEG-4 FAP values (in FAPU; AU for the eye turns) at a weight of 1.\n// Made by: {command}\n{body}\n"
        ))
    }
}

/// The eye turn an eye-look blendshape gives at a weight of 1, as FAP values: `eyeLookInLeft`
/// turns the left eye toward the nose (the face's right), `eyeLookOutLeft` away, `Up`/`Down`
/// pitch both ways. `None` for other names.
pub(crate) fn eye_look_faps(blendshape: &str) -> Option<[(FapId, f32); 2]> {
    let name = blendshape.to_ascii_lowercase();
    let rest = name.strip_prefix("eyelook")?;
    let (direction, eye) = if let Some(d) = rest.strip_suffix("left") {
        (d, Eye::Left)
    } else {
        (rest.strip_suffix("right")?, Eye::Right)
    };
    // Yaw is positive toward the face's left: "in" for the right eye, "out" for the left.
    let toward_left = match eye {
        Eye::Left => 1.0,
        Eye::Right => -1.0,
    };
    let (yaw, pitch) = match direction {
        "in" => (-toward_left * EYE_LOOK_SIDEWAYS, 0.0),
        "out" => (toward_left * EYE_LOOK_SIDEWAYS, 0.0),
        "up" => (0.0, -EYE_LOOK_UP_DOWN),
        "down" => (0.0, EYE_LOOK_UP_DOWN),
        _ => return None,
    };
    Some(eye_faps(eye, yaw, pitch))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_carried_table_parses_with_the_52_blendshapes() {
        let table = RetargetTable::builtin();
        // tongueOut moves no vertex of the head (it has no tongue), so it has no entry.
        assert_eq!(
            table.blendshapes.len(),
            51,
            "{:?}",
            table.blendshapes.keys()
        );
        assert!(table.faps("tongueOut").is_none());
        let jaw = table.faps("JAWOPEN").unwrap();
        let open_jaw = jaw.iter().find(|(f, _)| f.number() == 3).unwrap().1;
        assert!(open_jaw > 500.0, "jawOpen opens the jaw: {open_jaw}");
    }

    #[test]
    fn eye_looks_turn_each_eye_its_way() {
        let value = |name: &str, fap: u8| {
            eye_look_faps(name)
                .unwrap()
                .iter()
                .find(|(f, _)| f.number() == fap)
                .unwrap()
                .1
        };
        let sideways = crate::mpeg4::angles::fap_of_radians(EYE_LOOK_SIDEWAYS);
        assert_eq!(value("eyeLookOutLeft", 23), sideways);
        assert_eq!(value("eyeLookInLeft", 23), -sideways);
        assert_eq!(value("eyeLookInRight", 24), sideways);
        assert!(
            value("eyeLookDownRight", 26) > 0.0,
            "positive pitch is down"
        );
        assert!(value("eyeLookUpLeft", 25) < 0.0);
        assert!(eye_look_faps("eyeBlinkLeft").is_none());
    }
}
