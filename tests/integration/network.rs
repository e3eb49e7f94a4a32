//! Remote control: `xface serve` against a client that writes the original's exact bytes
//! (one NUL after tasks, two expected after notifications), uploads and headless playback,
//! load and abuse (bounded in count and time, loopback only), `xface client`, pipelines and
//! SMIL-Agent scripts.

use std::io::{BufRead, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use xface_host::formats::fap::FapSequence;
use xface_host::formats::smil::read_smil;
use xface_tests::{Noise, shared_file, skip, write_wav, xface, xface_binary};

/// A server process, killed when dropped.
struct Server {
    child: Child,
    address: SocketAddr,
    log: PathBuf,
}

impl Server {
    /// Starts `xface serve --port 0 --fast` in `dir` with more arguments.
    fn start(dir: &Path, args: &[&str]) -> Server {
        Server::launch(dir, &[&["--fast"], args].concat())
    }

    /// Starts `xface serve --port 0` in `dir` with more arguments.
    fn launch(dir: &Path, args: &[&str]) -> Server {
        let log = dir.join("serve.log");
        let mut child = Command::new(server_binary())
            .current_dir(dir)
            .args(["serve", "--port", "0"])
            .args(args)
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .unwrap();
        let address = listening_address(child.stdout.as_mut().unwrap());
        Server {
            child,
            address,
            log,
        }
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn log(&self) -> String {
        read(&self.log)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The `xface` that serves: the tests' own build, or `XFACE_SERVE_BIN` (for load figures from
/// a release build: `cargo build --release -p xface-host && XFACE_SERVE_BIN=target/release/xface
/// cargo test -p xface-tests --test integration network::fifty -- --nocapture`).
fn server_binary() -> PathBuf {
    match std::env::var_os("XFACE_SERVE_BIN") {
        Some(path) => Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path),
        None => xface_binary().to_owned(),
    }
}

/// The address in the server's first line, `xface serve: listening on ADDRESS; …`.
fn listening_address(stdout: &mut impl Read) -> SocketAddr {
    let mut line = Vec::new();
    let mut byte = [0u8; 1];
    while stdout.read(&mut byte).unwrap() == 1 && byte[0] != b'\n' {
        line.push(byte[0]);
    }
    let line = String::from_utf8(line).unwrap();
    line.split("listening on ")
        .nth(1)
        .and_then(|rest| rest.split(';').next())
        .and_then(|address| address.parse().ok())
        .unwrap_or_else(|| panic!("no address in `{line}`"))
}

/// The lines `from` writes, as they come (read on a thread of their own).
fn lines_of(from: impl Read + Send + 'static) -> mpsc::Receiver<String> {
    let (lines, received) = mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(from).lines() {
            let Ok(line) = line else { break };
            if lines.send(line).is_err() {
                break;
            }
        }
    });
    received
}

/// Waits (a minute at most) for a line that contains `wanted`; panics with the lines seen.
fn wait_for_line(lines: &mpsc::Receiver<String>, wanted: &str) {
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut seen = Vec::new();
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match lines.recv_timeout(left) {
            Ok(line) if line.contains(wanted) => return,
            Ok(line) => seen.push(line),
            Err(_) => break,
        }
    }
    panic!("no line with `{wanted}` within a minute; saw {seen:#?}");
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_default()
}

/// A client writing bytes as Xface's client does, reading notifications by their two NULs.
struct RawClient {
    stream: TcpStream,
    buffer: Vec<u8>,
}

