//! Helpers for the integration tests: where the shared real data is, skipping visibly when
//! something a test needs is not there (a user's fresh clone has no `../shared`), and running
//! the `xface` binary of this workspace.

pub mod fuzz;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus};
use std::sync::OnceLock;

/// The shared data folder (`../shared` beside the repository), if present.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared");
    dir.is_dir().then(|| dir.canonicalize().unwrap_or(dir))
}

/// A file under `../shared`, or `None` with a printed notice that the test is skipped.
pub fn shared_file(relative: &str) -> Option<PathBuf> {
    match shared_dir()
        .map(|d| d.join(relative))
        .filter(|p| p.exists())
    {
        Some(path) => Some(path),
        None => {
            skip(&format!(
                "../shared/{relative} is not available (tests on real data need ../shared)"
            ));
            None
        }
    }
}

/// The switch that makes every skip a failure: `.ci/run` sets it, where everything the tests
/// need is installed, so a test that would skip there fails instead.
pub const NO_SKIPS: &str = "XFACE_NO_SKIPS";

/// Skips allowed although [`NO_SKIPS`] is set: reasons starting with one of these
/// comma-separated prefixes (`.ci/run` sets it only for what a machine may refuse it, such as a
/// tmpfs where mounting is not allowed, and says so).
pub const ALLOWED_SKIPS: &str = "XFACE_ALLOWED_SKIPS";

/// Says a test is skipped, and why: `SKIPPED: {reason}` on the real standard error (the test
/// harness captures `eprintln!` in passing tests, and a skip must be seen). Where [`NO_SKIPS`]
/// is set, it fails the test instead, unless [`ALLOWED_SKIPS`] allows the reason.
pub fn skip(reason: &str) {
    let allowed = std::env::var(ALLOWED_SKIPS).unwrap_or_default();
    let allowed = allowed
        .split(',')
        .any(|prefix| !prefix.is_empty() && reason.starts_with(prefix));
    assert!(
        std::env::var_os(NO_SKIPS).is_none() || allowed,
        "{NO_SKIPS} is set, so this test may not skip: {reason}"
    );
    let notice = format!("SKIPPED: {reason}\n");
    let _ = std::io::stderr().write_all(notice.as_bytes());
}

/// The workspace's root folder.
pub fn workspace() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    root.canonicalize().unwrap_or(root)
}

/// Runs `cargo build` in the workspace and returns the dynamic libraries and executables it
/// produced, by target name; panics with cargo's errors when the build fails.
///
/// A build into a target folder of its own (`--target-dir`: a plugin as its author builds it)
/// runs without the lint wrapper CI compiles the workspace with (`.ci/run`); a build into the
/// workspace's folder keeps it, so it finds what the test build left there.
pub fn cargo_build(args: &[&str], env: &[(&str, &str)]) -> BTreeMap<String, PathBuf> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned());
    let mut command = Command::new(cargo);
    if args.contains(&"--target-dir") {
        command
            .env_remove("RUSTC_WORKSPACE_WRAPPER")
            .env_remove("CLIPPY_ARGS");
    }
    let output = command
        .current_dir(workspace())
        .arg("build")
        .args(args)
        .arg("--message-format=json")
        .envs(env.iter().copied())
        .output()
        .unwrap_or_else(|e| panic!("cannot run cargo: {e}"));
    assert!(
        output.status.success(),
        "cargo build {args:?} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let mut artifacts = BTreeMap::new();
    for line in String::from_utf8_lossy(&output.stdout).lines() {
        let Ok(message) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if message["reason"] != "compiler-artifact" {
            continue;
        }
        let name = message["target"]["name"].as_str().unwrap_or("").to_owned();
        if let Some(executable) = message["executable"].as_str() {
            artifacts.insert(name.clone(), PathBuf::from(executable));
        }
        let library = message["filenames"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|f| f.as_str())
            .find(|f| f.ends_with(std::env::consts::DLL_SUFFIX));
        if let Some(library) = library {
            artifacts.insert(name, PathBuf::from(library));
        }
    }
    artifacts
}

/// The `xface` binary, built once for all tests.
pub fn xface_binary() -> &'static Path {
    static BINARY: OnceLock<PathBuf> = OnceLock::new();
    BINARY.get_or_init(|| {
        let built = cargo_build(&["-p", "xface-host", "--bin", "xface"], &[]);
        built
            .get("xface")
            .cloned()
            .unwrap_or_else(|| panic!("cargo built no `xface`: {built:?}"))
    })
}

/// A command running `xface` in `dir`; add arguments, environment and input as needed.
pub fn xface_command(dir: &Path) -> Command {
    let mut command = Command::new(xface_binary());
    command.current_dir(dir);
    command
}

/// What a run of `xface` did.
#[derive(Debug)]
pub struct Ran {
    /// How it exited.
    pub status: ExitStatus,
    /// Its standard output.
    pub stdout: String,
    /// Its standard error.
    pub stderr: String,
}

impl Ran {
    /// Whether it succeeded, and what it printed.
    pub fn parts(self) -> (bool, String, String) {
        (self.status.success(), self.stdout, self.stderr)
    }
}

/// Runs `xface ARGS` in `dir` to its end.
pub fn xface(args: &[&str], dir: &Path) -> Ran {
    let output = xface_command(dir)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run xface: {e}"));
    Ran {
        status: output.status,
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    }
}

/// A deterministic generator of numbers and bytes for abuse tests (SplitMix64): the same seed,
/// the same hostile input on every run.
pub struct Noise(pub u64);

impl Noise {
    /// The next number.
    #[allow(clippy::should_implement_trait)]
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// `count` bytes.
    pub fn bytes(&mut self, count: usize) -> Vec<u8> {
        (0..count).map(|_| (self.next() & 0xFF) as u8).collect()
    }

    /// A number below `bound`.
    pub fn below(&mut self, bound: usize) -> usize {
        (self.next() % bound as u64) as usize
    }
}

/// Writes a WAV of `seconds` of a quiet tone (16 kHz, mono, 16-bit).
pub fn write_wav(path: &Path, seconds: f64) {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut writer = hound::WavWriter::create(path, spec).expect("a WAV file can be created");
    for i in 0..(seconds * 16000.0) as usize {
        let sample = ((i as f64 * 0.05).sin() * 1000.0) as i16;
        writer
            .write_sample(sample)
            .expect("a WAV sample can be written");
    }
    writer.finalize().expect("a WAV file can be finished");
}

/// Held by the tests that keep both cores busy for long (Blender, Chromium, many `xface`
/// runs) and by those that count frames drawn in real time, so that the two never overlap.
pub fn exclusive() -> std::sync::MutexGuard<'static, ()> {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    // A test that panicked while holding it leaves nothing to clean up.
    LOCK.lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}
