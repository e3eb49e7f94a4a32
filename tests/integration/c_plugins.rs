//! Deformers in C (`plugins/c/xface_deformer.h`): the example built with the system's C
//! compiler, loaded, and bit-identical to the same deformer in Rust; the host's checks on what
//! a C plugin gives it.

use std::path::{Path, PathBuf};
use std::process::Command;

use xface_host::config::{ConfigFile, DeformerChoice};
use xface_host::face::{Face, LoadOptions, load_face, open_face};
use xface_host::plugins::{C_ABI_VERSION, Registry};
use xface_tests::{skip, workspace, xface};

use super::deformers::{example, frame};
use super::plugins::library;

/// Compiles `source` (relative to the workspace) into a C plugin named `name` with `flags`;
/// `None`, said, without a C compiler.
fn compile(source: &str, name: &str, flags: &[&str]) -> Option<PathBuf> {
    if Command::new("cc").arg("--version").output().is_err() {
        skip("no C compiler `cc` (apt-get install gcc)");
        return None;
    }
    let folder = workspace().join("target/c-plugins");
    std::fs::create_dir_all(&folder).unwrap();
    let library = folder.join(format!("lib{name}.so"));
    let output = Command::new("cc")
        .args([
            "-shared",
            "-fPIC",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Werror",
        ])
        .arg("-I")
        .arg(workspace().join("plugins/c"))
        .args(flags)
        .arg(workspace().join(source))
        .arg("-o")
        .arg(&library)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "cc failed on {source}:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    Some(library)
}

fn c_gaussian() -> Option<PathBuf> {
    compile("plugins/examples/c-gaussian/gaussian.c", "gaussian_c", &[])
}

fn misbehaving() -> Option<PathBuf> {
    compile("tests/data/c-plugins/misbehaving.c", "misbehaving", &[])
}

/// A face (`None`: the built-in head) with every region under `deformer` and `params`.
pub fn face_under(
    config: Option<&Path>,
    registry: &Registry,
    deformer: &str,
    params: Option<&str>,
) -> Result<Face, String> {
    let options = LoadOptions {
        deformer: Some(DeformerChoice::new(deformer, params).unwrap()),
        ..Default::default()
    };
    open_face(config, registry, &options)
        .map(|loaded| loaded.face)
        .map_err(|e| e.to_string())
}

fn bits(positions: &[[f32; 3]]) -> Vec<u32> {
    positions.iter().flat_map(|v| v.map(f32::to_bits)).collect()
}

#[test]
fn the_c_example_gives_bit_identical_vertices_to_the_rust_example() {
    let Some(c_library) = c_gaussian() else {
        return;
    };
    let mut registry = Registry::with_builtins();
    registry
        .load_library(library("xface_example_gaussian"))
        .unwrap();
    let names = registry.load_library(&c_library).unwrap();
    assert_eq!(names, ["gaussian-c"]);
    let frames = [
        frame(&[(3, 315.0), (53, 110.0), (59, -60.0)]),
        frame(&[
            (3, -6.0),
            (54, 40.0),
            (60, 150.0),
            (48, 1414.0),
            (31, 200.0),
        ]),
    ];
    let grid = example();
    for (config, params) in [
        (Some(grid.as_path()), None),
        (Some(grid.as_path()), Some("(sigma: 0.25)")),
        (None, None),
        (None, Some("(sigma: 0.7)")),
    ] {
        let rust = face_under(config, &registry, "gaussian", params).unwrap();
        let c = face_under(config, &registry, "gaussian-c", params).unwrap();
        assert_eq!(
            rust.frame_layout().fused_weights,
            c.frame_layout().fused_weights,
            "{config:?} {params:?}"
        );
        let (mut by_rust, mut by_c) = (rust.rest_pose(), c.rest_pose());
        for f in &frames {
            rust.deform(f, &mut by_rust);
            c.deform(f, &mut by_c);
            assert_eq!(
                bits(&by_rust.positions),
                bits(&by_c.positions),
                "{config:?} {params:?}"
            );
            assert_ne!(
                by_c.positions,
                c.rest_pose().positions,
                "the frame moves the face"
            );
        }
    }
}

#[test]
fn a_c_plugin_of_another_header_version_is_refused_before_any_call() {
    // Its `xface_deformers` aborts the process: the test would die if the host called it.
    let Some(path) = compile(
        "tests/data/c-plugins/misbehaving.c",
        "wrong_version",
        &["-DWRONG_VERSION"],
    ) else {
        return;
    };
    let err = Registry::with_builtins().load_library(&path).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "plugin {}: built against xface_deformer.h version 1, but this host reads version {C_ABI_VERSION}; rebuild it against this host's plugins/c/xface_deformer.h",
            path.display()
        )
    );
}

