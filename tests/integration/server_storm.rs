//! 10,000 generated hostile messages against an in-process server on loopback, with the
//! process's memory measured before and after: a test binary of its own, so that no other test
//! allocates while it measures.
//!
//! Every message gets exactly one final answer (FINISHED, DISCARDED or ERROR), over-long ones
//! close their socket, clients come and go mid-message, and afterwards the server holds no more
//! memory than before (within a stated bound) and serves a well-formed client.

// The counting allocator below is the one unsafe part: GlobalAlloc is an unsafe trait.
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used)]

#[path = "server_support.rs"]
#[allow(dead_code)]
mod server_support;

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use xface_host::net::server::ServerHandle;
use xface_host::plugins::Registry;
use xface_tests::{Noise, workspace};

use server_support::{raw, served, spawn, task_text};

/// The system allocator, counting the bytes allocated and not yet freed.
struct Counting;

static LIVE_BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every call goes to the system allocator unchanged; only a counter is added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let pointer = unsafe { System.alloc(layout) };
        if !pointer.is_null() {
            LIVE_BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        }
        pointer
    }

    unsafe fn dealloc(&self, pointer: *mut u8, layout: Layout) {
        unsafe { System.dealloc(pointer, layout) };
        LIVE_BYTES.fetch_sub(layout.size(), Ordering::Relaxed);
    }

    unsafe fn realloc(&self, pointer: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let moved = unsafe { System.realloc(pointer, layout, new_size) };
        if !moved.is_null() {
            LIVE_BYTES.fetch_add(new_size, Ordering::Relaxed);
            LIVE_BYTES.fetch_sub(layout.size(), Ordering::Relaxed);
        }
        moved
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

const MESSAGES: usize = 10_000;
/// Messages sent before their answers are read (well inside a client's outbox).
const BATCH: usize = 50;
/// A message longer than this closes its socket.
const MAX_MESSAGE: usize = 64 * 1024;
/// How much more heap the process may hold after the storm than before it.
const HEAP_GROWTH_BOUND: usize = 4 * 1024 * 1024;
/// How much more resident memory the process may have after (freed memory the allocator keeps
/// counts here, so the bound is looser).
const RSS_GROWTH_BOUND: usize = 64 * 1024 * 1024;

/// Resident memory of this process, from /proc (Linux).
fn resident_bytes() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|kb| {
            kb.trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<usize>()
                .ok()
        })
        .map_or(0, |kb| kb * 1024)
}

fn mib(bytes: usize) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}

/// A raw client: sends bytes, counts the final answers among the notifications it reads.
struct Client {
    stream: TcpStream,
    owner: u64,
    buffer: Vec<u8>,
}

impl Client {
    fn connect(server: &ServerHandle) -> Client {
        let mut client = Client {
            stream: raw(server),
            owner: 0,
            buffer: Vec::new(),
        };
        let greeting = client.next_notification().unwrap();
        client.owner = attribute(&greeting, "ownerId").unwrap();
        client
    }

    fn send(&mut self, bytes: &[u8]) -> bool {
        self.stream.write_all(bytes).is_ok()
    }

    /// The next notification (up to its two NULs), or `None` when the socket closed.
    fn next_notification(&mut self) -> Option<String> {
        loop {
            if let Some(end) = self.buffer.windows(2).position(|w| w == [0, 0]) {
                let bytes: Vec<u8> = self.buffer.drain(..end + 2).collect();
                return Some(String::from_utf8_lossy(&bytes).into_owned());
            }
            let mut chunk = [0u8; 65536];
            match self.stream.read(&mut chunk) {
                Ok(0) | Err(_) => return None,
                Ok(n) => self.buffer.extend_from_slice(&chunk[..n]),
            }
        }
    }

    /// Reads notifications until `count` final answers came; how many did.
    fn final_answers(&mut self, count: usize) -> usize {
        let mut seen = 0;
        while seen < count {
            let Some(notification) = self.next_notification() else {
                break;
            };
            if matches!(attribute(&notification, "status"), Some(3 | 4 | 7)) {
                seen += 1;
            }
        }
        seen
    }
}

/// A numeric attribute of a notification.
fn attribute(notification: &str, name: &str) -> Option<u64> {
    let start = notification.find(&format!("{name}=\""))? + name.len() + 2;
    let value = &notification[start..];
    value[..value.find('"')?].parse().ok()
}

/// Text for a parameter: no NUL (which ends a message) and no `<` (which would be markup).
fn noise_text(noise: &mut Noise, length: usize) -> String {
    let bytes: Vec<u8> = noise
        .bytes(length)
        .into_iter()
        .map(|b| if b == 0 || b == b'<' { b'#' } else { b })
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

fn pick<'a>(noise: &mut Noise, choices: &[&'a str]) -> &'a str {
    choices[noise.below(choices.len())]
}

