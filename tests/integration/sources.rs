//! Animation sources end to end: FAP files sampled, FAP 1/2 driving the blender, lip sync
//! timing, `xface say` with Festival, `.anim` scripts, layering with the dynamic idle plugin,
//! ARKit takes on the MakeHuman head.

use std::path::Path;
use std::process::Command;

use xface_host::animation::fap_stream::{FapFileSource, Sampling};
use xface_host::animation::layers::{LayerMode, Layered};
use xface_host::animation::lipsync::LipSyncOptions;
use xface_host::animation::speech::{anim_timeline, lipsync};
use xface_host::animation::{AnimationSource, FaceState, context_of};
use xface_host::config::{ConfigFile, MorphSource};
use xface_host::formats::fap::{FapHeader, FapRecord, FapSequence, FapWriter};
use xface_host::formats::phonemes::{PhonemeFormat, read_phonemes};
use xface_host::plugins::Registry;
use xface_plugin_api::{Expression, FapFrame, FapId, Viseme};
use xface_tests::{shared_file, skip, xface_binary};

use super::builtin_head::{config_path, head};
use super::plugins::library;
use super::quality::FAP_FILES;

pub fn fap(n: u32) -> FapId {
    FapId::new(n).unwrap()
}

pub fn sample(source: &mut dyn AnimationSource, t: f64) -> FaceState {
    let mut state = FaceState::new();
    source.sample(t, &mut state).unwrap();
    state
}

fn builtin_context() -> (ConfigFile, xface_plugin_api::SourceContext) {
    let file = ConfigFile::read(&config_path()).unwrap();
    let context = context_of(&file.config);
    (file, context)
}

/// The FAP values of one of the built-in head's FAP-defined morph targets.
fn target_faps(file: &ConfigFile, name: &str) -> Vec<(FapId, f32)> {
    let target = file
        .config
        .morph_targets
        .iter()
        .find(|t| t.name == name)
        .unwrap();
    let MorphSource::Faps(faps) = &target.source else {
        panic!("{name} is not FAP-defined");
    };
    faps.iter().map(|(&n, &v)| (fap(n), v)).collect()
}

#[test]
fn shared_fap_files_reproduce_their_frames_and_interpolate_between_them() {
    for name in FAP_FILES {
        let Some(path) = shared_file(&format!("data/xface/faps/{name}")) else {
            return;
        };
        let sequence = FapSequence::read_file(&path).unwrap();
        let fps = sequence.header.fps;
        let mut held = FapFileSource::new(sequence.clone(), Sampling::Hold);
        for (k, frame) in sequence.frames.iter().enumerate() {
            assert_eq!(
                &sample(&mut held, k as f64 / fps).faps,
                frame,
                "{path:?} frame {k}"
            );
        }
        let mut linear = FapFileSource::new(sequence.clone(), Sampling::Linear);
        let steps = (sequence.header.duration() * 60.0) as usize;
        for i in 0..steps {
            let t = i as f64 / 60.0;
            let k = ((t * fps + 1e-6).floor() as usize).min(sequence.frames.len() - 1);
            let (a, b) = (
                &sequence.frames[k],
                sequence.frames.get(k + 1).unwrap_or(&sequence.frames[k]),
            );
            for (f, value) in sample(&mut linear, t).faps.low_level() {
                let va = a.get(f).unwrap();
                let vb = b.get(f).unwrap_or(va);
                let (lo, hi) = (va.min(vb), va.max(vb));
                assert!(
                    (lo - 1e-3..=hi + 1e-3).contains(&value),
                    "{path:?} at {t:.3} s: {f} = {value}, outside frames {k}..{} ({va}, {vb})",
                    k + 1
                );
            }
        }
    }
}

