//! Files and clients of other projects (issue 29), from fixtures written here from each
//! dialect's description (`tests/data/dialects/`): Greta's and SEMAINE's FAP files, phoneme
//! files in seconds, MaryXML and Furhat JSON, Live Link Face takes that lose the face and turn
//! the head and eyes, MediaPipe's blendshape CSV, and a client that drives the server as HMI's
//! `XfaceInterface` does.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use xface_host::animation::arkit::ArkitSource;
use xface_host::animation::fap_stream::{FapFileSource, Sampling};
use xface_host::animation::speech::{FormatChoice, read_phoneme_file};
use xface_host::animation::{AnimationSource, FaceState, context_of};
use xface_host::config::ConfigFile;
use xface_host::formats::fap::{FapDialect, FapFormat, FapSequence, FapSummary, FrameNumbers};
use xface_host::formats::phonemes::PhonemeFormat;
use xface_host::mpeg4::angles::fap_of_radians;
use xface_host::net::protocol::{Frame, Framer, Notification, Status};
use xface_host::net::server::ServerEvent;
use xface_host::plugins::Registry;
use xface_tests::xface;

use super::builtin_head::{config_path, head};
use super::render::has_adapter;
use super::server_support::{spawn, wait_for};
use super::sources::{fap, sample};

fn dialect(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/dialects")
        .join(name)
}

#[test]
fn a_greta_java_file_reads_with_its_name_69_entry_masks_and_single_fap1() {
    let sequence = FapSequence::read_file(&dialect("greta-au-interpolation.fap")).unwrap();
    assert_eq!(
        sequence.format,
        FapFormat {
            dialect: FapDialect::GretaJava,
            mask_entries: 69,
            numbering: FrameNumbers::Frames,
        }
    );
    assert_eq!(sequence.header.name, "AU Interpolation_12.fap");
    assert_eq!(
        (sequence.header.fps, sequence.header.frame_count),
        (25.0, 3)
    );
    assert_eq!(sequence.frames.len(), 3);
    assert_eq!(sequence.ignored.single_value_visemes, 3);
    let last = &sequence.frames[2];
    let values: Vec<Option<f32>> = [3, 5, 19, 20, 31, 32, 48]
        .iter()
        .map(|&n| last.get(fap(n)))
        .collect();
    let expected = [400.0, -120.0, 900.0, 900.0, 240.0, 240.0, -4000.0].map(Some);
    assert_eq!(values, expected);
    assert_eq!(
        last.get(fap(1)),
        None,
        "a single-value FAP 1 selects no viseme"
    );
    assert_eq!(last.viseme(), None);
}

#[test]
fn a_greta_file_plays_on_the_default_face() {
    let (ok, stdout, stderr) = xface(
        &[
            "fap",
            "info",
            dialect("greta-au-interpolation.fap").to_str().unwrap(),
        ],
        Path::new("."),
    )
    .parts();
    assert!(ok, "{stderr}");
    assert!(stdout.contains("greta-java (69 mask entries)"), "{stdout}");
    let out = tempfile::tempdir().unwrap();
    let fap = dialect("greta-au-interpolation.fap");
    let (ok, stdout, stderr) = xface(
        &[
            "deform",
            "--fap",
            fap.to_str().unwrap(),
            "--time",
            "0.08",
            "-o",
            "greta.obj",
        ],
        out.path(),
    )
    .parts();
    assert!(ok, "{stdout}{stderr}");
    assert!(
        out.path().join("greta.obj").exists() || std::fs::read_dir(out.path()).unwrap().count() > 0
    );
    assert!(
        stderr
            .contains("FAP 1 written as one value (not a viseme selection) in 3 frame(s): ignored"),
        "{stderr}"
    );
    // The library's view on the procedural head: the frame moves the skin.
    let face = head(None);
    let sequence = FapSequence::read_file(&fap).unwrap();
    let mut source = FapFileSource::new(sequence, Sampling::Hold);
    let state = sample(&mut source, 0.1);
    let mut pose = face.rest_pose();
    face.deform_state(&state, &mut pose);
    let rest = &face.meshes[0].positions;
    let moved = rest
        .iter()
        .zip(&pose.positions)
        .map(|(r, p)| (0..3).map(|k| (p[k] - r[k]).abs()).fold(0.0, f32::max))
        .fold(0.0, f32::max);
    assert!(
        moved > 1e-3,
        "the Greta frame moves the face: at most {moved}"
    );
}

