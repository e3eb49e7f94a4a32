//! The MPEG-4 feature points of groups 2 to 11 (ISO/IEC 14496-2 Annex C, figure C-1).

use std::fmt;
use std::str::FromStr;

use xface_plugin_api::FapId;

use super::faps::FAP_TABLE;

/// A feature point `group.index`, e.g. `2.1` (bottom of the chin). Always one of the 84
/// points of [`FEATURE_POINTS`] when made by [`FeaturePointId::new`] or parsing.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct FeaturePointId {
    group: u8,
    index: u8,
}

impl FeaturePointId {
    /// The point `group.index`, or `None` when the standard has no such point.
    pub fn new(group: u8, index: u8) -> Option<FeaturePointId> {
        let size = group_size(group)?;
        (1..=size)
            .contains(&index)
            .then_some(FeaturePointId { group, index })
    }

    pub(crate) const fn new_unchecked(group: u8, index: u8) -> FeaturePointId {
        FeaturePointId { group, index }
    }

    /// The group, 2 to 11.
    pub fn group(self) -> u8 {
        self.group
    }

    /// The index within the group, from 1.
    pub fn index(self) -> u8 {
        self.index
    }

    /// The standard's description of the point.
    pub fn description(self) -> &'static str {
        feature_point_info(self).description
    }

    /// The FAPs that move this point, in FAP order.
    pub fn faps(self) -> impl Iterator<Item = FapId> {
        FAP_TABLE
            .iter()
            .filter(move |row| row.feature_points.contains(&self))
            .map(|row| row.id())
    }

    /// The point's mirror image across the face's symmetry plane (3.1 ↔ 3.2, 8.9 ↔ 8.10), or
    /// `None` for a point on the midline (2.1, 9.3).
    pub fn twin(self) -> Option<FeaturePointId> {
        let name = (self.group, self.index);
        TWINS.iter().find_map(|&(a, b)| {
            if a == name {
                Some(FeaturePointId::new_unchecked(b.0, b.1))
            } else if b == name {
                Some(FeaturePointId::new_unchecked(a.0, a.1))
            } else {
                None
            }
        })
    }

    /// All 84 feature points, group by group.
    pub fn all() -> impl Iterator<Item = FeaturePointId> {
        FEATURE_POINTS.iter().map(|info| info.id)
    }
}

impl fmt::Display for FeaturePointId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}.{}", self.group, self.index)
    }
}

/// Why a text is not a feature point name.
#[derive(Clone, PartialEq, Eq, Debug, thiserror::Error)]
#[error("expected an MPEG-4 feature point `group.index` (groups 2 to 11, e.g. `2.1`), found `{0}`")]
pub struct UnknownFeaturePoint(pub String);

impl FromStr for FeaturePointId {
    type Err = UnknownFeaturePoint;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let parsed = text.split_once('.').and_then(|(group, index)| {
            FeaturePointId::new(group.parse().ok()?, index.parse().ok()?)
        });
        parsed.ok_or_else(|| UnknownFeaturePoint(text.to_owned()))
    }
}

/// One row of the feature-point table.
#[derive(Clone, Copy, Debug)]
pub struct FeaturePointInfo {
    /// The point.
    pub id: FeaturePointId,
    /// The standard's description.
    pub description: &'static str,
}

/// Number of points in a group, or `None` for a group the standard does not define.
pub fn group_size(group: u8) -> Option<u8> {
    const SIZES: [u8; 10] = [14, 14, 6, 4, 4, 1, 10, 15, 10, 6];
    SIZES.get(usize::from(group).checked_sub(2)?).copied()
}

/// The table row of a point.
pub fn feature_point_info(id: FeaturePointId) -> &'static FeaturePointInfo {
    let offset: usize = (2..id.group)
        .map(|g| usize::from(group_size(g).unwrap_or(0)))
        .sum();
    &FEATURE_POINTS[offset + usize::from(id.index) - 1]
}

const fn p(group: u8, index: u8, description: &'static str) -> FeaturePointInfo {
    FeaturePointInfo {
        id: FeaturePointId { group, index },
        description,
    }
}

