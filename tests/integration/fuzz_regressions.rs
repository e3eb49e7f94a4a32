//! The fuzz targets' regression corpus, replayed: every input that once crashed, hung or
//! exhausted a reader (and the hostile inputs of the hardening issue) runs through its target
//! here on every `cargo test`, no nightly toolchain needed. Each must come back — an error is
//! fine — within a bound.

use std::time::{Duration, Instant};

use xface_tests::fuzz::TARGETS;
use xface_tests::workspace;

/// The longest one input may take, unoptimised.
const PATIENCE: Duration = Duration::from_secs(20);

#[test]
fn every_regression_input_comes_back_cleanly() {
    let root = workspace().join("tests/fuzz/regressions");
    let mut replayed = 0;
    for (name, target) in TARGETS {
        let folder = root.join(name);
        let mut files: Vec<_> = std::fs::read_dir(&folder)
            .unwrap_or_else(|e| panic!("{}: {e}", folder.display()))
            .map(|entry| entry.unwrap().path())
            .filter(|path| path.is_file())
            .collect();
        files.sort();
        for file in files {
            let data = std::fs::read(&file).unwrap();
            let started = Instant::now();
            target(&data);
            let took = started.elapsed();
            assert!(took < PATIENCE, "{} took {took:?}", file.display());
            replayed += 1;
        }
    }
    assert!(replayed >= 20, "the corpus has {replayed} inputs");
}

#[test]
fn every_target_reads_the_projects_own_files() {
    let seeds = [
        ("fap", "configs/examples/hello.fap"),
        ("face_config", "configs/makehuman-head.face.ron"),
        ("face_config", "configs/procedural-head.face.ron"),
        ("face_config", "configs/examples/grid.face.ron"),
        ("obj", "configs/examples/grid.obj"),
        ("placement", "tests/data/makehuman-head.placement.ron"),
        ("pipeline", "configs/client/festival.pipeline.ron"),
    ];
    for (name, file) in seeds {
        let (_, target) = TARGETS.iter().find(|(n, _)| *n == name).unwrap();
        target(&std::fs::read(workspace().join(file)).unwrap());
    }
    for (name, target) in TARGETS {
        let folder = workspace().join("tests/fuzz/seeds").join(name);
        for entry in std::fs::read_dir(&folder).into_iter().flatten() {
            target(&std::fs::read(entry.unwrap().path()).unwrap());
        }
    }
}
