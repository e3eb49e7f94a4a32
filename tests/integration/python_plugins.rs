//! Deformers in Python through the Python bridge (`plugins/python`): the examples on both heads,
//! the same fused product as Rust, the bridge's checks of what a module gives, the CLI, the
//! plugin path, and `compare` against Xface's raised cosine.
//!
//! They need `python3` with numpy, scipy and libigl (`pip install numpy scipy libigl`) and skip
//! visibly without them (in CI, where skips are failures, they fail).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use xface_host::compare::report::read_csv;
use xface_host::face::Face;
use xface_host::plugins::{PYTHON_BRIDGE_VARIABLE, Registry};
use xface_tests::{cargo_build, shared_file, skip, workspace, xface_command};

use super::c_plugins::{check_lift, face_under};
use super::deformers::{example, frame};
use super::plugins::library;

/// The bridge library, built with Python once for all tests; `Err` says why there is none.
pub fn bridge() -> Option<&'static Path> {
    static BRIDGE: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    let built = BRIDGE.get_or_init(|| {
        let probe = Command::new("python3")
            .args(["-c", "import numpy, scipy, igl"])
            .output();
        if let Err(why) = probe.as_ref().map_err(ToString::to_string).and_then(|o| {
            o.status
                .success()
                .then_some(())
                .ok_or_else(|| String::from_utf8_lossy(&o.stderr).into_owned())
        }) {
            return Err(format!(
                "python3 with numpy, scipy and libigl is not available (pip install numpy scipy libigl): {}",
                why.trim()
            ));
        }
        let folder = workspace().join("target/plugins");
        let artifacts = cargo_build(
            &[
                "-p",
                "xface-python",
                "--features",
                "python",
                "--target-dir",
                folder.to_str().unwrap(),
            ],
            &[],
        );
        Ok(artifacts["xface_python"].clone())
    });
    match built {
        Ok(path) => Some(path),
        Err(why) => {
            skip(why);
            None
        }
    }
}

fn module(relative: &str) -> PathBuf {
    workspace().join(relative)
}

const BIHARMONIC: &str = "plugins/examples/python/biharmonic.py";
const SCIPY_RBF: &str = "plugins/examples/python/scipy_rbf.py";
const GAUSSIAN: &str = "tests/data/python-plugins/gaussian.py";
const MISBEHAVING: &str = "tests/data/python-plugins/misbehaving.py";
const FAILS_LATE: &str = "tests/data/python-plugins/fails_late.py";

/// The built-ins and the Python modules, loaded through `bridge`.
fn registry_with(bridge: &Path, modules: &[&str]) -> Registry {
    let mut registry = Registry::with_builtins();
    for m in modules {
        registry.load_python_module(&module(m), bridge).unwrap();
    }
    registry
}

/// The heads to test on: the built-in one (`None`) and, with ../shared, the MakeHuman head.
fn heads() -> Vec<Option<PathBuf>> {
    let mut heads = vec![None];
    if shared_file("data/meshes/makehuman-head/anny_head_neutral.obj").is_some() {
        heads.push(Some(workspace().join("tests/data/makehuman-head.face.ron")));
    }
    heads
}

/// Every region's weight is 0 outside the zone of its influence's point, 1 at the point's own
/// vertex, and 0 (to `tolerance`) at the vertices of the zone's other feature points.
fn check_zones_and_handles(face: &Face, deformer: &str, tolerance: f32) {
    for region in &face.regions {
        let spec = &region.spec;
        let weights = region
            .linear_weights()
            .unwrap_or_else(|| panic!("{deformer} is linear ({})", region.name));
        let weight = |v: u32, c: u32| {
            weights
                .row(v as usize)
                .find(|&(column, _)| column == c)
                .map_or(0.0, |(_, w)| w)
        };
        for v in 0..spec.vertices.len() {
            for (c, w) in weights.row(v) {
                let zone = &spec.points[spec.influences[c as usize].point as usize].zone;
                assert!(
                    w == 0.0 || zone.binary_search(&(v as u32)).is_ok(),
                    "{deformer} {}: weight {w} at vertex {v} outside the zone of influence {c}",
                    region.name
                );
            }
        }
        for (c, influence) in spec.influences.iter().enumerate() {
            let point = &spec.points[influence.point as usize];
            let Some(own) = point.vertex else { continue };
            let at = weight(own, c as u32);
            assert!(
                (at - 1.0).abs() <= tolerance,
                "{deformer} {}: {at} at its point {}",
                region.name,
                point.name
            );
            if influence.falloff == xface_plugin_api::Falloff::Uniform {
                continue;
            }
            let handles = spec.solved_points();
            for other in handles.iter().map(|&p| &spec.points[p as usize]) {
                let Some(v) = other.vertex.filter(|&v| v != own) else {
                    continue;
                };
                if point.zone.binary_search(&v).is_ok() {
                    let at = weight(v, c as u32);
                    assert!(
                        at.abs() <= tolerance,
                        "{deformer} {}: {at} of {} at the other point {}",
                        region.name,
                        point.name,
                        other.name
                    );
                }
            }
        }
    }
}