impl RawClient {
    fn connect(address: SocketAddr) -> RawClient {
        let stream = TcpStream::connect(address).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(60)))
            .unwrap();
        RawClient {
            stream,
            buffer: Vec::new(),
        }
    }

    /// The next notification's bytes, with its two NULs.
    fn next(&mut self) -> Vec<u8> {
        loop {
            if let Some(end) = self.buffer.windows(2).position(|w| w == [0, 0]) {
                return self.buffer.drain(..end + 2).collect();
            }
            let mut chunk = [0u8; 4096];
            let n = self.stream.read(&mut chunk).unwrap();
            assert!(n > 0, "the server closed the connection");
            self.buffer.extend_from_slice(&chunk[..n]);
        }
    }

    fn next_text(&mut self) -> String {
        String::from_utf8(self.next()).unwrap()
    }

    /// Whether the server closes the socket within `patience` (data before the close is
    /// kept in the buffer).
    fn closed_within(&mut self, patience: Duration) -> bool {
        self.stream.set_read_timeout(Some(patience)).unwrap();
        let deadline = Instant::now() + patience;
        let mut chunk = [0u8; 4096];
        while Instant::now() < deadline {
            match self.stream.read(&mut chunk) {
                Ok(0) => return true,
                Ok(n) => self.buffer.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => return true,
                Err(_) => return false,
            }
        }
        false
    }

    fn send(&mut self, bytes: &[u8]) {
        self.stream.write_all(bytes).unwrap();
    }

    /// A task exactly as `XMLUtils::xmlify` writes it: params raw, one NUL.
    fn task(&mut self, name: &str, owner: u64, id: u64, params: &[&str]) {
        let mut text = format!("<task name=\"{name}\" ownerId=\"{owner}\" taskId=\"{id}\">\n");
        for param in params {
            text.push_str(&format!("<param>{param}</param>\n"));
        }
        text.push_str("</task>");
        let mut bytes = text.into_bytes();
        bytes.push(0);
        self.send(&bytes);
    }
}

fn notify(name: &str, owner: u64, task: u64, status: u8) -> String {
    format!(
        "<notify name=\"{name}\" ownerId=\"{owner}\" taskId=\"{task}\" status=\"{status}\"/>\0\0"
    )
}

fn hello_fap() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/examples/hello.fap")
}

/// The shared sample.wav, or a made one when ../shared is absent.
fn sample_wav(dir: &Path) -> PathBuf {
    shared_file("data/xface/sample.wav").unwrap_or_else(|| {
        let path = dir.join("sample.wav");
        write_wav(&path, 1.0);
        path
    })
}

#[test]
fn the_example_exchange_of_the_reference_runs_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &[]);
    let mut client = RawClient::connect(server.address);
    assert_eq!(client.next_text(), notify("CONNECTION_OK", 1, 0, 0));

    let fap = std::fs::read_to_string(hello_fap()).unwrap();
    client.task("UPLOAD_FAP", 1, 1_000_001, &[&fap]);
    for status in [1, 2, 3] {
        assert_eq!(
            client.next_text(),
            notify("UPLOAD_FAP", 1, 1_000_001, status)
        );
    }

    let wav = std::fs::read(sample_wav(dir.path())).unwrap();
    let size = wav.len().to_string();
    client.task("UPLOAD_WAV", 1, 1_000_002, &["speech.wav", &size]);
    assert_eq!(client.next_text(), notify("UPLOAD_WAV", 1, 1_000_002, 1));
    std::thread::sleep(Duration::from_millis(100)); // as Xface's client does
    client.send(&wav);
    assert_eq!(client.next_text(), notify("UPLOAD_WAV", 1, 1_000_002, 3));

    client.task("RESUME_PLAYBACK", 1, 1_000_003, &[]);
    for status in [1, 2, 3] {
        assert_eq!(
            client.next_text(),
            notify("RESUME_PLAYBACK", 1, 1_000_003, status)
        );
    }
    client.task("STOP_PLAYBACK", 1, 1_000_004, &[]);
    assert_eq!(client.next_text(), notify("STOP_PLAYBACK", 1, 1_000_004, 1));
    assert_eq!(client.next_text(), notify("STOP_PLAYBACK", 1, 1_000_004, 3));
    // Xface's dictionary has no PAUSE_PLAYBACK; unknown names get Xface's ERROR.
    client.task("DANCE", 1, 1_000_005, &[]);
    assert_eq!(client.next_text(), notify("ERROR", 0, 0, 7));
    // The WAV was saved whole in the upload folder.
    let log = server.log();
    assert!(!log.contains("UPLOAD_WAV:"), "{log}");
}

#[test]
fn liberal_framing_two_nuls_crlf_batched_and_split_messages() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &[]);
    let mut client = RawClient::connect(server.address);
    client.next();
    let rewind = |id: u64| {
        format!("<task name=\"REWIND_PLAYBACK\" ownerId=\"1\" taskId=\"{id}\">\r\n</task>")
    };
    // Two messages in one write, the first with two NULs and CRLF line ends.
    client.send(format!("{}\0\0\r\n{}\0", rewind(1), rewind(2)).as_bytes());
    // A message split over three writes.
    let third = format!("{}\0", rewind(3));
    let (a, b) = third.split_at(10);
    let (b, c) = b.split_at(20);
    for part in [a, b, c] {
        client.send(part.as_bytes());
        std::thread::sleep(Duration::from_millis(30));
    }
    let mut got = Vec::new();
    for _ in 0..6 {
        got.push(client.next_text());
    }
    for id in 1..=3 {
        let queued = notify("REWIND_PLAYBACK", 1, id, 1);
        let finished = notify("REWIND_PLAYBACK", 1, id, 3);
        let q = got.iter().position(|n| *n == queued).expect(&queued);
        let f = got.iter().position(|n| *n == finished).expect(&finished);
        assert!(q < f, "{got:?}");
    }
}

