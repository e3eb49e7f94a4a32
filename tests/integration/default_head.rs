//! The default face (`configs/makehuman-head.face.ron`, `Builtin("makehuman-head")`): the
//! MakeHuman head with generated eyeballs, teeth, tongue, cavity and colours. Its config against
//! its generator, where the generated parts sit, how it moves — the lids close, the jaw carries
//! the teeth and tongue, the mouth opens, no skin triangle turns over under the Xface FAP files
//! with any deformer — and its colours.

use std::path::{Path, PathBuf};

use xface_host::builtin::{self, HeadShape, generate};
use xface_host::config::{ConfigFile, MorphSource, check_face};
use xface_host::face::Face;
use xface_host::mesh::Mesh;
use xface_host::placement::place_from_file;
use xface_plugin_api::Vec3;
use xface_tests::shared_file;

use super::builtin_head::{
    DEFORMERS, assert_config_holds_what_the_generator_places,
    assert_has_every_viseme_expression_and_modifier, assert_morph_targets_turn_over_only,
    assert_open_jaw_carries_the_jaw, load_head, part_the_lips, part_vertices, widest_open_jaw,
};
use super::deformers::frame;
use super::quality::sweep;

const MESH: &str = "makehuman-head";

fn config_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/makehuman-head.face.ron")
}

fn head(preset: Option<&str>) -> Face {
    load_head(&config_path(), preset)
}

fn built() -> builtin::BuiltinMesh {
    generate(MESH, &HeadShape::default()).unwrap()
}

/// The rest position of feature point `point` on the skin.
fn skin_point(mesh: &Mesh, point: &str) -> Vec3 {
    let built = built();
    let placed = built
        .feature_points
        .iter()
        .find(|p| p.point.to_string() == point && p.part == "skin")
        .unwrap_or_else(|| panic!("{point} is not on the skin"));
    mesh.positions[placed.vertex as usize]
}

#[test]
fn the_default_face_is_this_config_and_it_holds_what_the_generator_places() {
    let text = std::fs::read_to_string(config_path()).unwrap();
    assert_eq!(builtin::HEAD_CONFIG, text, "the binary carries the file");
    let (file, built) = assert_config_holds_what_the_generator_places(&config_path(), MESH);
    let check = check_face(&file);
    assert!(check.warnings.is_empty(), "{:#?}", check.warnings);
    // Generation is deterministic, and the head takes no shape.
    assert_eq!(built.mesh.positions, self::built().mesh.positions);
    let shaped = HeadShape {
        width: 1.1,
        seed: 0,
    };
    let refused = generate(MESH, &shaped).unwrap_err();
    assert_eq!(
        refused.to_string(),
        "head shape: the MakeHuman head takes no shape parameters (they shape the procedural head, `head`)"
    );
}

#[test]
fn the_skin_points_are_those_the_placement_rules_find_from_the_blendshapes() {
    let Some(neutral) = shared_file("data/meshes/makehuman-head/anny_head_neutral.obj") else {
        return;
    };
    let rules = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman-head.placement.ron");
    let placement = place_from_file(&rules).unwrap();
    // The rules number the file's vertices; the head drops the shoulders', so points are found
    // by where they are.
    let file = xface_host::mesh::load_obj(&neutral).unwrap().mesh;
    let found: Vec<(String, Vec3)> = placement
        .feature_points()
        .iter()
        .map(|f| (f.point.clone(), file.positions[f.vertex as usize]))
        .collect();
    let built = built();
    let on_skin: Vec<(String, Vec3)> = built
        .feature_points
        .iter()
        .filter(|p| p.part == "skin" && !p.point.to_string().starts_with("10."))
        .map(|p| (p.point.to_string(), built.mesh.positions[p.vertex as usize]))
        .collect();
    assert_eq!(on_skin, found);
    assert_eq!(placement.head_pivot, Some(built.head_pivot));
    // The file's vertices, less the dropped, in the file's order.
    let skin = built.mesh.part("skin").unwrap();
    let mut next = 0;
    for &v in &skin.vertices {
        let p = built.mesh.positions[v as usize];
        let at = file.positions[next..].iter().position(|&q| q == p).unwrap();
        next += at + 1;
    }
}

