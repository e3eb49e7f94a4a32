//! The procedural head (`configs/procedural-head.face.ron`, `--face builtin:procedural`): its
//! config against its generator, and how it moves — the lids close, the jaw carries the teeth and tongue, no skin triangle turns
//! over under the Xface FAP files with any deformer.

use std::path::{Path, PathBuf};

use xface_host::builtin::{BuiltinMesh, HeadShape, generate};
use xface_host::config::{ConfigFile, FapuConfig, MorphSource, Zone, check_face};
use xface_host::face::{Face, LoadOptions, load_face};
use xface_host::formats::fap::FapSequence;
use xface_host::plugins::Registry;
use xface_plugin_api::{FapFrame, FapId};
use xface_tests::shared_file;

use super::deformers::frame;
use super::quality::{FAP_FILES, flipped_triangles, length, sweep, triangle_normal};

/// The config's own deformers (raised cosine), then its presets.
pub const DEFORMERS: [Option<&str>; 3] = [None, Some("rbf"), Some("ffd")];

pub fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/procedural-head.face.ron")
}

/// The head with its own deformers (`None`) or one of its presets.
pub fn head(preset: Option<&str>) -> Face {
    load_head(&config_path(), preset)
}

/// The face of a config with its own deformers (`None`) or one of its presets.
pub fn load_head(config: &Path, preset: Option<&str>) -> Face {
    let file = ConfigFile::read(config).unwrap();
    let options = LoadOptions {
        preset: preset.map(str::to_owned),
        ..Default::default()
    };
    let (check, face) = load_face(&file, &Registry::with_builtins(), &options);
    face.unwrap_or_else(|| panic!("{:#?}", check.problems))
}

/// The face vertex of feature point `point` on `part`, as `config` places it.
pub fn vertex_in(face: &Face, config: &Path, point: &str, part: &str) -> usize {
    let file = ConfigFile::read(config).unwrap();
    let placed = file
        .config
        .feature_points
        .iter()
        .find(|f| f.point == point && f.part == part)
        .unwrap_or_else(|| panic!("{point} is not placed on {part}"));
    let part = face.meshes[0]
        .parts
        .iter()
        .find(|p| p.name == part)
        .unwrap();
    part.vertices[placed.vertex as usize] as usize
}

pub fn part_vertices<'f>(face: &'f Face, part: &str) -> &'f [u32] {
    &face.meshes[0]
        .parts
        .iter()
        .find(|p| p.name == part)
        .unwrap()
        .vertices
}

pub fn fap_frame(faps: &std::collections::BTreeMap<u32, f32>) -> FapFrame {
    let pairs: Vec<(u32, f32)> = faps.iter().map(|(&f, &v)| (f, v)).collect();
    frame(&pairs)
}

#[test]
fn the_config_holds_what_the_generator_places() {
    let (file, built) = assert_config_holds_what_the_generator_places(&config_path(), "head");
    // The upper lids' zones are the vertices the generator lifted to open the eyes.
    let upper_lids = file
        .config
        .regions
        .iter()
        .find(|r| r.name == "upper_lids")
        .unwrap();
    for (point, lid) in upper_lids.points.iter().zip(&built.upper_lids) {
        assert_eq!(
            point.zone,
            Zone::Indices(lid.clone()),
            "zone of {}",
            point.point
        );
    }
}

/// The config checks without problems, names the feature points and pivots the built-in mesh
/// `mesh` places, and computes its FAPU; returns the config and the mesh.
pub fn assert_config_holds_what_the_generator_places(
    config: &Path,
    mesh: &str,
) -> (ConfigFile, BuiltinMesh) {
    let file = ConfigFile::read(config).unwrap();
    let check = check_face(&file);
    assert!(check.problems.is_empty(), "{:#?}", check.problems);
    let built = generate(mesh, &HeadShape::default()).unwrap();
    let placed: Vec<(String, String, u32)> = built
        .feature_points
        .iter()
        .map(|p| (p.point.to_string(), p.part.to_owned(), p.vertex))
        .collect();
    let configured: Vec<(String, String, u32)> = file
        .config
        .feature_points
        .iter()
        .map(|f| (f.point.clone(), f.part.clone(), f.vertex))
        .collect();
    assert_eq!(configured, placed);
    let pivots = &file.config.pivots;
    assert_eq!(pivots.left_eye, Some(built.eye_centres[0]));
    assert_eq!(pivots.right_eye, Some(built.eye_centres[1]));
    assert_eq!(pivots.head, Some(built.head_pivot));
    assert_eq!(file.config.fapu, FapuConfig::Computed);
    (file, built)
}

