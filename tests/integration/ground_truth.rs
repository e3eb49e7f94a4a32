//! Ground truth: FAPs fitted back from shapes (`fit`), deformers scored against real targets
//! (`compare --truth`), ARKit takes retargeted through FAPs, on the MakeHuman head of ../shared.

use std::path::PathBuf;

use xface_host::face::{Face, LoadOptions, open_face};
use xface_host::fit::{FitOptions, Fitter, TargetShape};
use xface_host::mpeg4::fap_info;
use xface_host::plugin_api::{FapFrame, FapId};
use xface_host::plugins::Registry;
use xface_tests::{Noise, shared_file, workspace};

pub(crate) fn makehuman_config() -> Option<PathBuf> {
    shared_file("data/meshes/makehuman-head/anny_head_neutral.obj")?;
    Some(workspace().join("tests/data/makehuman-head.face.ron"))
}

pub(crate) fn makehuman_face() -> Option<Face> {
    let config = makehuman_config()?;
    let registry = Registry::with_builtins();
    Some(
        open_face(Some(&config), &registry, &LoadOptions::default())
            .unwrap()
            .face,
    )
}

/// Known values for every FAP the map can tell apart, uniform within each FAP's range.
fn known_values(fitter: &Fitter<'_>, seed: u64) -> FapFrame {
    let mut noise = Noise(seed);
    let mut frame = FapFrame::new();
    let indistinct: Vec<FapId> = fitter.indistinct().iter().flatten().copied().collect();
    for &fap in fitter.faps().iter().filter(|f| !indistinct.contains(f)) {
        let range = fap_info(fap).range().unwrap();
        let share = (noise.next() % 1_000_001) as f32 / 1e6;
        frame.set(fap, range.min + share * range.span());
    }
    frame
}

fn played(face: &Face, frame: &FapFrame) -> TargetShape {
    let mut pose = face.rest_pose();
    face.deform(frame, &mut pose);
    TargetShape::Vertices {
        first: 0,
        positions: face.world_positions(&pose),
    }
}

fn assert_within_a_hundredth_of_range(known: &FapFrame, fitted: &FapFrame) {
    for (fap, value) in known.low_level() {
        let span = fap_info(fap).range().unwrap().span();
        let error = (fitted.value_or_zero(fap) - value).abs();
        assert!(
            error <= 0.01 * span,
            "FAP {fap}: fitted {} for {value} (error {error}, 1 % of its range is {})",
            fitted.value_or_zero(fap),
            0.01 * span
        );
    }
}

#[test]
fn known_fap_values_played_on_the_makehuman_head_are_fitted_back() {
    let Some(face) = makehuman_face() else { return };
    let fitter = Fitter::new(&face, FitOptions::default()).unwrap();
    assert_eq!(
        fitter.rank(),
        fitter.faps().len(),
        "{:?}",
        fitter.indistinct()
    );
    assert!(fitter.faps().len() >= 40, "{} FAPs", fitter.faps().len());
    let known = known_values(&fitter, 32);
    let fit = fitter.fit(&played(&face, &known)).unwrap();
    assert_within_a_hundredth_of_range(&known, &fit.faps);
    assert!(
        fit.rms_residual() < 1e-4 * f64::from(face.fapu.mns0),
        "{}",
        fit.rms_residual()
    );
    assert!(fit.turn.yaw.abs() < 1e-6 && fit.turn.pitch.abs() < 1e-6);
}

#[test]
fn a_head_turn_comes_back_in_faps_48_to_50() {
    let Some(face) = makehuman_face() else { return };
    let fitter = Fitter::new(&face, FitOptions::default()).unwrap();
    let mut known = known_values(&fitter, 7);
    let turn = [(48, 6.0f64), (49, -9.0), (50, 3.5)];
    for (fap, degrees) in turn {
        known.set(
            FapId::new(fap).unwrap(),
            xface_host::mpeg4::angles::fap_of_radians(degrees.to_radians()),
        );
    }
    let fit = fitter.fit(&played(&face, &known)).unwrap();
    assert!(fit.rigid);
    for (fap, degrees) in turn {
        let fitted = xface_host::mpeg4::angles::radians_of_fap(
            fit.faps.value_or_zero(FapId::new(fap).unwrap()),
        );
        assert!(
            (fitted.to_degrees() - degrees).abs() < 0.5,
            "FAP {fap}: {}° for {degrees}°",
            fitted.to_degrees()
        );
    }
    let mut non_rigid = known.clone();
    (48..=50).for_each(|f| non_rigid.remove(FapId::new(f).unwrap()));
    assert_within_a_hundredth_of_range(&non_rigid, &fit.faps);
}
