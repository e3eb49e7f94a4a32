//! Hostile input: each class of input that once crashed, hung or exhausted the host, with its
//! exact input, now a clean error (or correct output); for the server, a well-formed client
//! is served right after.

use std::io::{Read, Write};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};

use xface_host::animation::sampling::{Timing, TimingError};
use xface_host::animation::speech::anim_timeline;
use xface_host::compare::{CompareError, Contender, compare, load_contenders};
use xface_host::config::ConfigFile;
use xface_host::face::{LoadOptions, load_face};
use xface_host::formats::fap::{FapReader, FapSequence};
use xface_host::formats::fdp::read_fdp;
use xface_host::formats::smil::read_smil;
use xface_host::mesh::parse_obj;
use xface_host::net::client::Outgoing;
use xface_host::net::protocol::{Frame, Framer, Status, TaskName};
use xface_host::net::server::ServerEvent;
use xface_host::play::playback::FrameError;
use xface_host::plugins::{Origin, Registry};
use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, FaceState, FapId, PluginInfo, Region, SourceContext,
    Vec3,
};
use xface_tests::{workspace, write_wav, xface};

use crate::server_support::{connect, hello, raw, run, served, spawn, task_text, wait_for};

fn fap_header(count: &str) -> String {
    let mask: Vec<&str> = (0..68).map(|i| if i == 2 { "1" } else { "0" }).collect();
    format!("2.1 hostile 25 {count}\n{}\n0 100\n", mask.join(" "))
}

#[test]
fn a_fap_header_announcing_four_billion_frames_is_refused() {
    let text = fap_header("4294967295");
    let err = FapReader::new(text.as_bytes(), "huge.fap")
        .err()
        .unwrap()
        .to_string();
    assert_eq!(
        err,
        "huge.fap:1:16: expected a frame count from 0 to 1000000 (limits::MAX_FAP_FRAMES), found `4294967295`"
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("huge.fap"), &text).unwrap();
    let (ok, _, err) = xface(
        &["deform", "--fap", "huge.fap", "--frame", "0", "-o", "x.obj"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        err.contains("expected a frame count from 0 to 1000000"),
        "{err}"
    );
    let fine = FapSequence::read(FapReader::new(fap_header("1").as_bytes(), "ok.fap").unwrap());
    assert_eq!(fine.unwrap().frames.len(), 1);
}

#[test]
fn time_values_at_the_edges_are_refused_where_they_enter() {
    let dir = tempfile::tempdir().unwrap();
    let text = fap_header("1").replacen(" 25 ", " 1e-300 ", 1);
    std::fs::write(dir.path().join("slow.fap"), text).unwrap();
    let err = FapReader::new(
        std::fs::read(dir.path().join("slow.fap"))
            .unwrap()
            .as_slice(),
        "slow.fap",
    )
    .err()
    .unwrap()
    .to_string();
    assert_eq!(
        err,
        "slow.fap:1:13: expected a frame rate from 0.01 to 1000 frames per second, found `1e-300`"
    );
    assert_eq!(
        Timing::new(1e-310, 1.0),
        Err(TimingError::FrameRate(1e-310))
    );
    let hello = workspace().join("configs/examples/hello.fap");
    let (ok, _, err) = xface(
        &[
            "deform",
            "--fap",
            hello.to_str().unwrap(),
            "--fps",
            "1e-310",
            "--all-frames",
            "frames",
        ],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        err.contains("the frame rate must be from 0.01 to 1000 frames per second"),
        "{err}"
    );
    assert!(!dir.path().join("frames").exists(), "nothing written");
    // A still at a time that is not a number, or past the end, was the rest face, exit 0.
    for time in ["nan", "1e300", "-1"] {
        let (ok, _, err) = xface(
            &[
                "deform",
                "--fap",
                hello.to_str().unwrap(),
                &format!("--time={time}"),
                "-o",
                "still.obj",
            ],
            dir.path(),
        )
        .parts();
        assert!(!ok, "--time {time}");
        assert!(
            err.contains("s is not in the animation: it runs from 0 to 4 s"),
            "{err}"
        );
    }
    assert!(!dir.path().join("still.obj").exists(), "nothing written");
}

#[test]
fn scripts_that_run_for_ever_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let anim = dir.path().join("long.anim");
    std::fs::write(
        &anim,
        "Head pointing 0 1000000000000000 1 10 0 0\nBlinkEyes 5000\n",
    )
    .unwrap();
    let err = anim_timeline(&anim, &SourceContext::default(), Default::default())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.ends_with(":1:17: expected an end time in ms, from 0 to 3600000 (limits::MAX_SCRIPT_SECONDS), found `1000000000000000`"),
        "{err}"
    );
    let smil = r#"<par><action begin="0s" dur="1000000000000s" action-type="look"/></par>"#;
    let err = read_smil(smil, "long.smil").err().unwrap().to_string();
    assert_eq!(
        err,
        "long.smil:1:6: expected in `dur` a time of at most 3600 s (limits::MAX_SCRIPT_SECONDS), found `1000000000000s`"
    );
}

