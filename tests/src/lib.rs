//! Helpers for the integration tests: where the shared real data is, and skipping visibly
//! when it is not there (a user's fresh clone has no `../shared`).

use std::io::Write;
use std::path::PathBuf;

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
            // Written straight to stderr: the test harness captures `eprintln!` in passing
            // tests, and a skip must be seen.
            let notice = format!(
                "SKIPPED: ../shared/{relative} is not available (tests on real data need ../shared)\n"
            );
            let _ = std::io::stderr().write_all(notice.as_bytes());
            None
        }
    }
}
