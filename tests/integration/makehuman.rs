//! The MakeHuman head (from ../shared) with the config in tests/data.

use std::path::{Path, PathBuf};

use xface_host::config::{ConfigFile, FapuConfig, check_face};
use xface_host::formats::fap::FapSequence;
use xface_host::placement::place_from_file;
use xface_host::plugins::Registry;
use xface_tests::shared_file;

use super::deformers::load;

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data")
        .join(name)
}

fn available() -> bool {
    shared_file("data/meshes/makehuman-head/anny_head_neutral.obj").is_some()
}

#[test]
fn the_config_checks_clean_and_holds_what_the_placement_rules_give() {
    if !available() {
        return;
    }
    let file = ConfigFile::read(&data("makehuman-head.face.ron")).unwrap();
    let check = check_face(&file);
    assert!(check.problems.is_empty(), "{:#?}", check.problems);
    assert_eq!(
        check.morph_meshes.len(),
        52,
        "every ARKit blendshape loads as a morph target"
    );
    let placement = place_from_file(&data("makehuman-head.placement.ron")).unwrap();
    assert_eq!(file.config.feature_points, placement.feature_points());
    assert_eq!(file.config.fapu, FapuConfig::Explicit(placement.fapu));
    assert_eq!(file.config.pivots.head, placement.head_pivot);
    // Sizes of a real face, in decimetres: a 6.7 cm mouth, 7 cm between the pupils.
    let f = placement.fapu;
    assert!(
        (0.6..0.75).contains(&f.mw0) && (0.6..0.8).contains(&f.es0),
        "{f:?}"
    );
    assert!(
        (0.1..0.25).contains(&f.mns0)
            && (0.4..0.65).contains(&f.ens0)
            && (0.05..0.15).contains(&f.irisd0),
        "{f:?}"
    );
}

#[test]
fn open_jaw_opens_the_mouth_under_every_deformer() {
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    if !available() {
        return;
    }
    let sequence = FapSequence::read_file(&joy).unwrap();
    // Frame 35 has joy's largest open_jaw, 315.
    let open_jaw = xface_plugin_api::FapId::new(3).unwrap();
    assert_eq!(sequence.frames[35].get(open_jaw), Some(315.0));
    let mns0 = 0.16349983;
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let face = load(
            &data("makehuman-head.face.ron"),
            &Registry::with_builtins(),
            Some(deformer),
        );
        let mut pose = face.rest_pose();
        // open_jaw alone, so the head stays still: the chin drops by exactly 315 MNS.
        let mut only_jaw = xface_plugin_api::FapFrame::new();
        only_jaw.set(open_jaw, 315.0);
        face.deform(&only_jaw, &mut pose);
        let rest = &face.meshes[0].positions;
        let (chin, upper, lower) = (1825, 521, 678);
        let drop = rest[chin][1] - pose.positions[chin][1];
        assert!(
            (drop - 315.0 * mns0 / 1024.0).abs() < 1e-5,
            "{deformer}: the chin drops {drop}"
        );
        // The whole of joy's frame 35: the lips part by more than 5% of the mouth's width.
        face.deform(&sequence.frames[35], &mut pose);
        let gap = pose.positions[upper][1] - pose.positions[lower][1];
        // Raised cosine adds the inner and outer lip zones; rbf and ffd put each lip point on
        // its own target, half of it for the inner contour's half weights.
        assert!(gap > 0.05 * 0.6656, "{deformer}: lip gap {gap}");
        assert!(pose.failures.is_empty());
    }
}

#[test]
fn under_the_xface_fap_files_the_skin_stays_whole_and_the_lips_apart() {
    if !available() {
        return;
    }
    // The middle of the upper and lower lip, 2.2 and 2.3 (decimetres; 0.2 mm apart at rest).
    let lip_pairs = [(521, 678)];
    const FLIPPED_BOUND: usize = 80;
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let face = load(
            &data("makehuman-head.face.ron"),
            &Registry::with_builtins(),
            Some(deformer),
        );
        let Some(sweep) = super::quality::sweep(&face, 0, &lip_pairs) else {
            return;
        };
        eprintln!(
            "{deformer}: {} triangles ever turn over ({} at worst in one frame); largest move {:.3} dm; lips overlap by {:.4} dm at worst",
            sweep.flipped.len(),
            sweep.worst_flipped,
            sweep.largest_move,
            sweep.lip_overlap
        );
        // A real mesh with fine lip margins folds a few of its triangles at the lips when
        // fear.fap drops the lower lip by 0.87 MNS (measured: raised cosine 26, rbf 18, ffd 74
        // of 8731, under 1%).
        assert!(
            sweep.flipped.len() <= FLIPPED_BOUND,
            "{deformer}: {} triangles turn over",
            sweep.flipped.len()
        );
        assert!(
            sweep.largest_move < 0.3,
            "{deformer}: {}",
            sweep.largest_move
        );
        assert!(
            sweep.lip_overlap < 0.05,
            "{deformer}: {}",
            sweep.lip_overlap
        );
    }
}

#[test]
fn a_frame_after_a_blendshape_puts_the_morph_meshes_back_at_rest() {
    if !available() {
        return;
    }
    // The bench face's zones leave most of the blendshapes' vertices to the morph meshes
    // alone, so only a morphed frame moves them.
    let face = load(
        &data("bench/makehuman-17k.face.ron"),
        &Registry::with_builtins(),
        None,
    );
    let plain = xface_plugin_api::FaceState::from(super::deformers::frame(&[(3, 300.0)]));
    let mut smiling = plain.clone();
    smiling.set_weight("mouthSmileLeft", 1.0);
    let mut pose = face.rest_pose();
    face.deform_state(&plain, &mut pose);
    let before = pose.positions.clone();
    face.deform_state(&smiling, &mut pose);
    let moved = |a: &[[f32; 3]], b: &[[f32; 3]]| a.iter().zip(b).filter(|(p, q)| p != q).count();
    assert!(moved(&pose.positions, &before) > 100, "the smile moves");
    face.deform_state(&plain, &mut pose);
    let mut fresh = face.rest_pose();
    face.deform_state(&plain, &mut fresh);
    assert_eq!(
        moved(&pose.positions, &fresh.positions),
        0,
        "positions off rest"
    );
    assert_eq!(
        moved(&pose.normals, &fresh.normals),
        0,
        "normals not redone"
    );
}