#[test]
fn a_semaine_stream_is_timed_by_its_milliseconds_and_reports_its_gap() {
    let text = std::fs::read_to_string(dialect("semaine-stream.fap")).unwrap();
    let reader =
        xface_host::formats::fap::FapReader::new(text.as_bytes(), "semaine-stream.fap").unwrap();
    let summary = FapSummary::read(reader).unwrap();
    assert_eq!(summary.format.dialect, FapDialect::Semaine);
    assert_eq!(
        summary.format.numbering,
        FrameNumbers::Milliseconds {
            first_ms: 1720,
            period_ms: 40
        }
    );
    assert_eq!(
        summary.header.name, "960",
        "the first line is the stream's label"
    );
    assert_eq!((summary.header.fps, summary.header.frame_count), (25.0, 5));
    assert_eq!(summary.records, 4);
    assert_eq!(
        summary.missing,
        [(2, 2)],
        "1800 ms (frame 2) is not in the stream"
    );
    assert!((summary.header.duration() - 0.2).abs() < 1e-12);
    let sequence = FapSequence::read_file(&dialect("semaine-stream.fap")).unwrap();
    // 1840 ms is frame 3 (0.12 s after the first), 1880 ms frame 4; frame 2 is empty.
    assert_eq!(sequence.frames[3].get(fap(49)), Some(2000.0));
    assert_eq!(sequence.frames[4].get(fap(3)), Some(350.0));
    assert_eq!(
        sequence.frames[2],
        xface_plugin_api::FapFrame::new(),
        "the missing frame sets nothing"
    );
}

#[test]
fn a_seconds_pho_lasts_its_true_length() {
    let file = read_phoneme_file(&dialect("greta-seconds.pho"), FormatChoice::Detected).unwrap();
    assert_eq!(file.format, PhonemeFormat::Seconds);
    assert_eq!(file.timeline.phonemes.len(), 49);
    assert!(
        (file.timeline.duration() - 5.9).abs() < 1e-9,
        "{}",
        file.timeline.duration()
    );
    let (ok, stdout, stderr) = xface(
        &[
            "pho",
            "info",
            dialect("greta-seconds.pho").to_str().unwrap(),
        ],
        Path::new("."),
    )
    .parts();
    assert!(ok, "{stderr}");
    let first = stdout.lines().next().unwrap();
    assert!(
        first.ends_with(
            "greta-seconds.pho: Greta/MARY .pho (durations in seconds) (--pho-format seconds), 49 phonemes, 5.9 s"
        ),
        "{first}"
    );
}

#[test]
fn an_ambiguous_pho_is_refused_with_both_readings_unless_its_format_is_named() {
    let path = dialect("ambiguous.pho");
    let (ok, _, stderr) = xface(&["pho", "info", path.to_str().unwrap()], Path::new(".")).parts();
    assert!(!ok);
    assert!(
        stderr.contains(
            "ambiguous.pho: the times fit Xface .pho (cumulative end times in seconds) (0.500 s of speech) \
             and Greta/MARY .pho (durations in seconds) (1.350 s of speech); \
             name the format (--pho-format xface or seconds)"
        ),
        "{stderr}"
    );
    let (ok, stdout, stderr) = xface(
        &[
            "pho",
            "info",
            "--pho-format",
            "seconds",
            path.to_str().unwrap(),
        ],
        Path::new("."),
    )
    .parts();
    assert!(ok, "{stderr}");
    assert!(
        stdout
            .lines()
            .next()
            .unwrap()
            .ends_with("5 phonemes, 1.35 s"),
        "{stdout}"
    );
    // Where no format can be named, Xface's reading, with a notice.
    let file = read_phoneme_file(&path, FormatChoice::DetectedOrXface).unwrap();
    assert_eq!(file.format, PhonemeFormat::Xface);
    assert!((file.timeline.duration() - 0.5).abs() < 1e-12);
    assert_eq!(file.notices.len(), 1);
    assert!(file.notices[0].ends_with("read as Xface .pho (cumulative end times in seconds)"));
}

