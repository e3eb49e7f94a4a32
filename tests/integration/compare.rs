//! `xface compare`: zero against itself and against the same deformer loaded dynamically, a
//! known feature-point error, a folding deformer caught, a report that reads back whole and
//! repeats.

use std::path::Path;
use std::process::Command;
use std::sync::Arc;

use xface_host::compare::report::{Summary, read_csv};
use xface_host::compare::{Contender, Result, compare, load_contenders};
use xface_host::config::{ConfigFile, DeformerChoice};
use xface_host::plugins::{Origin, Registry};
use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, FaceState, FapId, PluginInfo, Region, Vec3,
};

use super::builtin_head::config_path;
use super::plugins::library;
use xface_tests::xface_binary;

fn contender(name: &str) -> Contender {
    Contender {
        label: name.to_owned(),
        choice: DeformerChoice {
            name: name.to_owned(),
            params: None,
        },
    }
}

/// A few frames of the built-in head: joy, an open jaw, a blink.
fn states() -> Vec<FaceState> {
    [("joy", 1.0), ("A", 1.0), ("blink", 1.0), ("surprise", 0.6)]
        .iter()
        .map(|&(target, w)| {
            let mut state = FaceState::new();
            state.set_weight(target, w);
            state
        })
        .collect()
}

fn run(
    file: &ConfigFile,
    registry: &Registry,
    contenders: &[Contender],
    states: &[FaceState],
) -> Vec<Result> {
    let loaded = load_contenders(file, registry, contenders, None).unwrap();
    compare(loaded, registry, states, 25.0, 0, &|| {}).unwrap()
}

#[test]
fn a_deformer_against_itself_differs_by_nothing() {
    let file = ConfigFile::read(&config_path()).unwrap();
    let registry = Registry::with_builtins();
    let mut twin = contender("rbf");
    twin.label = "rbf again".into();
    let results = run(&file, &registry, &[contender("rbf"), twin], &states());
    for row in &results[1].frames {
        assert_eq!(
            (row.diff_rms, row.diff_max),
            (0.0, 0.0),
            "frame {}",
            row.frame
        );
    }
    let (a, b) = (&results[0].frames, &results[1].frames);
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            (x.fp_error_max, x.laplacian_rms, x.inverted),
            (y.fp_error_max, y.laplacian_rms, y.inverted)
        );
    }
}

#[test]
fn raised_cosine_static_and_dynamic_differ_by_nothing() {
    let file = ConfigFile::read(&config_path()).unwrap();
    let builtin = Registry::with_builtins();
    let mut dynamic = Registry::empty();
    dynamic
        .load_library(library("xface_raised_cosine"))
        .unwrap();
    let mut loaded = load_contenders(&file, &builtin, &[contender("raised-cosine")], None).unwrap();
    let mut plugin = load_contenders(&file, &dynamic, &[contender("raised-cosine")], None).unwrap();
    plugin[0].0.label = "raised-cosine (plugin)".into();
    loaded.append(&mut plugin);
    let results = compare(loaded, &builtin, &states(), 25.0, 0, &|| {}).unwrap();
    assert!(
        results[1].frames.iter().all(|r| r.diff_max == 0.0),
        "{:?}",
        results[1].frames
    );
}

/// Two feature points of one region whose zones hold each other: a mouth corner pulled out
/// by FAP 53 and the other corner, asked to stay.
fn pair_config(dir: &Path) -> ConfigFile {
    let grid = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/examples/grid.obj");
    let text = format!(
        "FaceConfig(schema: 1, name: \"pair\", meshes: [Mesh(source: File({grid:?}), parts: [Part(name: \"skin\", role: Skin)])],\n\
         fapu: Explicit((es0: 60, irisd0: 20, ens0: 40, mns0: 10, mw0: 40)),\n\
         feature_points: [FeaturePoint(point: \"8.3\", part: \"skin\", vertex: 69), FeaturePoint(point: \"8.4\", part: \"skin\", vertex: 65)],\n\
         regions: [Region(name: \"pair\", part: \"skin\", deformer: \"raised-cosine\", points: [\n\
           ZonePoint(point: \"8.3\", zone: Radius(45.0), influences: [Influence(fap: 53, weight: 0.5)]),\n\
           ZonePoint(point: \"8.4\", zone: Radius(45.0), influences: [Influence(fap: 54, weight: 0.5)]),\n\
         ])])\n",
        grid = grid.display().to_string()
    );
    let path = dir.join("pair.face.ron");
    std::fs::write(&path, text).unwrap();
    ConfigFile::read(&path).unwrap()
}