#[test]
fn nesting_without_end_is_an_error_not_a_stack_overflow() {
    let deep = "<par>".repeat(200_000) + &"</par>".repeat(200_000);
    let err = read_smil(&deep, "deep.smil").err().unwrap().to_string();
    assert!(
        err.starts_with("deep.smil:1:641: expected elements nested at most 128 deep (limits::MAX_NESTING), found <par> at depth 129"),
        "{err}"
    );
    let ron = "[".repeat(200_000);
    let err = ConfigFile::parse(ron, Path::new("deep.face.ron"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(
            "deep.face.ron:1:129: expected values nested at most 128 deep (limits::MAX_NESTING)"
        ),
        "{err}"
    );
    let fdp = "<xfdp>".to_owned() + &"<fdp>".repeat(200_000);
    assert!(read_fdp(&fdp, "deep.fdp").is_err());
}

#[test]
fn xml_entities_are_refused() {
    let mut text =
        String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE xfdp [\n<!ENTITY a \"aaaaaaaaaa\">\n");
    for level in 0..20 {
        text.push_str(&format!("<!ENTITY e{level} \"{}\">\n", "&a;".repeat(50)));
    }
    text.push_str("]>\n<xfdp><head/></xfdp>\n");
    let started = Instant::now();
    let err = read_fdp(&text, "bomb.fdp").unwrap_err().to_string();
    assert_eq!(
        err,
        "bomb.fdp:3:1: expected no entity declarations (an .fdp needs none), found <!ENTITY"
    );
    assert!(started.elapsed() < Duration::from_secs(5));
}

#[test]
fn non_finite_and_far_vertices_are_refused_with_their_line() {
    let obj = "v 0 0 0\nv 0 1 0 1e-40\nv 1 0 0\nf 1 2 3\n";
    let err = parse_obj(obj, "w.obj", Path::new("."))
        .err()
        .unwrap()
        .to_string();
    assert_eq!(
        err,
        "w.obj:2:9: expected a vertex within 1e6 of the origin on every axis (limits::MAX_COORDINATE), found 0 1 0 1e-40 = (0, inf, 0)"
    );
    let obj = "v 0 0 0\nv 1e20 1 0\nv 1 0 0\nf 1 2 3\n";
    let err = parse_obj(obj, "far.obj", Path::new("."))
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.starts_with("far.obj:2:3: expected a vertex within 1e6"),
        "{err}"
    );
}

/// A nonlinear deformer that moves its first vertex to NaN when anything moves, and panics
/// when asked to move far.
struct Broken;

struct BrokenBound(usize);

impl Deformer for Broken {
    fn info(&self) -> PluginInfo {
        PluginInfo::new("broken", "0.0.1", "NaN and panics, for tests")
    }

    fn bind(
        &self,
        region: &Region,
        _: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        Ok(Box::new(BrokenBound(region.vertices.len())))
    }
}