#[test]
fn fap_1_and_fap_2_in_a_file_drive_the_blender() {
    let (file, _) = builtin_context();
    let face = head(None);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("high-level.fap");
    let header = FapHeader {
        version: "2.1".into(),
        name: "high-level".into(),
        fps: 25.0,
        frame_count: 3,
    };
    let mut writer = FapWriter::new(Vec::new(), &header).unwrap();
    let frames = [
        // Viseme A (10) fully: blend 63 is all of select1 (ISO/IEC 14496-2).
        (Some((10, 1, 63)), None),
        // Joy (1) at full intensity, nothing else.
        (None, Some((1, 63))),
        // Half A, half p_b_m, with joy at full: speech keeps 30 % of joy where A claims.
        (Some((10, 1, 32)), Some((1, 63))),
    ];
    for (index, (viseme, expression)) in frames.into_iter().enumerate() {
        let mut frame = FapFrame::new();
        frame.set_viseme(viseme.map(|(s1, s2, blend)| Viseme {
            select1: s1,
            select2: s2,
            blend,
            define: false,
        }));
        frame.set_expression(expression.map(|(s, i)| Expression {
            select1: s,
            intensity1: i,
            ..Expression::default()
        }));
        writer
            .write(&FapRecord {
                index: index as u32,
                frame,
            })
            .unwrap();
    }
    std::fs::write(&path, writer.finish().unwrap()).unwrap();
    let mut source = FapFileSource::new(FapSequence::read_file(&path).unwrap(), Sampling::Hold);
    let mut played = |t| face.state_faps(&sample(&mut source, t));
    let a = target_faps(&file, "A");
    let joy = target_faps(&file, "joy");
    let first = played(0.0);
    for &(f, v) in &a {
        assert_eq!(first.get(f), Some(v), "viseme A: {f}");
    }
    let second = played(0.04);
    for &(f, v) in &joy {
        assert_eq!(second.get(f), Some(v), "joy: {f}");
    }
    // FAP 3 (open_jaw): A 450, p_b_m 40, joy 200; blend 32/63 of A.
    let w = 32.0 / 63.0;
    let viseme = w * 450.0 + (1.0 - w) * 40.0;
    let expected = viseme + 200.0 * (1.0 - 0.7);
    let jaw = played(0.08).get(fap(3)).unwrap();
    assert!(
        (jaw - expected).abs() < 0.01,
        "open_jaw {jaw}, expected {expected}"
    );
}

/// A Festival segment file: the phonemes of "Hello, I am a talking head." as Festival 2.4
/// times them.
const HELLO_SEGS: &str = "#\n0.2200 100 pau\n0.2871 100 hh\n0.3221 100 ax\n0.4259 100 l\n\
0.5997 100 ow\n0.7636 100 ay\n0.8940 100 ae\n0.9502 100 m\n1.0120 100 ax\n1.1099 100 t\n\
1.2899 100 ao\n1.4065 100 k\n1.4426 100 ax\n1.5173 100 ng\n1.5962 100 hh\n1.7807 100 eh\n\
1.8712 100 d\n2.3200 100 pau\n";

#[test]
fn each_phonemes_viseme_is_dominant_at_its_midpoint_and_the_end_is_exact() {
    let (file, context) = builtin_context();
    let timeline = read_phonemes(HELLO_SEGS, "hello.segs", PhonemeFormat::Festival).unwrap();
    let mut notices = Vec::new();
    let options = LipSyncOptions::default();
    let lips = lipsync(
        &timeline,
        PhonemeFormat::Festival,
        "english",
        &context,
        options,
        &mut notices,
    )
    .unwrap();
    assert!(notices.is_empty(), "{notices:?}");
    let map = file
        .config
        .phoneme_maps
        .iter()
        .find(|m| m.phoneme_set == "festival")
        .unwrap();
    for p in &timeline.phonemes {
        let mut state = FaceState::new();
        lips.add_weights(0.5 * (p.start + p.end), &mut state);
        let viseme = &map.visemes[&p.symbol];
        let strongest =
            state.weights().fold(
                ("Rest", 0.0f32),
                |best, (n, w)| if w > best.1 { (n, w) } else { best },
            );
        let rest = 1.0 - state.weights().map(|(_, w)| w).sum::<f32>();
        let dominant = if rest > strongest.1 {
            "Rest"
        } else {
            strongest.0
        };
        assert_eq!(
            dominant,
            viseme,
            "{} at {:.3} s: {state:?}",
            p.symbol,
            0.5 * (p.start + p.end)
        );
    }
    assert_eq!(lips.duration(), 2.32, "the last phoneme's end, exactly");
}

