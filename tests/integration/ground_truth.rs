//! Ground truth: FAPs fitted back from shapes (`fit`), deformers scored against real targets
//! (`compare --truth`), ARKit takes retargeted through FAPs, on the MakeHuman head of ../shared.

use std::path::PathBuf;
use std::sync::Arc;

use xface_host::animation::context_of;
use xface_host::animation::inputs::Inputs;
use xface_host::animation::retarget::{Retarget, RetargetTable};
use xface_host::animation::sampling::Sampler;
use xface_host::compare::study::contenders;
use xface_host::compare::truth::{TruthStudy, TruthSummary};
use xface_host::config::DeformerChoice;
use xface_host::face::{Face, LoadOptions, open_face};
use xface_host::fit::{FitMap, FitOptions, Fitter, TargetShape};
use xface_host::mpeg4::fap_info;
use xface_host::plugin_api::{
    BoundDeformer, Deformer, DeformerError, FapFrame, FapId, PluginInfo, Region, Vec3,
};
use xface_host::plugins::{Origin, Registry};
use xface_tests::{Noise, shared_file, workspace, xface};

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
    let fitter = Fitter::new(
        &face,
        FitOptions {
            map: FitMap::Face,
            ..FitOptions::default()
        },
    )
    .unwrap();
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
    let fitter = Fitter::new(
        &face,
        FitOptions {
            map: FitMap::Face,
            ..FitOptions::default()
        },
    )
    .unwrap();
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

fn take() -> PathBuf {
    workspace().join("tests/data/dialects/livelink-expressions.csv")
}

/// Every frame of the take on `face` (positions in the head's frame), its blendshapes reaching
/// the face as `retarget` says.
fn take_played(
    face: &Face,
    config: &xface_host::config::FaceConfig,
    retarget: Retarget,
) -> Vec<Vec<[f32; 3]>> {
    let inputs = Inputs {
        arkit: Some(take()),
        retarget,
        ..Inputs::default()
    };
    let registry = Registry::with_builtins();
    let source = inputs.build(&context_of(config), &registry, None).unwrap();
    let mut sampler = Sampler::of(Box::new(source), Some(60.0), None).unwrap();
    let timing = sampler.timing();
    let mut pose = face.rest_pose();
    timing
        .frames()
        .map(|frame| {
            sampler
                .deform(timing.time_of(frame), face, &mut pose)
                .unwrap();
            pose.positions.clone()
        })
        .collect()
}

#[test]
fn a_live_link_take_moves_the_default_faces_jaw_lips_lids_and_brows() {
    let registry = Registry::with_builtins();
    let loaded = open_face(None, &registry, &LoadOptions::default()).unwrap();
    let face = &loaded.face;
    let frames = take_played(face, &loaded.file.config, Retarget::Auto);
    let rest = face.rest_positions();
    let table = RetargetTable::builtin();
    // MediaPipe's blendshape names are ARKit's: its take drives the same FAPs.
    let context = context_of(&loaded.file.config);
    let mediapipe = workspace().join("tests/data/dialects/mediapipe-blendshapes.csv");
    let mut take =
        xface_host::animation::arkit::ArkitSource::read(&mediapipe, 30.0, &context).unwrap();
    let notices = xface_host::plugin_api::AnimationSource::notices(&mut take);
    assert!(
        notices
            .iter()
            .any(|n| n
                .contains("drive FAPs through the retargeting table (configs/arkit-retarget.ron)")),
        "{notices:?}"
    );
    for blendshape in ["jawOpen", "mouthSmileLeft", "eyeBlinkLeft", "browInnerUp"] {
        // The FAP the table moves most for it, and that FAP's feature point on the face.
        let (fap, value) = table
            .faps(blendshape)
            .unwrap()
            .into_iter()
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .unwrap();
        let point = fap_info(fap).feature_points[0];
        let &(_, vertex) = face
            .feature_points()
            .iter()
            .find(|(p, _)| *p == point)
            .unwrap();
        let moved = frames
            .iter()
            .map(|positions| {
                xface_host::mesh::distance(positions[vertex as usize], rest[vertex as usize])
            })
            .fold(0.0f32, f32::max);
        // Decimetres: 0.01 is a millimetre.
        assert!(
            moved > 0.01,
            "{blendshape} (FAP {fap} at {value} for a weight of 1) moves feature point {point} by {moved} dm at most"
        );
    }
}

