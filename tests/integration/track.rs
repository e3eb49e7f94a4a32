//! FAPs from video (`xface track`, `--video`): the default face rendered playing a known FAP
//! file, tracked back by MediaPipe and compared FAP by FAP; a video without a face, a face that
//! leaves the frame; the tracker's tables against the canonical face mesh and the host's.
//!
//! They need the Python bridge, `mediapipe==0.10.14` in its Python, ffmpeg and a graphics
//! adapter, and skip visibly without them (in CI, where skips are failures, they fail). The
//! test videos are 3 s at 25 fps and 320², rendered once per run.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use xface_host::formats::fap::{FapHeader, FapRecord, FapSequence, FapWriter};
use xface_host::mpeg4::angles::{Turn, rotation_of_turn};
use xface_host::plugins::PYTHON_BRIDGE_VARIABLE;
use xface_plugin_api::{FapFrame, FapId};
use xface_tests::{Ran, shared_file, skip, workspace, xface_command};

use super::python_plugins::bridge;
use super::render::has_adapter;

const FPS: u32 = 25;
const FRAMES: u32 = 75;

/// The closed loop's motions: FAP, from and to (seconds), peak value. A viseme-like jaw, a
/// smile, lips apart without the jaw, raised brows, then a head turn to the face's right.
const MOTIONS: &[(u32, f64, f64, f32)] = &[
    (3, 0.3, 0.9, 700.0),
    (6, 0.9, 1.5, 250.0),
    (7, 0.9, 1.5, 250.0),
    (12, 0.9, 1.5, 250.0),
    (13, 0.9, 1.5, 250.0),
    (53, 0.9, 1.5, 250.0),
    (54, 0.9, 1.5, 250.0),
    (59, 0.9, 1.5, 250.0),
    (60, 0.9, 1.5, 250.0),
    (4, 1.5, 2.1, -250.0),
    (51, 1.5, 2.1, -250.0),
    (5, 1.5, 2.1, -350.0),
    (52, 1.5, 2.1, -350.0),
    (31, 2.0, 2.6, 300.0),
    (32, 2.0, 2.6, 300.0),
    (33, 2.0, 2.6, 300.0),
    (34, 2.0, 2.6, 300.0),
    (35, 2.0, 2.6, 300.0),
    (36, 2.0, 2.6, 300.0),
    (49, 2.4, 3.0, -8000.0),
];

/// The FAPs that miss r ≥ 0.9 on this face or come within 0.02 of it here, with the floor
/// they are held to (measured here: 12 at 0.89, 52 at 0.76, 7, 13 and 49 at 0.90-0.91; see
/// the closing note of issue 33). 52's point, the outer lower lip, moves with open_jaw and the
/// smile on the default face, so a tracker that sees points cannot part them.
const WEAK: &[(u32, f64)] = &[(7, 0.85), (12, 0.85), (13, 0.85), (49, 0.85), (52, 0.7)];

fn bump(t: f64, from: f64, to: f64) -> f32 {
    if (from..=to).contains(&t) {
        (std::f64::consts::PI * (t - from) / (to - from))
            .sin()
            .powi(2) as f32
    } else {
        0.0
    }
}

/// The closed loop's FAP file.
fn closed_loop_faps() -> Vec<u8> {
    let header = FapHeader {
        version: "2.1".to_owned(),
        name: "closed_loop".to_owned(),
        fps: f64::from(FPS),
        frame_count: FRAMES,
    };
    let mut writer = FapWriter::new(Vec::new(), &header).unwrap();
    for index in 0..FRAMES {
        let t = f64::from(index) / f64::from(FPS);
        let mut frame = FapFrame::new();
        for &(fap, from, to, peak) in MOTIONS {
            frame.set(FapId::new(fap).unwrap(), peak * bump(t, from, to));
        }
        writer.write(&FapRecord { index, frame }).unwrap();
    }
    writer.finish().unwrap()
}