#[test]
fn sixty_seconds_of_speech_does_not_drift() {
    let (_, context) = builtin_context();
    // 60 s of "pau m aa" syllables of irregular lengths; the last phoneme ends at 60.000 s.
    let mut text = String::from("#\n");
    let (mut t, mut i) = (0.0f64, 0u32);
    let mut last = Vec::new();
    while t < 59.5 {
        let d = 0.05 + 0.01 * f64::from(i % 7);
        t += d;
        let symbol = ["m", "aa", "s", "iy"][(i % 4) as usize];
        text.push_str(&format!("{t:.4} 100 {symbol}\n"));
        last.push((t - d, t, symbol));
        i += 1;
    }
    text.push_str("60.0000 100 pau\n");
    let timeline = read_phonemes(&text, "long.segs", PhonemeFormat::Festival).unwrap();
    let lips = lipsync(
        &timeline,
        PhonemeFormat::Festival,
        "english",
        &context,
        LipSyncOptions::default(),
        &mut Vec::new(),
    )
    .unwrap();
    assert_eq!(lips.duration(), 60.0);
    // The last syllables still land where the file puts them.
    for &(start, end, symbol) in last.iter().rev().take(8) {
        let mut state = FaceState::new();
        lips.add_weights(0.5 * (start + end), &mut state);
        let viseme = match symbol {
            "m" => "p_b_m",
            "aa" => "A",
            "s" => "s_z",
            _ => "I",
        };
        let w = state.weight(viseme);
        assert!(
            state.weights().all(|(n, x)| n == viseme || x < w),
            "{symbol} at {start:.3}: {state:?}"
        );
    }
}

#[test]
fn unknown_phonemes_play_rest_and_are_reported_once() {
    let (_, context) = builtin_context();
    let timeline = read_phonemes(
        "#\n0.1 100 aa\n0.2 100 xx\n0.3 100 xx\n0.35 100 aa\n0.4 100 xx\n",
        "x.segs",
        PhonemeFormat::Festival,
    )
    .unwrap();
    let mut notices = Vec::new();
    let lips = lipsync(
        &timeline,
        PhonemeFormat::Festival,
        "english",
        &context,
        LipSyncOptions::default(),
        &mut notices,
    )
    .unwrap();
    assert_eq!(
        notices,
        ["phoneme `xx` is not in the english/festival table; it plays Rest"]
    );
    let mut state = FaceState::new();
    lips.add_weights(0.2, &mut state);
    assert!(state.weight("A") < 0.1, "{state:?}");
    let err = lipsync(
        &timeline,
        PhonemeFormat::Festival,
        "klingon",
        &context,
        LipSyncOptions::default(),
        &mut notices,
    )
    .unwrap_err();
    assert_eq!(
        err.to_string(),
        "the face has no phoneme map for language `klingon`; its languages: english, italian"
    );
}