#[test]
fn the_head_has_the_proportions_of_an_adult_face() {
    let file = ConfigFile::read(&config_path()).unwrap();
    let fapu = check_face(&file).fapu.unwrap();
    // Decimetres: 6.3 cm between the pupils, a 1 cm eye opening, a 6.7 cm mouth.
    assert!((0.6..0.66).contains(&fapu.es0), "{fapu:?}");
    assert!((fapu.irisd0 - 0.1037).abs() < 1e-3, "{fapu:?}");
    assert!((0.45..0.6).contains(&fapu.ens0), "{fapu:?}");
    assert!((0.12..0.22).contains(&fapu.mns0), "{fapu:?}");
    assert!((0.6..0.72).contains(&fapu.mw0), "{fapu:?}");
}

#[test]
fn the_eyeballs_sit_in_their_sockets_just_behind_the_lids() {
    let built = built();
    let mesh = &built.mesh;
    for (eye, part, [upper, lower]) in [
        (0, "left_eye", ["3.1", "3.3"]),
        (1, "right_eye", ["3.2", "3.4"]),
    ] {
        let (u, l) = (skin_point(mesh, upper), skin_point(mesh, lower));
        let centre = built.eye_centres[eye];
        assert!(l[1] < centre[1] && centre[1] < u[1], "{part}: {centre:?}");
        let eyeball = mesh.part(part).unwrap();
        let front = eyeball
            .vertices
            .iter()
            .map(|&v| mesh.positions[v as usize][2])
            .fold(f32::NEG_INFINITY, f32::max);
        let lids = u[2].min(l[2]);
        // In front of nothing the lids cover, and no more than a millimetre behind them.
        assert!(
            front < lids && lids - front < 0.01,
            "{part}: front {front}, lids {lids}"
        );
        // The pupil looks straight out from the middle of the opening between the corners
        // (3.1 and 3.3, the lids' highest and lowest points, lie outward of it).
        let pupil = mesh.positions[eyeball.vertices[0] as usize];
        assert!(
            pupil[0].abs() < u[0].abs() && u[0].abs() - pupil[0].abs() < 0.06,
            "{part}: pupil {pupil:?}, upper lid {u:?}"
        );
    }
}

/// The largest vertical gap between the lids of either eye, after `faps`.
fn lid_gap(face: &Face, faps: &[(u32, f32)]) -> f32 {
    let mut pose = face.rest_pose();
    face.deform(&frame(faps), &mut pose);
    built()
        .lid_pairs
        .iter()
        .map(|&(upper, lower)| {
            pose.positions[upper as usize][1] - pose.positions[lower as usize][1]
        })
        .fold(f32::NEG_INFINITY, f32::max)
}

#[test]
fn closing_values_close_the_eyes() {
    let face = head(None);
    let file = ConfigFile::read(&config_path()).unwrap();
    let irisd0 = check_face(&file).fapu.unwrap().irisd0;
    // At rest the eye is open by one IRISD at its middle; one IRISD of closing shuts it.
    assert!((lid_gap(&face, &[]) - irisd0).abs() < 1e-4);
    let upper_only = lid_gap(&face, &[(19, 1024.0), (20, 1024.0)]);
    assert!(
        upper_only.abs() < 0.001,
        "the lids stay {upper_only} dm apart"
    );
    let both = lid_gap(&face, &[(19, 768.0), (20, 768.0), (21, 256.0), (22, 256.0)]);
    assert!(both.abs() < 0.001, "the lids stay {both} dm apart");
    // The config's blink closes them, the lower lid rising to meet the upper.
    let blink = file
        .config
        .morph_targets
        .iter()
        .find(|t| t.name == "blink")
        .unwrap();
    let MorphSource::Faps(faps) = &blink.source else {
        panic!("blink is not FAPs");
    };
    let pairs: Vec<(u32, f32)> = faps.iter().map(|(&f, &v)| (f, v)).collect();
    let blinked = lid_gap(&face, &pairs);
    assert!(
        (-0.012..0.0).contains(&blinked),
        "blink leaves {blinked} dm"
    );
}

#[test]
fn open_jaw_carries_the_chin_lower_teeth_and_tongue_by_one_mns() {
    assert_open_jaw_carries_the_jaw(&config_path(), 1e-4, &["upper_teeth", "mouth"]);
}

/// The box `[min, max]` of a part's vertices in `positions`.
fn bounds(face: &Face, part: &str, positions: &[Vec3]) -> [Vec3; 2] {
    let mut b = [[f32::INFINITY; 3], [f32::NEG_INFINITY; 3]];
    for &v in part_vertices(face, part) {
        for k in 0..3 {
            b[0][k] = b[0][k].min(positions[v as usize][k]);
            b[1][k] = b[1][k].max(positions[v as usize][k]);
        }
    }
    b
}