/// The tracker's needs; `None`, said, when one is missing.
fn tracker() -> Option<&'static Path> {
    static READY: OnceLock<Result<(), String>> = OnceLock::new();
    let ready = READY.get_or_init(|| {
        let probe = Command::new("python3")
            .args(["-c", "import mediapipe; mediapipe.solutions.face_mesh"])
            .output();
        match probe {
            Ok(out) if out.status.success() => {}
            Ok(out) => {
                return Err(format!(
                    "python3 cannot use mediapipe (pip install mediapipe==0.10.14): {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                ));
            }
            Err(e) => return Err(format!("no python3: {e}")),
        }
        if Command::new("ffmpeg").arg("-version").output().is_err() {
            return Err("ffmpeg is not installed (apt-get install ffmpeg)".to_owned());
        }
        Ok(())
    });
    if let Err(why) = ready {
        skip(why);
        return None;
    }
    if !has_adapter() {
        skip("no graphics adapter to render the test videos (install mesa-vulkan-drivers)");
        return None;
    }
    bridge()
}

/// `xface ARGS` in `dir` with the bridge.
fn run(bridge: &Path, dir: &Path, args: &[&str]) -> Ran {
    let output = xface_command(dir)
        .env(PYTHON_BRIDGE_VARIABLE, bridge)
        .args(args)
        .output()
        .unwrap();
    Ran {
        status: output.status,
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

fn ffmpeg(dir: &Path, args: &[&str]) {
    let output = Command::new("ffmpeg")
        .current_dir(dir)
        .args(["-hide_banner", "-loglevel", "error", "-y"])
        .args(args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "ffmpeg {args:?}: {}",
        String::from_utf8_lossy(&output.stderr)
    );
}

/// The folder with `loop.fap` and `loop.mp4` (the default face playing it, 320², with a tone
/// as its audio), made once.
fn closed_loop(bridge: &Path) -> &'static Path {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(|| {
        let folder = workspace().join("target/track-tests");
        std::fs::create_dir_all(&folder).unwrap();
        std::fs::write(folder.join("loop.fap"), closed_loop_faps()).unwrap();
        let rendered = run(
            bridge,
            &folder,
            &[
                "render", "--fap", "loop.fap", "--size", "320x320", "-o", "face.mp4", "--force",
            ],
        );
        assert!(rendered.status.success(), "{}", rendered.stderr);
        ffmpeg(
            &folder,
            &[
                "-i",
                "face.mp4",
                "-f",
                "lavfi",
                "-i",
                "sine=frequency=440:duration=3",
                "-c:v",
                "copy",
                "-c:a",
                "aac",
                "-shortest",
                "loop.mp4",
            ],
        );
        folder
    })
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

fn values(sequence: &FapSequence, fap: u32) -> Vec<f64> {
    let fap = FapId::new(fap).unwrap();
    sequence
        .frames
        .iter()
        .map(|f| f64::from(f.value_or_zero(fap)))
        .collect()
}

#[test]
fn the_default_face_tracked_from_its_own_video_gives_back_its_faps() {
    let Some(bridge) = tracker() else { return };
    let folder = closed_loop(bridge);
    let tracked = run(
        bridge,
        folder,
        &["track", "loop.mp4", "-o", "tracked.fap", "--force"],
    );
    assert!(tracked.status.success(), "{}", tracked.stderr);
    assert!(
        tracked
            .stdout
            .starts_with("wrote tracked.fap: 75 frames at 25 fps (3.00 s), tracked in "),
        "{}",
        tracked.stdout
    );
    assert!(
        !tracked.stderr.contains("XNNPACK"),
        "MediaPipe's logs: {}",
        tracked.stderr
    );
    let truth = FapSequence::read_file(&folder.join("loop.fap")).unwrap();
    let found = FapSequence::read_file(&folder.join("tracked.fap")).unwrap();
    assert_eq!(found.frames.len(), FRAMES as usize);
    let mut table = String::from("FAP      r   mean |error| (FAP units, FAPU)\n");
    let mut failures = Vec::new();
    for &(fap, ..) in MOTIONS {
        let (want, got) = (values(&truth, fap), values(&found, fap));
        let r = pearson(&want, &got);
        let error = want
            .iter()
            .zip(&got)
            .map(|(a, b)| (a - b).abs())
            .sum::<f64>()
            / want.len() as f64;
        let in_fapu = error / 1024.0;
        table.push_str(&format!("{fap:>3} {r:>6.3} {error:>8.1} {in_fapu:>7.3}\n"));
        let floor = WEAK
            .iter()
            .find(|(f, _)| *f == fap)
            .map_or(0.9, |(_, floor)| *floor);
        if r.is_nan() || r < floor {
            failures.push(format!("FAP {fap}: r = {r:.3} < {floor}"));
        }
    }
    eprintln!("{table}");
    assert!(failures.is_empty(), "{}\n{table}", failures.join("\n"));
    // The head turns to the face's right (a negative yaw) and comes back so: at the turn's
    // peak the tracked yaw is negative, within a third of the true one.
    let peak = 68;
    let (want, got) = (values(&truth, 49)[peak], values(&found, 49)[peak]);
    assert!(
        got < 0.0 && (got - want).abs() < want.abs() / 3.0,
        "yaw {got} for {want}"
    );
}

#[test]
fn a_video_without_a_face_is_refused_with_what_was_looked_at() {
    let Some(bridge) = tracker() else { return };
    let dir = tempfile::tempdir().unwrap();
    ffmpeg(
        dir.path(),
        &[
            "-f",
            "lavfi",
            "-i",
            "color=c=gray:s=160x160:d=1:r=25",
            "-pix_fmt",
            "yuv420p",
            "grey.mp4",
        ],
    );
    let ran = run(bridge, dir.path(), &["track", "grey.mp4", "-o", "grey.fap"]);
    assert!(!ran.status.success());
    assert_eq!(
        ran.stderr.trim(),
        "error: tracking grey.mp4: source `mediapipe-face`: grey.mp4: no face found between 0.00 s and 0.20 s (the neutral frames); MediaPipe finds no face in the frames read"
    );
    assert!(!dir.path().join("grey.fap").exists(), "nothing written");
    let ran = run(bridge, dir.path(), &["track", "none.mp4", "-o", "none.fap"]);
    assert_eq!(
        ran.stderr.trim(),
        "error: tracking none.mp4: source `mediapipe-face`: none.mp4: no such video file"
    );
}

#[test]
fn frames_where_the_face_is_gone_hold_the_last_values_and_are_counted() {
    let Some(bridge) = tracker() else { return };
    let folder = closed_loop(bridge);
    // A second of black from 1.2 s: frames 30 to 54.
    ffmpeg(
        folder,
        &[
            "-i",
            "loop.mp4",
            "-vf",
            "drawbox=enable='between(n,30,54)':x=0:y=0:w=iw:h=ih:color=black:t=fill",
            "-c:a",
            "copy",
            "gone.mp4",
        ],
    );
    let ran = run(
        bridge,
        folder,
        &["track", "gone.mp4", "-o", "gone.fap", "--force"],
    );
    assert!(ran.status.success(), "{}", ran.stderr);
    for told in [
        "source `mediapipe-face`: no face in frames 30-54 (1.20-2.20 s): the last values held for 25 frames",
        "source `mediapipe-face`: 25 of 75 frames had no face (their values held)",
    ] {
        assert!(ran.stderr.contains(told), "{told}\nnot in\n{}", ran.stderr);
    }
    let gone = FapSequence::read_file(&folder.join("gone.fap")).unwrap();
    for index in 30..=54 {
        assert_eq!(
            gone.frames[index], gone.frames[29],
            "frame {index} holds frame 29"
        );
    }
    assert_ne!(gone.frames[55], gone.frames[29], "tracking resumes");
}

#[test]
fn a_video_is_an_input_like_a_fap_file_and_plays_beside_the_face() {
    let Some(bridge) = tracker() else { return };
    let folder = closed_loop(bridge);
    let baked = run(
        bridge,
        folder,
        &["bake", "--video", "loop.mp4", "-o", "baked.fap", "--force"],
    );
    assert!(baked.status.success(), "{}", baked.stderr);
    let (truth, baked) = (
        FapSequence::read_file(&folder.join("loop.fap")).unwrap(),
        FapSequence::read_file(&folder.join("baked.fap")).unwrap(),
    );
    assert_eq!(baked.frames.len(), truth.frames.len());
    let jaw = pearson(&values(&truth, 3), &values(&baked, 3));
    assert!(jaw > 0.9, "open_jaw r = {jaw}");
    let ran = run(
        bridge,
        folder,
        &[
            "render",
            "--video",
            "loop.mp4",
            "--side-by-side",
            "--size",
            "320x320",
            "-o",
            "beside.mp4",
            "--force",
        ],
    );
    assert!(ran.status.success(), "{}", ran.stderr);
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-show_entries",
            "stream=codec_type,width,height,nb_frames",
        ])
        .args(["-of", "csv=p=0"])
        .arg(folder.join("beside.mp4"))
        .output()
        .unwrap();
    let streams = String::from_utf8_lossy(&probe.stdout);
    let lines: Vec<&str> = streams.lines().collect();
    assert_eq!(
        lines[0], "video,640,320,75",
        "the video and the face side by side: {streams}"
    );
    assert!(
        lines[1].starts_with("audio"),
        "the video's audio: {streams}"
    );
    let refused = run(
        bridge,
        folder,
        &[
            "render",
            "--fap",
            "loop.fap",
            "--side-by-side",
            "-o",
            "x.mp4",
            "--force",
        ],
    );
    assert_eq!(
        refused.stderr.trim(),
        "error: --side-by-side shows the --video beside the face: give --video"
    );
}