/// The `i`th hostile message, from ten classes in turn.
fn hostile(i: usize, owner: u64, noise: &mut Noise) -> Vec<u8> {
    let id = i as u64;
    let task = |name: &str, params: &[&str]| task_text(name, owner, id, params);
    match i % 10 {
        // Random bytes.
        0 => {
            let length = 1 + noise.below(300);
            let mut bytes = noise_text(noise, length).into_bytes();
            bytes.insert(0, b'#');
            bytes.push(0);
            bytes
        }
        // Broken markup, entities, a DOCTYPE.
        1 => {
            let broken = [
                "<task name=\"LOAD_FAP\"",
                "<task><param>",
                "</task>",
                "<notify/>",
                "<<>>",
                "<task name=\"STOP_PLAYBACK\" ownerId=\"1\" taskId=\"1\"><param>",
                "<!DOCTYPE t [<!ENTITY a \"aaaaaaaa\"><!ENTITY b \"&a;&a;&a;&a;\">]><task name=\"&b;\"/>",
                "<task name=\"&#0;\" ownerId=\"1\" taskId=\"1\"/>",
                "<?xml version=\"1.0\"?>",
            ];
            format!("{}\0", pick(noise, &broken)).into_bytes()
        }
        // Unknown tasks; every other one without its NUL (HMI's client sends none).
        2 => {
            let mut bytes = task(&format!("NO_SUCH_TASK_{i}"), &[]);
            if i % 20 == 12 {
                bytes.pop();
            }
            bytes
        }
        // Ids that are not ids.
        3 => {
            let ids = [
                ("-1", "1"),
                ("1", "18446744073709551616"),
                ("abc", "1"),
                ("1", ""),
                ("99999999999999999999999999", "-5"),
            ];
            let (owner, task) = ids[noise.below(ids.len())];
            format!("<task name=\"STOP_PLAYBACK\" ownerId=\"{owner}\" taskId=\"{task}\"></task>\0")
                .into_bytes()
        }
        // Files outside the allowed folder.
        4 => {
            let name = pick(noise, &["LOAD_FAP", "LOAD_PHO", "LOAD_WAV", "LOAD_ANIM"]);
            let path = pick(
                noise,
                &[
                    "../secret.fap",
                    "/etc/passwd",
                    "/dev/zero",
                    "hello.fap/../../secret.fap",
                    "",
                    "/proc/self/mem",
                ],
            );
            task(name, &[path])
        }
        // FAP files announcing too much, or garbage.
        5 => {
            let mask = vec!["1"; 68].join(" ");
            let garbage = noise_text(noise, 200);
            let faps = [
                format!("2.1 x 25 4294967295\n{mask}\n0 1\n"),
                format!("2.1 x 1e-300 1\n{mask}\n0 1\n"),
                format!("2.1 x 25 1\n{mask}\n0 nan inf\n"),
                garbage,
            ];
            task("UPLOAD_FAP", &[&faps[noise.below(faps.len())]])
        }
        // Scripts naming files outside, or running for ever.
        6 => {
            let scripts = [
                "Viseme /dev/zero 1000 english\n",
                "Viseme ../secret.pho 1000 english\n",
                "HeadTurn 1000000000000000 0.5\nBlinkEyes\n",
                "Nonsense 1 2 3\n",
            ];
            task("UPLOAD_ANIM", &[pick(noise, &scripts)])
        }
        // Deformers too costly, unknown, or with broken params.
        7 => {
            let nesting = "[".repeat(5000);
            let choices: [(&str, &str); 5] = [
                ("ffd", "(lattice: (20, 20, 20))"),
                ("rbf", "(support: -1)"),
                ("no-such-deformer", ""),
                ("raised-cosine", "((((((("),
                ("rbf", &nesting),
            ];
            let (name, params) = choices[noise.below(choices.len())];
            task("SET_DEFORMER", &[name, params])
        }
        // Uploads whose names climb out, or that are not phoneme files.
        8 => {
            let uploads: [[&str; 3]; 4] = [
                ["_ 0.5\n", "english", "../../escape.pho"],
                ["_ 0.5\n", "english", "/tmp/escape.pho"],
                ["no phonemes here", "english", "a.pho"],
                ["_ 1e300\n", "klingon", "b.pho"],
            ];
            task("UPLOAD_PHO", &uploads[noise.below(uploads.len())])
        }
        // Deep markup and many parameters.
        _ => {
            if noise.below(2) == 0 {
                let deep = format!("{}x", "<a>".repeat(5000));
                let mut bytes =
                    format!("<task name=\"STOP_PLAYBACK\" ownerId=\"{owner}\" taskId=\"{id}\">")
                        .into_bytes();
                bytes.extend_from_slice(deep.as_bytes());
                bytes.extend_from_slice(b"</task>\0");
                bytes
            } else {
                task("LOAD_FAP", &vec![""; 2000])
            }
        }
    }
}