/// Left/right pairs (the face's own left first where the standard numbers it first); every
/// point not listed is on the midline. A test checks each pair's descriptions swap "left" and
/// "right".
const TWINS: [((u8, u8), (u8, u8)); 32] = [
    ((2, 4), (2, 5)),
    ((2, 6), (2, 7)),
    ((2, 8), (2, 9)),
    ((2, 11), (2, 12)),
    ((2, 13), (2, 14)),
    ((3, 1), (3, 2)),
    ((3, 3), (3, 4)),
    ((3, 5), (3, 6)),
    ((3, 7), (3, 12)),
    ((3, 9), (3, 10)),
    ((3, 11), (3, 8)),
    ((3, 13), (3, 14)),
    ((4, 1), (4, 2)),
    ((4, 3), (4, 4)),
    ((4, 5), (4, 6)),
    ((5, 1), (5, 2)),
    ((5, 3), (5, 4)),
    ((6, 3), (6, 4)),
    ((8, 3), (8, 4)),
    ((8, 5), (8, 6)),
    ((8, 7), (8, 8)),
    ((8, 10), (8, 9)),
    ((9, 1), (9, 2)),
    ((9, 5), (9, 4)),
    ((9, 7), (9, 6)),
    ((9, 13), (9, 14)),
    ((10, 1), (10, 2)),
    ((10, 3), (10, 4)),
    ((10, 5), (10, 6)),
    ((10, 7), (10, 8)),
    ((10, 9), (10, 10)),
    ((11, 3), (11, 2)),
];

