//! Property tests: what a writer writes, its reader reads back unchanged, for generated FAP
//! files, `.fdp` files and face configs, and an `.fdp` import survives export and re-import.
//! The generators reach what hand-written examples miss: extreme but finite numbers, names
//! with quotes, markup and non-ASCII characters, empty lists, every enum variant. The seed is
//! fixed so a run is repeatable; a failure prints the shrunk input.

use std::path::Path;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use xface_host::builtin::HeadShape;
use xface_host::config::fdp::{export_fdp, import_fdp};
use xface_host::config::{
    CameraConfig, ConfigFile, DeformerChoice, FaceConfig, Falloff, FapConventions, FapuConfig,
    FeaturePointConfig, InfluenceConfig, MeshConfig, MeshSource, MorphCategory, MorphSource,
    MorphTargetConfig, PartConfig, PartRole, PathRebase, PhonemeMapConfig, Pivots, RegionConfig,
    SCHEMA_VERSION, ViewConfig, Zone, ZonePoint, to_ron,
};
use xface_host::formats::fap::{FapHeader, FapReader, FapRecord, FapWriter};
use xface_host::formats::fdp::{
    BindItem, FdpBind, FdpCategory, FdpEntity, FdpFapu, FdpFile, FdpInfluence, FdpItem, FdpMesh,
    FdpRotation, InfluenceKind, read_fdp, write_fdp,
};
use xface_host::limits::{MAX_FPS, MIN_FPS};
use xface_host::mpeg4::FeaturePointId;
use xface_plugin_api::{Expression, FapFrame, FapId, Viseme};

/// `cases` per property unless `PROPTEST_CASES` asks for more (a deeper search by hand).
fn config(cases: u32) -> Config {
    let asked = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok());
    Config {
        cases: asked.unwrap_or(cases),
        rng_seed: RngSeed::Fixed(0x5846_6163_652d_7273),
        failure_persistence: None,
        ..Config::default()
    }
}

/// Any finite `f32`: zero, subnormal, normal, either sign.
fn finite_f32() -> impl Strategy<Value = f32> {
    use proptest::num::f32::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn point3() -> impl Strategy<Value = [f32; 3]> {
    [finite_f32(), finite_f32(), finite_f32()]
}

/// Text a user might put in a name: printable characters, quotes, backslashes, markup.
fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        "[a-z][a-z0-9_.]{0,10}",
        r#"[\PC&&[^\u{85}\u{2028}\u{2029}]]{0,12}"#,
        Just(r#"a"b\c'<d>&e"#.to_owned()),
    ]
}

/// A deformer by name, with RON params a deformer could be given (or none).
fn deformer_choice() -> impl Strategy<Value = DeformerChoice> {
    let params = proptest::option::of(prop_oneof![
        Just("(support: 1.5)"),
        Just("(max_influences_per_vertex: Some(8))"),
        Just("(lattice: (4, 4, 4), padding: 0.05)"),
        Just("()"),
    ]);
    (text(), params)
        .prop_map(|(name, params)| DeformerChoice::new(&name, params).expect("the params are RON"))
}

fn fap_conventions() -> impl Strategy<Value = FapConventions> {
    prop_oneof![Just(FapConventions::Mpeg4), Just(FapConventions::Xface)]
}

fn mesh() -> impl Strategy<Value = MeshConfig> {
    let source = prop_oneof![
        text().prop_map(MeshSource::File),
        text().prop_map(MeshSource::Builtin)
    ];
    let shape = proptest::option::of((finite_f32(), any::<u64>()))
        .prop_map(|s| s.map(|(width, seed)| HeadShape { width, seed }));
    let part = (
        text(),
        proptest::sample::select(PartRole::ALL.to_vec()),
        any::<bool>(),
    )
        .prop_map(|(name, role, one_sided)| PartConfig {
            name,
            role,
            one_sided,
        });
    (source, shape, prop::collection::vec(part, 0..4)).prop_map(|(source, shape, parts)| {
        MeshConfig {
            source,
            shape,
            parts,
        }
    })
}

fn fapu() -> impl Strategy<Value = FapuConfig> {
    let explicit = std::array::from_fn::<_, 5, _>(|_| finite_f32()).prop_map(
        |[es0, irisd0, ens0, mns0, mw0]| {
            FapuConfig::Explicit(xface_host::mpeg4::Fapu {
                es0,
                irisd0,
                ens0,
                mns0,
                mw0,
            })
        },
    );
    prop_oneof![explicit, Just(FapuConfig::Computed)]
}