#[test]
fn maryxml_and_furhat_files_read_by_their_contents() {
    let mary = read_phoneme_file(&dialect("hello.maryxml"), FormatChoice::Detected).unwrap();
    assert_eq!(mary.format, PhonemeFormat::MaryXml);
    let symbols: Vec<&str> = mary
        .timeline
        .phonemes
        .iter()
        .map(|p| p.symbol.as_str())
        .collect();
    assert_eq!(symbols, ["h", "@", "l", "@U", "_"]);
    assert!((mary.timeline.phonemes[3].end - 0.39).abs() < 1e-12);
    assert!(
        (mary.timeline.duration() - 0.79).abs() < 1e-12,
        "a 400 ms boundary"
    );
    let furhat = read_phoneme_file(&dialect("hello-furhat.pho"), FormatChoice::Detected).unwrap();
    assert_eq!(furhat.format, PhonemeFormat::Furhat);
    let spans: Vec<(&str, f64, f64)> = furhat
        .timeline
        .phonemes
        .iter()
        .map(|p| (p.symbol.as_str(), p.start, p.end))
        .collect();
    assert_eq!(
        spans.len(),
        10,
        "nine phones and the pause between the words"
    );
    assert_eq!(spans[5], ("_", 0.47, 0.62));
    assert_eq!(spans[9], ("d", 0.86, 0.93));
}

fn makehuman_context() -> xface_plugin_api::SourceContext {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman-head.face.ron");
    context_of(&ConfigFile::read(&config).unwrap().config)
}

#[test]
fn a_take_with_20_lost_tracking_rows_plays_with_one_notice() {
    let context = makehuman_context();
    let mut take =
        ArkitSource::read(&dialect("livelink-lost-tracking.csv"), 60.0, &context).unwrap();
    assert!((take.timing().duration.unwrap() - 89.0 / 60.0).abs() < 1e-9);
    let notices = take.notices();
    let lost: Vec<&String> = notices.iter().filter(|n| n.contains("tracked")).collect();
    assert_eq!(lost.len(), 1, "one notice for the lost rows: {notices:?}");
    assert!(
        lost[0].ends_with(
            "livelink-lost-tracking.csv: 20 row(s) without a tracked face (fewer fields than the header) hold the last tracked pose"
        ),
        "{notices:?}"
    );
    // Row 29 is the last tracked before the loss; rows 30–49 hold it.
    let held = sample(&mut take, 40.0 / 60.0);
    assert!(
        (held.weight("jawOpen") - 0.29).abs() < 1e-6,
        "{}",
        held.weight("jawOpen")
    );
    let back = sample(&mut take, 60.0 / 60.0);
    assert!((back.weight("jawOpen") - 0.6).abs() < 1e-6);
}

#[test]
fn a_turned_head_and_eyes_drive_faps_48_to_50_and_23_to_26() {
    let context = makehuman_context();
    let mut take =
        ArkitSource::read(&dialect("livelink-lost-tracking.csv"), 60.0, &context).unwrap();
    let notices = take.notices();
    assert!(
        notices
            .iter()
            .any(|n| n.contains("LeftEyeRoll") && n.contains("MPEG-4 has no eye roll")),
        "{notices:?}"
    );
    let state = sample(&mut take, 10.0 / 60.0);
    let got = |n| state.faps.get(fap(n)).unwrap_or(f32::NAN);
    let near = |a: f32, b: f32| (a - b).abs() < 0.5;
    // Head: yaw 0.05 rad at row 10 (FAP 49), pitch −0.05 rad (FAP 48), no roll (FAP 50).
    assert!(near(got(49), fap_of_radians(0.05)), "{}", got(49));
    assert!(near(got(48), fap_of_radians(-0.05)), "{}", got(48));
    assert!(near(got(50), 0.0));
    // Eyes: yaw 0.2 rad (FAPs 23, 24), pitch −0.1 rad (FAPs 25, 26).
    for (n, radians) in [(23, 0.2), (24, 0.2), (25, -0.1), (26, -0.1)] {
        assert!(near(got(n), fap_of_radians(radians)), "FAP {n}: {}", got(n));
    }
    assert!(
        (fap_of_radians(0.2) - 20_000.0).abs() < 0.01,
        "1e-5 rad per unit"
    );
}