/// The tracker's tables, read by running its module (it imports mediapipe only to track).
fn tracker_tables() -> Option<serde_json::Value> {
    let module = workspace().join("target/track-tests/tables.py");
    std::fs::create_dir_all(module.parent().unwrap()).unwrap();
    std::fs::write(&module, xface_host::animation::track::tracker_module()).unwrap();
    let script = "import json, runpy, sys\n\
        m = runpy.run_path(sys.argv[1])\n\
        turns = [m['turn_of_rotation'](r) for r in json.loads(sys.argv[2])]\n\
        print(json.dumps({'points': m['FEATURE_POINTS'], 'faps': m['TRACKED_FAPS'], \
        'table': {str(k): v for k, v in m['FAP_TABLE'].items()}, 'turns': turns}))";
    let turns: Vec<Turn> = [(0.1, -0.2, 0.3), (-0.5, 0.4, -0.1), (1.2, 0.0, 0.7)]
        .iter()
        .map(|&(yaw, pitch, roll)| Turn { yaw, pitch, roll })
        .collect();
    let rotations: Vec<_> = turns.iter().map(|t| rotation_of_turn(*t)).collect();
    let output = Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&module)
        .arg(serde_json::to_string(&rotations).unwrap())
        .output();
    let output = match output {
        Ok(o) if o.status.success() => o,
        Ok(o) => panic!("{}", String::from_utf8_lossy(&o.stderr)),
        Err(e) => {
            skip(&format!("no python3: {e}"));
            return None;
        }
    };
    let mut tables: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    // The tracker's (pitch, yaw, roll) of each rotation is the turn it was made from.
    for (turn, back) in turns.iter().zip(tables["turns"].as_array().unwrap()) {
        let back: Vec<f64> = back
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for (want, got) in [turn.pitch, turn.yaw, turn.roll].iter().zip(&back) {
            assert!((want - got).abs() < 1e-12, "{turn:?} came back as {back:?}");
        }
    }
    tables["turns"] = serde_json::Value::Null;
    Some(tables)
}