/// The FAP file of the playback test: the shared joy.fap, else the project's hello.fap.
fn playback_fap() -> PathBuf {
    shared_file("data/xface/faps/joy.fap").unwrap_or_else(hello_fap)
}

#[test]
fn uploaded_wav_and_fap_play_headless_to_exactly_the_files_frames() {
    if !super::render::has_adapter() {
        return;
    }
    // It counts frames drawn in real time: not beside the tests that load every core.
    let _alone = xface_tests::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let server = Server::start(dir.path(), &["-o", "out", "--size", "96x96"]);
    let mut client = RawClient::connect(server.address);
    client.next();
    let wav = std::fs::read(sample_wav(dir.path())).unwrap();
    client.task("UPLOAD_WAV", 1, 1, &["sample.wav", &wav.len().to_string()]);
    client.send(&wav);
    assert_eq!(client.next_text(), notify("UPLOAD_WAV", 1, 1, 1));
    assert_eq!(client.next_text(), notify("UPLOAD_WAV", 1, 1, 3));
    let fap_path = playback_fap();
    let fap = std::fs::read_to_string(&fap_path).unwrap();
    client.task("UPLOAD_FAP", 1, 2, &[&fap]);
    for status in [1, 2, 3] {
        assert_eq!(client.next_text(), notify("UPLOAD_FAP", 1, 2, status));
    }
    client.task("RESUME_PLAYBACK", 1, 3, &[]);
    for status in [1, 2, 3] {
        assert_eq!(
            client.next_text(),
            notify("RESUME_PLAYBACK", 1, 3, status),
            "{}",
            server.log()
        );
    }
    let frames = FapSequence::read_file(&fap_path)
        .unwrap()
        .header
        .frame_count as usize;
    let folders: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert_eq!(folders.len(), 1, "{folders:?}");
    let pngs = count_pngs(&folders[0]);
    assert_eq!(pngs, frames, "one PNG per frame of {}", fap_path.display());
    assert_eq!(
        std::fs::read(folders[0].join("sample.wav")).unwrap(),
        wav,
        "the uploaded WAV beside the frames, byte for byte"
    );
}