impl BoundDeformer for BrokenBound {
    fn apply(&self, controls: &[Vec3], out: &mut [Vec3]) -> Result<(), DeformerError> {
        out.iter_mut().for_each(|o| *o = [0.0; 3]);
        let largest = controls
            .iter()
            .flatten()
            .fold(0.0f32, |m, c| m.max(c.abs()));
        assert!(largest < 1000.0, "asked to move {largest}");
        if largest > 0.0 && self.0 > 0 {
            out[0] = [f32::NAN, 0.0, 0.0];
        }
        Ok(())
    }
}

pub(crate) fn registry_with_broken() -> Registry {
    let mut registry = Registry::with_builtins();
    registry
        .register_deformer(Arc::new(Broken), Origin::BuiltIn)
        .unwrap();
    registry
}

/// The grid face with every region under `broken`.
fn broken_grid() -> xface_host::face::Face {
    let grid = workspace().join("configs/examples/grid.face.ron");
    let file = ConfigFile::read(&grid).unwrap();
    let options = LoadOptions {
        deformer: Some(xface_host::config::DeformerChoice::new("broken", None).unwrap()),
        ..LoadOptions::default()
    };
    let (check, face) = load_face(&file, &registry_with_broken(), &options);
    face.unwrap_or_else(|| panic!("{:?}", check.problems))
}

#[test]
fn a_deformers_nan_is_caught_naming_the_deformer_and_the_vertex() {
    let face = broken_grid();
    let mut frame = xface_plugin_api::FapFrame::new();
    frame.set(xface_plugin_api::FapId::new(3).unwrap(), 100.0);
    let mut pose = face.rest_pose();
    face.deform(&frame, &mut pose);
    let (region, error) = &pose.failures[0];
    assert!(!region.is_empty());
    assert!(
        error
            .to_string()
            .starts_with("deformer failed: deformer `broken` moved face vertex "),
        "{error}"
    );
    assert!(
        pose.positions.iter().flatten().all(|c| c.is_finite()),
        "left at rest"
    );
}

#[test]
fn a_comparison_stops_at_the_frame_a_contenders_deformer_fails_on() {
    let grid = workspace().join("configs/examples/grid.face.ron");
    let file = ConfigFile::read(&grid).unwrap();
    let registry = registry_with_broken();
    let contenders = ["raised-cosine", "broken"].map(|name| Contender {
        label: name.to_owned(),
        choice: xface_host::config::DeformerChoice::new(name, None).unwrap(),
    });
    let loaded = load_contenders(&file, &registry, &contenders, None).unwrap();
    // Frames 0 and 1 at rest (nothing moves, nothing fails), frame 2 opens the jaw.
    let mut states = vec![FaceState::new(); 4];
    for state in &mut states[2..] {
        state.faps.set(FapId::new(3).unwrap(), 100.0);
    }
    let error = match compare(loaded, &registry, &states, 25.0, 0, &|| {}) {
        Err(error) => error,
        Ok(_) => panic!("a NaN measured as if the region stood at rest"),
    };
    assert!(
        matches!(
            &error,
            CompareError::Frame { label, error: FrameError::Deformer { frame: 2, .. } }
                if label == "broken"
        ),
        "{error:?}"
    );
    let message = error.to_string();
    assert!(
        message.starts_with("deformer `broken`: frame 2: region `")
            && message.contains(
                "` could not be deformed: deformer failed: deformer `broken` moved face vertex "
            ),
        "{message}"
    );
}

