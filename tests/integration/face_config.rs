//! Face configs on disk: a small complete face, and configs with mistakes.

use std::fs;
use std::path::Path;

use xface_host::config::{ConfigError, ConfigFile, PartRole, check_face};

/// A square of two triangles as the skin and a triangle as the left eye.
const MESH: &str = "o skin\nv 0 0 0\nv 10 0 0\nv 10 10 0\nv 0 10 0\nf 1 2 3\nf 1 3 4\no eye\nv 2 7 1\nv 3 7 1\nv 2 8 1\nf 5 6 7\n";

const CONFIG: &str = r#"FaceConfig(
    schema: 1,
    name: "square",
    meshes: [Mesh(source: File("square.obj"), parts: [Part(name: "skin", role: Skin), Part(name: "eye", role: LeftEye)])],
    fapu: Explicit((es0: 6, irisd0: 1, ens0: 4, mns0: 2, mw0: 5)),
    feature_points: [
        FeaturePoint(point: "2.1", part: "skin", vertex: 0),
        FeaturePoint(point: "3.5", part: "eye", vertex: 2),
    ],
    regions: [
        Region(
            name: "chin", part: "skin", deformer: "raised-cosine",
            params: (falloff: "cosine"),
            points: [ZonePoint(point: "2.1", zone: Radius(11.0), influences: [Influence(fap: 3, weight: 0.5)])],
        ),
    ],
    pivots: Pivots(left_eye: Some((2.5, 7.5, 0.5))),
    morph_targets: [MorphTarget(name: "open", category: Viseme, source: Faps({3: 200.0}))],
    phoneme_maps: [PhonemeMap(language: "english", phoneme_set: "festival", visemes: {"aa": "open"})],
)
"#;

fn write_face(dir: &Path, config: &str) -> std::path::PathBuf {
    fs::write(dir.join("square.obj"), MESH).unwrap();
    let path = dir.join("square.face.ron");
    fs::write(&path, config).unwrap();
    path
}

#[test]
fn a_complete_face_checks_clean() {
    let dir = tempfile::tempdir().unwrap();
    let file = ConfigFile::read(&write_face(dir.path(), CONFIG)).unwrap();
    let check = check_face(&file);
    assert!(check.problems.is_empty(), "{:#?}", check.problems);
    assert!(check.warnings.is_empty(), "{:#?}", check.warnings);
    let parts: Vec<(&str, PartRole, Option<usize>, Option<usize>)> = check
        .parts
        .iter()
        .map(|p| (p.name.as_str(), p.role, p.vertices, p.triangles))
        .collect();
    assert_eq!(
        parts,
        [
            ("skin", PartRole::Skin, Some(4), Some(2)),
            ("eye", PartRole::LeftEye, Some(3), Some(1))
        ]
    );
    assert_eq!(
        file.config.regions[0].params.as_ref().unwrap().get_ron(),
        r#"(falloff: "cosine")"#
    );
}

#[test]
fn every_unknown_field_is_named_with_its_place_and_the_nearest_valid_name() {
    let dir = tempfile::tempdir().unwrap();
    let typos = CONFIG
        .replace("feature_points:", "feature_pionts:")
        .replace("influences:", "influnces:");
    let path = write_face(dir.path(), &typos);
    let file = ConfigFile::read(&path).unwrap();
    let messages: Vec<String> = file.problems.iter().map(ToString::to_string).collect();
    let shown = path.display();
    assert_eq!(messages.len(), 2, "{messages:#?}");
    assert!(
        messages[0].starts_with(&format!(
            "{shown}:6:5: unknown field `feature_pionts`; did you mean `feature_points`?"
        )),
        "{}",
        messages[0]
    );
    assert!(
        messages[1].starts_with(&format!(
            "{shown}:14:66: unknown field `influnces`; did you mean `influences`?"
        )),
        "{}",
        messages[1]
    );
    // An unknown field is a problem: the face does not check clean.
    assert_eq!(
        check_face(&file).problems.len(),
        2 + 1,
        "the misspelt feature points are also missing"
    );
}