/// One well-formed session: upload a FAP, play it; returns the statuses seen.
fn well_formed_session(address: SocketAddr, wav: &[u8]) -> Vec<String> {
    let mut client = RawClient::connect(address);
    let hello = client.next_text();
    let owner: u64 = hello
        .split("ownerId=\"")
        .nth(1)
        .and_then(|s| s.split('"').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    let fap = std::fs::read_to_string(hello_fap()).unwrap();
    let id = |n: u64| n + 1_000_000 * owner;
    let mut seen = Vec::new();
    client.task(
        "UPLOAD_WAV",
        owner,
        id(1),
        &[&format!("c{owner}.wav"), &wav.len().to_string()],
    );
    client.send(wav);
    client.task("UPLOAD_FAP", owner, id(2), &[&fap]);
    client.task("RESUME_PLAYBACK", owner, id(3), &[]);
    let last = notify("RESUME_PLAYBACK", owner, id(3), 3);
    loop {
        let n = client.next_text();
        seen.push(n.clone());
        if n == last || n.contains("status=\"7\"") {
            return seen;
        }
    }
}

fn count_errors(bytes: &[u8]) -> usize {
    bytes.windows(10).filter(|w| *w == b"status=\"7\"").count()
}

/// Reads until `expected` ERROR notifications have come (or 30 s pass); returns how many did.
fn collect_errors(client: &mut RawClient, expected: usize) -> usize {
    let deadline = Instant::now() + Duration::from_secs(30);
    client
        .stream
        .set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let mut chunk = [0u8; 65536];
    while count_errors(&client.buffer) < expected && Instant::now() < deadline {
        if let Ok(n) = client.stream.read(&mut chunk) {
            if n == 0 {
                break;
            }
            client.buffer.extend_from_slice(&chunk[..n]);
        }
    }
    let found = count_errors(&client.buffer);
    client.buffer.clear();
    found
}

#[test]
fn fifty_clients_at_once_then_a_thousand_malformed_messages_and_the_server_carries_on() {
    let dir = tempfile::tempdir().unwrap();
    let allowed = dir.path().join("allowed");
    std::fs::create_dir(&allowed).unwrap();
    std::fs::copy(hello_fap(), allowed.join("hello.fap")).unwrap();
    let secret = dir.path().join("secret.fap");
    std::fs::copy(hello_fap(), &secret).unwrap();
    let mut server = Server::start(
        dir.path(),
        &[
            "--allow",
            "allowed",
            "--max-message-kib",
            "64",
            "--idle-timeout",
            "30",
        ],
    );
    let wav_path = dir.path().join("short.wav");
    write_wav(&wav_path, 0.2);
    let wav = std::fs::read(&wav_path).unwrap();

    let started = Instant::now();
    let sessions: Vec<_> = (0..50)
        .map(|_| {
            let (address, wav) = (server.address, wav.clone());
            std::thread::spawn(move || well_formed_session(address, &wav))
        })
        .collect();
    let mut finished = 0;
    for session in sessions {
        let seen = session.join().unwrap();
        assert!(
            seen.last().unwrap().contains("RESUME_PLAYBACK")
                && seen.last().unwrap().contains("status=\"3\""),
            "{seen:?}"
        );
        assert_eq!(
            seen.iter().filter(|n| n.contains("status=\"7\"")).count(),
            0
        );
        finished += 1;
    }
    let concurrent = started.elapsed();
    assert_eq!(finished, 50);

    let started = Instant::now();
    let mut noise = Noise(7);
    let mut errors = 0;
    let mut closed = 0;
    let mut client = RawClient::connect(server.address);
    client.next();
    // Malformed messages sent on this connection whose ERROR has not been counted yet.
    let mut outstanding = 0;
    let traversal = [
        "../secret.fap".to_owned(),
        secret.display().to_string(),
        "hello.fap/../../secret.fap".to_owned(),
        "/etc/passwd".to_owned(),
        "".to_owned(),
    ];
    let broken = [
        "<task name=\"LOAD_FAP\"",
        "<task><param>",
        "</task>",
        "<notify/>",
        "<<>>",
    ];
    for i in 0..1000 {
        match i % 5 {
            // Random bytes (no NULs inside, and never blank, so each is one message).
            0 => {
                let length = 1 + (noise.next() % 200) as usize;
                let mut bytes: Vec<u8> = noise.bytes(length);
                bytes.retain(|&b| b != 0);
                bytes.insert(0, b'#');
                bytes.push(0);
                client.send(&bytes);
            }
            1 => client.send(format!("{}\0", broken[i / 5 % broken.len()]).as_bytes()),
            2 => client.task(&format!("NO_SUCH_TASK_{i}"), 1, i as u64, &[]),
            // Path traversal and reads outside the allowed folder.
            3 => client.task(
                "LOAD_FAP",
                1,
                i as u64,
                &[&traversal[i / 5 % traversal.len()]],
            ),
            // A huge message: over the limit, the socket is closed; reconnect.
            _ if i % 50 == 4 => {
                errors += collect_errors(&mut client, outstanding);
                outstanding = 0;
                let huge = "9".repeat(100 * 1024);
                client.task("UPLOAD_FAP", 1, i as u64, &[&huge]);
                if client.closed_within(Duration::from_secs(10)) {
                    closed += 1;
                }
                errors += count_errors(&client.buffer);
                client = RawClient::connect(server.address);
                client.next();
                continue;
            }
            // A big upload whose file name climbs out of the upload folder.
            _ => {
                let big = "x".repeat(20 * 1024);
                client.task(
                    "UPLOAD_PHO",
                    1,
                    i as u64,
                    &[&big, "english", "../../escape.pho"],
                );
            }
        }
        outstanding += 1;
    }
    errors += collect_errors(&mut client, outstanding);
    // A truncated WAV upload, then a client that leaves in the middle of a playback.
    let mut truncated = RawClient::connect(server.address);
    truncated.next();
    truncated.task("UPLOAD_WAV", 9, 1, &["cut.wav", "100000"]);
    truncated.send(&wav[..100]);
    drop(truncated);
    let mut leaver = RawClient::connect(server.address);
    leaver.next();
    leaver.task("LOAD_FAP", 9, 1, &["hello.fap"]);
    leaver.task("RESUME_PLAYBACK", 9, 2, &[]);
    drop(leaver);
    let abuse = started.elapsed();

    assert!(server.alive(), "{}", server.log());
    let seen = well_formed_session(server.address, &wav);
    assert!(seen.last().unwrap().contains("status=\"3\""), "{seen:?}");
    let mut checker = RawClient::connect(server.address);
    checker.next();
    checker.task("LOAD_FAP", 5, 5, &["hello.fap"]);
    assert_eq!(checker.next_text(), notify("LOAD_FAP", 5, 5, 1));
    assert_eq!(checker.next_text(), notify("LOAD_FAP", 5, 5, 2));
    assert_eq!(checker.next_text(), notify("LOAD_FAP", 5, 5, 3));
    let log = server.log();
    assert!(!dir.path().join("escape.pho").exists());
    assert!(
        log.contains("is outside the folders this server may read"),
        "{log}"
    );
    assert!(!log.contains("panicked"), "{log}");
    // Every malformed message got ERROR: 200 random, 200 broken, 200 unknown, 200 refused
    // paths, 180 refused upload names, 20 over the limit.
    assert_eq!(closed, 20, "each over-long message closes its socket");
    assert_eq!(errors, 1000, "one ERROR per malformed message");
    eprintln!(
        "load test: 50 clients (upload WAV + FAP, play) in {:.2} s; 1000 malformed messages + a truncated upload + a client leaving mid-playback in {:.2} s; {errors} ERROR notifications, {closed} sockets closed for size; server up",
        concurrent.as_secs_f64(),
        abuse.as_secs_f64()
    );
}

#[test]
fn idle_sockets_time_out_and_extra_clients_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &["--idle-timeout", "1", "--max-clients", "2"]);
    let mut first = RawClient::connect(server.address);
    let mut second = RawClient::connect(server.address);
    assert!(first.next_text().contains("CONNECTION_OK"));
    assert!(second.next_text().contains("CONNECTION_OK"));
    let mut third = RawClient::connect(server.address);
    assert_eq!(third.next_text(), notify("ERROR", 0, 0, 7));
    assert!(third.closed_within(Duration::from_secs(5)));
    assert!(
        first.closed_within(Duration::from_secs(5)),
        "idle for over 1 s"
    );
}