#[test]
fn the_head_has_the_proportions_of_an_adult_face() {
    let file = ConfigFile::read(&config_path()).unwrap();
    let fapu = check_face(&file).fapu.unwrap();
    // Millimetres: 62 mm between the pupils, an 11 mm eye opening, a mouth about 5.6 cm wide.
    assert!((fapu.es0 - 62.0).abs() < 0.5, "{fapu:?}");
    assert!((fapu.irisd0 - 11.0).abs() < 0.01, "{fapu:?}");
    assert!((45.0..60.0).contains(&fapu.ens0), "{fapu:?}");
    assert!((12.0..22.0).contains(&fapu.mns0), "{fapu:?}");
    assert!((48.0..60.0).contains(&fapu.mw0), "{fapu:?}");
}

#[test]
fn generation_is_deterministic_and_every_triangle_has_area() {
    let a = generate("head", &HeadShape::default()).unwrap();
    let b = generate("head", &HeadShape::default()).unwrap();
    assert_eq!(a.mesh.positions, b.mesh.positions);
    assert_eq!(a.feature_points, b.feature_points);
    let mesh = &a.mesh;
    assert!(
        (6000..12000).contains(&mesh.positions.len()),
        "{} vertices",
        mesh.positions.len()
    );
    for part in &mesh.parts {
        for &t in &part.triangles {
            let global = t.map(|v| part.vertices[v as usize]);
            let area = length(triangle_normal(&mesh.positions, global)) / 2.0;
            assert!(area > 1e-4, "{}: triangle {t:?} has area {area}", part.name);
        }
    }
    // Another seed and width give another head, whose points `face check` says are not where
    // the default head's config puts them.
    let shape = HeadShape {
        width: 1.1,
        seed: 7,
    };
    let other = generate("head", &shape).unwrap();
    assert_ne!(other.mesh.positions, mesh.positions);
    let mut file = ConfigFile::read(&config_path()).unwrap();
    file.config.meshes[0].shape = Some(shape);
    let check = check_face(&file);
    assert!(check.problems.is_empty(), "{:#?}", check.problems);
    let moved = check
        .warnings
        .iter()
        .filter(|w| {
            w.message
                .contains("but the built-in `head` (width 1.1, seed 7)")
        })
        .count();
    assert!(moved > 10, "{:#?}", check.warnings);
    assert!(check.warnings.iter().any(|w| {
        w.message
            .contains("`xface builtin points head --width 1.1 --seed 7` prints")
    }));
}

/// How far apart the upper and lower lids are, at worst along the eye slits, after `faps`.
fn lid_gap(face: &Face, faps: &[(u32, f32)]) -> f32 {
    let mut pose = face.rest_pose();
    face.deform(&frame(faps), &mut pose);
    let built = generate("head", &HeadShape::default()).unwrap();
    assert!(
        built.lid_pairs.len() >= 10,
        "{} lid pairs",
        built.lid_pairs.len()
    );
    built
        .lid_pairs
        .iter()
        .map(|&(upper, lower)| {
            (pose.positions[upper as usize][1] - pose.positions[lower as usize][1]).abs()
        })
        .fold(0.0, f32::max)
}

#[test]
fn closing_values_close_the_eyes() {
    let face = head(None);
    // One IRISD of closing in all: the upper lid alone, or three quarters of it from above and
    // one from below. The lids were opened so that the first meets exactly.
    let upper_only = lid_gap(&face, &[(19, 1024.0), (20, 1024.0)]);
    assert!(upper_only < 0.3, "the lids stay {upper_only} mm apart");
    let both = lid_gap(&face, &[(19, 768.0), (20, 768.0), (21, 256.0), (22, 256.0)]);
    assert!(both < 1.0, "the lids stay {both} mm apart");
    eprintln!("lid gaps: {upper_only} mm (upper lid alone), {both} mm (both)");
    // At rest the eye is open by one IRISD (11 mm) at its middle.
    assert!((lid_gap(&face, &[]) - 11.0).abs() < 0.5);
}

#[test]
fn open_jaw_carries_the_chin_lower_teeth_and_tongue_by_one_mns() {
    assert_open_jaw_carries_the_jaw(&config_path(), 1e-3, &["upper_teeth"]);
}

