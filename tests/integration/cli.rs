//! The `xface` command line as a user runs it.

use std::fs;
use std::path::Path;

use xface_tests::{Ran, shared_file, xface};

/// Runs `xface ARGS` here.
fn run(args: &[&str]) -> Ran {
    xface(args, Path::new("."))
}

fn example(name: &str) -> String {
    xface_tests::workspace()
        .join("configs/examples")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn fap_info_on_joy() {
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let output = run(&["fap", "info", joy.to_str().unwrap()]);
    assert!(output.status.success(), "{}", output.stderr);
    let text = output.stdout;
    assert!(text.contains("  frame rate  25 fps\n"), "{text}");
    assert!(
        text.contains("  frames      108 (header), 108 in the file\n"),
        "{text}"
    );
    assert!(text.contains("  duration    4.320 s\n"), "{text}");
    assert!(text.contains("  FAP 1 viseme      not used\n"), "{text}");
    assert!(
        text.contains("        3  open_jaw                MNS           -6        315\n"),
        "{text}"
    );

    let output = run(&["fap", "info", "--json", joy.to_str().unwrap()]);
    let json = output.stdout;
    assert!(json.contains("\"fps\": 25.0"), "{json}");
    assert!(json.contains("\"frame_count\": 108"), "{json}");
}

#[test]
fn fap_info_reports_a_cut_file_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.fap");
    let mask: Vec<&str> = (0..68).map(|i| if i == 2 { "1" } else { "0" }).collect();
    fs::write(
        &path,
        format!("2.1 cut 25 2\n{m}\n0 100\n{m}\n1", m = mask.join(" ")),
    )
    .unwrap();
    let output = run(&["fap", "info", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2));
    let expected = format!(
        "error: {}:5:2: expected 1 values for frame 1 (as its mask asks), found 0 at the end of the line\n",
        path.display()
    );
    assert_eq!(output.stderr, expected);
}