/// The PNG files in a folder.
fn count_pngs(folder: &Path) -> usize {
    std::fs::read_dir(folder)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "png")
        })
        .count()
}

#[test]
fn xface_client_uploads_plays_and_fails_on_error() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &[]);
    let port = server.address.port().to_string();
    let fap = hello_fap().display().to_string();
    let (ok, out, err) =
        xface(&["client", "--port", &port, "upload-fap", &fap], dir.path()).parts();
    assert!(ok, "{out}{err}");
    assert!(
        out.contains("UPLOAD_FAP task 1000001 (owner 1): Finished"),
        "{out}"
    );
    let (ok, out, err) = xface(&["client", "--port", &port, "play"], dir.path()).parts();
    assert!(ok, "{out}{err}");
    assert!(
        out.ends_with("RESUME_PLAYBACK task 2000001 (owner 2): Finished\n"),
        "{out}"
    );
    let (ok, out, _) = xface(
        &["client", "--port", &port, "load-fap", "/etc/passwd"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        out.contains("LOAD_FAP task 3000001 (owner 3): Error"),
        "{out}"
    );
    let (ok, _, err) = xface(&["client", "--port", &port, "task", "DANCE"], dir.path()).parts();
    assert!(!ok);
    assert!(err.contains("unknown task `DANCE`"), "{err}");

    // A pipeline: a tool copies the FAP into the scratch folder, it is uploaded, it plays.
    let pipeline = dir.path().join("copy.pipeline.ron");
    std::fs::write(
        &pipeline,
        format!(
            r#"Pipeline(
    description: "copy, upload, play",
    steps: [
        Run(program: "cp", args: ["{fap}", "{{work}}/copy.fap"]),
        Upload(task: "UPLOAD_FAP", file: "{{work}}/copy.fap"),
        Task(name: "RESUME_PLAYBACK"),
    ],
)"#
        ),
    )
    .unwrap();
    let (ok, out, err) = xface(
        &[
            "client",
            "--port",
            &port,
            "pipeline",
            &pipeline.display().to_string(),
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{out}{err}");
    assert!(
        out.contains("UPLOAD_FAP task 5000001 (owner 5): Finished"),
        "{out}"
    );
    assert!(
        out.contains("RESUME_PLAYBACK task 5000002 (owner 5): Finished"),
        "{out}"
    );
    std::fs::write(&pipeline, "Pipeline(steps: [Dance()])").unwrap();
    let (ok, _, err) = xface(
        &[
            "client",
            "--port",
            &port,
            "pipeline",
            &pipeline.display().to_string(),
        ],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(err.contains("copy.pipeline.ron:1:"), "{err}");

    // Interactive: commands on standard input, notifications as they come.
    let mut child = Command::new(xface_binary())
        .current_dir(dir.path())
        .args(["client", "--port", &port, "interactive"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(format!("upload-fap \"{fap}\"\nrewind\nplay\n").as_bytes())
        .unwrap();
    let output = child.wait_with_output().unwrap();
    let out = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{out}");
    for line in [
        "UPLOAD_FAP task 7000001 (owner 7): Finished",
        "REWIND_PLAYBACK task 7000002 (owner 7): Finished",
        "RESUME_PLAYBACK task 7000003 (owner 7): Finished",
    ] {
        assert!(out.contains(line), "{line} in {out}");
    }
}

#[test]
fn every_shared_smil_script_parses() {
    let Some(folder) = shared_file("data/xface/smil") else {
        return;
    };
    let mut names = Vec::new();
    for entry in std::fs::read_dir(&folder).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let script =
            read_smil(&text, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"));
        assert!(script.notices.is_empty(), "{:?}", script.notices);
        names.push(path.file_name().unwrap().to_string_lossy().into_owned());
    }
    names.sort();
    assert_eq!(
        names,
        [
            "actionOnlySeq.smil",
            "externalWav.smil",
            "italian.smil",
            "simpleEnglish.smil",
            "withMarks.smil",
            "withSilent.smil"
        ]
    );
}

fn has_festival() -> bool {
    let found = Command::new("festival").arg("--version").output().is_ok();
    if !found {
        skip("Festival is not installed (apt-get install festival)");
    }
    found
}

#[test]
fn simple_english_smil_renders_with_its_speech() {
    let Some(smil) = shared_file("data/xface/smil/simpleEnglish.smil") else {
        return;
    };
    if !has_festival() || !super::render::has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let smil = smil.display().to_string();
    let (ok, out, err) = xface(
        &[
            "render", "--smil", &smil, "--size", "48x48", "--msaa", "1", "-o", "frames",
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{out}{err}");
    let wav = dir.path().join("frames-speech.wav");
    let reader = hound::WavReader::open(&wav).unwrap();
    let seconds = f64::from(reader.duration()) / f64::from(reader.spec().sample_rate);
    assert!((5.0..15.0).contains(&seconds), "{seconds} s of speech");
    let frames = count_pngs(&dir.path().join("frames"));
    assert_eq!(
        frames,
        (seconds * 25.0 - 1e-9).ceil() as usize,
        "frames for {seconds} s at 25 fps"
    );
    let anim = std::fs::read_to_string(dir.path().join("frames-speech.anim")).unwrap();
    assert!(anim.starts_with("Viseme frames-speech.segs "), "{anim}");
    assert!(anim.contains("\nExpression sadness 0 "), "{anim}");
    assert!(
        anim.contains("\nEyes turning 0 ") && anim.contains(" 0.7 look_left\n"),
        "{anim}"
    );

    // The same script through the server's UPLOAD_SCRIPT.
    let server = Server::start(dir.path(), &[]);
    let mut client = RawClient::connect(server.address);
    client.next();
    let script = std::fs::read_to_string(&smil).unwrap();
    client.task("UPLOAD_SCRIPT", 1, 1, &[&script, "SMIL-Agent"]);
    for status in [1, 2, 3] {
        assert_eq!(
            client.next_text(),
            notify("UPLOAD_SCRIPT", 1, 1, status),
            "{}",
            server.log()
        );
    }
    client.task("RESUME_PLAYBACK", 1, 2, &[]);
    for status in [1, 2, 3] {
        assert_eq!(client.next_text(), notify("RESUME_PLAYBACK", 1, 2, status));
    }
}

#[test]
fn pause_from_another_client_stops_playback_and_resume_continues_where_it_was() {
    if !super::render::has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    // Real time (no --fast), so the pause lands mid-playback: hello.fap is 100 frames, 4 s.
    let server = Server::launch(dir.path(), &["-o", "out", "--size", "32x32"]);
    let mut player = RawClient::connect(server.address);
    player.next();
    let fap = std::fs::read_to_string(hello_fap()).unwrap();
    player.task("UPLOAD_FAP", 1, 1, &[&fap]);
    for status in [1, 2, 3] {
        assert_eq!(player.next_text(), notify("UPLOAD_FAP", 1, 1, status));
    }
    player.task("RESUME_PLAYBACK", 1, 2, &[]);
    assert_eq!(player.next_text(), notify("RESUME_PLAYBACK", 1, 2, 1));
    assert_eq!(player.next_text(), notify("RESUME_PLAYBACK", 1, 2, 2));
    std::thread::sleep(Duration::from_millis(800));
    let mut other = RawClient::connect(server.address);
    other.next();
    other.task("PAUSE_PLAYBACK", 2, 1, &[]);
    assert_eq!(other.next_text(), notify("PAUSE_PLAYBACK", 2, 1, 1));
    assert_eq!(other.next_text(), notify("PAUSE_PLAYBACK", 2, 1, 3));
    assert_eq!(player.next_text(), notify("RESUME_PLAYBACK", 1, 2, 3));
    player.task("RESUME_PLAYBACK", 1, 3, &[]);
    for status in [1, 2, 3] {
        assert_eq!(player.next_text(), notify("RESUME_PLAYBACK", 1, 3, status));
    }
    let frames_in = |n: u32| {
        let mut names: Vec<String> =
            std::fs::read_dir(dir.path().join(format!("out/playback-{n}")))
                .unwrap()
                .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect();
        names.sort();
        names
    };
    let (first, second) = (frames_in(1), frames_in(2));
    assert!(
        !first.is_empty() && first.len() < 100,
        "paused after {} frames",
        first.len()
    );
    assert_eq!(first.len() + second.len(), 100, "every frame once");
    assert_eq!(
        second[0],
        format!("frame_{:05}.png", first.len()),
        "resumed where it paused"
    );
}

#[test]
fn serve_window_shows_playback_under_a_virtual_display_and_kill_app_closes_it() {
    if Command::new("xvfb-run").arg("--help").output().is_err() {
        skip("xvfb-run is not installed (apt-get install xvfb xauth)");
        return;
    }
    if !super::render::has_adapter() {
        return;
    }
    // It counts frames drawn in real time: not beside the tests that load every core.
    let _alone = xface_tests::exclusive();
    let dir = tempfile::tempdir().unwrap();
    let xface = xface_binary().display().to_string();
    let mut child = Command::new("xvfb-run")
        .current_dir(dir.path())
        .args([
            "-a",
            &xface,
            "serve",
            "--window",
            "--allow-kill",
            "--port",
            "0",
        ])
        .args(["--size", "64x64"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let notices = lines_of(child.stderr.take().unwrap());
    let address = listening_address(&mut stdout);
    let mut client = RawClient::connect(address);
    client.next();
    let fap = std::fs::read_to_string(hello_fap()).unwrap();
    client.task("UPLOAD_FAP", 1, 1, &[&fap]);
    for status in [1, 2, 3] {
        assert_eq!(client.next_text(), notify("UPLOAD_FAP", 1, 1, status));
    }
    // A window that opens slowly (a loaded machine) would otherwise miss the playback.
    wait_for_line(&notices, "the window shows its first frame");
    client.task("RESUME_PLAYBACK", 1, 2, &[]);
    for status in [1, 2, 3] {
        assert_eq!(client.next_text(), notify("RESUME_PLAYBACK", 1, 2, status));
    }
    client.task("KILL_APP", 1, 3, &[]);
    assert_eq!(client.next_text(), notify("KILL_APP", 1, 3, 1));
    assert_eq!(client.next_text(), notify("KILL_APP", 1, 3, 3));
    let mut rest = String::new();
    stdout.read_to_string(&mut rest).unwrap();
    assert!(child.wait().unwrap().success());
    let drawn: u64 = rest
        .split("the window closed after ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("{rest}"));
    assert!(drawn > 10, "{drawn} frames drawn during a 4 s playback");
}
