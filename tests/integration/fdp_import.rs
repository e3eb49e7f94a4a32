//! Importing the real `alice.fdp`, checking it, and converting it back.

use xface_host::config::fdp::{export_fdp, import_fdp};
use xface_host::config::{
    ConfigFile, Falloff, FapConventions, FapuConfig, MorphCategory, PathRebase, check_face, to_ron,
};
use xface_host::formats::fdp::{read_fdp, read_fdp_file, write_fdp};
use xface_host::mpeg4::Fapu;
use xface_tests::shared_file;

fn alice() -> Option<ConfigFile> {
    let path = shared_file("data/xface/alice.fdp")?;
    let fdp = read_fdp_file(&path).unwrap();
    let config = import_fdp(
        &fdp,
        "alice",
        &PathRebase::identity(),
        FapConventions::Xface,
    )
    .unwrap();
    // As if written next to the .fdp, so mesh paths resolve where the .fdp's do.
    Some(ConfigFile::from_config(
        config,
        &path.with_file_name("alice.face.ron"),
    ))
}

#[test]
fn alice_imports_with_every_zone_and_influence() {
    let Some(file) = alice() else { return };
    let config = &file.config;
    let zones_on = |part: &str| {
        config
            .regions
            .iter()
            .filter(|r| r.part == part)
            .map(|r| r.points.len())
            .sum::<usize>()
    };
    assert_eq!(zones_on("alice.wrl_3"), 32, "on the face skin");
    assert_eq!(zones_on("alice.wrl_1"), 2, "on the left eye");
    assert_eq!(zones_on("alice.wrl_5"), 1, "on the lower teeth");
    let influences: Vec<Falloff> = config
        .regions
        .iter()
        .flat_map(|r| &r.points)
        .flat_map(|p| &p.influences)
        .map(|i| i.falloff)
        .collect();
    assert_eq!(influences.len(), 43);
    let count = |falloff| influences.iter().filter(|&&f| f == falloff).count();
    assert_eq!(
        [
            count(Falloff::Spherical),
            count(Falloff::AlongY),
            count(Falloff::AlongX),
            count(Falloff::AlongZ)
        ],
        [36, 4, 3, 0]
    );
    assert_eq!(
        config.fapu,
        FapuConfig::Explicit(Fapu {
            es0: 69.0,
            irisd0: 16.0,
            ens0: 51.0,
            mns0: 30.0,
            mw0: 50.0
        })
    );
    let targets = |category| {
        config
            .morph_targets
            .iter()
            .filter(|t| t.category == category)
            .count()
    };
    assert_eq!(config.morph_targets.len(), 29);
    assert_eq!(
        [
            targets(MorphCategory::Expression),
            targets(MorphCategory::Modifier),
            targets(MorphCategory::Viseme)
        ],
        [8, 5, 16]
    );
    assert!(config.morph_targets.iter().any(|t| t.name == "Rest"));
}

#[test]
fn alice_keeps_xface_conventions_at_the_boundary() {
    let Some(file) = alice() else { return };
    let config = &file.config;
    let chin = config.regions[0]
        .points
        .iter()
        .find(|p| p.point == "2.1")
        .unwrap();
    // fap="2" in the file is FAP 3, open_jaw.
    assert_eq!(chin.influences[0].fap, 3);
    assert_eq!(chin.influences[0].weight, 0.3);
    // The left eye's pivot (-33.8, -33.2, -28.8) is its negated centre.
    assert_eq!(config.pivots.left_eye, Some([33.8, 33.2, 28.8]));
    assert_eq!(config.pivots.right_eye, Some([-33.8, 33.2, 28.8]));
    let roles: Vec<(&str, &str)> = config.meshes[0]
        .parts
        .iter()
        .map(|p| (p.name.as_str(), p.role.name()))
        .collect();
    assert_eq!(
        roles,
        [
            ("alice.wrl_0", "Hair"),
            ("alice.wrl_1", "LeftEye"),
            ("alice.wrl_2", "RightEye"),
            ("alice.wrl_3", "Skin"),
            ("alice.wrl_5", "LowerTeeth"),
            ("alice.wrl_6", "UpperTeeth"),
            ("alice.wrl_7", "Tongue"),
        ]
    );
}

#[test]
fn checking_alice_reports_the_missing_meshes_by_name() {
    let Some(file) = alice() else { return };
    let check = check_face(&file);
    let messages: Vec<String> = check.problems.iter().map(ToString::to_string).collect();
    assert!(
        messages
            .iter()
            .any(|m| m.starts_with("meshes[0].source: mesh file `alice.wrl` not found")),
        "{messages:#?}"
    );
    assert!(
        messages
            .iter()
            .any(|m| m.contains("morph target `aah`: mesh file `alice_Phonemeaah.wrl` not found")),
        "{messages:#?}"
    );
    // The rest mesh, and the 29 entities' meshes (Rest's included).
    assert_eq!(check.problems.len(), 1 + 29);
    assert_eq!(check.fapu.map(|f| f.mw0), Some(50.0));
}

#[test]
fn import_export_import_gives_the_same_config() {
    let Some(file) = alice() else { return };
    let exported = export_fdp(&file, &PathRebase::identity()).unwrap();
    assert!(exported.warnings.is_empty(), "{:?}", exported.warnings);
    let text = write_fdp(&exported.fdp);
    let again = import_fdp(
        &read_fdp(&text, "exported.fdp").unwrap(),
        "alice",
        &PathRebase::identity(),
        FapConventions::Xface,
    )
    .unwrap();
    assert_eq!(again.feature_points, file.config.feature_points);
    assert_eq!(again.regions, file.config.regions);
    assert_eq!(again, file.config);
}

#[test]
fn the_written_config_reads_back_the_same() {
    let Some(file) = alice() else { return };
    let text = to_ron(&file.config);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("alice.face.ron");
    let read = ConfigFile::parse(text, &path).unwrap();
    assert!(read.problems.is_empty());
    assert_eq!(read.config, file.config);
}