#[test]
fn an_anim_script_plays_expressions_blinks_head_and_speech() {
    let (_, context) = builtin_context();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("hello.segs"), HELLO_SEGS).unwrap();
    let script = dir.path().join("hello.anim");
    std::fs::write(
        &script,
        "Viseme hello.segs 2320 english\nExpression joy 0 2000 0.8\nEyes look 500 900 1 look_left\n\
         Head pointing 0 1000 1 10 0 0\nExpression Smirk 0 100 1\nBlinkEyes 100\n",
    )
    .unwrap();
    let mut timeline = anim_timeline(&script, &context, LipSyncOptions::default()).unwrap();
    assert_eq!(timeline.duration(), 2.32);
    assert_eq!(
        timeline.notices(),
        [format!(
            "{}:5: the face has no morph target `Smirk`; it plays nothing",
            script.display()
        )]
    );
    let at = |timeline: &mut dyn AnimationSource, t| sample(timeline, t);
    assert_eq!(
        at(&mut timeline, 1.0).weight("joy"),
        0.8,
        "joy held at its intensity"
    );
    assert_eq!(
        at(&mut timeline, 0.0).weight("joy"),
        0.0,
        "ramps in from rest"
    );
    assert_eq!(at(&mut timeline, 0.7).weight("look_left"), 1.0);
    let yaw = at(&mut timeline, 0.5).faps.get(fap(49)).unwrap();
    assert!(
        (yaw - 10f32.to_radians() / 1e-5).abs() < 1.0,
        "head yaw {yaw}"
    );
    // BlinkEyes 100: the first blink starts at 1.5 s and is closed 50 ms later.
    assert_eq!(at(&mut timeline, 1.55).weight("blink"), 1.0);
    // `ay` (0.5997–0.7636 s) is viseme A.
    assert!(at(&mut timeline, 0.68).weight("A") > 0.5);
}

#[test]
fn a_fap_file_and_the_dynamic_idle_plugin_play_layered() {
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let (_, context) = builtin_context();
    let mut registry = Registry::with_builtins();
    registry
        .load_library(library("xface_example_idle"))
        .unwrap();
    let idle = registry.source("idle").unwrap();
    let mut layers = Layered::new();
    let sequence = FapSequence::read_file(&joy).unwrap();
    layers.push(
        Box::new(FapFileSource::new(sequence.clone(), Sampling::Hold)),
        LayerMode::Set,
    );
    layers.push(
        idle.factory
            .create(Some("(seed: 7, blink_interval: (1.0, 1.5))"), &context)
            .unwrap(),
        LayerMode::Add,
    );
    assert_eq!(layers.timing().duration, Some(sequence.header.duration()));
    let face = head(None);
    let mut peaks = 0;
    for k in 0..sequence.frames.len() {
        let t = k as f64 / 25.0;
        let state = sample(&mut layers, t);
        let file = &sequence.frames[k];
        // The file's mouth is untouched by the idle layer; the head sways on top of it.
        assert_eq!(state.faps.get(fap(3)), file.get(fap(3)));
        let sway = state.faps.value_or_zero(fap(50)) - file.value_or_zero(fap(50));
        assert!(sway.abs() < 1.5f32.to_radians() / 1e-5 + 1.0, "sway {sway}");
        let blink = state.weight("blink");
        if blink > 0.5 {
            peaks += 1;
            // The blink (a modifier) claims the lid by its weight, over whatever joy says.
            let lid = face.state_faps(&state).get(fap(19)).unwrap();
            let expected = file.value_or_zero(fap(19)) * (1.0 - blink) + 1024.0 * blink;
            assert!(
                (lid - expected).abs() < 0.01,
                "lid {lid}, expected {expected}"
            );
        }
    }
    assert!(peaks >= 1, "blinks every 1–1.5 s show in 4.3 s");
    // Deterministic: the same seed gives the same face.
    let mut again = idle
        .factory
        .create(Some("(seed: 7, blink_interval: (1.0, 1.5))"), &context)
        .unwrap();
    let mut first = idle
        .factory
        .create(Some("(seed: 7, blink_interval: (1.0, 1.5))"), &context)
        .unwrap();
    for t in [3.0, 0.5, 2.25] {
        assert_eq!(sample(first.as_mut(), t), sample(again.as_mut(), t));
    }
    let err = idle
        .factory
        .create(Some("(sed: 7)"), &context)
        .err()
        .unwrap();
    assert!(err.to_string().starts_with("params: "), "{err}");
}

