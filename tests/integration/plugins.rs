//! Dynamic plugins for real: the tests build the plugin libraries with cargo, load them, and
//! compare them with the statically linked deformers.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use xface_host::plugins::{Origin, PluginError, Registry};
use xface_plugin_api::ffi::PLUGIN_ABI_VERSION;
use xface_tests::{cargo_build, skip, workspace, xface_binary};

use super::deformers::{example, frame, load};

/// The plugin libraries (the built-ins as plugins and the examples) and the `xface` binary,
/// built once for all tests.
///
/// The plugins build in a target folder of their own: a crate that is also a `cdylib` gets
/// file names without a hash, so its plugin build would replace the very library the host's
/// own build linked (and the doc tests would find the wrong one).
pub fn built() -> &'static BTreeMap<String, PathBuf> {
    static BUILT: OnceLock<BTreeMap<String, PathBuf>> = OnceLock::new();
    BUILT.get_or_init(|| {
        let plugins = workspace().join("target/plugins");
        let mut built = cargo_build(
            &[
                "-p",
                "xface-raised-cosine",
                "-p",
                "xface-rbf",
                "-p",
                "xface-ffd",
                "-p",
                "xface-example-gaussian",
                "-p",
                "xface-example-idle",
                "--features",
                "xface-raised-cosine/plugin,xface-rbf/plugin,xface-ffd/plugin",
                "--target-dir",
                plugins.to_str().unwrap(),
            ],
            &[],
        );
        built.insert("xface".to_owned(), xface_binary().to_owned());
        built
    })
}

pub fn library(name: &str) -> &'static Path {
    built()
        .get(name)
        .unwrap_or_else(|| panic!("{name} was not built: {:?}", built().keys()))
}

fn dynamic_registry() -> Registry {
    let mut registry = Registry::empty();
    for name in [
        "xface_raised_cosine",
        "xface_rbf",
        "xface_ffd",
        "xface_example_gaussian",
    ] {
        registry.load_library(library(name)).unwrap();
    }
    registry
}

#[test]
fn several_plugins_load_side_by_side() {
    let registry = dynamic_registry();
    let loaded: Vec<(&str, Origin)> = registry
        .deformers()
        .iter()
        .map(|e| (e.info.name.as_str(), e.origin.clone()))
        .collect();
    let expected: Vec<(&str, Origin)> = [
        ("raised-cosine", "xface_raised_cosine"),
        ("rbf", "xface_rbf"),
        ("ffd", "xface_ffd"),
        ("gaussian", "xface_example_gaussian"),
    ]
    .into_iter()
    .map(|(deformer, lib)| (deformer, Origin::Library(library(lib).to_owned())))
    .collect();
    assert_eq!(loaded, expected, "each library is its own root module");
}

#[test]
fn dynamic_deformers_give_bit_identical_vertices_to_the_static_ones() {
    let (dynamic, builtin) = (dynamic_registry(), Registry::with_builtins());
    let frames = [
        frame(&[(3, 315.0), (53, 110.0), (59, -60.0)]),
        frame(&[(3, -6.0), (54, 40.0), (60, 150.0), (48, 1414.0)]),
    ];
    for deformer in ["raised-cosine", "rbf", "ffd"] {
        let (a, b) = (
            load(&example(), &dynamic, Some(deformer)),
            load(&example(), &builtin, Some(deformer)),
        );
        let (mut pa, mut pb) = (a.rest_pose(), b.rest_pose());
        for f in &frames {
            a.deform(f, &mut pa);
            b.deform(f, &mut pb);
            let bits = |p: &[[f32; 3]]| {
                p.iter()
                    .flat_map(|v| v.map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&pa.positions), bits(&pb.positions), "{deformer}");
            assert_eq!(bits(&pa.normals), bits(&pb.normals), "{deformer}");
        }
    }
}

#[test]
fn the_example_plugin_deforms_a_face_through_its_config() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        example().with_file_name("grid.obj"),
        dir.path().join("grid.obj"),
    )
    .unwrap();
    let text = std::fs::read_to_string(example()).unwrap().replace(
        "    fapu: Computed,",
        "    fapu: Computed,\n    every_region: Some(DeformerChoice(name: \"gaussian\", params: (sigma: 0.3))),",
    );
    let config = dir.path().join("gaussian.face.ron");
    std::fs::write(&config, text).unwrap();
    let mut registry = Registry::with_builtins();
    registry
        .load_library(library("xface_example_gaussian"))
        .unwrap();
    let face = load(&config, &registry, None);
    assert!(face.regions.iter().all(|r| r.deformer == "gaussian"));
    let mut pose = face.rest_pose();
    face.deform(&frame(&[(3, 300.0)]), &mut pose);
    let rest = &face.meshes[0].positions;
    assert!(
        (pose.positions[94][1] - (rest[94][1] - 300.0 * 10.0 / 1024.0)).abs() < 1e-5,
        "the chin reaches its target"
    );
    assert!(
        pose.positions[85][1] < rest[85][1] && pose.positions[85][1] > pose.positions[94][1],
        "its neighbour follows, less"
    );
    assert_eq!(pose.positions[0], rest[0]);
}