#[test]
fn every_semantic_problem_is_collected() {
    let dir = tempfile::tempdir().unwrap();
    let broken = CONFIG
        .replace(
            r#"point: "3.5", part: "eye", vertex: 2"#,
            r#"point: "3.15", part: "eye", vertex: 7"#,
        )
        .replace("fap: 3, weight", "fap: 69, weight")
        .replace(r#"part: "skin", deformer"#, r#"part: "skni", deformer"#)
        .replace("{3: 200.0}", "{1: 200.0}")
        .replace(r#""aa": "open""#, r#""aa": "opne""#);
    let file = ConfigFile::read(&write_face(dir.path(), &broken)).unwrap();
    let check = check_face(&file);
    let messages: Vec<String> = check
        .problems
        .iter()
        .map(|p| p.to_string().split_once(": ").unwrap().1.to_owned())
        .collect();
    let locations: Vec<String> = check
        .problems
        .iter()
        .map(|p| {
            let l = p.location.as_ref().unwrap();
            format!("{}:{}", l.line, l.column)
        })
        .collect();
    assert_eq!(
        messages,
        [
            "expected an MPEG-4 feature point `group.index` (groups 2 to 11, e.g. `2.1`), found `3.15`",
            "vertex 7 is out of range: part `eye` has 3 vertices (0 to 2)",
            "unknown part `skni`; did you mean `skin`? (known parts: `skin`, `eye`)",
            "expected a FAP number 3 to 68, found 69",
            "morph target `open`: expected FAP numbers 3 to 68, found 1",
            "phoneme map `english`/`festival` names morph target `opne`, which the config does not define",
        ]
    );
    assert_eq!(
        locations,
        ["8:29", "8:58", "12:33", "14:94", "18:73", "19:86"]
    );
}

#[test]
fn syntax_and_type_errors_stop_the_read_with_a_location() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_face(
        dir.path(),
        &CONFIG.replace("schema: 1,", "schema: \"one\","),
    );
    let Err(ConfigError::Invalid(problems)) = ConfigFile::read(&path) else {
        panic!("should not read")
    };
    assert_eq!(
        problems[0].to_string(),
        format!(
            "{}:2:13: invalid type: string \"one\", expected u32",
            path.display()
        )
    );

    let path = write_face(
        dir.path(),
        &CONFIG.replace("name: \"square\",", "name: \"square\""),
    );
    let Err(ConfigError::Invalid(problems)) = ConfigFile::read(&path) else {
        panic!("should not read")
    };
    assert_eq!(
        problems[0].to_string(),
        format!(
            "{}:4:5: expected `,` or `)`, found `meshes`",
            path.display()
        )
    );
}

#[test]
fn missing_mesh_and_wrong_schema_are_reported_together() {
    let dir = tempfile::tempdir().unwrap();
    let config = CONFIG
        .replace("schema: 1,", "schema: 2,")
        .replace("square.obj", "nowhere.obj");
    let file = ConfigFile::read(&write_face(dir.path(), &config)).unwrap();
    let check = check_face(&file);
    let messages: Vec<String> = check.problems.iter().map(|p| p.message.clone()).collect();
    assert_eq!(messages[0], "expected schema 1, found 2");
    assert!(
        messages[1].starts_with("mesh file `nowhere.obj` not found (looked for "),
        "{}",
        messages[1]
    );
    // The parts, feature points and regions are still checked against what the config says.
    assert_eq!(messages.len(), 2, "{messages:#?}");
}

#[test]
fn the_shipped_example_checks_clean() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs/examples/grid.face.ron");
    let file = ConfigFile::read(&path).unwrap();
    let check = check_face(&file);
    assert!(check.problems.is_empty(), "{:#?}", check.problems);
    assert!(check.warnings.is_empty(), "{:#?}", check.warnings);
    let fapu = check.fapu.unwrap();
    assert_eq!(
        [fapu.es0, fapu.irisd0, fapu.ens0, fapu.mns0, fapu.mw0],
        [60.0, 20.0, 40.0, 10.0, 40.0]
    );
}