#[test]
fn xface_say_speaks_with_festival_and_the_mouth_opens_on_vowels() {
    if Command::new("festival").arg("--version").output().is_err() {
        skip("Festival is not installed (apt-get install festival; CI installs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let stem = dir.path().join("hello");
    let output = Command::new(xface_binary())
        .args(["say", "Hello, I am a talking head.", "-o"])
        .arg(&stem)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{}{stdout}",
        String::from_utf8_lossy(&output.stderr)
    );
    let audio = xface_host::animation::tts::wav_seconds(&stem.with_extension("wav")).unwrap();
    let sequence = FapSequence::read_file(&stem.with_extension("fap")).unwrap();
    let animation = sequence.header.duration();
    assert!(
        (animation - audio).abs() <= 1.0 / 25.0,
        "animation {animation} s, audio {audio} s"
    );
    let segs = std::fs::read_to_string(stem.with_extension("segs")).unwrap();
    let timeline = read_phonemes(&segs, "hello.segs", PhonemeFormat::Festival).unwrap();
    let jaw_at = |t: f64| {
        let k = ((t * 25.0).round() as usize).min(sequence.frames.len() - 1);
        sequence.frames[k].value_or_zero(fap(3))
    };
    let (mut vowels, mut pauses) = (Vec::new(), Vec::new());
    for p in &timeline.phonemes {
        let jaw = jaw_at(0.5 * (p.start + p.end));
        match p.symbol.as_str() {
            "aa" | "ae" | "ah" | "ao" | "aw" | "ay" | "eh" | "ow" => vowels.push(jaw),
            "pau" => pauses.push(jaw),
            _ => {}
        }
    }
    assert!(vowels.len() >= 3, "{vowels:?}");
    let closed = pauses.iter().copied().fold(0.0f32, f32::max);
    assert!(closed < 20.0, "pauses leave the mouth shut: {pauses:?}");
    assert!(
        vowels.iter().all(|&j| j > 100.0),
        "the jaw opens on every open vowel: {vowels:?}"
    );
    assert!(stdout.contains("text to first frame"), "{stdout}");
}

#[test]
fn say_refuses_empty_text_and_reports_a_failing_tts_command() {
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        let output = Command::new(xface_binary())
            .current_dir(dir.path())
            .args(args)
            .output()
            .unwrap();
        (
            output.status.code(),
            String::from_utf8_lossy(&output.stderr).into_owned(),
        )
    };
    let (code, stderr) = run(&["say", "   "]);
    assert_eq!(
        (code, stderr.trim()),
        (Some(2), "error: nothing to say: the text is empty")
    );
    let (code, stderr) = run(&["say", "hi", "--tts-command", "exit 7"]);
    assert_eq!(code, Some(2));
    assert_eq!(
        stderr.trim(),
        "error: the TTS command `exit 7` failed (exit status: 7): it printed nothing on stderr"
    );
    assert!(
        !dir.path().join("say.fap").exists(),
        "nothing written on failure"
    );
    std::fs::write(dir.path().join("say.segs"), "mine").unwrap();
    let (code, stderr) = run(&["say", "hi"]);
    assert_eq!(
        (code, stderr.trim()),
        (
            Some(2),
            "error: say.segs already exists; pass --force to replace it"
        )
    );
    assert_eq!(
        std::fs::read_to_string(dir.path().join("say.segs")).unwrap(),
        "mine"
    );
}