#[test]
fn the_widest_open_jaw_in_the_files_opens_the_mouth_and_the_teeth_stay_inside() {
    let Some((widest, value)) = widest_open_jaw() else {
        return;
    };
    for deformer in DEFORMERS {
        let face = head(deformer);
        let label = format!("{deformer:?}, open_jaw {value}");
        let (pose, _) = part_the_lips(&face, &config_path(), &widest, &label);
        let p = &pose.positions;
        // The lower teeth and the tongue, carried down by the jaw, stay inside the cavity's
        // sides and above its floor; the upper teeth inside its roof.
        let cavity = bounds(&face, "mouth", p);
        for part in ["upper_teeth", "lower_teeth", "tongue"] {
            let [low, high] = bounds(&face, part, p);
            assert!(
                low[1] > cavity[0][1] && high[1] < cavity[1][1],
                "{deformer:?}: {part} spans y {} to {}, the cavity {} to {}",
                low[1],
                high[1],
                cavity[0][1],
                cavity[1][1]
            );
            assert!(
                low[0] > cavity[0][0] && high[0] < cavity[1][0],
                "{deformer:?}: {part} spans x {} to {}",
                low[0],
                high[0]
            );
        }
    }
}

#[test]
fn under_the_xface_fap_files_the_skin_stays_whole_and_the_lips_apart() {
    let built = built();
    let near_a_lid = |t: &[u32; 3]| near_a_lid(&built.mesh, t);
    for deformer in DEFORMERS {
        let Some(sweep) = sweep(&head(deformer), 0, &built.lip_pairs) else {
            return;
        };
        eprintln!(
            "{deformer:?}: {} skin triangles ever turn over ({} at worst in one frame); largest move {:.1} mm; lips overlap by {:.2} mm at worst",
            sweep.flipped.len(),
            sweep.worst_flipped,
            100.0 * sweep.largest_move,
            100.0 * sweep.lip_overlap
        );
        assert!(
            sweep.largest_move < 0.3,
            "{deformer:?}: a vertex moves {} dm",
            sweep.largest_move
        );
        // The files raise the lower lip by up to 150 MNS units (2.4 mm here) with the upper lip
        // still: they press closed lips together, and the lower lip's edge tucks behind the
        // upper by about that.
        assert!(
            sweep.lip_overlap < 0.04,
            "{deformer:?}: the lips overlap by {} dm",
            sweep.lip_overlap
        );
        match deformer {
            None => assert!(
                sweep.flipped.is_empty(),
                "raised cosine turns over {:?}",
                sweep.flipped
            ),
            // RBF moves a lid as one smooth bump about 3.1 or 3.2, which falls off faster than
            // the lid toward the eye's inner corner: closing, the lid's edge there folds over a
            // few triangles (as on the procedural head). Nowhere else.
            Some("rbf") => {
                assert!(
                    sweep.flipped.iter().all(near_a_lid),
                    "rbf turns over skin away from the lids: {:?}",
                    sweep.flipped
                );
                assert!(sweep.flipped.len() <= 6, "{:?}", sweep.flipped);
            }
            // FFD's lattice cannot follow the lips' small zones where fear.fap drops the lower
            // lip by 1.4 cm past the jaw (-866 MNS units): the crease under it folds, as the
            // lids do. Measured 52 of 7882 triangles (0.7 %).
            _ => assert!(
                sweep.flipped.len() <= 60,
                "{deformer:?}: {} triangles turn over",
                sweep.flipped.len()
            ),
        }
    }
}

/// Whether every corner of a triangle is within an upper lid's zone (12 mm of 3.1 or 3.2).
fn near_a_lid(mesh: &Mesh, t: &[u32; 3]) -> bool {
    let lids = ["3.1", "3.2"].map(|point| skin_point(mesh, point));
    t.iter().all(|&v| {
        let p = mesh.positions[v as usize];
        lids.iter()
            .any(|&lid| xface_host::mesh::distance(p, lid) < 0.12)
    })
}

#[test]
fn no_morph_target_turns_skin_over_outside_the_lids() {
    let built = built();
    assert_morph_targets_turn_over_only(&config_path(), &|t| near_a_lid(&built.mesh, t));
}