#[test]
fn face_check_passes_the_example_and_fails_a_typo() {
    let output = run(&["face", "check", &example("grid.face.ron")]);
    assert_eq!(output.status.code(), Some(0), "{}", output.stdout);
    assert!(output.stdout.ends_with("ok: no problems\n"));

    let dir = tempfile::tempdir().unwrap();
    let text = fs::read_to_string(example("grid.face.ron"))
        .unwrap()
        .replace("deformer:", "deformr:");
    fs::copy(example("grid.obj"), dir.path().join("grid.obj")).unwrap();
    let path = dir.path().join("typo.face.ron");
    fs::write(&path, text).unwrap();
    let output = run(&["face", "check", path.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    let text = output.stdout;
    let shown = path.display();
    assert!(
        text.contains(&format!(
            "{shown}:35:13: unknown field `deformr`; did you mean `deformer`?"
        )),
        "{text}"
    );
    // The typo also leaves the region without its deformer.
    assert!(
        text.contains(&format!("{shown}:32:9: missing field `deformer`")),
        "{text}"
    );
}

#[test]
fn fdp_import_then_face_check_names_the_missing_meshes() {
    let Some(alice) = shared_file("data/xface/alice.fdp") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("alice.face.ron");
    let output = run(&[
        "fdp",
        "import",
        alice.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", output.stderr);
    assert!(
        output
            .stdout
            .contains("35 feature-point zones in 3 regions, 43 influences, 29 morph targets")
    );

    let output = run(&["face", "check", out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(1));
    let text = output.stdout;
    assert!(text.contains("alice.wrl: not loaded (not found)"), "{text}");
    assert!(
        text.contains("FAPU (given): ES0=69 IRISD0=16 ENS0=51 MNS0=30 MW0=50"),
        "{text}"
    );
    assert!(text.contains("problems (30):"), "{text}");
    assert!(text.contains("morph target `aah`: mesh file `"), "{text}");

    // A second import does not replace the first without --force.
    let output = run(&[
        "fdp",
        "import",
        alice.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(output.status.code(), Some(2));
    assert_eq!(
        output.stderr,
        format!(
            "error: {} already exists; pass --force to replace it\n",
            out.display()
        )
    );
}

#[test]
fn fdp_export_writes_an_fdp_that_imports_again() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grid.fdp");
    let output = run(&[
        "fdp",
        "export",
        &example("grid.face.ron"),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", output.stderr);
    let warnings = output.stderr;
    assert!(
        warnings.contains("morph target `open` is defined by FAP values"),
        "{warnings}"
    );
    let text = fs::read_to_string(&out).unwrap();
    assert!(
        text.contains(r#"<fapu ENS0="40" ES0="60" IRISD0="20" MNS0="10" MW0="40"/>"#),
        "{text}"
    );
    // The radius zone of 2.1 is resolved on the mesh: the grid vertices within 25 units of
    // the chin at (0, -60), and the geodesic zone of 8.3 its neighbours along the edges.
    assert!(
        text.contains("<indices>75 76 77 83 84 85 86 87 92 93 94 95 96 </indices>"),
        "{text}"
    );
    assert!(
        text.contains("<indices>59 60 68 69 70 78 79 </indices>"),
        "{text}"
    );
    let back = dir.path().join("back.face.ron");
    let output = run(&[
        "fdp",
        "import",
        out.to_str().unwrap(),
        "-o",
        back.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", output.stderr);
}

#[test]
fn pho_info_reads_festival_segments() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hello.segs");
    fs::write(&path, "#\n0.2100 100 pau\n0.2825 100 hh\n0.3400 100 ax\n").unwrap();
    let output = run(&["pho", "info", path.to_str().unwrap()]);
    assert!(output.status.success(), "{}", output.stderr);
    let text = output.stdout;
    assert!(
        text.starts_with(&format!(
            "{}: Festival segments (--pho-format festival), 3 phonemes, 0.34 s\n",
            path.display()
        )),
        "{text}"
    );
    assert!(text.contains("    0.2100     0.2825  hh\n"), "{text}");
}

#[test]
fn deform_writes_every_frame_in_file_order() {
    let dir = tempfile::tempdir().unwrap();
    let fap = dir.path().join("jaw.fap");
    let mask: Vec<&str> = (1..=68).map(|n| if n == 3 { "1" } else { "0" }).collect();
    fs::write(
        &fap,
        format!(
            "2.1 jaw 25 3\n{m}\n0 0\n{m}\n1 300\n{m}\n2 600\n",
            m = mask.join(" ")
        ),
    )
    .unwrap();
    let out = dir.path().join("frames");
    let output = run(&[
        "deform",
        "--face",
        &example("grid.face.ron"),
        "--fap",
        fap.to_str().unwrap(),
        "--all-frames",
        out.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", output.stderr);
    let original = fs::read_to_string(example("grid.obj")).unwrap();
    let chin = |text: &str| -> f32 {
        // Skin vertex 94 is the chin; the OBJ keeps the file's vertex order.
        let line = text
            .lines()
            .filter(|l| l.starts_with("v "))
            .nth(94)
            .unwrap();
        line.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    let frames: Vec<String> = (0..3)
        .map(|i| fs::read_to_string(out.join(format!("jaw_{i:05}.obj"))).unwrap())
        .collect();
    assert_eq!(
        frames[0], original,
        "frame 0 has open_jaw 0: the file comes back unchanged"
    );
    // MNS0 = 10, weight 0.5: 300 lowers the chin by 300 * 10/1024, 600 by twice that.
    assert!((chin(&frames[1]) - (-60.0 - 300.0 * 10.0 / 1024.0)).abs() < 1e-4);
    assert!((chin(&frames[2]) - (-60.0 - 600.0 * 10.0 / 1024.0)).abs() < 1e-4);
    let again = run(&[
        "deform",
        "--face",
        &example("grid.face.ron"),
        "--fap",
        fap.to_str().unwrap(),
        "--all-frames",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        again.status.code(),
        Some(2),
        "existing frames are not replaced without --force"
    );
}

/// The `v` lines of an OBJ, as positions.
fn obj_positions(text: &str) -> Vec<[f32; 3]> {
    text.lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| {
            let mut coordinates = l.split_whitespace().skip(1).map(|c| c.parse().unwrap());
            [(); 3].map(|_| coordinates.next().unwrap())
        })
        .collect()
}

#[test]
fn deform_plays_a_smile_on_the_built_in_head() {
    let dir = tempfile::tempdir().unwrap();
    let (rest, smile) = (dir.path().join("rest.obj"), dir.path().join("smile.obj"));
    let exported = run(&[
        "builtin",
        "export",
        "makehuman-head",
        "-o",
        rest.to_str().unwrap(),
    ]);
    assert!(exported.status.success(), "{}", exported.stderr);
    // No --face: the default face, the MakeHuman head.
    let output = run(&[
        "deform",
        "--fap",
        &example("hello.fap"),
        "--frame",
        "30",
        "-o",
        smile.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", output.stderr);
    assert!(output.stdout.contains("frame 30 of"), "{}", output.stdout);
    let rest = obj_positions(&fs::read_to_string(rest).unwrap());
    let smile = obj_positions(&fs::read_to_string(smile).unwrap());
    assert_eq!(rest.len(), smile.len());
    // The left mouth corner (2.4, skin vertex 2602 on the default head) moves out and up, by
    // about 1 cm and 2 mm (decimetres).
    let corner = 2602;
    let moved: Vec<f32> = (0..3).map(|k| smile[corner][k] - rest[corner][k]).collect();
    assert!(
        moved[0] > 0.05 && moved[1] > 0.01,
        "the corner moved {moved:?}"
    );
}

#[test]
fn deform_by_a_morph_target_and_by_a_preset() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("blink.obj");
    let output = run(&["deform", "--target", "blink", "-o", out.to_str().unwrap()]);
    assert!(output.status.success(), "{}", output.stderr);
    assert!(
        output
            .stdout
            .contains("morph target `blink`, largest displacement 0.1037"),
        "{}",
        output.stdout
    );
    let unknown = run(&["deform", "--target", "wink", "-o", out.to_str().unwrap()]);
    assert!(!unknown.status.success());
    assert!(
        unknown
            .stderr
            .contains("the config has no morph target `wink`; its targets are: Rest, p_b_m,"),
        "{}",
        unknown.stderr
    );
    let check = run(&["face", "check", "--preset", "ffd"]);
    assert!(check.status.success(), "{}", check.stdout);
    assert!(
        check
            .stdout
            .contains("upper_lids           on skin        deformer ffd")
    );
    let missing = run(&["face", "check", "--preset", "spline"]);
    assert!(!missing.status.success());
    assert!(
        missing
            .stdout
            .contains("--preset: the config has no preset `spline`; its presets are: ffd, rbf"),
        "{}",
        missing.stdout
    );
}

/// `xface bench` times the original engine's loop beside the frame, on the same weights: the
/// built-in face's 7,722 (vertex, control) weights, 370 of them on vertices past eight.
#[test]
fn bench_times_the_original_engine_beside_the_frame() {
    let Some(joy) = shared_file("data/xface/faps/joy.fap") else {
        return;
    };
    let output = run(&["bench", "--fap", joy.to_str().unwrap(), "--passes", "2"]);
    assert!(output.status.success(), "{}", output.stderr);
    let text = output.stdout;
    assert!(
        text.contains("  original engine (Xface's loop, 8 slots)       : median "),
        "{text}"
    );
    let ratio = text
        .lines()
        .find_map(|l| l.strip_prefix("  the deformation runs "))
        .and_then(|l| l.split_once("x the original's speed, in this run "))
        .unwrap_or_else(|| panic!("no ratio line in {text}"));
    assert!(ratio.0.parse::<f64>().is_ok_and(|r| r > 0.0), "{text}");
    assert_eq!(
        ratio.1,
        "(7352 weights in slots, 370 dropped past eight a vertex)"
    );
}

/// Every command of `xface`, as `--help` lists them.
const COMMANDS: [&str; 19] = [
    "fap",
    "fdp",
    "face",
    "pho",
    "plugins",
    "deform",
    "bench",
    "bake",
    "demo",
    "compare",
    "render",
    "play",
    "say",
    "serve",
    "client",
    "edit",
    "builtin",
    "completions",
    "man",
];

#[test]
fn the_version_names_the_plugin_abi() {
    let output = run(&["--version"]);
    assert!(output.status.success());
    let version = env!("CARGO_PKG_VERSION");
    assert_eq!(
        output.stdout,
        format!("xface {version} (plugin ABI {version})\n")
    );
}

#[test]
fn completions_for_every_shell_name_every_command() {
    for shell in ["bash", "zsh", "fish"] {
        let output = run(&["completions", shell]);
        assert!(output.status.success(), "{shell}: {}", output.stderr);
        for command in COMMANDS.iter().chain(&["auto-zones", "upload-wav", "info"]) {
            assert!(
                output.stdout.contains(command),
                "{shell} completion lacks `{command}`"
            );
        }
    }
    let unknown = run(&["completions", "tcsh"]);
    assert_eq!(unknown.status.code(), Some(2));
    assert!(
        unknown.stderr.contains("invalid value 'tcsh'"),
        "{}",
        unknown.stderr
    );
}

#[test]
fn the_manual_has_a_page_per_command_and_subcommand() {
    let page = run(&["man"]);
    assert!(page.status.success(), "{}", page.stderr);
    assert!(page.stdout.starts_with(".ie \\n(.g .ds Aq"), "roff");
    for command in COMMANDS {
        assert!(page.stdout.contains(command), "the page lacks `{command}`");
    }
    let dir = tempfile::tempdir().unwrap();
    let output = run(&["man", "--dir", dir.path().to_str().unwrap()]);
    assert!(output.status.success(), "{}", output.stderr);
    for command in COMMANDS {
        let file = dir.path().join(format!("xface-{command}.1"));
        assert!(file.is_file(), "no {}", file.display());
    }
    for nested in [
        "fap-info",
        "fdp-auto-zones",
        "client-upload-wav",
        "plugins-list",
    ] {
        assert!(
            dir.path().join(format!("xface-{nested}.1")).is_file(),
            "{nested}"
        );
    }
    let pages = fs::read_dir(dir.path()).unwrap().count();
    assert_eq!(
        output.stdout,
        format!("wrote {pages} manual pages into {}\n", dir.path().display())
    );
}
