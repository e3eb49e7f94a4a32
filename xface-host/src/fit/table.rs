//! The retargeting table made: each mesh-defined morph target of a face fitted to FAP values
//! (`xface fit --morph-targets`), the eye looks given their turn (by angle, as `animation::retarget` says).

use xface_plugin_api::FaceState;

use super::{FitError, Fitter, TargetShape};
use crate::animation::retarget::{RetargetTable, eye_look_faps};
use crate::animation::sampling::Progress;

/// Values are kept to a tenth of a unit (1/10240 of a FAPU).
fn tenth(value: f32) -> f32 {
    (value * 10.0).round() / 10.0
}

/// Fits every mesh-defined morph target of the fitter's face at a weight of 1; the head's turn
/// is left out (a blendshape does not turn the head). `source` says where the values came from.
pub fn fit_mesh_targets(
    fitter: &Fitter<'_>,
    source: &str,
    progress: &mut dyn Progress,
) -> Result<RetargetTable, FitError> {
    let face = fitter.face();
    let targets = face.morphs.mesh_targets();
    progress.start(targets.len() as u32);
    let mut table = RetargetTable {
        source: source.to_owned(),
        ..RetargetTable::default()
    };
    let mut pose = face.rest_pose();
    for (name, _) in targets {
        let mut state = FaceState::new();
        state.add_weight(name, 1.0);
        face.deform_state(&state, &mut pose);
        let fit = fitter.fit(&TargetShape::Vertices {
            first: 0,
            positions: face.world_positions(&pose),
        })?;
        let mut values: std::collections::BTreeMap<u32, f32> = fit
            .faps
            .low_level()
            .filter(|(fap, _)| !(48..=50).contains(&fap.number()))
            .map(|(fap, value)| (u32::from(fap.number()), tenth(value)))
            .filter(|(_, value)| *value != 0.0)
            .collect();
        for (fap, value) in eye_look_faps(name).into_iter().flatten() {
            values.insert(u32::from(fap.number()), tenth(value));
        }
        table.blendshapes.insert(name.to_owned(), values);
        progress.tick();
    }
    progress.finish();
    Ok(table)
}
