//! The three built-in deformers through a whole face (the example grid face).

use std::path::{Path, PathBuf};

use xface_host::config::{ConfigFile, DeformerChoice};
use xface_host::face::{Face, LoadOptions, load_face};
use xface_host::plugins::Registry;
use xface_plugin_api::{FapFrame, FapId};

pub fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/examples/grid.face.ron")
}

pub fn load(config: &Path, registry: &Registry, deformer: Option<&str>) -> Face {
    let file = ConfigFile::read(config).unwrap();
    let options = LoadOptions {
        deformer: deformer.map(|name| DeformerChoice {
            name: name.to_owned(),
            params: None,
        }),
        ..Default::default()
    };
    let (check, face) = load_face(&file, registry, &options);
    face.unwrap_or_else(|| panic!("{:#?}", check.problems))
}

pub fn frame(faps: &[(u32, f32)]) -> FapFrame {
    let mut frame = FapFrame::new();
    faps.iter()
        .for_each(|&(fap, value)| frame.set(FapId::new(fap).unwrap(), value));
    frame
}

/// Skin vertex 94 is feature point 2.1 (the chin); skin vertex 0 is in no zone.
const CHIN: usize = 94;
const CORNER: usize = 0;
/// The grid's MNS0 is 10 and the jaw influence's weight 0.5: open_jaw = 300 moves the chin by
/// 2 · 0.5 · 300 · 10/1024 = 2.9297 down, under every deformer.
const CHIN_DROP: f32 = 300.0 * 10.0 / 1024.0;

/// Area-weighted unit normals of every vertex, computed from scratch.
fn all_normals(triangles: &[[u32; 3]], positions: &[[f32; 3]]) -> Vec<[f32; 3]> {
    let mut normals = vec![[0.0f32; 3]; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|v| glam::Vec3::from(positions[v as usize]));
        let n = (b - a).cross(c - a);
        t.iter().for_each(|&v| {
            normals[v as usize] = (glam::Vec3::from(normals[v as usize]) + n).to_array()
        });
    }
    normals
        .iter()
        .map(|&n| {
            glam::Vec3::from(n)
                .try_normalize()
                .unwrap_or(glam::Vec3::Z)
                .to_array()
        })
        .collect()
}

#[test]
fn every_deformer_puts_the_chin_on_its_target_and_leaves_the_rest_alone() {
    let registry = Registry::with_builtins();
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let face = load(&example(), &registry, Some(deformer));
        let mut pose = face.rest_pose();
        face.deform(&frame(&[(3, 300.0)]), &mut pose);
        let rest = &face.meshes[0].positions;
        let chin = pose.positions[CHIN];
        let tolerance = 1e-5 * 25.0 * 2.0;
        assert!(
            (chin[1] - (rest[CHIN][1] - CHIN_DROP)).abs() <= tolerance,
            "{deformer}: chin at {chin:?}"
        );
        assert!(
            (chin[0] - rest[CHIN][0]).abs() <= tolerance
                && (chin[2] - rest[CHIN][2]).abs() <= tolerance,
            "{deformer}"
        );
        assert_eq!(
            pose.positions[CORNER], rest[CORNER],
            "{deformer}: a vertex outside every region moved"
        );
        let outside = face
            .regions
            .iter()
            .all(|r| !r.vertices.contains(&(CORNER as u32)));
        assert!(outside);
        assert!(pose.failures.is_empty());
        // Normals are recomputed from the deformed triangles: thrusting the jaw pushes the flat
        // grid's chin forward and tilts its normals; far from it they stay. The frame's normals
        // are those of recomputing every one of them.
        face.deform(&frame(&[(3, 300.0), (14, 500.0)]), &mut pose);
        assert!(
            pose.normals[CHIN - 9][1].abs() > 1e-3,
            "{deformer}: {:?}",
            pose.normals[CHIN - 9]
        );
        assert_eq!(pose.normals[CORNER], [0.0, 0.0, 1.0], "{deformer}");
        let all = all_normals(face.triangles(), &pose.positions);
        for (v, (n, m)) in pose.normals.iter().zip(&all).enumerate() {
            assert!(
                (0..3).all(|k| (n[k] - m[k]).abs() < 1e-6),
                "{deformer}: vertex {v}: {n:?} vs {m:?}"
            );
        }
    }
}