#[test]
fn c_deformers_that_break_the_rules_are_refused_with_what_they_broke() {
    let Some(path) = misbehaving() else {
        return;
    };
    let mut registry = Registry::with_builtins();
    registry.load_library(&path).unwrap();
    let grid = example();
    for (deformer, expected) in [
        (
            "nan-weight",
            "(deformer `nan-weight`): deformer failed: the weight of vertex 1, influence 0, is NaN",
        ),
        (
            "out-of-range",
            "(deformer `out-of-range`): deformer failed: a weight at vertex ",
        ),
        (
            "twice",
            "(deformer `twice`): deformer failed: the weight of vertex 0, influence 0, is given twice",
        ),
        (
            "refuses",
            "(deformer `refuses`): this region has no feature point 8.1",
        ),
        (
            "failing-apply",
            "(deformer `failing-apply`): deformer failed: the solver diverged",
        ),
    ] {
        let err = face_under(Some(&grid), &registry, deformer, None)
            .err()
            .expect("refused");
        assert!(err.contains(expected), "{deformer}: {err}");
        assert!(err.contains("region `"), "names the region: {err}");
    }
    // The host carries on: the same registry still loads faces with a deformer that works.
    assert!(face_under(Some(&grid), &registry, "lift", None).is_ok());
}

#[test]
fn a_c_deformer_that_is_not_linear_runs_every_frame() {
    let Some(path) = misbehaving() else {
        return;
    };
    let mut registry = Registry::with_builtins();
    registry.load_library(&path).unwrap();
    let face = face_under(Some(&example()), &registry, "lift", None).unwrap();
    check_lift(&face);
}

/// The `lift` test deformers (in C and in Python) on the grid face: every frame, each zone
/// rises by the square of its control's length, and only that.
pub fn check_lift(face: &Face) {
    let rest = face.rest_pose().positions;
    let mut pose = face.rest_pose();
    // open_jaw = 300 moves the chin's control by 2 · 0.5 · 300 · 10/1024 down; lift moves the
    // zone up by that length squared.
    face.deform(&frame(&[(3, 300.0)]), &mut pose);
    let drop = 300.0f32 * 10.0 / 1024.0;
    let lifted = pose
        .positions
        .iter()
        .zip(&rest)
        .map(|(p, r)| p[1] - r[1])
        .fold(0.0f32, f32::max);
    assert!((lifted - drop * drop).abs() < 1e-3, "{lifted}");
    assert!(
        pose.positions
            .iter()
            .zip(&rest)
            .all(|(p, r)| p[0] == r[0] && p[2] == r[2] && p[1] >= r[1])
    );
    assert_eq!(pose.positions[0], rest[0], "outside every zone");
    face.deform(&frame(&[]), &mut pose);
    assert_eq!(pose.positions, rest, "no FAPs, no motion");
}

#[test]
fn c_params_are_checked_by_name_and_the_plugin_checks_their_values() {
    let Some(path) = c_gaussian() else {
        return;
    };
    let mut registry = Registry::with_builtins();
    registry.load_library(&path).unwrap();
    let grid = example();
    let cases = [
        (
            "(sigm: 0.3)",
            "param `sigm`: not a param of `gaussian-c` (did you mean `sigma`?); its params: sigma",
        ),
        (
            "(sigma: \"wide\")",
            "param `sigma`: expected a number, found",
        ),
        ("(sigma: 0)", "param `sigma`: must be above 0, found 0"),
        (
            "[0.3]",
            "params: expected a struct of numbers, e.g. `(sigma: 0.5)`",
        ),
    ];
    for (params, expected) in cases {
        let err = face_under(Some(&grid), &registry, "gaussian-c", Some(params))
            .err()
            .expect("refused");
        assert!(err.contains(expected), "{params}: {err}");
    }
    let file = ConfigFile::read(&grid).unwrap();
    let (check, face) = load_face(&file, &registry, &LoadOptions::default());
    assert!(face.is_some(), "{:?}", check.problems);
}

#[test]
fn a_deformer_plugin_built_against_header_version_2_keeps_loading() {
    // Version 3 only added the sources: the version-2 header is this one saying 2.
    let header = std::fs::read_to_string(workspace().join("plugins/c/xface_deformer.h")).unwrap();
    let old = workspace().join("target/c-plugins/header-v2");
    std::fs::create_dir_all(&old).unwrap();
    let define = "#define XFACE_C_ABI_VERSION 3u";
    assert!(header.contains(define), "the header's version line moved");
    std::fs::write(
        old.join("xface_deformer.h"),
        header.replace(define, "#define XFACE_C_ABI_VERSION 2u"),
    )
    .unwrap();
    let Some(path) = compile(
        "plugins/examples/c-gaussian/gaussian.c",
        "gaussian_v2",
        &["-iquote", old.to_str().unwrap()],
    ) else {
        return;
    };
    let mut registry = Registry::with_builtins();
    assert_eq!(registry.load_library(&path).unwrap(), ["gaussian-c"]);
    let Some(current) = c_gaussian() else { return };
    let mut now = Registry::with_builtins();
    now.load_library(&current).unwrap();
    let grid = example();
    let (old_face, new_face) = (
        face_under(Some(&grid), &registry, "gaussian-c", None).unwrap(),
        face_under(Some(&grid), &now, "gaussian-c", None).unwrap(),
    );
    let jaw = frame(&[(3, 300.0), (53, 120.0)]);
    let (mut by_old, mut by_new) = (old_face.rest_pose(), new_face.rest_pose());
    old_face.deform(&jaw, &mut by_old);
    new_face.deform(&jaw, &mut by_new);
    assert_eq!(bits(&by_old.positions), bits(&by_new.positions));
    assert_ne!(by_old.positions, old_face.rest_pose().positions);
}

