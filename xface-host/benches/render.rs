//! Headless rendering throughput: one frame of the default head at 512², 640² (what `xface
//! render` writes) and 1024², with the animation step (FAP frame → deformation → normals),
//! without it (the pose only drawn and read back), and drawn ahead (each frame drawn while the
//! one before it is read), and drawn ahead into only the part of the frame the animation covers
//! (as `xface render` does); after each size, where a frame's time went (upload, GPU, read-back)
//! is printed, for the whole frame and for the part. `cargo bench -p xface-host --bench render`; needs a
//! graphics adapter (lavapipe on a machine without a GPU).

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, criterion_group};
use xface_host::config::ConfigFile;
use xface_host::face::{Pose, load_face};
use xface_host::formats::fap::{FapReader, FapSequence};
use xface_host::plugins::Registry;
use xface_host::render::gpu::DrawTimes;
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
        draw_ahead(c, &format!("{name}/draw-ahead"), &mut offscreen, &pose);
        let whole = offscreen.times();
        let covered = frames
            .iter()
            .map(|frame| {
                face.deform(frame, &mut pose);
                offscreen.pixel_bounds(&pose)
            })
            .reduce(|a, b| Some(a?.union(b?)))
            .flatten();
        offscreen.draw_only(covered).expect("region");
        draw_ahead(
            c,
            &format!("{name}/draw-ahead-covered"),
            &mut offscreen,
            &pose,
        );
        let all = offscreen.times();
        print_times(&format!("{name} whole frame"), whole, DrawTimes::default());
        let region = offscreen.drawn_region();
        let part = format!("{name} {}x{} of it", region.width, region.height);
        print_times(&part, all, whole);
    }
}

/// Benchmarks drawing `pose` with the frame before it read meanwhile.
fn draw_ahead(c: &mut Criterion, name: &str, offscreen: &mut Offscreen, pose: &Pose) {
    c.bench_function(&format!("render/default-head/{name}"), |b| {
        b.iter(|| {
            black_box(
                offscreen
                    .render_ahead(Some(pose))
                    .expect("frame")
                    .map(<[u8]>::len),
            )
        })
    });
}

/// Where the frames drawn between `before` and `after` spent their time, per frame.
fn print_times(what: &str, after: DrawTimes, before: DrawTimes) {
    let frames = after.frames - before.frames;
    if frames == 0 {
        return; // filtered out
    }
    let each = |a: Duration, b: Duration| (a - b).as_secs_f64() * 1000.0 / f64::from(frames);
    eprintln!(
        "render/default-head/{what}: per frame, upload {:.2} ms, GPU {:.2} ms, read-back {:.2} ms ({frames} frames)",
        each(after.upload, before.upload),
        each(after.gpu, before.gpu),
        each(after.read_back, before.read_back),
    );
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