#[test]
fn a_mediapipe_blendshape_csv_is_a_take_too() {
    let context = makehuman_context();
    let mut take =
        ArkitSource::read(&dialect("mediapipe-blendshapes.csv"), 60.0, &context).unwrap();
    assert!((take.timing().duration.unwrap() - 0.133).abs() < 1e-9);
    let state = sample(&mut take, 0.1);
    assert!((state.weight("jawOpen") - 0.6).abs() < 1e-6);
    assert!((state.weight("mouthSmileLeft") - 0.3).abs() < 1e-6);
    assert!(take.notices().iter().all(|n| !n.contains("_neutral")));
}

/// A client as HMI's `XfaceInterface` writes to XfacePlayer: a one-frame FAP file per pose in
/// an `UPLOAD_FAP` (68 mask entries, each followed by a space, no newline before `</param>`),
/// then a `STOP_PLAYBACK` with a `status` attribute, no NUL after either; it reads the
/// handshake and nothing after.
struct HmiClient {
    stream: TcpStream,
    owner: u64,
    next_task: u64,
}

impl HmiClient {
    fn connect(address: std::net::SocketAddr) -> HmiClient {
        let mut stream = TcpStream::connect(address).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(30)))
            .unwrap();
        let mut handshake = Vec::new();
        let mut byte = [0u8; 256];
        while !handshake.ends_with(b"\0\0") {
            let n = stream.read(&mut byte).unwrap();
            assert!(n > 0, "the server closed before its handshake");
            handshake.extend_from_slice(&byte[..n]);
        }
        let text = String::from_utf8_lossy(&handshake);
        let notification = Notification::parse(text.trim_end_matches('\0')).unwrap();
        assert_eq!(notification.name, "CONNECTION_OK");
        HmiClient {
            stream,
            owner: notification.owner,
            next_task: 1,
        }
    }

    fn pose(&mut self, faps: &[(usize, i32)]) {
        let mut text = format!(
            "<task name=\"UPLOAD_FAP\" ownerId=\"{}\" taskId=\"{}\"><param>2.1 C:\\Users\\agent\\exml2fap\\files\\TempFile 25 1\n",
            self.owner, self.next_task
        );
        for n in 1..=68 {
            let set = faps.iter().any(|&(f, _)| f == n);
            text.push_str(if set { "1 " } else { "0 " });
        }
        text.push_str("\n0 ");
        for n in 1..=68 {
            if let Some(&(_, value)) = faps.iter().find(|&&(f, _)| f == n) {
                text.push_str(&format!("{value} "));
            }
        }
        text.push_str("</param></task>");
        let stop = format!(
            "<task name=\"STOP_PLAYBACK\" ownerId=\"{}\" taskId=\"{}\" status=\"0\"></task>",
            self.owner,
            self.next_task + 1
        );
        self.next_task += 2;
        self.stream.write_all(text.as_bytes()).unwrap();
        self.stream.write_all(stop.as_bytes()).unwrap();
    }

    /// What the server said after the handshake, up to the `finished`-th notification of a
    /// finished task (HMI never reads it; the test does).
    fn until_finished(&mut self, finished: usize) -> Vec<Notification> {
        let mut framer = Framer::new(1 << 20);
        let mut seen: Vec<Notification> = Vec::new();
        let mut buffer = [0u8; 4096];
        let done = |seen: &[Notification]| {
            seen.iter().filter(|n| n.status == Status::Finished).count() >= finished
        };
        while !done(&seen) {
            let n = self.stream.read(&mut buffer).unwrap();
            assert!(n > 0, "closed after {seen:?}");
            framer.push(&buffer[..n]);
            while let Some(frame) = framer.next_frame() {
                if let Frame::Message(text) = frame {
                    seen.push(Notification::parse(&text).unwrap());
                }
            }
        }
        seen
    }
}