#[test]
fn bind_cost_is_bounded() {
    let grid = workspace().join("configs/examples/grid.face.ron");
    let file = ConfigFile::read(&grid).unwrap();
    let options = |name: &str, params: &str| LoadOptions {
        deformer: Some(xface_host::config::DeformerChoice::new(name, Some(params)).unwrap()),
        ..LoadOptions::default()
    };
    let started = Instant::now();
    let (check, face) = load_face(
        &file,
        &Registry::with_builtins(),
        &options("ffd", "(lattice: (20, 20, 20))"),
    );
    assert!(face.is_none());
    let problem = check.problems[0].to_string();
    assert!(
        problem
            .contains("param `lattice`: (20, 20, 20) has 6859 movable control points; at most 512"),
        "{problem}"
    );
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "refused before solving"
    );
}

// The server.

#[test]
fn a_panicking_deformer_fails_its_task_and_the_player_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let grid = workspace().join("configs/examples/grid.face.ron");
    let server = spawn(dir.path(), registry_with_broken(), |c| c.face = Some(grid));
    let mut client = connect(&server);
    let set = Outgoing::plain(TaskName::SetDeformer, vec!["broken".into(), String::new()]);
    assert_eq!(run(&mut client, &set).last(), Some(&Status::Finished));
    // open_jaw of a million moves the chin far enough to make `broken` panic.
    let fap = fap_header("1").replace("0 100", "0 1000000");
    // The upload makes its first frame at once (the face holds it), so the upload fails, and
    // so does playing what it loaded.
    let upload = Outgoing::plain(TaskName::UploadFap, vec![fap]);
    assert_eq!(run(&mut client, &upload).last(), Some(&Status::Error));
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.starts_with("the player failed (asked to move")),
    );
    let play = Outgoing::plain(TaskName::ResumePlayback, vec![]);
    assert_eq!(run(&mut client, &play).last(), Some(&Status::Error));
    let back = Outgoing::plain(TaskName::SetDeformer, vec!["config".into(), String::new()]);
    assert_eq!(run(&mut client, &back).last(), Some(&Status::Finished));
    served(&server);
}

#[test]
fn owner_zero_tasks_run_as_the_connections_own() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut socket = raw(&server);
    let fap = std::fs::read_to_string(workspace().join("configs/examples/hello.fap")).unwrap();
    socket
        .write_all(&task_text("UPLOAD_FAP", 0, 0, &[&fap]))
        .unwrap();
    socket
        .write_all(&task_text("RESUME_PLAYBACK", 0, 0, &[]))
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut finished = 0;
    while finished < 2 && Instant::now() < deadline {
        if let Ok(event) = server.events().recv_timeout(Duration::from_secs(1))
            && matches!(event, ServerEvent::TaskFinished { .. })
        {
            finished += 1;
        }
    }
    assert_eq!(finished, 2, "both owner-0 tasks ran");
    drop(socket);
    served(&server);
}

#[test]
fn queues_are_bounded_and_a_full_queue_says_error() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |c| {
        c.fast = false;
        c.max_queued_tasks = 8;
    });
    let mut client = connect(&server);
    assert_eq!(run(&mut client, &hello()).last(), Some(&Status::Finished));
    // A playback of 4 s in real time, then more frame steps than the queue takes.
    let mut socket = raw(&server);
    let mut greeting = [0u8; 256];
    let _ = socket.read(&mut greeting).unwrap();
    socket
        .write_all(&task_text("RESUME_PLAYBACK", 2, 1, &[]))
        .unwrap();
    for id in 2..40 {
        socket
            .write_all(&task_text("ADVANCE_FRAME", 2, id, &[]))
            .unwrap();
    }
    let mut seen = String::new();
    let mut chunk = [0u8; 4096];
    while seen.matches("status=\"7\"").count() < 31 {
        let n = socket.read(&mut chunk).unwrap();
        assert!(n > 0);
        seen.push_str(&String::from_utf8_lossy(&chunk[..n]));
    }
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("tasks wait already (the limit is 8)")),
    );
    let stop = Outgoing::plain(TaskName::StopPlayback, vec![]);
    assert_eq!(run(&mut client, &stop).last(), Some(&Status::Finished));
    drop(socket);
    served(&server);
}