fn falloff() -> impl Strategy<Value = Falloff> {
    proptest::sample::select(vec![
        Falloff::Spherical,
        Falloff::AlongX,
        Falloff::AlongY,
        Falloff::AlongZ,
        Falloff::Uniform,
    ])
}

fn zone() -> impl Strategy<Value = Zone> {
    prop_oneof![
        prop::collection::vec(any::<u32>(), 0..20).prop_map(Zone::Indices),
        finite_f32().prop_map(Zone::Radius),
        finite_f32().prop_map(Zone::Geodesic),
        (text(), finite_f32()).prop_map(|(target, fraction)| Zone::MovedBy(target, fraction)),
    ]
}

fn region() -> impl Strategy<Value = RegionConfig> {
    let influence = (any::<u32>(), finite_f32(), falloff()).prop_map(|(fap, weight, falloff)| {
        InfluenceConfig {
            fap,
            weight,
            falloff,
        }
    });
    let point = (text(), zone(), prop::collection::vec(influence, 0..3)).prop_map(
        |(point, zone, influences)| ZonePoint {
            point,
            zone,
            influences,
        },
    );
    (
        text(),
        text(),
        deformer_choice(),
        prop::collection::vec(point, 0..4),
    )
        .prop_map(|(name, part, deformer, points)| RegionConfig {
            name,
            part,
            deformer: deformer.name,
            params: deformer.params,
            points,
        })
}

fn morph_target() -> impl Strategy<Value = MorphTargetConfig> {
    let category = proptest::sample::select(vec![
        MorphCategory::Viseme,
        MorphCategory::Expression,
        MorphCategory::Modifier,
    ]);
    let source = prop_oneof![
        prop::collection::vec(text(), 0..3).prop_map(MorphSource::Meshes),
        prop::collection::btree_map(any::<u32>(), finite_f32(), 0..4).prop_map(MorphSource::Faps),
    ];
    (text(), category, source).prop_map(|(name, category, source)| MorphTargetConfig {
        name,
        category,
        source,
    })
}

fn face_config() -> impl Strategy<Value = FaceConfig> {
    let pivots = [
        proptest::option::of(point3()),
        proptest::option::of(point3()),
        proptest::option::of(point3()),
        proptest::option::of(point3()),
    ]
    .prop_map(|[left_eye, right_eye, jaw, head]| Pivots {
        left_eye,
        right_eye,
        jaw,
        head,
    });
    let feature_point =
        (text(), text(), any::<u32>()).prop_map(|(point, part, vertex)| FeaturePointConfig {
            point,
            part,
            vertex,
        });
    let phoneme_map = (
        text(),
        text(),
        prop::collection::btree_map(text(), text(), 0..4),
    )
        .prop_map(|(language, phoneme_set, visemes)| PhonemeMapConfig {
            language,
            phoneme_set,
            visemes,
        });
    let view =
        (point3(), point3(), finite_f32()).prop_map(|(translation, axis, angle)| ViewConfig {
            translation,
            rotation_axis: axis,
            rotation_angle: angle,
        });
    let camera =
        (point3(), point3(), finite_f32()).prop_map(|(eye, target, fov_degrees)| CameraConfig {
            eye,
            target,
            fov_degrees,
        });
    let looks = (
        pivots,
        prop::collection::vec(morph_target(), 0..3),
        prop::collection::vec(phoneme_map, 0..2),
        proptest::option::of(view),
        proptest::option::of(camera),
    );
    let body = (
        text(),
        prop::collection::vec(mesh(), 0..3),
        fapu(),
        fap_conventions(),
        proptest::option::of(deformer_choice()),
        prop::collection::btree_map(text(), deformer_choice(), 0..3),
        prop::collection::vec(feature_point, 0..4),
        prop::collection::vec(region(), 0..3),
    );
    (body, looks).prop_map(
        |(
            (name, meshes, fapu, fap_conventions, every_region, presets, feature_points, regions),
            (pivots, morph_targets, phoneme_maps, view, camera),
        )| FaceConfig {
            schema: SCHEMA_VERSION,
            name,
            meshes,
            fapu,
            fap_conventions,
            millimetres_per_unit: None,
            every_region,
            presets,
            feature_points,
            regions,
            pivots,
            stable_points: Vec::new(),
            morph_targets,
            phoneme_maps,
            view,
            camera,
        },
    )
}

