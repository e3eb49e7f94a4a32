//! Rendering: golden images under lavapipe, deterministic frames, `xface render` to a folder
//! and to MP4 (checked with ffprobe), `xface play` under a virtual display.
//!
//! Golden images are regenerated only on request:
//! `XFACE_UPDATE_GOLDEN=1 cargo test -p xface-tests --test integration golden`.
//! Tests that need a graphics adapter, ffmpeg or xvfb print `SKIPPED: …` without them (CI
//! installs mesa-vulkan-drivers, ffmpeg and xvfb).

use std::path::{Path, PathBuf};
use std::process::Command;

use xface_host::animation::FaceState;
use xface_host::face::Face;
use xface_host::render::{Offscreen, PixelRect, RenderError, View};

use super::builtin_head::head;
use xface_tests::{skip, write_wav, xface, xface_binary};

/// Pixels may differ by this much per channel (out of 255) without counting as different:
/// room for another LLVM or Mesa version's rounding.
const CHANNEL_TOLERANCE: u8 = 12;
/// At most this fraction of pixels may differ by more than the tolerance.
const DIFFERENT_PIXELS: f64 = 0.005;

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("golden")
        .join(format!("{name}.png"))
}

/// An offscreen renderer, or `None` with a notice when the machine has no adapter.
fn offscreen(face: &Face, size: u32) -> Option<Offscreen> {
    let view = View {
        width: size,
        height: size,
        ..View::default()
    };
    match Offscreen::new(face, view) {
        Ok(offscreen) => Some(offscreen),
        Err(RenderError::NoAdapter(reason)) => {
            skip(&format!(
                "no graphics adapter ({reason}); install mesa-vulkan-drivers"
            ));
            None
        }
        Err(e) => panic!("{e}"),
    }
}

fn render_target(face: &Face, offscreen: &mut Offscreen, target: Option<&str>) -> Vec<u8> {
    let mut state = FaceState::new();
    if let Some(target) = target {
        state.set_weight(target, 1.0);
    }
    let mut pose = face.rest_pose();
    face.deform_state(&state, &mut pose);
    offscreen.render(&pose).unwrap().to_vec()
}

/// Compares with the golden image (or writes it when asked); returns the fraction of pixels
/// off by more than the tolerance.
fn compare(name: &str, size: u32, pixels: &[u8]) -> f64 {
    let path = golden(name);
    if std::env::var_os("XFACE_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        image::save_buffer(&path, pixels, size, size, image::ExtendedColorType::Rgba8).unwrap();
        eprintln!("wrote {}", path.display());
        return 0.0;
    }
    let expected = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; regenerate with XFACE_UPDATE_GOLDEN=1",
                path.display()
            )
        })
        .to_rgba8();
    assert_eq!(expected.dimensions(), (size, size));
    let different = expected
        .as_raw()
        .chunks_exact(4)
        .zip(pixels.chunks_exact(4))
        .filter(|(a, b)| {
            a.iter()
                .zip(b.iter())
                .any(|(x, y)| x.abs_diff(*y) > CHANNEL_TOLERANCE)
        })
        .count();
    different as f64 / f64::from(size * size)
}

/// The default face with its own deformers.
fn default_head() -> Face {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/makehuman-head.face.ron");
    super::builtin_head::load_head(&config, None)
}

#[test]
fn golden_images_of_the_default_head() {
    golden_images(&default_head(), "");
}

#[test]
fn golden_images_of_the_procedural_head() {
    golden_images(&head(None), "procedural-");
}

/// Renders a face at rest, with the mouth open (viseme A) and smiling (joy), against the golden
/// images `PREFIX{neutral, mouth-open, joy}.png`.
fn golden_images(face: &Face, prefix: &str) {
    let size = 256;
    let Some(mut offscreen) = offscreen(face, size) else {
        return;
    };
    let images = [
        ("neutral", None),
        ("mouth-open", Some("A")),
        ("joy", Some("joy")),
    ];
    let mut rendered = Vec::new();
    for (name, target) in images {
        let name = format!("{prefix}{name}");
        let name = name.as_str();
        let pixels = render_target(face, &mut offscreen, target);
        let off = compare(name, size, &pixels);
        assert!(
            off <= DIFFERENT_PIXELS,
            "{name}: {:.2} % of pixels differ by more than {CHANNEL_TOLERANCE}/255 from {}",
            off * 100.0,
            golden(name).display()
        );
        rendered.push(pixels);
    }
    // The images are not all the same picture: the mouth opens, the face smiles.
    let changed = |a: &[u8], b: &[u8]| {
        a.chunks_exact(4)
            .zip(b.chunks_exact(4))
            .filter(|(x, y)| x != y)
            .count()
    };
    assert!(
        changed(&rendered[0], &rendered[1]) > 500,
        "the open mouth shows"
    );
    assert!(changed(&rendered[0], &rendered[2]) > 500, "the smile shows");
}

