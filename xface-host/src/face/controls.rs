//! Controls: FAP × FAPU × direction × weight, the same for every deformer.
//!
//! Influence `(FAP f, weight w)` of a feature point gives the control displacement
//! `2·w·FAP_f·FAPU_f·dir_f`: what Xface's raised cosine moves the point itself by (its falloff
//! `w·(1 + cos(π·d/d_max))` is `2w` at `d = 0`), so a feature point moves by the same amount
//! under every deformer.

use xface_plugin_api::{FapFrame, FapId, Vec3};

use crate::config::FapConventions;
use crate::mpeg4::{FapMotion, Fapu, fap_info};

/// One control channel: a FAP influence, with everything but the FAP value folded in.
#[derive(Clone, Copy, PartialEq, Debug)]
pub(crate) struct Control {
    /// The FAP that drives it.
    pub fap: FapId,
    /// `2·weight·unit`: the displacement per unit of FAP value.
    pub scale: f32,
    /// Direction of motion for a positive value.
    pub direction: Vec3,
}

/// Why an influence moves nothing under the standard's conventions.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Ignored {
    /// The FAP turns a rigid part (eyeballs, head, tongue roll) rather than translating a point.
    Rotation,
    /// The FAP dilates a pupil.
    Dilation,
    /// FAP 1 and FAP 2 drive morph targets.
    HighLevel,
}

impl Control {
    /// The control of an influence, or why it has none under these conventions.
    pub(crate) fn new(
        fap: FapId,
        weight: f32,
        fapu: &Fapu,
        conventions: FapConventions,
    ) -> Result<Control, Ignored> {
        let info = fap_info(fap);
        let (unit, direction) = match conventions {
            FapConventions::Mpeg4 => match info.motion() {
                FapMotion::Translation(direction) => (info.unit, direction),
                FapMotion::Rotation(_) => return Err(Ignored::Rotation),
                FapMotion::Dilation => return Err(Ignored::Dilation),
                FapMotion::HighLevel => return Err(Ignored::HighLevel),
            },
            FapConventions::Xface if fap.is_high_level() => return Err(Ignored::HighLevel),
            FapConventions::Xface => (info.xface_unit, info.xface_direction),
        };
        let unit = unit.map_or(0.0, |u| fapu.unit(u));
        Ok(Control {
            fap,
            scale: 2.0 * weight * unit,
            direction,
        })
    }

    /// The displacement this control asks for in `frame` (zero when its FAP is absent).
    pub(crate) fn displacement(&self, frame: &FapFrame) -> Vec3 {
        let amount = frame.value_or_zero(self.fap) * self.scale;
        [
            amount * self.direction[0],
            amount * self.direction[1],
            amount * self.direction[2],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALICE: Fapu = Fapu {
        es0: 69.0,
        irisd0: 16.0,
        ens0: 51.0,
        mns0: 30.0,
        mw0: 50.0,
    };

    fn fap(n: u32) -> FapId {
        FapId::new(n).unwrap()
    }

    #[test]
    fn alice_chin_moves_5_54_down_for_open_jaw_315() {
        let control = Control::new(fap(3), 0.3, &ALICE, FapConventions::Xface).unwrap();
        let mut frame = FapFrame::new();
        frame.set(fap(3), 315.0);
        let d = control.displacement(&frame);
        assert!(
            (d[1] + 315.0 * 30.0 / 1024.0 * 0.3 * 2.0).abs() < 1e-5,
            "{d:?}"
        );
        assert!((d[1] + 5.537).abs() < 1e-3);
        assert_eq!([d[0], d[2]], [0.0, 0.0]);
        assert_eq!(
            Control::new(fap(3), 0.3, &ALICE, FapConventions::Mpeg4),
            Ok(control)
        );
    }

    #[test]
    fn conventions_differ_on_the_eyelids() {
        let mut frame = FapFrame::new();
        frame.set(fap(19), 1024.0);
        let standard = Control::new(fap(19), 0.5, &ALICE, FapConventions::Mpeg4)
            .unwrap()
            .displacement(&frame);
        let xface = Control::new(fap(19), 0.5, &ALICE, FapConventions::Xface)
            .unwrap()
            .displacement(&frame);
        // MPEG-4: IRISD0 down. Xface: MNS0, down and half forward.
        assert_eq!(standard, [0.0, -16.0, 0.0]);
        assert_eq!(xface, [0.0, -30.0, 15.0]);
    }

    #[test]
    fn rotations_move_no_influence_under_the_standard() {
        assert_eq!(
            Control::new(fap(25), 1.0, &ALICE, FapConventions::Mpeg4),
            Err(Ignored::Rotation)
        );
        assert_eq!(
            Control::new(fap(29), 1.0, &ALICE, FapConventions::Mpeg4),
            Err(Ignored::Dilation)
        );
        assert_eq!(
            Control::new(fap(1), 1.0, &ALICE, FapConventions::Xface),
            Err(Ignored::HighLevel)
        );
        let xface = Control::new(fap(25), 1.0, &ALICE, FapConventions::Xface).unwrap();
        assert_eq!((xface.scale, xface.direction), (2e-5, [0.0, -1.0, 0.0]));
    }
}