/// Under each deformer, open_jaw at 1024 drops the chin by one MNS0 (within 5 %) and the lower
/// teeth and tongue by exactly that (within `tolerance`), and leaves the `still` parts at rest.
pub fn assert_open_jaw_carries_the_jaw(config: &Path, tolerance: f32, still: &[&str]) {
    let file = ConfigFile::read(config).unwrap();
    let mns0 = check_face(&file).fapu.unwrap().mns0;
    for deformer in DEFORMERS {
        let face = load_head(config, deformer);
        let mut pose = face.rest_pose();
        face.deform(&frame(&[(3, 1024.0)]), &mut pose);
        let rest = &face.meshes[0].positions;
        let drop = |v: usize| rest[v][1] - pose.positions[v][1];
        let chin = vertex_in(&face, config, "2.1", "skin");
        assert!(
            (drop(chin) - mns0).abs() < 0.05 * mns0,
            "{deformer:?}: chin {}",
            drop(chin)
        );
        for part in ["lower_teeth", "tongue"] {
            for &v in part_vertices(&face, part) {
                assert!(
                    (drop(v as usize) - mns0).abs() < tolerance,
                    "{deformer:?}: {part} vertex {v} drops {}",
                    drop(v as usize)
                );
            }
        }
        for part in still {
            for &v in part_vertices(&face, part) {
                assert_eq!(pose.positions[v as usize], rest[v as usize], "{part}");
            }
        }
    }
}

/// The frame of the six files with the largest open_jaw, and that value.
pub fn widest_open_jaw() -> Option<(FapFrame, f32)> {
    let open_jaw = FapId::new(3).unwrap();
    let mut widest: Option<(FapFrame, f32)> = None;
    for name in FAP_FILES {
        let sequence =
            FapSequence::read_file(&shared_file(&format!("data/xface/faps/{name}"))?).unwrap();
        for f in sequence.frames {
            let value = f.get(open_jaw).unwrap_or(0.0);
            if widest.as_ref().is_none_or(|(_, w)| value > *w) {
                widest = Some((f, value));
            }
        }
    }
    widest
}

/// `face` (loaded from `config`) posed by `widest`, and how far its lips part (2.2 above 2.3):
/// asserted to be more than 0.08 MW0.
pub fn part_the_lips(
    face: &Face,
    config: &Path,
    widest: &FapFrame,
    label: &str,
) -> (xface_host::face::Pose, f32) {
    let file = ConfigFile::read(config).unwrap();
    let mw0 = check_face(&file).fapu.unwrap().mw0;
    let mut pose = face.rest_pose();
    face.deform_positions(widest, &mut pose);
    let p = &pose.positions;
    let upper = vertex_in(face, config, "2.2", "skin");
    let lower = vertex_in(face, config, "2.3", "skin");
    let gap = p[upper][1] - p[lower][1];
    assert!(gap > 0.08 * mw0, "{label}: the lips part by {gap}");
    eprintln!("{label}: the lips part by {gap} ({:.2} MW0)", gap / mw0);
    (pose, gap)
}

#[test]
fn the_widest_open_jaw_in_the_files_opens_the_mouth_and_the_teeth_follow() {
    let Some((widest, value)) = widest_open_jaw() else {
        return;
    };
    // fear.fap's 713 MNS.
    assert_eq!(value, 713.0);
    let file = ConfigFile::read(&config_path()).unwrap();
    let fapu = check_face(&file).fapu.unwrap();
    for deformer in DEFORMERS {
        let face = head(deformer);
        // Raised cosine parts the lips by 0.28 MW0; rbf and ffd, which put each lip point exactly
        // on its own FAP's target without the overlapping zones' sum, by 0.1 MW0.
        let (pose, _) = part_the_lips(&face, &config_path(), &widest, &format!("{deformer:?}"));
        let p = &pose.positions;
        let rest = &face.meshes[0].positions;
        let jaw = value * fapu.mns0 / 1024.0;
        for part in ["lower_teeth", "tongue"] {
            let &v = part_vertices(&face, part).first().unwrap();
            let drop = rest[v as usize][1] - p[v as usize][1];
            assert!(
                (drop - jaw).abs() < 0.01,
                "{deformer:?}: {part} drops {drop}, the jaw {jaw}"
            );
        }
    }
}