/// Every feature point of groups 2 to 11, in order. "Left" and "right" are the face's own.
pub static FEATURE_POINTS: [FeaturePointInfo; 84] = [
    p(2, 1, "Bottom of the chin"),
    p(2, 2, "Middle point of inner upper lip contour"),
    p(2, 3, "Middle point of inner lower lip contour"),
    p(2, 4, "Left corner of inner lip contour"),
    p(2, 5, "Right corner of inner lip contour"),
    p(
        2,
        6,
        "Midpoint between 2.2 and 2.4 in the inner upper lip contour",
    ),
    p(
        2,
        7,
        "Midpoint between 2.2 and 2.5 in the inner upper lip contour",
    ),
    p(
        2,
        8,
        "Midpoint between 2.3 and 2.4 in the inner lower lip contour",
    ),
    p(
        2,
        9,
        "Midpoint between 2.3 and 2.5 in the inner lower lip contour",
    ),
    p(2, 10, "Chin boss"),
    p(2, 11, "Chin left corner"),
    p(2, 12, "Chin right corner"),
    p(2, 13, "Left corner of jaw bone"),
    p(2, 14, "Right corner of jaw bone"),
    p(3, 1, "Center of upper inner left eyelid"),
    p(3, 2, "Center of upper inner right eyelid"),
    p(3, 3, "Center of lower inner left eyelid"),
    p(3, 4, "Center of lower inner right eyelid"),
    p(3, 5, "Center of the pupil of left eye"),
    p(3, 6, "Center of the pupil of right eye"),
    p(3, 7, "Left corner of left eye"),
    p(3, 8, "Left corner of right eye"),
    p(3, 9, "Center of lower outer left eyelid"),
    p(3, 10, "Center of lower outer right eyelid"),
    p(3, 11, "Right corner of left eye"),
    p(3, 12, "Right corner of right eye"),
    p(3, 13, "Center of upper outer left eyelid"),
    p(3, 14, "Center of upper outer right eyelid"),
    p(4, 1, "Right corner of left eyebrow"),
    p(4, 2, "Left corner of right eyebrow"),
    p(4, 3, "Uppermost point of the left eyebrow"),
    p(4, 4, "Uppermost point of the right eyebrow"),
    p(4, 5, "Left corner of left eyebrow"),
    p(4, 6, "Right corner of right eyebrow"),
    p(5, 1, "Center of the left cheek"),
    p(5, 2, "Center of the right cheek"),
    p(5, 3, "Left cheek bone"),
    p(5, 4, "Right cheek bone"),
    p(6, 1, "Tip of the tongue"),
    p(6, 2, "Center of the tongue body"),
    p(6, 3, "Left border of the tongue"),
    p(6, 4, "Right border of the tongue"),
    p(7, 1, "Top of spine (center of head rotation)"),
    p(8, 1, "Middle point of outer upper lip contour"),
    p(8, 2, "Middle point of outer lower lip contour"),
    p(8, 3, "Left corner of outer lip contour"),
    p(8, 4, "Right corner of outer lip contour"),
    p(
        8,
        5,
        "Midpoint between 8.3 and 8.1 in outer upper lip contour",
    ),
    p(
        8,
        6,
        "Midpoint between 8.4 and 8.1 in outer upper lip contour",
    ),
    p(
        8,
        7,
        "Midpoint between 8.3 and 8.2 in outer lower lip contour",
    ),
    p(
        8,
        8,
        "Midpoint between 8.4 and 8.2 in outer lower lip contour",
    ),
    p(8, 9, "Right high point of Cupid's bow"),
    p(8, 10, "Left high point of Cupid's bow"),
    p(9, 1, "Left nostril border"),
    p(9, 2, "Right nostril border"),
    p(9, 3, "Nose tip"),
    p(9, 4, "Bottom right edge of nose"),
    p(9, 5, "Bottom left edge of nose"),
    p(9, 6, "Right upper edge of nose bone"),
    p(9, 7, "Left upper edge of nose bone"),
    p(9, 8, "Top of the upper teeth"),
    p(9, 9, "Bottom of the upper teeth"),
    p(9, 10, "Bottom of the lower teeth"),
    p(9, 11, "Top of the lower teeth"),
    p(9, 12, "Middle lower edge of nose bone (or nose bump)"),
    p(9, 13, "Left lower edge of nose bone"),
    p(9, 14, "Right lower edge of nose bone"),
    p(9, 15, "Bottom middle edge of nose"),
    p(10, 1, "Upper contact point between left ear and face"),
    p(10, 2, "Upper contact point between right ear and face"),
    p(10, 3, "Back of left ear"),
    p(10, 4, "Back of right ear"),
    p(10, 5, "Lower contact point between left lobe and face"),
    p(10, 6, "Lower contact point between right lobe and face"),
    p(10, 7, "Bottom of left ear lobe"),
    p(10, 8, "Bottom of right ear lobe"),
    p(10, 9, "Top of left ear"),
    p(10, 10, "Top of right ear"),
    p(11, 1, "Middle border between hair and forehead"),
    p(11, 2, "Right border between hair and forehead"),
    p(11, 3, "Left border between hair and forehead"),
    p(11, 4, "Top of skull"),
    p(11, 5, "Hair thickness over 11.4"),
    p(11, 6, "Back of skull"),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// "Left" and "right" swapped, and a point named in the description replaced by its twin.
    fn mirrored(description: &str) -> String {
        description
            .split(' ')
            .map(|word| match word {
                "left" => "right".to_owned(),
                "right" => "left".to_owned(),
                "Left" => "Right".to_owned(),
                "Right" => "Left".to_owned(),
                _ => match word.parse::<FeaturePointId>() {
                    Ok(id) => id.twin().unwrap_or(id).to_string(),
                    Err(_) => word.to_owned(),
                },
            })
            .collect::<Vec<_>>()
            .join(" ")
    }

    #[test]
    fn twins_are_the_mirrored_descriptions() {
        let mut paired = 0;
        for id in FeaturePointId::all() {
            match id.twin() {
                Some(twin) => {
                    paired += 1;
                    assert_eq!(twin.twin(), Some(id), "{id}");
                    assert_eq!(
                        mirrored(id.description()),
                        twin.description(),
                        "{id} ↔ {twin}"
                    );
                }
                None => assert_eq!(mirrored(id.description()), id.description(), "{id}"),
            }
        }
        assert_eq!(paired, 64);
    }

    #[test]
    fn table_is_complete_and_ordered() {
        let sizes: u32 = (2..=11).map(|g| u32::from(group_size(g).unwrap())).sum();
        assert_eq!(sizes, 84);
        for (i, info) in FEATURE_POINTS.iter().enumerate() {
            assert_eq!(feature_point_info(info.id).id, info.id, "row {i}");
            assert!(FeaturePointId::new(info.id.group(), info.id.index()).is_some());
        }
        assert_eq!(FeaturePointId::all().count(), 84);
    }

    #[test]
    fn parses_and_prints() {
        let chin_boss: FeaturePointId = "2.10".parse().unwrap();
        assert_eq!((chin_boss.group(), chin_boss.index()), (2, 10));
        assert_eq!(chin_boss.to_string(), "2.10");
        assert_eq!(chin_boss.description(), "Chin boss");
        for bad in ["2.15", "1.1", "12.1", "2", "2.x", "7.2", ""] {
            let err = bad.parse::<FeaturePointId>().unwrap_err();
            assert_eq!(err, UnknownFeaturePoint(bad.to_owned()));
        }
    }

    #[test]
    fn faps_moving_a_point_come_from_the_fap_table() {
        let numbers = |fp: &str| -> Vec<u8> {
            fp.parse::<FeaturePointId>()
                .unwrap()
                .faps()
                .map(FapId::number)
                .collect()
        };
        assert_eq!(numbers("2.1"), [3, 14, 15]);
        assert_eq!(numbers("2.4"), [6, 12]);
        assert_eq!(numbers("3.5"), [23, 25, 27, 29]);
        assert_eq!(numbers("6.4"), [47]);
        assert_eq!(numbers("7.1"), [48, 49, 50]);
        assert!(numbers("11.4").is_empty());
    }
}