#[test]
fn frames_drawn_ahead_are_the_frames_drawn_one_at_a_time() {
    let face = head(None);
    let Some(mut offscreen) = offscreen(&face, 96) else {
        return;
    };
    let poses: Vec<_> = ["surprise", "joy", "A"]
        .iter()
        .map(|target| {
            let mut state = FaceState::new();
            state.set_weight(target, 1.0);
            let mut pose = face.rest_pose();
            face.deform_state(&state, &mut pose);
            pose
        })
        .collect();
    let one_at_a_time: Vec<Vec<u8>> = poses
        .iter()
        .map(|pose| offscreen.render(pose).unwrap().to_vec())
        .collect();
    let mut ahead = Vec::new();
    for pose in poses.iter().map(Some).chain([None]) {
        if let Some(pixels) = offscreen.render_ahead(pose).unwrap() {
            ahead.push(pixels.to_vec());
        }
    }
    assert_eq!(ahead.len(), 3, "each frame once, in order");
    for (k, (a, b)) in ahead.iter().zip(&one_at_a_time).enumerate() {
        assert!(a == b, "frame {k} differs drawn ahead");
    }
    assert!(ahead[0] != ahead[1], "the frames are not all one picture");
}

#[test]
fn a_frame_size_the_adapter_cannot_draw_is_an_error_not_a_panic() {
    if !has_adapter() {
        return;
    }
    let face = head(None);
    for (width, height) in [(0, 64), (64, 0), (1_000_000, 64)] {
        let view = View {
            width,
            height,
            ..View::default()
        };
        let Err(error) = Offscreen::new(&face, view) else {
            panic!("{width}×{height} was drawn");
        };
        let message = error.to_string();
        assert!(
            message.starts_with(&format!(
                "cannot draw {width}×{height} pixels: each side must be from 1 to "
            )),
            "{message}"
        );
    }
}

#[test]
fn a_frame_renders_the_same_twice() {
    let face = head(None);
    let Some(mut offscreen) = offscreen(&face, 128) else {
        return;
    };
    let a = render_target(&face, &mut offscreen, Some("surprise"));
    let _ = render_target(&face, &mut offscreen, None);
    let b = render_target(&face, &mut offscreen, Some("surprise"));
    assert!(a == b, "deterministic output for one build and adapter");
    // The background colour fills the corners; the head is in the middle.
    let pixel = |x: usize, y: usize| &a[(y * 128 + x) * 4..(y * 128 + x) * 4 + 3];
    assert_eq!(
        pixel(0, 0),
        [38, 40, 46],
        "the background, the default #26282e (View::default, as --background)"
    );
    assert_ne!(pixel(64, 64), pixel(0, 0));
}

fn hello_fap() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../configs/examples/hello.fap")
        .display()
        .to_string()
}

pub fn has_adapter() -> bool {
    let face = head(None);
    offscreen(&face, 16).is_some()
}