#[test]
fn the_tracker_uses_the_host_s_fap_table_and_its_turn_of_a_rotation() {
    let Some(tables) = tracker_tables() else {
        return;
    };
    // open_jaw moves 2.1 down in MNS; head yaw is about +y in AU; each as the host's table.
    assert_eq!(
        tables["table"]["3"],
        serde_json::json!(["2.1", 1, -1.0, "MNS"])
    );
    assert_eq!(
        tables["table"]["53"],
        serde_json::json!(["8.3", 0, 1.0, "MW"])
    );
    assert_eq!(
        tables["table"]["54"],
        serde_json::json!(["8.4", 0, -1.0, "MW"])
    );
    assert_eq!(
        tables["table"]["49"],
        serde_json::json!(["7.1", 1, 1.0, "AU"])
    );
    // Every tracked FAP's point is one the tracker sees (or the head, for 48-50).
    let points = tables["points"].as_object().unwrap();
    for fap in tables["faps"].as_array().unwrap() {
        let row = &tables["table"][fap.to_string()];
        let point = row[0].as_str().unwrap();
        assert!(
            points.contains_key(point) || point == "7.1",
            "FAP {fap} moves {point}"
        );
    }
}

#[test]
fn the_tracker_s_feature_points_sit_where_the_standard_puts_them_on_the_canonical_mesh() {
    let Some(obj) = shared_file("data/meshes/mediapipe/canonical_face_model.obj") else {
        return;
    };
    let Some(tables) = tracker_tables() else {
        return;
    };
    let vertices: Vec<[f64; 3]> = std::fs::read_to_string(obj)
        .unwrap()
        .lines()
        .filter_map(|l| l.strip_prefix("v "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|c| c.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    let at = |point: &str| vertices[tables["points"][point].as_u64().unwrap() as usize];
    // The face's left is +x; the MPEG-4 pairs mirror each other; the midline is at x = 0.
    for (left, right) in [
        ("2.4", "2.5"),
        ("2.6", "2.7"),
        ("2.8", "2.9"),
        ("3.1", "3.2"),
        ("3.3", "3.4"),
        ("3.7", "3.8"),
        ("3.11", "3.12"),
        ("4.1", "4.2"),
        ("4.3", "4.4"),
        ("4.5", "4.6"),
        ("8.3", "8.4"),
        ("8.5", "8.6"),
        ("8.7", "8.8"),
    ] {
        let (l, r) = (at(left), at(right));
        assert!(l[0] > 0.5, "{left} is on the face's left: {l:?}");
        assert!(
            (l[0] + r[0]).abs() < 1e-4 && (l[1] - r[1]).abs() < 1e-4,
            "{left}/{right}"
        );
    }
    for mid in ["2.1", "2.2", "2.3", "8.1", "8.2", "9.15"] {
        assert!(at(mid)[0].abs() < 1e-4, "{mid} on the midline");
    }
    // Top to bottom: brows, upper lid, lower lid, nose, outer and inner upper lip, inner and
    // outer lower lip, chin; outer corners outside the inner, eyes' outer corners outside theirs.
    let heights = [
        "4.3", "3.1", "3.3", "9.15", "8.1", "2.2", "2.3", "8.2", "2.1",
    ];
    for pair in heights.windows(2) {
        assert!(
            at(pair[0])[1] > at(pair[1])[1],
            "{} above {}",
            pair[0],
            pair[1]
        );
    }
    assert!(at("8.3")[0] > at("2.4")[0] && at("3.7")[0] > at("3.11")[0]);
    assert!(at("4.5")[0] > at("4.3")[0] && at("4.3")[0] > at("4.1")[0]);
}
