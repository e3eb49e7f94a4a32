//! Per-frame cost of the animation path: a source sampled, its state blended into FAPs and
//! morph targets, the face deformed (with normals).
//!
//! `cargo bench -p xface-host --bench sources`. On the built-in head: speech (lip sync of a
//! Festival segment list) under a joy expression; on the MakeHuman head (when ../shared is
//! there): all 52 ARKit blendshapes at once.

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use xface_host::animation::keyframes::{Channel, Shape, Timeline};
use xface_host::animation::lipsync::LipSyncOptions;
use xface_host::animation::speech::lipsync;
use xface_host::animation::{AnimationSource, FaceState, context_of};
use xface_host::config::ConfigFile;
use xface_host::face::{Face, load_face};
use xface_host::formats::phonemes::{PhonemeFormat, read_phonemes};
use xface_host::plugins::Registry;

const SEGS: &str = "#\n0.2200 100 pau\n0.2871 100 hh\n0.3221 100 ax\n0.4259 100 l\n0.5997 100 ow\n\
0.7636 100 ay\n0.8940 100 ae\n0.9502 100 m\n1.0120 100 ax\n1.1099 100 t\n1.2899 100 ao\n\
1.4065 100 k\n1.4426 100 ax\n1.5173 100 ng\n1.5962 100 hh\n1.7807 100 eh\n1.8712 100 d\n2.3200 100 pau\n";

fn repository(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(relative)
}

fn load(config: &Path) -> (ConfigFile, Face) {
    let file = ConfigFile::read(config).expect("bench configs read");
    let (check, face) = load_face(&file, &Registry::with_builtins(), &Default::default());
    let face = face.unwrap_or_else(|| panic!("{:?}", check.problems));
    (file, face)
}

/// Samples `source` at 25 fps times, cycling, and deforms the face by each state.
fn bench_source(c: &mut Criterion, name: &str, face: &Face, source: &mut dyn AnimationSource) {
    let duration = source.timing().duration.unwrap_or(1.0);
    let (mut state, mut pose, mut frame) = (FaceState::new(), face.rest_pose(), 0u32);
    c.bench_function(name, |b| {
        b.iter(|| {
            let t = (f64::from(frame) / 25.0) % duration;
            frame = frame.wrapping_add(1);
            state.clear();
            source.sample(t, &mut state).expect("sample");
            face.deform_state(black_box(&state), &mut pose);
        })
    });
}

fn speech(c: &mut Criterion) {
    let (file, face) = load(&repository("configs/makehuman-head.face.ron"));
    let context = context_of(&file.config);
    let timeline = read_phonemes(SEGS, "hello.segs", PhonemeFormat::Festival).expect("segs");
    let lips = lipsync(
        &timeline,
        PhonemeFormat::Festival,
        "english",
        &context,
        LipSyncOptions::default(),
        &mut Vec::new(),
    )
    .expect("lip sync");
    let mut joy = Channel::new("joy");
    joy.key(0.0, Shape::target("joy", 0.7));
    let mut source = Timeline {
        channels: vec![joy],
        speech: vec![(0.0, lips)],
        ..Timeline::default()
    };
    bench_source(c, "frame/default-head/speech+joy", &face, &mut source);
}

fn arkit(c: &mut Criterion) {
    if !repository("../shared/data/meshes/makehuman-head/anny_head_neutral.obj").exists() {
        return;
    }
    let (file, face) = load(&repository("tests/data/makehuman-head.face.ron"));
    let names: Vec<String> = file
        .config
        .morph_targets
        .iter()
        .map(|t| t.name.clone())
        .collect();
    let channels = names
        .iter()
        .map(|name| {
            let mut keyed = Channel::new(name);
            keyed
                .key(0.0, Shape::rest())
                .key(1.0, Shape::target(name, 0.5));
            keyed
        })
        .collect();
    let mut source = Timeline {
        channels,
        ..Timeline::default()
    };
    bench_source(c, "frame/makehuman/52-blendshapes", &face, &mut source);
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = speech, arkit
}
criterion_main!(benches);