#[test]
fn the_python_examples_put_the_feature_points_on_their_targets_and_nothing_outside_the_zones() {
    let Some(bridge) = bridge() else { return };
    let registry = registry_with(bridge, &[BIHARMONIC, SCIPY_RBF]);
    // Every FAP that moves a feature point of either head, at once.
    let faps: Vec<(u32, f32)> = (3..=68)
        .filter(|fap| !(23..=30).contains(fap) && !(48..=50).contains(fap))
        .map(|fap| (fap, if fap % 2 == 0 { 150.0 } else { -120.0 }))
        .collect();
    for head in heads() {
        for (deformer, tolerance) in [("biharmonic", 1e-6), ("scipy-rbf", 1e-4)] {
            let face = face_under(head.as_deref(), &registry, deformer, None)
                .unwrap_or_else(|e| panic!("{deformer} on {head:?}: {e}"));
            check_zones_and_handles(&face, deformer, tolerance);
            let mut pose = face.rest_pose();
            face.deform(&frame(&faps), &mut pose);
            assert!(pose.failures.is_empty(), "{:?}", pose.failures);
            let worst = face
                .feature_point_errors(&pose)
                .into_iter()
                .fold(0.0f32, f32::max);
            assert!(
                worst <= 1e-3 * face.size(),
                "{deformer} on {head:?}: a feature point {worst} from its target"
            );
        }
    }
}

#[test]
fn a_python_deformer_gives_the_rust_example_s_weights_and_the_same_fused_product() {
    let Some(bridge) = bridge() else { return };
    let mut registry = registry_with(bridge, &[GAUSSIAN]);
    registry
        .load_library(library("xface_example_gaussian"))
        .unwrap();
    let frames = [
        frame(&[(3, 315.0), (53, 110.0), (59, -60.0)]),
        frame(&[(3, -6.0), (54, 40.0), (60, 150.0), (31, 200.0)]),
    ];
    let grid = example();
    for config in [Some(grid.as_path()), None] {
        let rust = face_under(config, &registry, "gaussian", None).unwrap();
        let python = face_under(config, &registry, "gaussian-py", None).unwrap();
        // The same fused matrix, so the same work per frame.
        assert_eq!(
            rust.frame_layout().fused_weights,
            python.frame_layout().fused_weights,
            "{config:?}"
        );
        let (mut by_rust, mut by_python) = (rust.rest_pose(), python.rest_pose());
        for f in &frames {
            rust.deform(f, &mut by_rust);
            python.deform(f, &mut by_python);
            let far = by_rust
                .positions
                .iter()
                .zip(&by_python.positions)
                .flat_map(|(a, b)| (0..3).map(move |k| (a[k] - b[k]).abs()))
                .fold(0.0f32, f32::max);
            // numpy's float32 exp may differ from Rust's by an ulp or so.
            assert!(far <= 1e-5 * rust.size(), "{config:?}: {far}");
        }
    }
}