#[test]
fn an_arkit_take_drives_the_makehuman_blendshapes() {
    let Some(jaw_open) = shared_file("data/meshes/makehuman-head/anny_head_24_jawOpen.obj") else {
        return;
    };
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman-head.face.ron");
    let file = ConfigFile::read(&config).unwrap();
    let (check, face) =
        xface_host::face::load_face(&file, &Registry::with_builtins(), &Default::default());
    let face = face.unwrap_or_else(|| panic!("{:#?}", check.problems));
    let dir = tempfile::tempdir().unwrap();
    let take = dir.path().join("take.csv");
    std::fs::write(&take, "Timecode,BlendShapeCount,JawOpen,EyeBlinkLeft\n00:00:00:00.0,2,0.0,0.0\n00:00:01:00.0,2,1.0,1.0\n").unwrap();
    let context = context_of(&file.config);
    let params = format!("(file: {:?})", take.display().to_string());
    let mut source = Registry::with_builtins()
        .source("arkit")
        .unwrap()
        .factory
        .create(Some(&params), &context)
        .unwrap();
    assert_eq!(source.timing().duration, Some(1.0));
    let state = sample(source.as_mut(), 1.0);
    let mut pose = face.rest_pose();
    face.deform_state(&state, &mut pose);
    let target = xface_host::mesh::load_obj(&jaw_open).unwrap().mesh;
    let blink = xface_host::mesh::load_obj(
        &shared_file("data/meshes/makehuman-head/anny_head_08_eyeBlinkLeft.obj").unwrap(),
    )
    .unwrap()
    .mesh;
    let rest = &face.meshes[0].positions;
    let offset = |target: &[[f32; 3]], v: usize| -> [f32; 3] {
        [0, 1, 2].map(|k| target[v][k] - rest[v][k])
    };
    let mut worst = 0.0f32;
    for (v, (r, p)) in rest.iter().zip(&pose.positions).enumerate() {
        let (jaw, lid) = (offset(&target.positions, v), offset(&blink.positions, v));
        // Where both move a vertex the blink (a modifier, fully on) takes over; elsewhere
        // they add.
        let jaw = if lid != [0.0; 3] { [0.0; 3] } else { jaw };
        for k in 0..3 {
            worst = worst.max((p[k] - (r[k] + jaw[k] + lid[k])).abs());
        }
    }
    assert!(
        worst < 1e-5,
        "the take at 1 s is rest + jawOpen + eyeBlinkLeft (the blink over the jaw where both move): off by {worst}"
    );
}

#[test]
fn plugins_list_shows_the_built_in_and_dynamic_sources() {
    let idle = library("xface_example_idle");
    let output = Command::new(xface_binary())
        .arg("--plugin")
        .arg(idle)
        .args(["plugins", "list"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{stdout}");
    assert!(stdout.contains("\n5 animation sources\n"), "{stdout}");
    for builtin in ["fap", "anim", "phonemes", "arkit"] {
        assert!(
            stdout.contains(&format!(
                "\n{builtin} {} (built-in)\n",
                env!("CARGO_PKG_VERSION")
            )),
            "{stdout}"
        );
    }
    assert!(
        stdout.contains(&format!("\nidle 0.1.0 ({})\n", idle.display())),
        "{stdout}"
    );
    assert!(
        stdout.contains("  - seed = 1: the random seed\n"),
        "{stdout}"
    );
}

#[test]
fn a_fap_stream_on_stdin_bakes_to_the_same_frames() {
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("copy.fap");
    let output = Command::new(xface_binary())
        .args(["bake", "--fap", "-", "-o"])
        .arg(&out)
        .stdin(std::fs::File::open(&joy).unwrap())
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let (a, b) = (
        FapSequence::read_file(&joy).unwrap(),
        FapSequence::read_file(&out).unwrap(),
    );
    assert_eq!(
        a.frames, b.frames,
        "the stream plays every frame of the file"
    );
    assert_eq!(a.header.fps, b.header.fps);
}

#[test]
fn a_malformed_anim_line_stops_the_command_at_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("bad.anim");
    std::fs::write(&script, "Expression joy 0 1000 1\nBlinkEyes often\n").unwrap();
    let output = Command::new(xface_binary())
        .args(["deform", "--anim"])
        .arg(&script)
        .args(["--time", "0.5", "-o"])
        .arg(dir.path().join("x.obj"))
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&output.stderr).trim(),
        format!(
            "error: {}:2:11: expected a blink period in ms, from 0 to 3600000 (limits::MAX_SCRIPT_SECONDS), found `often`",
            script.display()
        )
    );
    assert!(!dir.path().join("x.obj").exists());
}