/// What the storm did.
#[derive(Debug, Default)]
struct Storm {
    sent: usize,
    answered: usize,
    closed_for_size: usize,
    churned: usize,
    flooded: usize,
    spoken: usize,
    /// How long each client that trickled an upload's payload was kept connected.
    trickles: Vec<Duration>,
}

/// A client that trickles an upload's payload one byte every 50 ms (a thousand bytes would
/// take 50 s): the time until the server cuts it off.
fn trickle(server: &ServerHandle) -> std::thread::JoinHandle<Duration> {
    let mut client = Client::connect(server);
    std::thread::spawn(move || {
        let started = Instant::now();
        client.send(&task_text(
            "UPLOAD_WAV",
            client.owner,
            1,
            &["a.wav", "1000"],
        ));
        for byte in b"RIFF".iter().cycle().take(1000) {
            if !client.send(&[*byte]) {
                break;
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        started.elapsed()
    })
}

fn storm(server: &ServerHandle) -> Storm {
    let mut noise = Noise(15);
    let mut result = Storm::default();
    let mut client = Client::connect(server);
    let mut outstanding = 0;
    let mut tricklers = Vec::new();
    for i in 0..MESSAGES {
        if i % 2500 == 600 {
            tricklers.push(trickle(server));
        }
        if i % 1000 == 999 {
            // An over-long message: ERROR, then the socket closes.
            result.answered += client.final_answers(outstanding);
            outstanding = 0;
            let huge = "9".repeat(MAX_MESSAGE + 1);
            client.send(&task_text("UPLOAD_FAP", client.owner, i as u64, &[&huge]));
            result.sent += 1;
            result.answered += client.final_answers(1);
            if client.next_notification().is_none() {
                result.closed_for_size += 1;
            }
            client = Client::connect(server);
            continue;
        }
        if i % 250 == 125 {
            // A client that leaves mid-message, or mid-upload.
            let mut leaver = Client::connect(server);
            let cut = if i % 500 == 125 {
                b"<task name=\"UPLOAD_WAV\" ownerId=\"1\" taskId=\"1\"><param>a.wav</param><param>100000</param></task>\0RIFF".to_vec()
            } else {
                b"<task name=\"UPLOAD_FAP\" ownerId=\"1\" taskId=\"1\"><param>2.1 x".to_vec()
            };
            leaver.send(&cut);
            result.churned += 1;
        }
        if i % 500 == 375 {
            // Megabytes of NULs where an upload's payload should be: closed after 16.
            let mut flooder = Client::connect(server);
            flooder.send(&task_text("UPLOAD_WAV", 1, 1, &["a.wav", "1000"]));
            flooder.send(&vec![0u8; 1 << 20]);
            result.flooded += 1;
        }
        if i % 2500 == 1777 {
            // Speech synthesised on the server goes into the client's folder, in its quota.
            let (name, params): (&str, &[&str]) = if i % 5000 == 1777 {
                ("SAY", &["Hello there."])
            } else {
                (
                    "UPLOAD_SCRIPT",
                    &["<par><speech>Hi.</speech></par>", "SMIL-Agent"],
                )
            };
            if client.send(&task_text(name, client.owner, i as u64, params)) {
                result.sent += 1;
                result.spoken += 1;
                outstanding += 1;
            }
            continue;
        }
        if client.send(&hostile(i, client.owner, &mut noise)) {
            result.sent += 1;
            outstanding += 1;
        }
        if outstanding == BATCH {
            result.answered += client.final_answers(outstanding);
            outstanding = 0;
        }
    }
    result.answered += client.final_answers(outstanding);
    result.trickles = tricklers.into_iter().map(|t| t.join().unwrap()).collect();
    result
}

/// Drops the events the server reported (so they are not counted as its memory), checking
/// that none tells of a panic.
fn drain_events(server: &ServerHandle) {
    while let Ok(event) = server.events().try_recv() {
        let text = event.to_string();
        assert!(!text.contains("panicked"), "{text}");
    }
}

/// Waits until every client but those still wanted has left (their threads free their
/// buffers as they end).
fn settle(server: &ServerHandle) {
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut last = usize::MAX;
    while Instant::now() < deadline {
        drain_events(server);
        std::thread::sleep(Duration::from_millis(200));
        let now = LIVE_BYTES.load(Ordering::Relaxed);
        if now >= last {
            break;
        }
        last = now;
    }
}

#[test]
fn ten_thousand_hostile_messages_leave_the_server_serving_and_its_memory_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let allowed = dir.path().join("allowed");
    std::fs::create_dir(&allowed).unwrap();
    std::fs::copy(
        workspace().join("configs/examples/hello.fap"),
        allowed.join("hello.fap"),
    )
    .unwrap();
    std::fs::write(dir.path().join("secret.fap"), "secret").unwrap();
    // A small face, so that SET_DEFORMER (which rebinds it) costs milliseconds.
    let grid = workspace().join("configs/examples/grid.face.ron");
    let server = spawn(&allowed, Registry::with_builtins(), |c| {
        c.face = Some(grid);
        c.max_message = MAX_MESSAGE;
        c.message_deadline = Duration::from_secs(2);
        c.idle_timeout = Duration::from_secs(2);
    });
    // Warm up what a first client allocates once (the face, the player's buffers).
    served(&server);
    settle(&server);
    let (heap_before, rss_before) = (LIVE_BYTES.load(Ordering::Relaxed), resident_bytes());
    let disk_before = bytes_under(&allowed.join("uploads"));

    let started = Instant::now();
    let storm = storm(&server);
    let took = started.elapsed();
    // The leavers' sockets close at the message deadline.
    std::thread::sleep(Duration::from_secs(3));
    served(&server);
    settle(&server);
    let (heap_after, rss_after) = (LIVE_BYTES.load(Ordering::Relaxed), resident_bytes());
    let disk_after = bytes_under(&allowed.join("uploads"));

    eprintln!(
        "server storm: {} hostile messages in {:.1} s, {} answered, {} sockets closed for size, \
         {} clients left mid-message, {} flooded a payload with NULs, {} speeches asked for, \
         payloads trickled for {:?}; \
         heap {:.2} → {:.2} MiB ({:+} bytes), resident {:.1} → {:.1} MiB, uploads on disk {} → {} bytes",
        storm.sent,
        took.as_secs_f64(),
        storm.answered,
        storm.closed_for_size,
        storm.churned,
        storm.flooded,
        storm.spoken,
        storm.trickles,
        mib(heap_before),
        mib(heap_after),
        heap_after as i64 - heap_before as i64,
        mib(rss_before),
        mib(rss_after),
        disk_before,
        disk_after,
    );
    assert_eq!(storm.flooded, MESSAGES / 500);
    assert_eq!(storm.spoken, MESSAGES / 2500);
    // Cut off at the 2 s deadline (1000 bytes add nothing); a write or two later the client sees it.
    assert_eq!(storm.trickles.len(), MESSAGES / 2500);
    for kept in &storm.trickles {
        assert!(
            *kept < Duration::from_secs(8),
            "a trickle was kept {kept:?}"
        );
    }
    assert!(
        disk_after <= disk_before,
        "the uploads grew from {disk_before} to {disk_after} bytes"
    );
    assert_eq!(storm.sent, MESSAGES);
    assert_eq!(storm.answered, MESSAGES, "one final answer per message");
    assert_eq!(storm.closed_for_size, MESSAGES / 1000);
    assert_eq!(storm.churned, MESSAGES / 250);
    let left_behind: Vec<String> = std::fs::read_dir(allowed.join("uploads"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|name| name.starts_with("client-"))
        .collect();
    assert!(
        left_behind.is_empty(),
        "uploads left behind: {left_behind:?}"
    );
    assert!(!dir.path().join("escape.pho").exists());
    assert!(!Path::new("/tmp/escape.pho").exists());
    assert!(
        heap_after <= heap_before + HEAP_GROWTH_BOUND,
        "the heap grew by {:.2} MiB (the bound is {:.0} MiB)",
        mib(heap_after.saturating_sub(heap_before)),
        mib(HEAP_GROWTH_BOUND)
    );
    assert!(
        rss_after <= rss_before + RSS_GROWTH_BOUND,
        "resident memory grew by {:.1} MiB (the bound is {:.0} MiB)",
        mib(rss_after.saturating_sub(rss_before)),
        mib(RSS_GROWTH_BOUND)
    );
}

/// Bytes of the files under `folder` (none when it does not exist), but the soundtrack the
/// player keeps from a client that left (one file, replaced by the next).
fn bytes_under(folder: &Path) -> u64 {
    let Ok(entries) = std::fs::read_dir(folder) else {
        return 0;
    };
    entries
        .filter_map(Result::ok)
        .filter(|entry| entry.file_name() != "soundtrack.wav")
        .map(|entry| match entry.file_type() {
            Ok(kind) if kind.is_dir() => bytes_under(&entry.path()),
            _ => entry.metadata().map_or(0, |m| m.len()),
        })
        .sum()
}