#[test]
fn feature_point_accuracy_shows_the_overlap_raised_cosine_cannot_undo() {
    let dir = tempfile::tempdir().unwrap();
    let file = pair_config(dir.path());
    let registry = Registry::with_builtins();
    let mut state = FaceState::new();
    state.faps.set(FapId::new(53).unwrap(), 512.0);
    let results = run(
        &file,
        &registry,
        &[contender("raised-cosine"), contender("rbf")],
        &[state],
    );
    // 8.3 pulls by 2·0.5·512·MW0/1024 = 20; raised cosine drags 8.4, 40 away, by
    // 0.5·(1 + cos(π·40/d_max))·20, d_max the farthest vertex of 8.3's zone (√(20² + 40²)).
    let d_max = (20.0f64.powi(2) + 40.0f64.powi(2)).sqrt();
    let expected = 0.5 * (1.0 + (std::f64::consts::PI * 40.0 / d_max).cos()) * 20.0;
    let rc = &results[0].frames[0];
    assert!(
        (rc.fp_error_max - expected).abs() < 1e-4,
        "raised cosine {} vs {expected}",
        rc.fp_error_max
    );
    assert!(
        (rc.fp_error_mean - expected / 2.0).abs() < 1e-4,
        "one of two points is off"
    );
    let rbf = &results[1].frames[0];
    assert!(
        rbf.fp_error_max < 1e-4,
        "rbf lands both points: {}",
        rbf.fp_error_max
    );
    assert!(rbf.diff_max > 0.1 && rbf.worst_region == "pair", "{rbf:?}");
}

/// A deliberately bad deformer: mirrors its region about the first feature point whenever a
/// control moves, turning every triangle over.
struct Folder;

struct Folded(Vec<Vec3>, f32);

impl Deformer for Folder {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "folder",
            "0.0.1",
            "folds its region (a test of the inversion metric)",
        )
    }
    fn bind(
        &self,
        region: &Region,
        _: Option<&str>,
    ) -> std::result::Result<Box<dyn BoundDeformer>, DeformerError> {
        let centre = region.points.first().map_or(0.0, |p| p.position[0]);
        Ok(Box::new(Folded(region.vertices.clone(), centre)))
    }
}

impl BoundDeformer for Folded {
    fn apply(&self, controls: &[Vec3], out: &mut [Vec3]) -> std::result::Result<(), DeformerError> {
        let moved = controls.iter().any(|c| *c != [0.0; 3]);
        for (o, v) in out.iter_mut().zip(&self.0) {
            *o = if moved {
                [2.0 * (self.1 - v[0]), 0.0, 0.0]
            } else {
                [0.0; 3]
            };
        }
        Ok(())
    }
}

#[test]
fn a_folding_deformer_is_caught_by_the_inversion_metric() {
    let file = ConfigFile::read(&config_path()).unwrap();
    let mut registry = Registry::with_builtins();
    registry
        .register_deformer(Arc::new(Folder), Origin::BuiltIn)
        .unwrap();
    let results = run(
        &file,
        &registry,
        &[contender("raised-cosine"), contender("folder")],
        &states(),
    );
    let worst = |r: &Result| r.frames.iter().map(|f| f.inverted).max().unwrap();
    assert_eq!(
        worst(&results[0]),
        0,
        "raised cosine folds nothing on these frames"
    );
    assert!(
        worst(&results[1]) > 100,
        "the folder turns triangles over: {}",
        worst(&results[1])
    );
    assert_eq!(results[1].version, "0.0.1");
}

fn xface_compare(dir: &Path, output: &str) -> String {
    let hello = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/examples/hello.fap");
    let result = Command::new(xface_binary())
        .current_dir(dir)
        .args(["compare", "--fap"])
        .arg(&hello)
        .args([
            "--deformer",
            "raised-cosine",
            "--deformer",
            "rbf",
            "--deformer",
            "ffd",
        ])
        .args(["--fps", "10", "--sheet-size", "48", "-o", output])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&result.stdout).into_owned();
    assert!(
        result.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&result.stderr)
    );
    stdout
}

#[test]
fn the_contact_sheet_labels_its_rows_with_the_deformers_and_its_columns_with_the_times() {
    if !super::render::has_adapter() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    xface_compare(dir.path(), "report");
    let sheet = image::open(dir.path().join("report/contact-sheet.png"))
        .unwrap()
        .to_rgb8();
    // Pictures of 48 pixels: five times, three deformers and two heat maps; a 43-pixel label
    // column on the left and a 24-pixel strip on top.
    assert_eq!(sheet.dimensions(), (43 + 5 * 48, 24 + 5 * 48));
    let ink = |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>| {
        ys.flat_map(|y| xs.clone().map(move |x| (x, y)))
            .filter(|&(x, y)| sheet.get_pixel(x, y).0.iter().all(|&c| c > 0xa0))
            .count()
    };
    for row in 0..5 {
        let band = 24 + row * 48..24 + (row + 1) * 48;
        assert!(ink(0..43, band) > 10, "row {row} has no label");
    }
    for column in 0..5 {
        let band = 43 + column * 48..43 + (column + 1) * 48;
        assert!(ink(band, 0..24) > 10, "column {column} has no time");
    }
}