#[test]
fn under_the_xface_fap_files_the_skin_stays_whole_and_the_lips_apart() {
    let built = generate("head", &HeadShape::default()).unwrap();
    for deformer in DEFORMERS {
        let Some(sweep) = sweep(&head(deformer), 0, &built.lip_pairs) else {
            return;
        };
        eprintln!(
            "{deformer:?}: {} skin triangles ever turn over ({} at worst in one frame); largest move {:.1} mm; lips overlap by {:.2} mm at worst",
            sweep.flipped.len(),
            sweep.worst_flipped,
            sweep.largest_move,
            sweep.lip_overlap
        );
        assert!(
            sweep.largest_move < 30.0,
            "{deformer:?}: a vertex moves {} mm",
            sweep.largest_move
        );
        // The files raise the lower lip by up to 150 MNS units (2.1 mm here) with the upper lip
        // still: they press closed lips together, and the slit's lower edge tucks behind the
        // upper by about that.
        assert!(
            sweep.lip_overlap < 3.5,
            "{deformer:?}: the lips overlap by {} mm",
            sweep.lip_overlap
        );
        if deformer.is_none() {
            assert!(
                sweep.flipped.is_empty(),
                "raised cosine turns over {:?}",
                sweep.flipped
            );
        } else {
            // RBF and FFD move a lid as one smooth bump about 3.1, which falls off faster than
            // the lid's almond toward the eye's inner corner: where a lid is most of the way
            // closed, its edge there folds over a few triangles. Nowhere else.
            let in_lid = |t: &[u32; 3]| {
                t.iter()
                    .all(|v| built.upper_lids.iter().any(|lid| lid.contains(v)))
            };
            assert!(
                sweep.flipped.iter().all(in_lid),
                "{deformer:?} turns over skin outside the lids: {:?}",
                sweep.flipped
            );
            assert!(
                sweep.flipped.len() <= 8,
                "{deformer:?}: {} triangles",
                sweep.flipped.len()
            );
        }
    }
}

#[test]
fn no_morph_target_turns_skin_over_outside_the_lids() {
    let built = generate("head", &HeadShape::default()).unwrap();
    let in_lid = |t: &[u32; 3]| {
        t.iter()
            .all(|v| built.upper_lids.iter().any(|lid| lid.contains(v)))
    };
    assert_morph_targets_turn_over_only(&config_path(), &in_lid);
}

/// Under each deformer, no morph target of `config` (all given as FAPs) turns a skin triangle
/// over, but for those `in_lid` takes under rbf and ffd, which fold a closing lid's inner end
/// as they do under the FAP files.
pub fn assert_morph_targets_turn_over_only(config: &Path, in_lid: &dyn Fn(&[u32; 3]) -> bool) {
    let file = ConfigFile::read(config).unwrap();
    for deformer in DEFORMERS {
        let face = load_head(config, deformer);
        let mut pose = face.rest_pose();
        for target in &file.config.morph_targets {
            let MorphSource::Faps(faps) = &target.source else {
                panic!("{} is not given as FAPs", target.name);
            };
            face.deform_positions(&fap_frame(faps), &mut pose);
            let flipped = flipped_triangles(&face, 0, &pose);
            let allowed = deformer.is_some() && flipped.iter().all(in_lid);
            assert!(
                flipped.is_empty() || allowed,
                "{deformer:?} {}: {flipped:?}",
                target.name
            );
        }
    }
}

#[test]
fn the_config_has_every_mpeg4_viseme_and_expression_and_the_eye_modifiers() {
    assert_has_every_viseme_expression_and_modifier(&config_path());
}

/// The config has the 14 MPEG-4 visemes, the 6 expressions and blink and gaze, and its phoneme
/// maps name only visemes it has.
pub fn assert_has_every_viseme_expression_and_modifier(config: &Path) {
    let file = ConfigFile::read(config).unwrap();
    let names: Vec<&str> = file
        .config
        .morph_targets
        .iter()
        .map(|t| t.name.as_str())
        .collect();
    let visemes = [
        "p_b_m", "f_v", "T_D", "t_d", "k_g", "tS_dZ_S", "s_z", "n_l", "r", "A", "e", "I", "Q", "U",
    ];
    let expressions = ["joy", "sadness", "anger", "fear", "disgust", "surprise"];
    let modifiers = ["blink", "look_left", "look_right", "look_up", "look_down"];
    for name in visemes.iter().chain(&expressions).chain(&modifiers) {
        assert!(names.contains(name), "no morph target `{name}`");
    }
    // Every phoneme of each map names a viseme the config has.
    for map in &file.config.phoneme_maps {
        for (phoneme, viseme) in &map.visemes {
            assert!(
                names.contains(&viseme.as_str()),
                "{}: {phoneme} → {viseme}",
                map.phoneme_set
            );
        }
    }
}
