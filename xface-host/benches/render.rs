//! Headless rendering throughput: one frame of the default head at 512², 640² (what `xface
//! render` writes) and 1024², with the animation step (FAP frame → deformation → normals),
//! without it (the pose only drawn and read back), and drawn ahead (each frame drawn while the
//! one before it is read, as `xface render` does); after each size, where a frame's time went
//! (upload, GPU, read-back) is printed. `cargo bench -p xface-host --bench render`; needs a
//! graphics adapter (lavapipe on a machine without a GPU).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group};
use xface_host::config::ConfigFile;
use xface_host::face::load_face;
use xface_host::formats::fap::{FapReader, FapSequence};
use xface_host::plugins::Registry;
use xface_host::render::{Offscreen, View};

fn render(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let file = ConfigFile::read(&root.join("configs/makehuman-head.face.ron")).expect("config");
    let (check, face) = load_face(&file, &Registry::with_builtins(), &Default::default());
    let face = face.unwrap_or_else(|| panic!("{:?}", check.problems));
    let joy = root.join("../shared/data/xface/faps/joy.fap");
    let hello = root.join("configs/examples/hello.fap");
    let path = if joy.exists() { joy } else { hello };
    let text = std::fs::read_to_string(&path).expect("FAP file");
    let reader = FapReader::new(text.as_bytes(), path.display().to_string()).expect("header");
    let frames = FapSequence::read(reader).expect("FAP file").frames;
    for (size, samples) in [(512, 4), (640, 4), (1024, 4), (512, 1), (640, 1), (1024, 1)] {
        let view = View {
            width: size,
            height: size,
            samples,
            ..View::default()
        };
        let mut offscreen = match Offscreen::new(&face, view) {
            Ok(o) => o,
            Err(e) => {
                eprintln!("SKIPPED render benches: {e}");
                return;
            }
        };
        let mut pose = face.rest_pose();
        let mut next = frames.iter().cycle();
        let name = format!("{size}/msaa{samples}");
        c.bench_function(&format!("render/default-head/{name}/animate+draw"), |b| {
            b.iter(|| {
                face.deform(next.next().expect("cycle"), &mut pose);
                black_box(offscreen.render(&pose).expect("frame").len())
            })
        });
        c.bench_function(&format!("render/default-head/{name}/draw"), |b| {
            b.iter(|| black_box(offscreen.render(&pose).expect("frame").len()))
        });
        c.bench_function(&format!("render/default-head/{name}/draw-ahead"), |b| {
            b.iter(|| {
                black_box(
                    offscreen
                        .render_ahead(Some(&pose))
                        .expect("frame")
                        .map(<[u8]>::len),
                )
            })
        });
        let times = offscreen.times();
        if times.frames == 0 {
            continue; // filtered out
        }
        let each =
            |d: std::time::Duration| d.as_secs_f64() * 1000.0 / f64::from(times.frames.max(1));
        eprintln!(
            "render/default-head/{name}: per frame, upload {:.2} ms, GPU {:.2} ms, read-back {:.2} ms ({} frames)",
            each(times.upload),
            each(times.gpu),
            each(times.read_back),
            times.frames
        );
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = render
}

fn main() {
    // SAFETY: before criterion or wgpu starts a thread.
    #[allow(unsafe_code)]
    unsafe {
        xface_host::render::gpu::quiet_mesa_device_select()
    };
    benches();
    Criterion::default().configure_from_args().final_summary();
}