proptest! {
    #![proptest_config(config(96))]

    #[test]
    fn a_written_config_reads_back_the_same(face in face_config()) {
        let text = to_ron(&face);
        let read = ConfigFile::parse(text.clone(), Path::new("generated.face.ron"));
        let read = read.map_err(|e| TestCaseError::fail(format!("{e}\nin:\n{text}")))?;
        prop_assert!(read.problems.is_empty(), "{:?}", read.problems);
        prop_assert_eq!(read.config, face, "written as:\n{}", text);
    }
}

fn viseme() -> impl Strategy<Value = Viseme> {
    (0..=14u8, 0..=14u8, 0..=63u8, any::<bool>()).prop_map(|(select1, select2, blend, define)| {
        Viseme {
            select1,
            select2,
            blend,
            define,
        }
    })
}

fn expression() -> impl Strategy<Value = Expression> {
    (
        0..=6u8,
        0..=63u8,
        0..=6u8,
        0..=63u8,
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(
            |(select1, intensity1, select2, intensity2, init_face, define)| Expression {
                select1,
                intensity1,
                select2,
                intensity2,
                init_face,
                define,
            },
        )
}

fn fap_frame() -> impl Strategy<Value = FapFrame> {
    let values = prop::collection::btree_map(3..=68u32, finite_f32(), 0..12);
    (
        values,
        proptest::option::of(viseme()),
        proptest::option::of(expression()),
    )
        .prop_map(|(values, viseme, expression)| {
            let mut frame = FapFrame::new();
            for (number, value) in values {
                if let Some(fap) = FapId::new(number) {
                    frame.set(fap, value);
                }
            }
            frame.set_viseme(viseme);
            frame.set_expression(expression);
            frame
        })
}

/// A header and frames at increasing indices below its count (files may skip frames).
fn fap_file() -> impl Strategy<Value = (FapHeader, Vec<FapRecord>)> {
    let header = (
        prop_oneof![Just("2.1"), Just("1"), Just("0.5")],
        "[A-Za-z0-9:_/.-]{1,20}",
        MIN_FPS..=MAX_FPS,
        1..40u32,
    )
        .prop_map(|(version, name, fps, frame_count)| FapHeader {
            version: version.to_owned(),
            name,
            fps,
            frame_count,
        });
    header.prop_flat_map(|header| {
        let count = header.frame_count as usize;
        let frames = prop::collection::btree_map(0..header.frame_count, fap_frame(), 0..=count);
        frames.prop_map(move |frames| {
            let records = frames
                .into_iter()
                .map(|(index, frame)| FapRecord { index, frame })
                .collect();
            (header.clone(), records)
        })
    })
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn a_written_fap_file_reads_back_the_same((header, records) in fap_file()) {
        let mut writer = FapWriter::new(Vec::new(), &header).unwrap();
        for record in &records {
            writer.write(record).unwrap();
        }
        let written = writer.finish().unwrap();
        let reader = FapReader::new(written.as_slice(), "written.fap").unwrap();
        prop_assert_eq!(reader.header(), &header);
        let read: Vec<FapRecord> = reader.collect::<Result<_, _>>().unwrap();
        prop_assert_eq!(read, records);
    }
}

/// Feature points an `.fdp` may name (groups 2 to 11).
fn feature_point_name() -> impl Strategy<Value = String> {
    let names: Vec<String> = FeaturePointId::all().map(|p| p.to_string()).collect();
    proptest::sample::select(names)
}

fn fdp_item(parts: Vec<String>) -> impl Strategy<Value = FdpItem> {
    let kind = proptest::sample::select(vec![
        InfluenceKind::Spherical,
        InfluenceKind::WaveX,
        InfluenceKind::WaveY,
        InfluenceKind::WaveZ,
    ]);
    let influence =
        (finite_f32(), 2..68u32, kind).prop_map(|(weight, fap_index, kind)| FdpInfluence {
            weight,
            fap_index,
            kind,
        });
    (
        feature_point_name(),
        0..5000u32,
        proptest::sample::select(parts),
        prop::collection::btree_set(0..5000u32, 0..30),
        prop::collection::vec(influence, 0..4),
    )
        .prop_map(|(name, index, affects, indices, influences)| FdpItem {
            name,
            index,
            affects,
            indices: indices.into_iter().collect(),
            influences,
        })
}

fn fdp_entity(
    alias: BoxedStrategy<String>,
    parts: Vec<String>,
) -> impl Strategy<Value = FdpEntity> {
    let category = proptest::sample::select(vec![
        FdpCategory::Expression,
        FdpCategory::Modifier,
        FdpCategory::Viseme,
    ]);
    let mesh_name = "[a-zA-Z0-9_ <>&'\"-]{1,12}";
    let mesh = (
        mesh_name,
        proptest::option::of(Just("wrl".to_owned())),
        proptest::option::of("[a-z]{1,6}/"),
    )
        .prop_map(|(file, format, path)| FdpMesh { file, format, path });
    let item = proptest::sample::select(vec![
        BindItem::Hair,
        BindItem::LeftEye,
        BindItem::RightEye,
        BindItem::LowerTeeth,
        BindItem::UpperTeeth,
        BindItem::Tongue,
        BindItem::None,
    ]);
    let bind = (
        proptest::sample::select(parts),
        item,
        proptest::option::of(point3()),
    )
        .prop_map(|(submesh, item, pivot)| FdpBind {
            submesh,
            item,
            pivot,
        });
    (
        alias,
        category,
        prop::collection::vec(mesh, 1..3),
        prop::collection::vec(bind, 0..3),
    )
        .prop_map(|(alias, category, meshes, binds)| FdpEntity {
            alias,
            category,
            meshes,
            binds,
        })
}

/// An `.fdp` as XfaceEd could write it: a `Rest` entity first, other entities after,
/// items on the submeshes it names.
fn fdp_file() -> impl Strategy<Value = FdpFile> {
    let parts: Vec<String> = ["alice.wrl_1", "alice.wrl_3", "base_mesh", "skin & <lips>"]
        .map(str::to_owned)
        .to_vec();
    let fapu = std::array::from_fn::<_, 5, _>(|_| finite_f32()).prop_map(
        |[es0, irisd0, ens0, mns0, mw0]| FdpFapu {
            es0: Some(es0),
            irisd0: Some(irisd0),
            ens0: Some(ens0),
            mns0: Some(mns0),
            mw0: Some(mw0),
        },
    );
    let rotation = (point3(), finite_f32()).prop_map(|(axis, angle)| FdpRotation { axis, angle });
    let rest = fdp_entity(Just("Rest".to_owned()).boxed(), parts.clone());
    let others = prop::collection::vec(fdp_entity("[a-zA-Z]{1,10}".boxed(), parts.clone()), 0..3);
    (
        fapu,
        proptest::option::of(point3()),
        proptest::option::of(rotation),
        rest,
        others,
        prop::collection::vec(fdp_item(parts), 0..6),
    )
        .prop_map(
            |(fapu, translation, rotation, rest, others, items)| FdpFile {
                version: "0.2".to_owned(),
                fapu,
                translation,
                rotation,
                entities: std::iter::once(rest).chain(others).collect(),
                items,
            },
        )
}

proptest! {
    #![proptest_config(config(128))]

    #[test]
    fn a_written_fdp_reads_back_the_same(fdp in fdp_file()) {
        let text = write_fdp(&fdp);
        let read = read_fdp(&text, "written.fdp")
            .map_err(|e| TestCaseError::fail(format!("{e}\nin:\n{text}")))?;
        prop_assert_eq!(read, fdp, "written as:\n{}", text);
    }

    #[test]
    fn an_imported_fdp_exports_and_imports_to_the_same_config(
        fdp in fdp_file(),
        conventions in fap_conventions(),
    ) {
        let rebase = PathRebase::identity();
        let imported = import_fdp(&fdp, "generated", &rebase, conventions).unwrap();
        let file = ConfigFile::from_config(imported.clone(), Path::new("generated.face.ron"));
        let exported = export_fdp(&file, &rebase)
            .map_err(|e| TestCaseError::fail(format!("{e}")))?;
        let text = write_fdp(&exported.fdp);
        let read = read_fdp(&text, "exported.fdp").unwrap();
        let again = import_fdp(&read, "generated", &rebase, conventions).unwrap();
        prop_assert_eq!(again, imported, "exported as:\n{}", text);
    }
}