#[test]
fn render_to_a_folder_writes_duration_times_fps_frames() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // hello.fap: 100 frames at 25 fps, 4 s; at 10 fps that is 40 frames.
    let (ok, stdout, stderr) = xface(
        &[
            "render",
            "--fap",
            &hello_fap(),
            "--fps",
            "10",
            "--size",
            "64x64",
            "-o",
            "frames",
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{stdout}{stderr}");
    let mut names: Vec<String> = std::fs::read_dir(dir.path().join("frames"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), 40, "{names:?}");
    assert_eq!(
        (names[0].as_str(), names[39].as_str()),
        ("frame_00000.png", "frame_00039.png")
    );
    let frame = image::open(dir.path().join("frames/frame_00012.png")).unwrap();
    assert_eq!((frame.width(), frame.height()), (64, 64));
}

#[test]
fn render_from_a_fap_stream_on_stdin_draws_every_frame() {
    if !has_adapter() {
        return;
    }
    // A stream cannot go back: the frames are sampled once, for their bounds and their drawing.
    let dir = tempfile::tempdir().unwrap();
    let output = xface_tests::xface_command(dir.path())
        .args(["render", "--fap", "-", "--fps", "10", "--size", "48x48"])
        .args(["-o", "frames"])
        .stdin(std::fs::File::open(hello_fap()).unwrap())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let count = std::fs::read_dir(dir.path().join("frames"))
        .unwrap()
        .count();
    assert_eq!(count, 40, "hello.fap's 4 s at 10 fps");
    // The jaw moves on the stream as it does from the file.
    let frame = |k: u32| image::open(dir.path().join(format!("frames/frame_{k:05}.png"))).unwrap();
    assert!(frame(0) != frame(20), "the frames are not all one picture");
}

/// ffprobe's value of `entry` for each stream, as `codec_type=value` lines.
fn probe(path: &Path) -> Vec<(String, f64)> {
    let output = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-show_entries",
            "stream=codec_type,duration",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output()
        .unwrap();
    String::from_utf8_lossy(&output.stdout)
        .lines()
        .filter_map(|l| {
            let (kind, duration) = l.split_once(',')?;
            Some((kind.to_owned(), duration.parse().ok()?))
        })
        .collect()
}

#[test]
fn render_to_mp4_matches_the_animation_and_carries_the_audio() {
    if !has_adapter() {
        return;
    }
    if Command::new("ffprobe").arg("-version").output().is_err() {
        skip("ffmpeg is not installed (apt-get install ffmpeg; CI installs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A 3.2 s WAV to mux.
    let wav = dir.path().join("quiet.wav");
    write_wav(&wav, 3.2);
    let (ok, stdout, stderr) = xface(
        &[
            "render",
            "--fap",
            &hello_fap(),
            "--wav",
            "quiet.wav",
            "--size",
            "96x96",
            "-o",
            "hello.mp4",
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{stdout}{stderr}");
    let streams = probe(&dir.path().join("hello.mp4"));
    let video = streams
        .iter()
        .find(|(k, _)| k == "video")
        .expect("a video stream")
        .1;
    assert!(
        (video - 4.0).abs() <= 1.0 / 25.0,
        "video {video} s for a 4 s animation"
    );
    let audio = streams
        .iter()
        .find(|(k, _)| k == "audio")
        .expect("an audio stream")
        .1;
    assert!((audio - 3.2).abs() < 0.05, "audio {audio} s");
    let (again, _, stderr) = xface(
        &["render", "--fap", &hello_fap(), "-o", "hello.mp4"],
        dir.path(),
    )
    .parts();
    assert!(!again, "an existing video is not replaced without --force");
    assert!(
        stderr.contains("hello.mp4 already exists; pass --force"),
        "{stderr}"
    );
}

#[test]
fn play_opens_a_window_under_a_virtual_display_and_plays() {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        skip("xvfb-run is not installed (apt-get install xvfb; CI installs it)");
        return;
    }
    if !has_adapter() {
        return;
    }
    let output = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 640x640x24"])
        .arg(xface_binary())
        .args([
            "play",
            "--fap",
            &hello_fap(),
            "--size",
            "160x160",
            "--exit-after",
            "1.5",
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let frames: u32 = stdout
        .split_whitespace()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(frames >= 5, "a few frames were drawn: {stdout}");
}

#[test]
fn play_without_a_display_points_to_render() {
    let output = Command::new(xface_binary())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .args(["play", "--fap", &hello_fap()])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("no display") && stderr.contains("xface render"),
        "{stderr}"
    );
}

#[test]
fn the_readme_main_job_renders_the_demo_video() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (ok, stdout, stderr) =
        xface(&["demo", "--no-install", "--size", "96x96"], dir.path()).parts();
    assert!(ok, "{stdout}{stderr}");
    assert!(stdout.contains("the default face"), "{stdout}");
    let ffmpeg = Command::new("ffprobe").arg("-version").output().is_ok();
    if !ffmpeg {
        assert!(
            dir.path().join("demo.frames/frame_00000.png").exists(),
            "{stderr}"
        );
        return;
    }
    let streams = probe(&dir.path().join("demo.mp4"));
    let video = streams
        .iter()
        .find(|(k, _)| k == "video")
        .expect("a video stream")
        .1;
    let festival = Command::new("festival").arg("--version").output().is_ok();
    match streams.iter().find(|(k, _)| k == "audio") {
        Some((_, audio)) => {
            assert!(festival);
            assert!(
                (video - audio).abs() <= 1.0 / 25.0,
                "video {video} s, audio {audio} s"
            );
        }
        None => assert!(
            !festival && (video - 4.0).abs() < 0.05,
            "hello.fap: {video} s"
        ),
    }
}

#[test]
fn a_camera_in_the_config_is_honoured_and_checked() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(super::builtin_head::config_path()).unwrap();
    let body = text.trim_end().strip_suffix(')').unwrap();
    let with_camera = |camera: &str| format!("{body}    camera: Some({camera}),\n)\n");
    let close_up = "Camera(eye: (0.0, 40.0, 420.0), target: (0.0, 40.0, 0.0), fov_degrees: 6.0)";
    std::fs::write(dir.path().join("close.face.ron"), with_camera(close_up)).unwrap();
    let size = ["--size", "64x64"];
    let (ok, stdout, stderr) = xface(
        &[
            &[
                "render",
                "--face",
                "close.face.ron",
                "--fap",
                &hello_fap(),
                "-o",
                "close.png",
            ],
            &size[..],
        ]
        .concat(),
        dir.path(),
    )
    .parts();
    assert!(ok, "{stdout}{stderr}");
    let (ok, _, stderr) = xface(
        &[
            &["render", "--fap", &hello_fap(), "-o", "framed.png"],
            &size[..],
        ]
        .concat(),
        dir.path(),
    )
    .parts();
    assert!(ok, "{stderr}");
    let close = image::open(dir.path().join("close.png"))
        .unwrap()
        .to_rgba8();
    let framed = image::open(dir.path().join("framed.png"))
        .unwrap()
        .to_rgba8();
    // Framed, the corner is background; from close up the face fills the picture.
    assert_eq!(framed.get_pixel(2, 2), framed.get_pixel(0, 0));
    assert_ne!(
        close.get_pixel(2, 2),
        framed.get_pixel(2, 2),
        "the close-up fills the corner"
    );
    let bad = "Camera(eye: (0.0, 0.0, 10.0), target: (0.0, 0.0, 10.0), fov_degrees: 200.0)";
    std::fs::write(dir.path().join("bad.face.ron"), with_camera(bad)).unwrap();
    let (ok, stdout, _) = xface(&["face", "check", "bad.face.ron"], dir.path()).parts();
    assert!(!ok);
    assert!(
        stdout.contains("the camera's target is where the camera is"),
        "{stdout}"
    );
    assert!(
        stdout.contains("expected a field of view between 1 and 170 degrees, found 200"),
        "{stdout}"
    );
}

#[test]
fn obj_materials_and_textures_colour_the_surface() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // A quad facing the camera: its left half textured (a red and blue texture, left to
    // right), its right half plain green (`Kd`).
    let texture = image::RgbaImage::from_fn(4, 1, |x, _| {
        if x < 2 {
            image::Rgba([255, 0, 0, 255])
        } else {
            image::Rgba([0, 0, 255, 255])
        }
    });
    texture.save(dir.path().join("stripes.png")).unwrap();
    std::fs::write(
        dir.path().join("quad.mtl"),
        "newmtl striped\nKd 1 1 1\nmap_Kd stripes.png\nnewmtl green\nKd 0 1 0\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("quad.obj"),
        "mtllib quad.mtl\no skin\nv -10 -10 0\nv 0 -10 0\nv 0 10 0\nv -10 10 0\nv 10 -10 0\nv 10 10 0\n\
         vt 0.01 0.5\nvt 0.99 0.5\nvt 0.99 0.5\nvt 0.01 0.5\n\
         usemtl striped\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\nusemtl green\nf 2 5 6\nf 2 6 3\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("quad.face.ron"),
        "FaceConfig(schema: 1, name: \"quad\", meshes: [Mesh(source: File(\"quad.obj\"), parts: [Part(name: \"skin\", role: Skin)])], \
         fapu: Explicit((es0: 6, irisd0: 1, ens0: 5, mns0: 3, mw0: 5)))\n",
    )
    .unwrap();
    // The still: a one-frame FAP file with nothing set.
    let empty_fap = dir.path().join("still.fap");
    std::fs::write(&empty_fap, "2.1 still 25 1\n").unwrap();
    let (ok, stdout, stderr) = xface(
        &[
            "render",
            "--face",
            "quad.face.ron",
            "--fap",
            "still.fap",
            "--size",
            "100x100",
            "-o",
            "quad.png",
            "--force",
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{stdout}{stderr}");
    let image = image::open(dir.path().join("quad.png")).unwrap().to_rgba8();
    let at = |x, y| image.get_pixel(x, y).0.map(u16::from);
    let dominant =
        |[r, g, b, _]: [u16; 4]| match (r > 2 * g.max(b), g > 2 * r.max(b), b > 2 * r.max(g)) {
            (true, _, _) => "red",
            (_, true, _) => "green",
            (_, _, true) => "blue",
            _ => "mixed",
        };
    // u runs from 0.01 at the quad's left edge (x ≈ 2) to 0.99 at the middle (x = 50): red
    // texels, then blue ones.
    assert_eq!(dominant(at(16, 50)), "red", "{:?}", at(16, 50));
    assert_eq!(dominant(at(36, 50)), "blue", "{:?}", at(36, 50));
    assert_eq!(dominant(at(75, 50)), "green", "{:?}", at(75, 50));
}

#[test]
fn without_ffmpeg_an_mp4_becomes_png_frames_and_the_wav() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 8000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut writer = hound::WavWriter::create(dir.path().join("a.wav"), spec).unwrap();
    (0..800).for_each(|_| writer.write_sample(0i16).unwrap());
    writer.finalize().unwrap();
    let output = render_small_video(
        dir.path(),
        dir.path().display().to_string(),
        &["--wav", "a.wav"],
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(
        stderr.contains("ffmpeg is not installed (sudo apt-get install ffmpeg)"),
        "{stderr}"
    );
    let frames = dir.path().join("v.frames");
    assert_eq!(
        std::fs::read_dir(&frames).unwrap().count(),
        20 + 1,
        "4 s at 5 fps, and the WAV"
    );
    assert!(frames.join("a.wav").exists());
}

#[test]
fn a_video_encoder_refuses_a_frame_of_another_size_and_removes_its_unfinished_file() {
    use xface_host::render::video::{VideoEncoder, VideoError};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.mp4");
    let mut encoder = match VideoEncoder::start(&path, (32, 16), 10.0, None) {
        Ok(encoder) => encoder,
        Err(VideoError::NoFfmpeg) => {
            skip("ffmpeg is not installed (apt-get install ffmpeg; CI installs it)");
            return;
        }
        Err(e) => panic!("{e}"),
    };
    assert!(encoder.frame(&[128; 32 * 16 * 4]).unwrap());
    let refused = encoder.frame(&[128; 100]).unwrap_err();
    assert_eq!(
        refused.to_string(),
        "a video frame must be 32x16 RGBA8 (2048 bytes), found 100 bytes"
    );
    drop(encoder);
    assert!(!path.exists(), "a video dropped unfinished is removed");
}

#[test]
fn a_video_encoder_refuses_a_size_of_zero_before_starting_ffmpeg() {
    use xface_host::render::video::VideoEncoder;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("v.mp4");
    let refused = VideoEncoder::start(&path, (0, 64), 25.0, None)
        .err()
        .unwrap();
    assert_eq!(
        refused.to_string(),
        "a video's width and height must be even and at least 2 (H.264 in 4:2:0 colour), found 0x64"
    );
    assert!(!path.exists());
}

#[test]
fn an_mp4_of_odd_size_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let (ok, stdout, stderr) = xface(
        &[
            "render",
            "--fap",
            &hello_fap(),
            "--size",
            "33x32",
            "-o",
            "odd.mp4",
        ],
        dir.path(),
    )
    .parts();
    assert!(!ok, "{stdout}");
    assert!(
        stderr.contains(
            "a video's width and height must be even and at least 2 (H.264 in 4:2:0 colour), found 33x32"
        ),
        "{stderr}"
    );
    assert!(!dir.path().join("odd.mp4").exists());
}

#[test]
fn a_video_ffmpeg_fails_to_finish_leaves_no_file_behind() {
    if !has_adapter() {
        return;
    }
    // An ffmpeg that writes part of its output, reads the frames, then fails.
    let dir = tempfile::tempdir().unwrap();
    let fake = dir.path().join("ffmpeg");
    std::fs::write(
        &fake,
        "#!/bin/sh\nfor last; do :; done\necho partial > \"$last\"\ncat > /dev/null\necho 'simulated failure' >&2\nexit 1\n",
    )
    .unwrap();
    let mut permissions = std::fs::metadata(&fake).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut permissions, 0o755);
    std::fs::set_permissions(&fake, permissions).unwrap();
    let path = format!("{}:/usr/bin:/bin", dir.path().display());
    let output = render_small_video(dir.path(), path, &[]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "{stderr}");
    assert!(
        stderr.contains("ffmpeg failed: exit status: 1: simulated failure"),
        "{stderr}"
    );
    assert!(
        !dir.path().join("v.mp4").exists(),
        "the unfinished video is removed"
    );
}

/// Runs `xface render` of hello.fap at 5 fps, 32×32, into `dir/v.mp4` (with `extra` arguments)
/// with `PATH` set to `path`: what the tests of a missing or failing ffmpeg change.
fn render_small_video(dir: &Path, path: String, extra: &[&str]) -> std::process::Output {
    let fap = hello_fap();
    let args = [
        "render", "--fap", &fap, "--fps", "5", "--size", "32x32", "-o", "v.mp4",
    ];
    Command::new(xface_binary())
        .current_dir(dir)
        .env("PATH", path)
        .args(args)
        .args(extra)
        .output()
        .unwrap()
}

/// Runs `xface ARGS` in `dir` without `XDG_RUNTIME_DIR` (as root on a fresh machine) and without
/// a choice of the user's about Mesa's device-selection layer; its success and standard error.
fn without_runtime_dir(args: &[&str], dir: &Path) -> (bool, String) {
    let output = Command::new(xface_binary())
        .current_dir(dir)
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .args(args)
        .output()
        .unwrap();
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn rendering_commands_print_nothing_of_mesa_s_wayland_probe() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let hello = hello_fap();
    let commands: [&[&str]; 3] = [
        &[
            "render",
            "--fap",
            &hello,
            "--frame",
            "10",
            "--size",
            "64x64",
            "-o",
            "still.png",
        ],
        &[
            "render", "--fap", &hello, "--fps", "5", "--size", "64x64", "-o", "frames",
        ],
        &[
            "compare",
            "--fap",
            &hello,
            "--deformer",
            "raised-cosine",
            "--deformer",
            "rbf",
            "--fps",
            "2",
            "--sheet-size",
            "32",
            "-o",
            "report",
        ],
    ];
    for args in commands {
        let (ok, stderr) = without_runtime_dir(args, dir.path());
        assert!(ok, "{args:?}: {stderr}");
        assert!(!stderr.contains("XDG_RUNTIME_DIR"), "{args:?}: {stderr}");
    }
}

#[test]
fn render_timings_account_for_the_command_s_time_by_stage() {
    if !has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let hello = hello_fap();
    let args = [
        "render",
        "--fap",
        &hello,
        "--fps",
        "5",
        "--size",
        "64x64",
        "-o",
        "look.gif",
        "--timings",
    ];
    let (ok, stdout, stderr) = xface(&args, dir.path()).parts();
    assert!(ok, "{stdout}{stderr}");
    let shares: Vec<(String, f64)> = stdout
        .lines()
        .filter_map(|line| {
            let share = line.strip_suffix('%')?.split_whitespace().last()?;
            Some((line.to_owned(), share.parse().ok()?))
        })
        .collect();
    let stages: Vec<&str> = shares.iter().map(|(l, _)| l.as_str()).collect();
    assert_eq!(shares.len(), 8, "seven stages and the rest: {stdout}");
    for (stage, line) in [
        "bounds (sampling, what frames cover)",
        "pose (animation, deformers, normals)",
        "upload and commands",
        "GPU: draw, MSAA resolve, copy",
        "read-back copy",
        "encoder (taking the frame)",
        "encoder (finishing the file)",
        "the rest (loading, speech, set-up)",
    ]
    .iter()
    .zip(&stages)
    {
        assert!(line.starts_with(stage), "{line}");
    }
    let total: f64 = shares.iter().map(|(_, s)| s).sum();
    assert!(
        (99.0..=101.0).contains(&total),
        "the shares add up: {total}\n{stdout}"
    );
    // 4 s at 5 fps: 20 frames drawn, each with a GPU wait.
    assert!(shares[3].1 > 0.0, "{stdout}");
    assert!(stdout.starts_with("wrote look.gif (20 frames,"), "{stdout}");
}

/// A unit cube, wound outward, with `changed` applied to its triangles' text lines.
fn cube(changed: impl Fn(Vec<String>) -> Vec<String>) -> xface_host::mesh::Mesh {
    let corners = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n";
    let faces: Vec<String> = [
        "1 4 3", "1 3 2", "5 6 7", "5 7 8", "1 2 6", "1 6 5", "4 8 7", "4 7 3", "1 5 8", "1 8 4",
        "2 3 7", "2 7 6",
    ]
    .iter()
    .map(|f| format!("f {f}"))
    .collect();
    let text = format!("o cube\n{corners}{}\n", changed(faces).join("\n"));
    xface_host::mesh::parse_obj(&text, "cube.obj", Path::new("."))
        .unwrap()
        .mesh
}

#[test]
fn back_faces_are_culled_only_on_parts_wound_outward() {
    use xface_host::render::scene::{faces_outward, signed_volume};
    let outward = cube(|f| f);
    let part = &outward.parts[0];
    assert!(faces_outward(part, &outward.positions));
    // Inside out: every triangle reversed.
    let inward = cube(|f| {
        f.iter()
            .map(|l| {
                let v: Vec<&str> = l.split_whitespace().collect();
                format!("f {} {} {}", v[3], v[2], v[1])
            })
            .collect()
    });
    assert!(!faces_outward(&inward.parts[0], &inward.positions));
    // One triangle the other way round: mixed winding, drawn two-sided.
    let mixed = cube(|mut f| {
        f[0] = "f 1 3 4".to_owned();
        f
    });
    assert!(!faces_outward(&mixed.parts[0], &mixed.positions));
    // Open: the cube without its top (its inside shows through the hole).
    let open = cube(|mut f| {
        f.drain(2..4);
        f
    });
    assert!(!faces_outward(&open.parts[0], &open.positions));
    // What `one_sided: true` in a config takes: the open cube still faces outward, the inside-out
    // cube does not (and stays two-sided).
    assert!(signed_volume(&open.parts[0], &open.positions) > 0.0);
    assert!(signed_volume(&inward.parts[0], &inward.positions) < 0.0);
    // The built-in head: its closed parts (eyeballs, teeth, tongue) are culled, and its skin
    // (open at the neck and the mouth) because its config says `one_sided: true`; the mouth's
    // cavity is drawn two-sided.
    let face = head(None);
    let scene = xface_host::render::Scene::new(&face);
    let culled: Vec<bool> = scene.draws.iter().map(|d| d.cull).collect();
    assert_eq!(
        culled,
        [true, true, true, true, true, true, false],
        "{:?}",
        scene.draws
    );
}

#[test]
fn the_default_camera_frames_the_face_from_brows_to_chin() {
    use xface_host::render::Camera;
    for (name, face) in [
        ("default", Some(default_head())),
        ("procedural", Some(head(None))),
        ("MakeHuman without its parts", makehuman_head()),
    ] {
        let Some(face) = face else { continue };
        let scene = xface_host::render::Scene::new(&face);
        let radius = 0.5 * (scene.bounds.1 - scene.bounds.0).length();
        let view_projection = Camera::framing(scene.framed, 1.0).view_projection(1.0, radius);
        // Every feature point in the picture, and together they fill most of it: from the
        // brows to the chin at least 60 % of its height, across at least 45 % of its width
        // (a face is taller than wide; the MakeHuman config has no ear points).
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for point in face.regions.iter().flat_map(|r| &r.spec.points) {
            let clip = view_projection * glam::Vec3::from(point.position).extend(1.0);
            let ndc = [clip.x / clip.w, clip.y / clip.w];
            for k in 0..2 {
                assert!(
                    ndc[k].abs() <= 1.0,
                    "{name}: {} outside the image",
                    point.name
                );
                lo[k] = lo[k].min(ndc[k]);
                hi[k] = hi[k].max(ndc[k]);
            }
        }
        let (width, height) = ((hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0);
        assert!(
            height >= 0.6 && width >= 0.45,
            "{name}: {width} × {height} of the image"
        );
    }
}

/// The MakeHuman head, or `None` (said) without ../shared.
fn makehuman_head() -> Option<Face> {
    xface_tests::shared_file("data/meshes/makehuman-head/anny_head_neutral.obj")?;
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman-head.face.ron");
    let registry = xface_host::plugins::Registry::with_builtins();
    Some(super::deformers::load(&config, &registry, None))
}

/// The default head at rest, smiling, with the mouth open and turned (FAP 49, head yaw).
fn poses_of_the_default_head(face: &Face) -> Vec<xface_host::face::Pose> {
    let mut poses = Vec::new();
    for target in [None, Some("joy"), Some("A")] {
        let mut state = FaceState::new();
        if let Some(target) = target {
            state.set_weight(target, 1.0);
        }
        let mut pose = face.rest_pose();
        face.deform_state(&state, &mut pose);
        poses.push(pose);
    }
    let mut turned = face.rest_pose();
    face.deform(&super::deformers::frame(&[(49, 40_000.0)]), &mut turned);
    poses.push(turned);
    poses
}

#[test]
fn drawing_only_what_the_face_covers_gives_the_whole_frames_pixels() {
    let face = default_head();
    let size = 200;
    let Some(mut offscreen) = offscreen(&face, size) else {
        return;
    };
    let poses = poses_of_the_default_head(&face);
    let whole: Vec<Vec<u8>> = poses
        .iter()
        .map(|pose| offscreen.render(pose).unwrap().to_vec())
        .collect();
    assert!(whole[0] != whole[3], "the head turns");
    let region = poses
        .iter()
        .map(|pose| offscreen.pixel_bounds(pose).expect("the face is in front"))
        .reduce(|a, b| a.union(b))
        .unwrap();
    let inside = |i: usize| {
        let (x, y) = ((i as u32) % size, (i as u32) / size);
        (region.x..region.x + region.width).contains(&x)
            && (region.y..region.y + region.height).contains(&y)
    };
    // A smaller part of the frame, yet all the face drawn in the whole frame.
    let area = f64::from(region.width * region.height) / f64::from(size * size);
    assert!(
        area < 0.9,
        "{region:?} is {:.0} % of the frame",
        area * 100.0
    );
    let background = &whole[0][..4];
    for (k, pixels) in whole.iter().enumerate() {
        let outside_face = pixels
            .chunks_exact(4)
            .enumerate()
            .filter(|&(i, p)| !inside(i) && p != background)
            .count();
        assert_eq!(outside_face, 0, "pose {k}: face pixels outside {region:?}");
    }
    offscreen.draw_only(Some(region)).unwrap();
    assert_eq!(offscreen.drawn_region(), region);
    for (k, (pose, expected)) in poses.iter().zip(&whole).enumerate() {
        let pixels = offscreen.render(pose).unwrap();
        let differing: Vec<u8> = pixels
            .chunks_exact(4)
            .zip(expected.chunks_exact(4))
            .filter(|(a, b)| a != b)
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)).max().unwrap())
            .collect();
        // Shifting the viewport rounds a vertex's position differently now and then: a step of
        // a colour somewhere, rarely an edge's sample.
        let far_off = differing.iter().filter(|&&d| d > CHANNEL_TOLERANCE).count();
        assert!(
            differing.len() <= 20 && far_off <= 2,
            "pose {k}: {} pixels differ, {far_off} by more than {CHANNEL_TOLERANCE}",
            differing.len()
        );
    }
    offscreen.draw_only(None).unwrap();
    assert_eq!(offscreen.drawn_region(), PixelRect::whole((size, size)));
    assert!(offscreen.render(&poses[1]).unwrap() == whole[1].as_slice());
}

#[test]
fn a_face_reaching_behind_the_camera_has_no_pixel_bounds() {
    use xface_host::render::Camera;
    let face = default_head();
    let Some(mut offscreen) = offscreen(&face, 64) else {
        return;
    };
    let pose = face.rest_pose();
    let bounds = offscreen.pixel_bounds(&pose).expect("framed, in front");
    assert!(bounds.width < 64 && bounds.height <= 64, "{bounds:?}");
    // The eye inside the head: some of it is behind the eye.
    let framed = offscreen.camera();
    offscreen.set_camera(Camera {
        eye: framed.target,
        target: framed.target - glam::Vec3::Z,
        fov_y: framed.fov_y,
    });
    assert_eq!(offscreen.pixel_bounds(&pose), None);
}