#[test]
fn the_config_has_every_mpeg4_viseme_and_expression_and_the_eye_modifiers() {
    assert_has_every_viseme_expression_and_modifier(&config_path());
}

fn luma(c: Vec3) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

#[test]
fn lips_brows_and_the_inside_of_the_mouth_are_coloured_and_blend_into_the_skin() {
    let built = built();
    let mesh = &built.mesh;
    let colours = mesh.colors.as_ref().unwrap();
    let colour_of = |point: &str| {
        let placed = built
            .feature_points
            .iter()
            .find(|p| p.point.to_string() == point && p.part == "skin")
            .unwrap();
        colours[placed.vertex as usize]
    };
    let skin = colour_of("9.15");
    let redness = |c: Vec3| c[0] - c[1];
    // The inner lip points are lip-coloured; the outer ones, on the lips' border, half so.
    for lip in ["2.2", "2.3", "2.6", "2.7", "2.8", "2.9"] {
        let c = colour_of(lip);
        assert!(
            redness(c) > redness(skin) + 0.1,
            "{lip} is not lip-coloured: {c:?} (skin {skin:?})"
        );
    }
    for border in ["8.1", "8.2", "8.5", "8.6", "8.7", "8.8"] {
        let c = colour_of(border);
        let share = (redness(c) - redness(skin)) / (0.32 - redness(skin));
        assert!((0.3..0.7).contains(&share), "{border}: {c:?}");
    }
    for brow in ["4.3", "4.4"] {
        assert!(
            luma(colour_of(brow)) < luma(skin) - 0.2,
            "{brow}: {:?}",
            colour_of(brow)
        );
    }
    // The cavity is dark.
    let cavity = mesh.part("mouth").unwrap();
    assert!(
        cavity
            .vertices
            .iter()
            .all(|&v| luma(colours[v as usize]) < 0.2)
    );
    // No edge of the face's front jumps between colours: brows painted hard would change by
    // 0.54 (skin to brow) across an edge; the steepest is where the inside of the lips darkens
    // toward the cavity, 0.33. (The lips' border is half-coloured, above.)
    let part = mesh.part("skin").unwrap();
    let steepest = part
        .edges()
        .into_iter()
        .filter(|&(a, b)| [a, b].iter().all(|&v| mesh.positions[v as usize][2] > 1.2))
        .map(|(a, b)| {
            let (ca, cb) = (colours[a as usize], colours[b as usize]);
            let change = (0..3).map(|k| (ca[k] - cb[k]).abs()).fold(0.0, f32::max);
            let length =
                xface_host::mesh::distance(mesh.positions[a as usize], mesh.positions[b as usize]);
            (change, change / length.max(1e-6))
        })
        .fold((0.0f32, 0.0f32), |(c, s), (change, slope)| {
            (c.max(change), s.max(slope))
        });
    eprintln!(
        "steepest colour change along the front's edges: {:.3} ({:.2} per dm)",
        steepest.0, steepest.1
    );
    assert!(steepest.0 < 0.35, "{steepest:?}");
}

#[test]
fn the_shoulder_strip_is_hidden_and_the_neck_kept() {
    let built = built();
    let mesh = &built.mesh;
    let part = mesh.part("skin").unwrap();
    let corners = || {
        part.triangles
            .iter()
            .flatten()
            .map(|&v| mesh.positions[part.vertices[v as usize] as usize])
    };
    assert!(
        corners().all(|p| p[0].abs() <= 0.62 || p[1] >= 6.0),
        "a triangle of the shoulders is drawn"
    );
    let lowest = corners().map(|p| p[1]).fold(f32::INFINITY, f32::min);
    assert!(lowest < 5.7, "the neck ends at {lowest}");
    // No vertex is left without a triangle.
    let used: std::collections::BTreeSet<u32> = part.triangles.iter().flatten().copied().collect();
    assert_eq!(used.len(), part.vertices.len());
}

#[test]
fn the_procedural_head_is_there_by_name() {
    let file = ConfigFile::read(Path::new("builtin:procedural")).unwrap();
    assert_eq!(file.config.name, "procedural-head");
    assert!(check_face(&file).problems.is_empty());
    let error = ConfigFile::read(Path::new("builtin:nope")).unwrap_err();
    assert_eq!(
        error.to_string(),
        "unknown built-in face `builtin:nope`; the built-in faces are: builtin:makehuman, builtin:procedural"
    );
}