/// The issue asked for at most 35 %; this config and the standard's FAPs give 88.4 %: the jaw's
/// backward travel in `jawOpen` has no FAP (`thrust_jaw` is unidirectional), and the lids' and
/// mouth corners' zones are smaller than what the blendshapes move (docs/ground-truth). The
/// bound keeps what was measured from getting worse.
#[test]
fn retargeted_playback_comes_closer_to_the_blendshapes_than_rest() {
    let Some(config) = makehuman_config() else {
        return;
    };
    let registry = Registry::with_builtins();
    let loaded = open_face(Some(&config), &registry, &LoadOptions::default()).unwrap();
    let face = &loaded.face;
    let truth = take_played(face, &loaded.file.config, Retarget::Auto);
    let retargeted = take_played(face, &loaded.file.config, Retarget::Fap);
    let rest = face.rest_positions();
    let (mut error, mut displacement, mut count) = (0.0f64, 0.0f64, 0usize);
    for (t, r) in truth.iter().zip(&retargeted) {
        for v in 0..rest.len() {
            error += f64::from(xface_host::mesh::distance(r[v], t[v])).powi(2);
            displacement += f64::from(xface_host::mesh::distance(t[v], rest[v])).powi(2);
            count += 1;
        }
    }
    let (error, displacement) = (
        (error / count as f64).sqrt(),
        (displacement / count as f64).sqrt(),
    );
    let ratio = error / displacement;
    println!(
        "retargeting: RMS vertex error {:.3} mm against an RMS blendshape displacement of {:.3} mm ({:.1} %)",
        error * 100.0,
        displacement * 100.0,
        ratio * 100.0
    );
    assert!(
        displacement > 0.005,
        "the take moves the face: {displacement}"
    );
    assert!(
        ratio <= 0.90,
        "RMS error is {:.1} % of the RMS displacement (88.4 % measured)",
        ratio * 100.0
    );
}

/// A deformer that moves nothing: it scores the target's own displacement.
struct Still;

struct StillBound;

impl Deformer for Still {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "still",
            "0.0.1",
            "moves nothing (a test of the ground-truth score)",
        )
    }
    fn bind(&self, _: &Region, _: Option<&str>) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        Ok(Box::new(StillBound))
    }
}

impl BoundDeformer for StillBound {
    fn apply(&self, _: &[Vec3], out: &mut [Vec3]) -> Result<(), DeformerError> {
        out.fill([0.0; 3]);
        Ok(())
    }
}

const THREE_TARGETS: [&str; 3] = [
    "anny_head_08_eyeBlinkLeft.obj",
    "anny_head_24_jawOpen.obj",
    "anny_head_43_mouthSmileLeft.obj",
];

/// A folder `name` in `dir` holding copies of the MakeHuman head's targets `names`.
fn targets_folder(dir: &std::path::Path, name: &str, names: &[&str]) -> PathBuf {
    let heads = shared_file("data/meshes/makehuman-head").unwrap();
    let folder = dir.join(name);
    std::fs::create_dir(&folder).unwrap();
    for target in names {
        std::fs::copy(heads.join(target), folder.join(target)).unwrap();
    }
    folder
}