#[test]
fn a_client_that_trickles_a_message_is_closed_at_the_deadline() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |c| {
        c.message_deadline = Duration::from_secs(2);
    });
    let mut socket = raw(&server);
    let started = Instant::now();
    let mut closed = false;
    for byte in b"<task name=\"STOP_PLAYBACK\" ownerId=\"1\" taskId=\"1\">" {
        if socket.write_all(&[*byte]).is_err() {
            closed = true;
            break;
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    let mut rest = Vec::new();
    let _ = socket.read_to_end(&mut rest);
    assert!(closed || started.elapsed() < Duration::from_secs(15));
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::Disconnected { reason: Some(r), .. } if r.contains("a message not finished within 2 s")),
    );
    served(&server);
}

#[test]
fn the_framer_is_linear_on_a_trickled_message() {
    let mut framer = Framer::new(8 * 1024 * 1024);
    let started = Instant::now();
    for _ in 0..4 * 1024 * 1024 {
        framer.push(b"a");
        assert_eq!(framer.next_frame(), None);
    }
    framer.push(b"\0");
    assert_eq!(
        framer.next_frame(),
        Some(Frame::Message("a".repeat(4 * 1024 * 1024)))
    );
    // Linear: millions of one-byte pushes in well under a minute even unoptimised.
    assert!(started.elapsed() < Duration::from_secs(60));
}

#[test]
fn files_an_anim_names_are_confined_too() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut client = connect(&server);
    for outside in ["/dev/zero", "/etc/passwd"] {
        let script = format!("Viseme {outside} 1000 english\n");
        let upload = Outgoing::plain(TaskName::UploadAnim, vec![script]);
        assert_eq!(run(&mut client, &upload).last(), Some(&Status::Error));
    }
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("is outside the folders this server may read")),
    );
    served(&server);
}

#[test]
fn uploads_are_per_client_and_within_a_quota() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |c| {
        c.upload_quota = 4096;
    });
    let (mut first, mut second) = (connect(&server), connect(&server));
    let pho = |text: &str| {
        Outgoing::plain(
            TaskName::UploadPho,
            vec![text.to_owned(), "english".into(), "same.pho".into()],
        )
    };
    assert_eq!(
        run(&mut first, &pho("_ 0.5\n")).last(),
        Some(&Status::Finished)
    );
    assert_eq!(
        run(&mut second, &pho("_ 0.7\n")).last(),
        Some(&Status::Finished)
    );
    let uploads = dir.path().join("uploads");
    let read = |client: u64| {
        std::fs::read_to_string(uploads.join(format!("client-{client}/same.pho"))).unwrap()
    };
    assert_eq!(
        (read(first.owner()), read(second.owner())),
        ("_ 0.5\n".into(), "_ 0.7\n".into())
    );
    let big = format!("_ 0.5\n{}", "# padding\n".repeat(500));
    assert_eq!(run(&mut first, &pho(&big)).last(), Some(&Status::Error));
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::TaskFailed { error, .. } if error.contains("its quota is 4096")),
    );
    served(&server);
}

#[test]
fn a_costly_deformer_is_refused_before_it_blocks_the_player() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let mut client = connect(&server);
    let started = Instant::now();
    let set = Outgoing::plain(
        TaskName::SetDeformer,
        vec!["ffd".into(), "(lattice: (20, 20, 20))".into()],
    );
    assert_eq!(run(&mut client, &set).last(), Some(&Status::Error));
    assert!(started.elapsed() < Duration::from_secs(10));
    served(&server);
}