#[test]
fn the_cli_lists_and_uses_a_c_plugin() {
    let Some(path) = c_gaussian() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let plugin = path.to_str().unwrap();
    let listed = xface(&["--plugin", plugin, "plugins", "list"], dir.path());
    assert!(listed.status.success(), "{}", listed.stderr);
    let line = listed
        .stdout
        .lines()
        .find(|l| l.starts_with("gaussian-c 0.1.0"))
        .unwrap_or_else(|| panic!("{}", listed.stdout));
    assert!(line.contains(plugin), "{line}");
    assert!(listed.stdout.contains("sigma = 0.4"), "{}", listed.stdout);
    let hello = workspace().join("configs/examples/hello.fap");
    let ran = xface(
        &[
            "--plugin",
            plugin,
            "deform",
            "--fap",
            hello.to_str().unwrap(),
            "--frame",
            "40",
            "--deformer",
            "gaussian-c",
            "--params",
            "(sigma: 0.3)",
            "-o",
            "out.obj",
        ],
        dir.path(),
    );
    assert!(ran.status.success(), "{}", ran.stderr);
    assert!(dir.path().join("out.obj").exists());
}

#[test]
fn the_rust_mirror_of_the_header_has_its_sizes_and_offsets() {
    use std::mem::{offset_of, size_of};
    use xface_c_abi::{
        XfaceControlPoint, XfaceDeformer, XfaceInfluence, XfaceParam, XfaceParamInfo, XfaceRegion,
        XfaceSource, XfaceStreamInfo, XfaceWeights,
    };
    if Command::new("cc").arg("--version").output().is_err() {
        skip("no C compiler `cc` (apt-get install gcc)");
        return;
    }
    macro_rules! layout {
        ($($t:ident { $($f:ident),* }),* $(,)?) => {
            vec![$(
                (stringify!($t).to_owned(), size_of::<$t>()),
                $((format!("{}.{}", stringify!($t), stringify!($f)), offset_of!($t, $f)),)*
            )*]
        };
    }
    let rust: Vec<(String, usize)> = layout![
        XfaceControlPoint {
            name,
            position,
            vertex,
            zone,
            zone_count
        },
        XfaceInfluence {
            point,
            falloff,
            weight,
            fap
        },
        XfaceRegion {
            name,
            vertices,
            vertex_count,
            triangles,
            triangle_count,
            points,
            point_count,
            influences,
            influence_count,
            boundary,
            boundary_count
        },
        XfaceParamInfo {
            name,
            default_value,
            description
        },
        XfaceParam { name, value },
        XfaceWeights {
            count,
            rows,
            columns,
            values
        },
        XfaceDeformer {
            abi_version,
            name,
            version,
            description,
            params,
            param_count,
            user_data,
            bind,
            linear_weights,
            apply,
            free_bound,
            free_error
        },
        XfaceStreamInfo {
            duration,
            frame_rate,
            faps,
            fap_count,
            morph_targets,
            morph_target_count
        },
        XfaceSource {
            abi_version,
            name,
            version,
            description,
            params,
            param_count,
            user_data,
            open,
            sample,
            notices,
            free_stream,
            free_error
        },
    ];
    let mut program = String::from(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"xface_deformer.h\"\nint main(void) {\n",
    );
    for (name, _) in &rust {
        let measure = match name.split_once('.') {
            Some((t, field)) => format!("offsetof({t}, {field})"),
            None => format!("sizeof({name})"),
        };
        program.push_str(&format!("    printf(\"%zu\\n\", {measure});\n"));
    }
    program.push_str("    return 0;\n}\n");
    let folder = workspace().join("target/c-plugins");
    std::fs::create_dir_all(&folder).unwrap();
    let (source, binary) = (folder.join("layout.c"), folder.join("layout"));
    std::fs::write(&source, program).unwrap();
    let built = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(workspace().join("plugins/c"))
        .arg(&source)
        .arg("-o")
        .arg(&binary)
        .output()
        .unwrap();
    assert!(
        built.status.success(),
        "{}",
        String::from_utf8_lossy(&built.stderr)
    );
    let printed = Command::new(&binary).output().unwrap();
    let c: Vec<usize> = String::from_utf8_lossy(&printed.stdout)
        .lines()
        .map(|l| l.parse().unwrap())
        .collect();
    let c: Vec<(String, usize)> = rust.iter().map(|(n, _)| n.clone()).zip(c).collect();
    assert_eq!(rust, c, "xface-c-abi and xface_deformer.h disagree");
}
