//! Bind and per-frame cost of each deformer, on the faces at hand.
//!
//! `cargo bench -p xface-host --bench deform`. Faces: the example grid and the built-in head
//! (always), the MakeHuman head, the same with 17k overlapping weights and MediaPipe's face
//! with 843 (when ../shared is there; tests/data/bench/README.md). Frames: joy.fap when ../shared is
//! there, else one with every low-level FAP set; `deform-every-fap` always uses the latter, so
//! every region is active.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use xface_host::config::{ConfigFile, DeformerChoice};
use xface_host::face::{Face, LoadOptions, load_face};
use xface_host::formats::fap::FapSequence;
use xface_host::plugins::Registry;
use xface_plugin_api::{FaceState, FapFrame, FapId};

const DEFORMERS: [&str; 3] = ["raised-cosine", "rbf", "ffd"];

fn repository(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(relative)
}

fn faces() -> Vec<(&'static str, PathBuf)> {
    let mut faces = vec![
        ("grid", repository("configs/examples/grid.face.ron")),
        (
            "default-head",
            repository("configs/makehuman-head.face.ron"),
        ),
        (
            "procedural-head",
            repository("configs/procedural-head.face.ron"),
        ),
    ];
    if repository("../shared/data/meshes/makehuman-head/anny_head_neutral.obj").exists() {
        faces.push((
            "makehuman",
            repository("tests/data/makehuman-head.face.ron"),
        ));
        // Overlapping zones: 16,975 fused weights on 4,418 vertices (tests/data/bench).
        faces.push((
            "makehuman-17k",
            repository("tests/data/bench/makehuman-17k.face.ron"),
        ));
    }
    if repository("../shared/data/meshes/mediapipe/canonical_face_model.obj").exists() {
        // 843 fused weights on MediaPipe's 468-vertex face (tests/data/bench).
        faces.push((
            "mediapipe-843",
            repository("tests/data/bench/mediapipe-843.face.ron"),
        ));
    }
    faces
}

fn load(config: &Path, deformer: &str) -> Face {
    let file = ConfigFile::read(config).expect("bench configs read");
    let options = LoadOptions {
        deformer: Some(DeformerChoice {
            name: deformer.to_owned(),
            params: None,
        }),
        ..Default::default()
    };
    let (check, face) = load_face(&file, &Registry::with_builtins(), &options);
    face.unwrap_or_else(|| panic!("{:?}", check.problems))
}

/// A frame with every low-level FAP at 100 units.
fn every_fap() -> FapFrame {
    let mut frame = FapFrame::new();
    FapId::all()
        .filter(|f| !f.is_high_level())
        .for_each(|f| frame.set(f, 100.0));
    frame
}

fn frames() -> Vec<FapFrame> {
    let joy = repository("../shared/data/xface/faps/joy.fap");
    match FapSequence::read_file(&joy) {
        Ok(sequence) => sequence.frames,
        Err(_) => vec![every_fap()],
    }
}

fn bind(c: &mut Criterion) {
    for (name, config) in faces() {
        for deformer in DEFORMERS {
            c.bench_function(&format!("bind/{name}/{deformer}"), |b| {
                b.iter(|| black_box(load(&config, deformer)))
            });
        }
    }
}

fn frame(c: &mut Criterion) {
    let frames = frames();
    for (name, config) in faces() {
        for deformer in DEFORMERS {
            let face = load(&config, deformer);
            let mut pose = face.rest_pose();
            let mut next = frames.iter().cycle();
            c.bench_function(&format!("deform/{name}/{deformer}"), |b| {
                b.iter(|| face.deform_positions(black_box(next.next().expect("cycle")), &mut pose))
            });
            c.bench_function(&format!("frame/{name}/{deformer}"), |b| {
                b.iter(|| face.deform(black_box(next.next().expect("cycle")), &mut pose))
            });
            let states: Vec<FaceState> = frames.iter().cloned().map(FaceState::from).collect();
            let mut out = vec![[0.0; 3]; states.len() * face.vertex_count()];
            c.bench_function(&format!("batch/{name}/{deformer}"), |b| {
                b.iter(|| face.deform_frames(black_box(&states), &mut pose, &mut out))
            });
            let all = every_fap();
            c.bench_function(&format!("deform-every-fap/{name}/{deformer}"), |b| {
                b.iter(|| face.deform_positions(black_box(&all), &mut pose))
            });
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = frame, bind
}
criterion_main!(benches);