#[test]
fn python_deformers_that_break_the_rules_are_refused_with_what_they_broke() {
    let Some(bridge) = bridge() else { return };
    let registry = registry_with(bridge, &[MISBEHAVING, GAUSSIAN]);
    let grid = example();
    for (deformer, expected) in [
        (
            "raises",
            vec![
                "(deformer `raises`): Traceback (most recent call last):",
                "misbehaving.py\", line 11, in solve",
                "ValueError: no handle in region ",
            ],
        ),
        (
            "nan-weight",
            vec![
                "(deformer `nan-weight`): deformer failed: the weight of vertex 1, influence 0, is NaN",
            ],
        ),
        (
            "wrong-shape",
            vec!["(deformer `wrong-shape`): `wrong-shape`.bind returned weights of shape ("],
        ),
        (
            "wrong-type",
            vec![
                "(deformer `wrong-type`): `wrong-type`.bind returned a str; expected the weights (a numpy array or scipy sparse matrix of shape (",
            ],
        ),
        (
            "huge-sparse",
            vec!["`huge-sparse`.bind returned 10000000 weight entries for "],
        ),
        (
            "bad-apply",
            vec![
                "(deformer `bad-apply`): deformer failed: `bad-apply`.apply returned an array of shape (3, 2); expected (",
            ],
        ),
    ] {
        let err = face_under(Some(&grid), &registry, deformer, None)
            .err()
            .expect("refused");
        for part in expected {
            assert!(err.contains(part), "{deformer}: {part}\nnot in\n{err}");
        }
        assert!(err.contains("region `"), "names the region: {err}");
        assert!(
            !err.contains("xface python bridge"),
            "the bridge's frames: {err}"
        );
    }
    // The host carries on: the same registry still binds Python deformers that work.
    assert!(face_under(Some(&grid), &registry, "gaussian-py", None).is_ok());
    let err = face_under(Some(&grid), &registry, "gaussian-py", Some("(sigma: -1.0)"))
        .err()
        .expect("refused");
    assert!(
        err.contains("ValueError: sigma must be above 0, found -1.0"),
        "{err}"
    );
}

#[test]
fn a_python_deformer_that_is_not_linear_runs_every_frame() {
    let Some(bridge) = bridge() else { return };
    let registry = registry_with(bridge, &[MISBEHAVING]);
    let face = face_under(Some(&example()), &registry, "lift-py", None).unwrap();
    assert_eq!(face.nonlinear_regions().len(), face.regions.len());
    check_lift(&face);
}

#[test]
fn python_modules_that_cannot_load_say_why() {
    let Some(bridge) = bridge() else { return };
    let mut registry = Registry::with_builtins();
    let nothing = module("tests/data/python-plugins/nothing.py");
    let err = registry.load_python_module(&nothing, bridge).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "plugin {}: defines no deformer and no source: give it a class `Deformer` or `Source`, or list them in `DEFORMERS` or `SOURCES`",
            nothing.display()
        )
    );
    let broken = module("tests/data/python-plugins/broken.py");
    let err = registry
        .load_python_module(&broken, bridge)
        .unwrap_err()
        .to_string();
    assert!(err.contains("broken.py\", line 3"), "{err}");
    assert!(err.contains("SyntaxError: expected ':'"), "{err}");
    // The Rust plugin library is not the bridge.
    let err = registry
        .load_python_module(&module(GAUSSIAN), library("xface_example_gaussian"))
        .unwrap_err()
        .to_string();
    assert!(
        err.ends_with("is not the Python bridge (no loadable C plugin)"),
        "{err}"
    );
    assert!(
        registry
            .deformers()
            .iter()
            .all(|d| d.info.name != "gaussian-py")
    );
}