/// RMS and max over every vertex of `|deformed − Rᵀ(target − t)|`.
fn dense(
    deformed: &[[f32; 3]],
    target: &[[f32; 3]],
    rotation: [[f64; 3]; 3],
    t: [f64; 3],
) -> (f64, f64) {
    let (mut sum, mut max) = (0.0f64, 0.0f64);
    for (p, q) in deformed.iter().zip(target) {
        let shifted: Vec<f64> = (0..3).map(|k| f64::from(q[k]) - t[k]).collect();
        let head: Vec<f64> = (0..3)
            .map(|c| (0..3).map(|r| rotation[r][c] * shifted[r]).sum::<f64>())
            .collect();
        // In single precision, as the face holds its positions.
        let head = [head[0] as f32, head[1] as f32, head[2] as f32];
        let d = (0..3)
            .map(|k| f64::from(p[k] - head[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        sum += d * d;
        max = max.max(d);
    }
    ((sum / deformed.len() as f64).sqrt(), max)
}

#[test]
fn compare_truth_scores_three_targets_as_an_independent_computation_does() {
    let Some(config) = makehuman_config() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let truth = targets_folder(dir.path(), "truth", &THREE_TARGETS);
    let mut registry = Registry::with_builtins();
    registry
        .register_deformer(Arc::new(Still), Origin::BuiltIn)
        .unwrap();
    let study = TruthStudy {
        face: Some(config.clone()),
        truth: truth.clone(),
        contenders: contenders(&["raised-cosine".to_owned(), "still".to_owned()], &[]).unwrap(),
        sheet_size: 48,
        output: dir.path().join("report"),
        ..TruthStudy::default()
    };
    let report = study.run(&registry, &|_, _| {}).unwrap();
    let text = std::fs::read_to_string(dir.path().join("report/summary.json")).unwrap();
    assert_eq!(text, serde_json::to_string_pretty(&report.summary).unwrap());
    let written: TruthSummary = serde_json::from_str(&text).unwrap();
    let sheet = image::open(dir.path().join("report/truth-sheet.png")).unwrap();
    assert_eq!(
        sheet.height() % 48,
        sheet.height() - 3 * 48,
        "a row per target: {}",
        sheet.height()
    );
    let csv = std::fs::read_to_string(dir.path().join("report/truth.csv")).unwrap();
    assert!(csv.starts_with("deformer,target,vertices_of,vertices,rms,max,rms_mm,max_mm,rms_mns0,max_mns0,worst_vertex,worst_region\n"));

    let raised_cosine = open_face(
        Some(&config),
        &registry,
        &LoadOptions {
            deformer: Some(DeformerChoice::new("raised-cosine", None).unwrap()),
            ..LoadOptions::default()
        },
    )
    .unwrap()
    .face;
    let rest = raised_cosine.rest_positions();
    let mns0 = f64::from(raised_cosine.fapu.mns0);
    for target in &written.targets {
        let shape = xface_host::mesh::load_obj(&truth.join(format!("{}.obj", target.name)))
            .unwrap()
            .mesh
            .positions;
        let mut frame = FapFrame::new();
        for (&fap, &value) in &target.faps {
            frame.set(FapId::new(fap).unwrap(), value);
        }
        let mut pose = raised_cosine.rest_pose();
        raised_cosine.deform(&frame, &mut pose);
        let score = |deformer: &str| {
            written
                .scores
                .iter()
                .find(|s| s.deformer == deformer && s.target == target.name)
                .unwrap()
        };
        let (rms, max) = dense(&pose.positions, &shape, target.rotation, target.translation);
        let ours = score("raised-cosine");
        assert_eq!(ours.skin.vertices, rest.len());
        assert!(
            (ours.skin.rms - rms).abs() < 1e-6,
            "{}: {} against {rms}",
            target.name,
            ours.skin.rms
        );
        assert!(
            (ours.skin.max - max).abs() < 1e-6,
            "{}: {} against {max}",
            target.name,
            ours.skin.max
        );
        assert!((ours.skin.rms_mm.unwrap() - rms * 100.0).abs() < 1e-4);
        assert!((ours.skin.rms_mns0 - rms / mns0).abs() < 1e-6);
        // Moving nothing scores the target's own displacement from rest (in the head's frame).
        let (own, own_max) = dense(rest, &shape, target.rotation, target.translation);
        let still = score("still");
        assert!(
            (still.skin.rms - own).abs() < 1e-12,
            "{}: {} against {own}",
            target.name,
            still.skin.rms
        );
        assert!((still.skin.max - own_max).abs() < 1e-12);
        assert!(
            still.skin.rms > ours.skin.rms,
            "raised cosine comes closer than nothing on {}",
            target.name
        );
    }
    let jaw = written
        .scores
        .iter()
        .find(|s| s.deformer == "still" && s.target.ends_with("jawOpen"))
        .unwrap();
    assert_eq!(
        jaw.regions["jaw"].vertices,
        raised_cosine
            .regions
            .iter()
            .find(|r| r.name == "jaw")
            .unwrap()
            .vertices
            .len()
    );
    assert!(
        report.table.contains("over 3 targets (mm / MNS0)"),
        "{}",
        report.table
    );
}

#[test]
fn xface_fit_writes_the_fap_file_and_names_what_it_cannot_read() {
    let Some(config) = makehuman_config() else {
        return;
    };
    let heads = shared_file("data/meshes/makehuman-head").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let config = config.display().to_string();
    let jaw = heads.join("anny_head_24_jawOpen.obj").display().to_string();
    let ran = xface(
        &["fit", "--face", &config, &jaw, "-o", "jaw.fap"],
        dir.path(),
    );
    assert_eq!(ran.status.code(), Some(0), "{}", ran.stderr);
    assert!(
        ran.stdout
            .starts_with("map: 36 feature points, 46 FAPs fitted, rank 46\n"),
        "{}",
        ran.stdout
    );
    assert!(
        ran.stdout.contains("\nresidual per feature point:\n  2.2 "),
        "{}",
        ran.stdout
    );
    assert!(
        ran.stdout.contains(" mm ") && ran.stdout.contains(" MNS\n"),
        "{}",
        ran.stdout
    );
    let fitted =
        xface_host::formats::fap::FapSequence::read_file(&dir.path().join("jaw.fap")).unwrap();
    assert_eq!(fitted.frames.len(), 1);
    let open_jaw = fitted.frames[0].value_or_zero(FapId::new(3).unwrap());
    assert!(
        open_jaw > 1000.0 && open_jaw.fract() == 0.0,
        "open_jaw {open_jaw}, in whole units"
    );
    // A folder of OBJs is a sequence, in file-name order.
    std::fs::create_dir(dir.path().join("frames")).unwrap();
    std::fs::copy(
        heads.join("anny_head_24_jawOpen.obj"),
        dir.path().join("frames/b.obj"),
    )
    .unwrap();
    std::fs::copy(
        heads.join("anny_head_neutral.obj"),
        dir.path().join("frames/a.obj"),
    )
    .unwrap();
    let ran = xface(
        &[
            "fit", "--face", &config, "frames", "--fps", "30", "-o", "seq.fap",
        ],
        dir.path(),
    );
    assert_eq!(ran.status.code(), Some(0), "{}", ran.stderr);
    assert!(
        ran.stdout.contains("feature-point RMS residual: mean "),
        "{}",
        ran.stdout
    );
    let sequence =
        xface_host::formats::fap::FapSequence::read_file(&dir.path().join("seq.fap")).unwrap();
    assert_eq!((sequence.frames.len(), sequence.header.fps), (2, 30.0));
    assert_eq!(
        sequence.frames[0].present_count(),
        0,
        "the neutral needs no FAP"
    );
    assert_eq!(
        sequence.frames[1].value_or_zero(FapId::new(3).unwrap()),
        open_jaw
    );
    let (ok, _, stderr) = xface(
        &["fit", "--face", &config, &jaw, "--fps", "0", "-o", "z.fap"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert_eq!(
        stderr,
        "error: --fps: the frame rate must be from 0.01 to 1000 frames per second, found 0\n"
    );
    // An existing output is kept.
    let again = xface(
        &["fit", "--face", &config, &jaw, "-o", "jaw.fap"],
        dir.path(),
    );
    assert_eq!(again.status.code(), Some(2));

    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let (ok, _, stderr) = xface(
        &["fit", "--face", &config, "tri.obj", "-o", "t.fap"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert_eq!(
        stderr,
        "error: tri.obj: expected the vertices of one of the face's meshes (4418), found 3\n"
    );

    // The neutral with its vertices in reverse order: the count fits, the numbering does not.
    let neutral = std::fs::read_to_string(heads.join("anny_head_neutral.obj")).unwrap();
    let mut vertices: Vec<&str> = neutral.lines().filter(|l| l.starts_with("v ")).collect();
    vertices.reverse();
    let faces: Vec<&str> = neutral.lines().filter(|l| l.starts_with("f ")).collect();
    std::fs::write(
        dir.path().join("reversed.obj"),
        [vertices, faces].concat().join("\n"),
    )
    .unwrap();
    let (ok, _, stderr) = xface(
        &["fit", "--face", &config, "reversed.obj", "-o", "r.fap"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        stderr.starts_with("error: reversed.obj: its 4418 vertices are not numbered as mesh 0's: the median edge changes length by "),
        "{stderr}"
    );

    std::fs::write(
        dir.path().join("points.csv"),
        "point,x,y,z\n2.1,0,6.1,0.9\n2.2,0,abc,1\n",
    )
    .unwrap();
    let (ok, _, stderr) = xface(
        &["fit", "--face", &config, "points.csv", "-o", "p.fap"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert_eq!(
        stderr,
        "error: points.csv:3: expected a finite number, found `abc`\n"
    );
    assert!(!dir.path().join("p.fap").exists() && !dir.path().join("r.fap").exists());
}

#[test]
fn the_carried_retargeting_table_is_what_its_command_makes() {
    let Some(face) = makehuman_face() else { return };
    let fitter = Fitter::new(&face, FitOptions::default()).unwrap();
    let made = xface_host::fit::table::fit_mesh_targets(&fitter, "", &mut ()).unwrap();
    let carried = RetargetTable::builtin();
    assert!(
        carried
            .source
            .starts_with("xface fit --morph-targets --face tests/data/makehuman-head.face.ron"),
        "{}",
        carried.source
    );
    assert_eq!(
        made.blendshapes.keys().collect::<Vec<_>>(),
        carried.blendshapes.keys().collect::<Vec<_>>()
    );
    for (name, values) in &made.blendshapes {
        let faps: Vec<&u32> = values.keys().collect();
        assert_eq!(
            faps,
            carried.blendshapes[name].keys().collect::<Vec<_>>(),
            "{name}"
        );
        for (fap, value) in values {
            let shipped = carried.blendshapes[name][fap];
            // Kept to a tenth of a unit; refitting may round the other way.
            assert!(
                (value - shipped).abs() <= 0.1 + 1e-3,
                "{name} FAP {fap}: {value} made, {shipped} carried"
            );
        }
    }
}

#[test]
fn stable_points_in_the_config_must_be_placed_and_carry_the_head_turn() {
    let Some(config) = makehuman_config() else {
        return;
    };
    let text = std::fs::read_to_string(&config).unwrap();
    let with = |points: &str| {
        let edited = text.replacen(
            "    pivots:",
            &format!("    stable_points: [{points}],\n    pivots:"),
            1,
        );
        xface_host::config::ConfigFile::parse(edited, &config).unwrap()
    };
    let registry = Registry::with_builtins();
    let unplaced = with("\"9.15\", \"11.1\"");
    let err = xface_host::face::load_checked(
        &unplaced,
        Some(&config),
        &registry,
        &LoadOptions::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        err.contains("stable point `11.1` is not a feature point the config places"),
        "{err}"
    );
    // The nose's points move little with the lips (9.15 moves with none): a turn fitted on the
    // bridge of the nose and the top of the nostrils.
    let named = with("\"9.15\", \"9.1\", \"9.2\", \"9.3\"");
    let (face, _) =
        xface_host::face::load_checked(&named, Some(&config), &registry, &LoadOptions::default())
            .unwrap();
    assert_eq!(face.stable_points.len(), 4);
    let fitter = Fitter::new(&face, FitOptions::default()).unwrap();
    let mut turned = FapFrame::new();
    turned.set(
        FapId::new(49).unwrap(),
        xface_host::mpeg4::angles::fap_of_radians(0.1),
    );
    let fit = fitter.fit(&played(&face, &turned)).unwrap();
    assert!(fit.rigid);
    assert!((fit.turn.yaw - 0.1).abs() < 1e-4, "{:?}", fit.turn);
}

#[test]
fn a_sweep_scores_every_setting_against_a_truth_folder() {
    let Some(config) = makehuman_config() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    targets_folder(dir.path(), "targets", &THREE_TARGETS[..2]);
    let sweep = format!(
        "Sweep(faces: [{:?}], inputs: [Truth(\"targets\")], deformers: [Deformer(name: \"raised-cosine\"), Deformer(name: \"rbf\")])",
        config.display().to_string()
    );
    std::fs::write(dir.path().join("truth.sweep.ron"), sweep).unwrap();
    for args in [
        &["sweep", "plan", "truth.sweep.ron", "-o", "study"][..],
        &["sweep", "run", "study", "--local"],
        &["sweep", "merge", "study"],
    ] {
        let (ok, out, err) = xface(args, dir.path()).parts();
        assert!(ok, "{args:?}: {out}{err}");
    }
    let task: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("study/tasks/0/result.json")).unwrap(),
    )
    .unwrap();
    let scores = task["truth"]["scores"].as_array().unwrap();
    assert_eq!(scores.len(), 4, "2 settings × 2 targets");
    let merged: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("study/report/summary.json")).unwrap(),
    )
    .unwrap();
    let truth = merged["truth"].as_array().unwrap();
    assert_eq!(truth.len(), 2);
    for setting in truth {
        let label = setting["label"].as_str().unwrap();
        let own: Vec<f64> = scores
            .iter()
            .filter(|s| s["deformer"] == label)
            .map(|s| s["skin"]["rms_mns0"].as_f64().unwrap())
            .collect();
        assert_eq!(setting["targets"], 2);
        let mean = own.iter().sum::<f64>() / 2.0;
        assert!(
            (setting["rms_mns0"]["mean"].as_f64().unwrap() - mean).abs() < 1e-12,
            "{setting}"
        );
        let worst = own.iter().copied().fold(0.0, f64::max);
        assert_eq!(setting["rms_mns0"]["worst"].as_f64().unwrap(), worst);
        assert!(
            setting["rms_mns0"]["worst_run"]["input"]
                .as_str()
                .unwrap()
                .starts_with("targets: anny_head_")
        );
    }
    let csv = std::fs::read_to_string(dir.path().join("study/report/truth.csv")).unwrap();
    assert!(
        csv.starts_with("task,face,deformer,target,vertices_of,vertices,rms,"),
        "{csv}"
    );
    // A row per setting, target and set of vertices: the skin and the config's 10 regions.
    assert_eq!(csv.lines().count(), 1 + 2 * 2 * 11);
    let html = std::fs::read_to_string(dir.path().join("study/report/index.html")).unwrap();
    assert!(html.contains("<h2>skin RMS error against the target shapes (MNS0)</h2>"));
}

#[test]
fn a_truth_folder_over_the_target_limit_is_refused_before_any_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let truth = dir.path().join("many");
    std::fs::create_dir(&truth).unwrap();
    for i in 0..=xface_host::limits::MAX_TRUTH_TARGETS {
        std::fs::write(truth.join(format!("{i:05}.obj")), "").unwrap();
    }
    let study = TruthStudy {
        truth: truth.clone(),
        contenders: contenders(&["raised-cosine".to_owned()], &[]).unwrap(),
        output: dir.path().join("report"),
        ..TruthStudy::default()
    };
    let err = study
        .run(&Registry::with_builtins(), &|_, _| {})
        .err()
        .unwrap();
    assert_eq!(
        err.to_string(),
        format!(
            "{}: holds 1025 target OBJs, over 1024 (limits::MAX_TRUTH_TARGETS): each is held whole while every deformer is scored",
            truth.display()
        )
    );
    assert!(!dir.path().join("report/summary.json").exists());
}