const HMI_POSES: [&[(usize, i32)]; 3] = [
    &[(3, 300), (48, 0)],
    &[(3, 600), (31, 200), (32, 200)],
    &[(3, 100), (49, 20000), (33, 150)],
];

/// The pose the built-in head makes of one HMI frame.
fn expected_pose(faps: &[(usize, i32)]) -> Vec<[f32; 3]> {
    let face = head(None);
    let mut state = FaceState::new();
    for &(n, value) in faps {
        state.faps.set(fap(n as u32), value as f32);
    }
    let mut pose = face.rest_pose();
    face.deform_state(&state, &mut pose);
    pose.positions
}

#[test]
fn an_hmi_style_client_sets_poses_without_terminators() {
    let dir = tempfile::tempdir().unwrap();
    let renders = dir.path().join("renders");
    let adapter = has_adapter();
    let output = adapter.then(|| renders.clone());
    let server = spawn(dir.path(), Registry::with_builtins(), move |c| {
        c.show = true;
        c.face = Some(config_path());
        c.output = output;
        c.size = (64, 64);
    });
    let mut client = HmiClient::connect(server.local_addr());
    let stage = server.stage().expect("a stage with show");
    for (i, faps) in HMI_POSES.iter().enumerate() {
        client.pose(faps);
        // Each pose is on the stage before the next is sent, as HMI's 500 ms apart.
        let want = expected_pose(faps);
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let (generation, _) = stage.face();
            let showing = stage.showing();
            let off = showing.pose(generation).map(|p| {
                p.positions
                    .iter()
                    .zip(&want)
                    .map(|(a, b)| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max))
                    .fold(0.0, f32::max)
            });
            drop(showing);
            if off.is_some_and(|off| off < 1e-5) {
                break;
            }
            assert!(
                Instant::now() < deadline,
                "pose {i} never shown: off by {off:?}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    let said = client.until_finished(6);
    let finished: Vec<(String, u64)> = said
        .iter()
        .filter(|n| n.status == Status::Finished)
        .map(|n| (n.name.clone(), n.task))
        .collect();
    assert_eq!(
        finished,
        [
            ("UPLOAD_FAP", 1),
            ("STOP_PLAYBACK", 2),
            ("UPLOAD_FAP", 3),
            ("STOP_PLAYBACK", 4),
            ("UPLOAD_FAP", 5),
            ("STOP_PLAYBACK", 6)
        ]
        .map(|(name, task)| (name.to_owned(), task)),
        "{said:?}"
    );
    if !adapter {
        xface_tests::skip("no graphics adapter: the RENDER_FRAME half of the HMI test");
        return;
    }
    let render = format!(
        "<task name=\"RENDER_FRAME\" ownerId=\"{}\" taskId=\"7\"/>",
        client.owner
    );
    client.stream.write_all(render.as_bytes()).unwrap();
    wait_for(
        &server,
        |e| matches!(e, ServerEvent::FrameWritten { path } if names_start(path, "frame")),
    );
    let pngs: Vec<PathBuf> = {
        let mut all: Vec<PathBuf> = std::fs::read_dir(&renders)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        all.sort();
        all
    };
    let names: Vec<String> = pngs
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 4, "three poses and the frame: {names:?}");
    let pixels = |p: &Path| image::open(p).unwrap().to_rgba8().into_raw();
    let frame = pngs.iter().find(|p| names_start(p, "frame")).unwrap();
    let poses: Vec<&PathBuf> = pngs.iter().filter(|p| names_start(p, "pose")).collect();
    assert_eq!(
        pixels(frame),
        pixels(poses[2]),
        "RENDER_FRAME shows the last pose"
    );
    assert_ne!(pixels(frame), pixels(poses[0]), "…not the first");
}

fn names_start(path: &Path, stem: &str) -> bool {
    path.file_name()
        .is_some_and(|n| n.to_string_lossy().starts_with(stem))
}