#[test]
fn a_plugin_of_another_abi_version_is_refused() {
    // A separate target folder: the override recompiles the plugin API, which must not
    // disturb the workspace's own build.
    let target = workspace().join("target/abi-mismatch");
    let built = cargo_build(
        &[
            "-p",
            "xface-example-gaussian",
            "--target-dir",
            target.to_str().unwrap(),
        ],
        &[("XFACE_PLUGIN_ABI_OVERRIDE", "9.9.0")],
    );
    let path = &built["xface_example_gaussian"];
    let err = Registry::with_builtins().load_library(path).unwrap_err();
    assert!(matches!(err, PluginError::WrongVersion { .. }), "{err:?}");
    assert_eq!(
        err.to_string(),
        format!(
            "plugin {}: built for plugin ABI 9.9.0, but this host speaks plugin ABI {PLUGIN_ABI_VERSION}; rebuild the plugin against xface-plugin-api {PLUGIN_ABI_VERSION}",
            path.display()
        )
    );
}

#[test]
fn a_plugin_of_another_layout_is_refused() {
    // `xface_layout_probe` adds a field to the region the host hands a deformer: the plugin's
    // types no longer have the host's layout. A separate target folder, as above.
    let target = workspace().join("target/layout-mismatch");
    let built = cargo_build(
        &[
            "-p",
            "xface-example-gaussian",
            "--target-dir",
            target.to_str().unwrap(),
        ],
        &[("RUSTFLAGS", "--cfg xface_layout_probe")],
    );
    let path = &built["xface_example_gaussian"];
    let err = Registry::with_builtins().load_library(path).unwrap_err();
    assert!(matches!(err, PluginError::WrongLayout { .. }), "{err:?}");
    let message = err.to_string();
    let expected = format!(
        "plugin {}: its plugin interface does not match this host's (built against a different xface-plugin-api or abi_stable): ",
        path.display()
    );
    assert!(message.starts_with(&expected), "{message}");
    assert!(message.contains("FfiRegion"), "names the type: {message}");
}

#[test]
fn a_library_that_is_not_a_plugin_is_refused() {
    let candidates = [
        "/lib/x86_64-linux-gnu/libm.so.6",
        "/usr/lib/x86_64-linux-gnu/libm.so.6",
        "/lib64/libm.so.6",
        "/usr/lib/libm.so.6",
    ];
    let Some(libm) = candidates.iter().map(Path::new).find(|p| p.exists()) else {
        skip("no system libm found to load as a non-plugin library");
        return;
    };
    let err = Registry::empty().load_library(libm).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "plugin {}: not an Xface-rs plugin (it exports no Xface-rs root module; was it built with export_deformers!?)",
            libm.display()
        )
    );
}

#[test]
fn plugins_list_shows_where_each_deformer_comes_from() {
    let gaussian = library("xface_example_gaussian");
    let output = Command::new(xface_binary())
        .arg("--plugin")
        .arg(gaussian)
        .args(["plugins", "list"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8_lossy(&output.stdout);
    let version = env!("CARGO_PKG_VERSION");
    for line in [
        &format!("raised-cosine {version} (built-in)"),
        &format!("rbf {version} (built-in)"),
        &format!("ffd {version} (built-in)"),
        &format!("gaussian 0.1.0 ({})", gaussian.display()),
        "  - sigma = 0.4: width of the bell as a fraction of the zone's radius",
    ] {
        assert!(
            text.lines().any(|l| l == line),
            "missing {line:?} in:\n{text}"
        );
    }
}

#[test]
fn plugins_are_found_in_the_folders_of_xface_plugin_path() {
    let dir = tempfile::tempdir().unwrap();
    let gaussian = library("xface_example_gaussian");
    let copy = dir.path().join(gaussian.file_name().unwrap());
    std::fs::copy(gaussian, &copy).unwrap();
    std::fs::write(
        dir.path().join("notes.txt"),
        "not a library, and not named like one",
    )
    .unwrap();
    let output = Command::new(xface_binary())
        .env("XFACE_PLUGIN_PATH", dir.path())
        .args(["plugins", "list"])
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(
        text.contains(&format!("gaussian 0.1.0 ({})", copy.display())),
        "{text}"
    );

    let output = Command::new(xface_binary())
        .args(["--plugin", "/nonexistent/libplugin.so", "plugins", "list"])
        .output()
        .unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&output.stderr),
        "error: plugin /nonexistent/libplugin.so: no such file\n"
    );
}