#[test]
fn a_whole_face_is_linear_in_its_faps_for_every_deformer() {
    let registry = Registry::with_builtins();
    let (a, b) = (
        frame(&[(3, 200.0), (53, 80.0)]),
        frame(&[(59, -120.0), (54, 40.0)]),
    );
    let sum = frame(&[
        (3, 200.0 * 2.0),
        (53, 80.0 * 2.0),
        (59, -120.0 * -0.5),
        (54, 40.0 * -0.5),
    ]);
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let face = load(&example(), &registry, Some(deformer));
        let rest = face.meshes[0].positions.clone();
        let displacement = |f: &FapFrame| {
            let mut pose = face.rest_pose();
            face.deform(f, &mut pose);
            pose.positions
                .iter()
                .zip(&rest)
                .map(|(p, r)| [p[0] - r[0], p[1] - r[1], p[2] - r[2]])
                .collect::<Vec<_>>()
        };
        let (da, db, ds) = (displacement(&a), displacement(&b), displacement(&sum));
        for v in 0..rest.len() {
            for k in 0..3 {
                let expected = 2.0 * da[v][k] - 0.5 * db[v][k];
                assert!(
                    (ds[v][k] - expected).abs() < 1e-4,
                    "{deformer}: vertex {v}: {} vs {expected}",
                    ds[v][k]
                );
            }
        }
    }
}

#[test]
fn the_eyes_and_the_head_turn_by_the_standard() {
    let face = load(&example(), &Registry::with_builtins(), None);
    let mut pose = face.rest_pose();
    // The left eye's centre vertex (face vertex 99 + 4) sits 5 in front of its pivot.
    face.deform(&frame(&[(23, 10_000.0)]), &mut pose);
    let eye = pose.positions[103];
    let angle = 10_000.0f32 * 1e-5;
    assert!(
        (eye[0] - (30.0 + 5.0 * angle.sin())).abs() < 1e-4,
        "{eye:?}"
    );
    assert_eq!(
        pose.positions[108], face.meshes[0].positions[108],
        "the right eye does not follow FAP 23"
    );
    face.deform(&frame(&[(48, 20_000.0)]), &mut pose);
    assert_eq!(
        pose.positions[CORNER], face.meshes[0].positions[CORNER],
        "the head's turn is a transform"
    );
    let world = face.world_positions(&pose);
    assert!(
        world[CORNER][2] > 1.0,
        "a nod brings the top of the face forward: {:?}",
        world[CORNER]
    );
}

#[test]
fn a_degenerate_zone_is_a_located_error() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        example().with_file_name("grid.obj"),
        dir.path().join("grid.obj"),
    )
    .unwrap();
    let text = std::fs::read_to_string(example())
        .unwrap()
        .replace("zone: Radius(25.0)", "zone: Indices([94])");
    let path = dir.path().join("grid.face.ron");
    std::fs::write(&path, text).unwrap();
    let file = ConfigFile::read(&path).unwrap();
    let (check, face) = load_face(&file, &Registry::with_builtins(), &LoadOptions::default());
    assert!(face.is_none());
    let messages: Vec<String> = check.problems.iter().map(ToString::to_string).collect();
    assert_eq!(messages.len(), 1, "{messages:#?}");
    assert!(
        messages[0].starts_with(&format!(
            "{}:35:23: region `jaw` (deformer `raised-cosine`): the zone of feature point 2.1",
            path.display()
        )),
        "{}",
        messages[0]
    );
}