#[test]
fn a_client_that_leaves_takes_its_uploads_but_the_wav_the_player_holds_stays() {
    let dir = tempfile::tempdir().unwrap();
    let server = spawn(dir.path(), Registry::with_builtins(), |_| {});
    let wav = dir.path().join("tone.wav");
    write_wav(&wav, 0.1);

    let mut leaver = connect(&server);
    let pho = Outgoing::plain(
        TaskName::UploadPho,
        vec!["_ 0.5\n".into(), "english".into(), "mine.pho".into()],
    );
    assert_eq!(run(&mut leaver, &pho).last(), Some(&Status::Finished));
    let upload = Outgoing::upload(TaskName::UploadWav, &wav, &[]).unwrap();
    assert_eq!(run(&mut leaver, &upload).last(), Some(&Status::Finished));
    let uploads = dir.path().join("uploads");
    let folder = uploads.join(format!("client-{}", leaver.owner()));
    assert!(folder.join("mine.pho").exists() && folder.join("tone.wav").exists());
    drop(leaver);

    let deadline = Instant::now() + Duration::from_secs(30);
    while folder.exists() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(!folder.exists(), "{} is still there", folder.display());
    let kept = hound::WavReader::open(uploads.join("soundtrack.wav")).unwrap();
    assert_eq!(kept.duration(), 1600);
    served(&server);
}

#[test]
fn weights_and_fap_values_past_the_float_range_are_caught_and_left_at_rest() {
    let grid = workspace().join("configs/examples/grid.face.ron");
    let text = std::fs::read_to_string(&grid).unwrap().replacen(
        "Influence(fap: 3, weight: 0.5)",
        "Influence(fap: 3, weight: 1e38)",
        1,
    );
    let file = ConfigFile::parse(text, &grid).unwrap();
    let (check, face) = load_face(&file, &Registry::with_builtins(), &LoadOptions::default());
    let face = face.unwrap_or_else(|| panic!("{:?}", check.problems));
    let mut frame = xface_plugin_api::FapFrame::new();
    frame.set(xface_plugin_api::FapId::new(3).unwrap(), 1000.0);
    let mut pose = face.rest_pose();
    face.deform(&frame, &mut pose);
    let (region, error) = &pose.failures[0];
    assert_eq!(region, "jaw");
    let error = error.to_string();
    assert!(
        error.starts_with("deformer failed: deformer `raised-cosine` moved face vertex ")
            && error.ends_with("(FAP values times weights past the range of 32-bit floats)"),
        "{error}"
    );
    assert!(pose.positions.iter().flatten().all(|c| c.is_finite()));
    // A sane frame after it deforms cleanly.
    frame.set(xface_plugin_api::FapId::new(3).unwrap(), 0.0);
    face.deform(&frame, &mut pose);
    assert!(pose.failures.is_empty());
}

#[test]
fn a_render_stops_with_the_frame_a_deformer_fails_on() {
    if !crate::render::has_adapter() {
        xface_tests::skip("no graphics adapter: the failing-deformer render test");
        return;
    }
    use xface_host::animation::fap_stream::{FapFileSource, Sampling};
    use xface_host::animation::sampling::Sampler;
    use xface_host::play::playback::Playback;
    use xface_host::render::View;
    use xface_host::render::video::{self, VideoOptions, VideoOutput};
    let face = broken_grid();
    // `broken` gives NaN once open_jaw is set: frame 0 is that frame.
    let sequence =
        FapSequence::read(FapReader::new(fap_header("1").as_bytes(), "t.fap").unwrap()).unwrap();
    let source = FapFileSource::new(sequence, Sampling::Hold);
    let mut playback = Playback::new(
        face,
        Sampler::new(Box::new(source), Timing::new(25.0, 0.04).unwrap()),
    );
    let dir = tempfile::tempdir().unwrap();
    let view = View {
        width: 32,
        height: 32,
        ..View::default()
    };
    for name in ["x.png", "frames"] {
        let output = VideoOutput::of(&dir.path().join(name));
        let err = video::write(
            &mut playback,
            view,
            &output,
            VideoOptions::default(),
            &mut (),
        )
        .err()
        .unwrap_or_else(|| panic!("{name}: a render with a failing deformer succeeded"))
        .to_string();
        assert!(
            err.starts_with("frame 0: region `")
                && err.contains("deformer `broken` moved face vertex"),
            "{name}: {err}"
        );
    }
    assert!(!dir.path().join("x.png").exists());
}