#[test]
fn the_side_by_side_video_shows_every_frame_under_each_deformer_labelled() {
    if !super::render::has_adapter() {
        return;
    }
    if Command::new("ffprobe").arg("-version").output().is_err() {
        xface_tests::skip("ffmpeg is not installed (apt-get install ffmpeg; CI installs it)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let stdout = xface_compare(dir.path(), "report");
    assert!(stdout.contains(", side-by-side.mp4"), "{stdout}");
    let video = dir.path().join("report/side-by-side.mp4");
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=width,height,nb_read_frames"])
        .args(["-of", "csv=p=0"])
        .arg(&video)
        .output()
        .unwrap();
    // Three pictures of 48 pixels in a row, a 24-pixel strip above (the deformers) and below
    // (the time); hello.fap's 4 s at 10 fps.
    assert_eq!(String::from_utf8_lossy(&probe.stdout).trim(), "144,96,40");
    let still = dir.path().join("frame.png");
    let extracted = Command::new("ffmpeg")
        .args(["-v", "error", "-i"])
        .arg(&video)
        .args(["-vf", "select=eq(n\\,20)", "-frames:v", "1"])
        .arg(&still)
        .output()
        .unwrap();
    assert!(extracted.status.success(), "{extracted:?}");
    let frame = image::open(&still).unwrap().to_rgb8();
    let count =
        |xs: std::ops::Range<u32>, ys: std::ops::Range<u32>, keep: &dyn Fn(&[u8]) -> bool| {
            ys.flat_map(|y| xs.clone().map(move |x| (x, y)))
                .filter(|&(x, y)| keep(&frame.get_pixel(x, y).0))
                .count()
        };
    let ink = |p: &[u8]| p.iter().all(|&c| c > 0xa0);
    // The renderer's background is #26282e; the head is lighter.
    let face = |p: &[u8]| p.iter().map(|&c| u32::from(c)).sum::<u32>() > 3 * 0x50;
    for column in 0..3 {
        let band = column * 48..(column + 1) * 48;
        assert!(
            count(band.clone(), 0..24, &ink) > 10,
            "picture {column} has no label"
        );
        assert!(
            count(band, 24..72, &face) > 48 * 48 / 4,
            "picture {column} shows no face"
        );
    }
    assert!(count(0..144, 72..96, &ink) > 10, "the frame has no time");
}

#[test]
fn the_report_reads_back_whole_and_repeats() {
    let dir = tempfile::tempdir().unwrap();
    let stdout = xface_compare(dir.path(), "first");
    assert!(stdout.starts_with("deformer "), "{stdout}");
    for name in ["raised-cosine", "rbf", "ffd"] {
        assert!(stdout.contains(&format!("\n{name} ")), "{stdout}");
    }
    let rows = read_csv(&dir.path().join("first/metrics.csv")).unwrap();
    // hello.fap is 4 s: 40 frames at 10 fps, for each of three deformers.
    assert_eq!(rows.len(), 120);
    for name in ["raised-cosine", "rbf", "ffd"] {
        let frames: Vec<u32> = rows
            .iter()
            .filter(|r| r.deformer == name)
            .map(|r| r.row.frame)
            .collect();
        assert_eq!(frames, (0..40).collect::<Vec<_>>(), "{name}");
    }
    let summary: Summary = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("first/summary.json")).unwrap(),
    )
    .unwrap();
    let labels: Vec<&str> = summary.deformers.iter().map(|d| d.label.as_str()).collect();
    assert_eq!(labels, ["raised-cosine", "rbf", "ffd"]);
    assert_eq!(
        (summary.frames, summary.fps, summary.reference.as_str()),
        (40, 10.0, "raised-cosine")
    );
    let fap = summary.inputs.iter().find(|i| i.role == "fap").unwrap();
    assert_eq!(fap.sha256.len(), 64);
    assert!(
        summary
            .deformers
            .iter()
            .all(|d| d.origin == "built-in" && !d.version.is_empty())
    );
    for file in ["index.html", "fp_error_max.svg", "diff_rms.svg"] {
        assert!(dir.path().join("first").join(file).exists(), "{file}");
    }
    // The same inputs give the same numbers (all but the timings).
    xface_compare(dir.path(), "second");
    let again = read_csv(&dir.path().join("second/metrics.csv")).unwrap();
    for (a, b) in rows.iter().zip(&again) {
        let (mut a, mut b) = (a.clone(), b.clone());
        a.row.apply_us = 0.0;
        b.row.apply_us = 0.0;
        assert_eq!(a, b);
    }
    let existing = Command::new(xface_binary())
        .current_dir(dir.path())
        .args([
            "compare",
            "--fap",
            "x.fap",
            "--deformer",
            "rbf",
            "-o",
            "first",
        ])
        .output()
        .unwrap();
    assert_eq!(existing.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&existing.stderr).contains("holds a report already; pass --force")
    );
}