#[test]
fn a_comparison_stops_at_the_frame_a_python_deformer_fails_on() {
    let Some(bridge) = bridge() else { return };
    let dir = tempfile::tempdir().unwrap();
    let hello = workspace().join("configs/examples/hello.fap");
    let output = xface_command(dir.path())
        .env(PYTHON_BRIDGE_VARIABLE, bridge)
        .args([
            "--plugin",
            module(FAILS_LATE).to_str().unwrap(),
            "compare",
            "--fap",
        ])
        .arg(&hello)
        .args([
            "--deformer",
            "raised-cosine",
            "--deformer",
            "late-nan",
            "--no-video",
        ])
        .args(["-o", "report"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert_eq!(
        stderr.lines().last(),
        Some(
            "error: deformer `late-nan`: frame 12: region `cheeks` could not be deformed: \
             deformer failed: deformer `late-nan` moved face vertex 369 to [NaN, 0.0, 0.0]"
        ),
        "{stderr}"
    );
    assert!(
        !dir.path().join("report/metrics.csv").exists(),
        "no metrics for a comparison that could not run"
    );
}

#[test]
fn the_cli_uses_python_plugins_named_or_on_the_plugin_path() {
    let Some(bridge) = bridge() else { return };
    let dir = tempfile::tempdir().unwrap();
    let run = |args: &[&str], plugin_path: Option<&Path>| {
        let mut command = xface_command(dir.path());
        command.env(PYTHON_BRIDGE_VARIABLE, bridge).args(args);
        if let Some(folder) = plugin_path {
            command.env("XFACE_PLUGIN_PATH", folder);
        }
        let output = command.output().unwrap();
        (
            output.status.success(),
            String::from_utf8_lossy(&output.stdout).into_owned(),
            String::from_utf8_lossy(&output.stderr).into_owned(),
        )
    };
    let biharmonic = module(BIHARMONIC);
    let biharmonic = biharmonic.to_str().unwrap();
    let (ok, listed, stderr) = run(&["--plugin", biharmonic, "plugins", "list"], None);
    assert!(ok, "{stderr}");
    let line = listed
        .lines()
        .find(|l| l.starts_with("biharmonic 0.1.0"))
        .unwrap_or_else(|| panic!("{listed}"));
    assert!(line.contains(biharmonic), "{line}");
    assert!(listed.contains("bounded = 1.0"), "{listed}");
    let hello = workspace().join("configs/examples/hello.fap");
    let (ok, _, stderr) = run(
        &[
            "--plugin",
            biharmonic,
            "deform",
            "--fap",
            hello.to_str().unwrap(),
            "--frame",
            "40",
            "--deformer",
            "biharmonic",
            "--params",
            "(bounded: 0.0)",
            "-o",
            "out.obj",
        ],
        None,
    );
    assert!(ok, "{stderr}");
    assert!(dir.path().join("out.obj").exists());
    // A folder on the plugin path: its modules load, a broken one is said and skipped, a
    // private one (`_helpers.py`) is not a plugin.
    let folder = module("tests/data/python-plugins");
    let (ok, listed, stderr) = run(&["plugins", "list"], Some(&folder));
    assert!(ok, "{stderr}");
    for name in ["gaussian-py ", "raises ", "lift-py "] {
        assert!(listed.contains(name), "{name}: {listed}");
    }
    assert!(stderr.contains("broken.py"), "{stderr}");
    assert!(
        stderr.contains("nothing.py: defines no deformer"),
        "{stderr}"
    );
    assert!(!stderr.contains("_helpers"), "{stderr}");
    // No bridge where it is said to be.
    let mut command = xface_command(dir.path());
    let output = command
        .env(PYTHON_BRIDGE_VARIABLE, "/nowhere/libxface_python.so")
        .args(["--plugin", biharmonic, "plugins", "list"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(&format!(
            "plugin {biharmonic}: XFACE_PYTHON_BRIDGE names /nowhere/libxface_python.so, which is not a file; build it with `cargo build --release -p xface-python --features python`"
        )),
        "{stderr}"
    );
}

#[test]
fn compare_of_raised_cosine_and_biharmonic_on_joy_writes_a_full_report() {
    let Some(bridge) = bridge() else { return };
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let output = xface_command(dir.path())
        .env(PYTHON_BRIDGE_VARIABLE, bridge)
        .arg("--plugin")
        .arg(module(BIHARMONIC))
        .args([
            "compare",
            "--deformer",
            "raised-cosine",
            "--deformer",
            "biharmonic",
        ])
        .arg("--fap")
        .arg(&joy)
        .args(["--sheet-size", "64", "-o", "report"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let report = dir.path().join("report");
    let rows = read_csv(&report.join("metrics.csv")).unwrap();
    let frames = |name: &str| rows.iter().filter(|r| r.deformer == name).count();
    assert!(frames("raised-cosine") > 100, "{}", rows.len());
    assert_eq!(frames("biharmonic"), frames("raised-cosine"));
    let mut files: Vec<String> = std::fs::read_dir(&report)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    for file in [
        "index.html",
        "summary.json",
        "contact-sheet.png",
        "fp_error_max.svg",
    ] {
        assert!(files.iter().any(|f| f == file), "{file} not in {files:?}");
    }
}

#[test]
fn a_bridge_built_without_python_says_how_to_build_it() {
    // Needs no Python: the bridge's default build.
    let folder = workspace().join("target/python-bridge-without-python");
    let built = cargo_build(
        &[
            "-p",
            "xface-python",
            "--target-dir",
            folder.to_str().unwrap(),
        ],
        &[],
    );
    let without = &built["xface_python"];
    let err = Registry::with_builtins()
        .load_python_module(&module(GAUSSIAN), without)
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "plugin {}: the Python bridge {} was built without Python: build it with `cargo build --release -p xface-python --features python` (it needs Python 3 and its shared library, libpython3)",
            module(GAUSSIAN).display(),
            without.display()
        )
    );
}

const SOURCES: &str = "tests/data/python-plugins/sources.py";

/// The source `name` of the registry, opened with `params`, or the message it was refused with.
fn open_source(
    registry: &Registry,
    name: &str,
    params: Option<&str>,
) -> Result<Box<dyn xface_plugin_api::AnimationSource>, String> {
    registry
        .source(name)
        .map_err(|e| e.to_string())?
        .factory
        .create(params, &xface_plugin_api::SourceContext::default())
        .map_err(|e| e.to_string())
}

#[test]
fn a_python_source_gives_its_faps_weights_and_timing() {
    let Some(bridge) = bridge() else { return };
    let registry = registry_with(bridge, &[SOURCES]);
    let entry = registry.source("wave").unwrap();
    assert_eq!(
        entry.info.description,
        "the jaw opens once a second; a smile grows over the take"
    );
    let params: Vec<_> = entry.info.params.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(params, ["amplitude", "seconds"]);
    let mut wave = open_source(&registry, "wave", Some("(amplitude: 300, seconds: 4)")).unwrap();
    let timing = wave.timing();
    assert_eq!(
        (timing.duration, timing.frame_rate),
        (Some(4.0), Some(25.0))
    );
    let mut state = xface_plugin_api::FaceState::new();
    wave.sample(0.5, &mut state).unwrap();
    let fap = |n| state.faps.get(xface_plugin_api::FapId::new(n).unwrap());
    assert_eq!(fap(3), Some(300.0));
    assert_eq!(fap(53), Some(75.0));
    assert_eq!(fap(4), None, "a FAP the source does not set stays absent");
    assert_eq!(state.weight("smile"), 0.125);
    // Back in time: a source is sampled where the player asks.
    wave.sample(0.0, &mut state).unwrap();
    assert_eq!(
        state.faps.get(xface_plugin_api::FapId::new(3).unwrap()),
        Some(0.0)
    );

    let numbers = tempfile::tempdir().unwrap();
    let input = numbers.path().join("jaw.txt");
    std::fs::write(&input, "10\n20\n30\n").unwrap();
    let params = format!("(input: {:?})", input.to_str().unwrap());
    let mut readout = open_source(&registry, "readout", Some(&params)).unwrap();
    assert_eq!(readout.timing().duration, Some(0.3));
    readout.sample(0.15, &mut state).unwrap();
    assert_eq!(
        state.faps.get(xface_plugin_api::FapId::new(3).unwrap()),
        Some(20.0)
    );
}

#[test]
fn python_sources_that_break_the_contract_are_refused_with_their_traceback() {
    let Some(bridge) = bridge() else { return };
    let registry = registry_with(bridge, &[SOURCES]);
    let sampled = |name: &str, time: f64| {
        let mut source = open_source(&registry, name, None).unwrap();
        let mut state = xface_plugin_api::FaceState::new();
        source
            .sample(0.0, &mut state)
            .and_then(|()| source.sample(time, &mut state))
    };
    let err = sampled("raises-in-sample", 1.0).unwrap_err().to_string();
    for part in [
        "source failed: source `raises-in-sample` at 0.000 s: Traceback (most recent call last):",
        "sources.py\", line 67, in lookup",
        "KeyError: 0",
    ] {
        assert!(err.contains(part), "{part}\nnot in\n{err}");
    }
    assert!(
        !err.contains("xface python bridge"),
        "the bridge's frames: {err}"
    );
    assert_eq!(
        sampled("wrong-shape", 1.0).unwrap_err().to_string(),
        "source failed: source `wrong-shape` at 0.000 s: `wrong-shape`.sample returned FAP values of shape (3,); expected (2,): a value per FAP in `faps`"
    );
    assert_eq!(
        sampled("nan-value", 1.0).unwrap_err().to_string(),
        "source failed: source `nan-value` at 1.000 s: `nan-value`.sample returned FAP values with nan at index 1"
    );
    assert_eq!(
        open_source(&registry, "bad-fap", None).err().unwrap(),
        "source `bad-fap`: `bad-fap`.open returned a stream that sets FAP 2; FAPs are 3 to 68"
    );
    let err = open_source(
        &registry,
        "raises-in-open",
        Some("(input: \"/no/such/file\")"),
    )
    .err()
    .unwrap();
    assert!(
        err.starts_with("source `raises-in-open`: Traceback"),
        "{err}"
    );
    assert!(
        err.contains("FileNotFoundError: [Errno 2] No such file or directory: '/no/such/file'"),
        "{err}"
    );
    assert_eq!(
        open_source(&registry, "wave", Some("(amplitud: 3)"))
            .err()
            .unwrap(),
        "param `amplitud`: not a param of `wave` (did you mean `amplitude`?); its params: amplitude, seconds"
    );
    // The host carries on: the same registry still opens and samples a source that works.
    let mut wave = open_source(&registry, "wave", None).unwrap();
    wave.sample(0.5, &mut xface_plugin_api::FaceState::new())
        .unwrap();
}
