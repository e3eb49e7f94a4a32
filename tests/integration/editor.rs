//! The face editor: its operations and session without a window, the headless
//! `xface fdp auto-zones|fapu|mirror`, and the real widgets driven with egui_kittest (a click
//! in the 3D view, a FAP slider, a snapshot rendered under lavapipe).
//!
//! The built-in head, exported as a bare OBJ, is the mesh: its feature points are known by
//! construction, so where a click or a mirror lands can be checked exactly.

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use xface_host::builtin::{HeadShape, generate};
use xface_host::config::{
    ConfigFile, FaceConfig, MorphCategory, MorphSource, PartRole, Zone, to_ron,
};
use xface_host::edit::ops::{self, EditError};
use xface_host::edit::{EditSession, SessionError};
use xface_host::mesh::{distance, to_obj};
use xface_host::mpeg4::FeaturePointId;

use super::render::has_adapter;
use xface_tests::{skip, xface};

fn fp(name: &str) -> FeaturePointId {
    name.parse().unwrap()
}

/// The built-in head written as `head.obj` in `dir`; the feature points its construction
/// places, by name: (part, vertex).
fn builtin_obj(dir: &Path) -> (PathBuf, BTreeMap<String, (String, u32)>) {
    let built = generate("head", &HeadShape::default()).unwrap();
    let path = dir.join("head.obj");
    std::fs::write(
        &path,
        to_obj(&built.mesh, &built.mesh.positions, "test head"),
    )
    .unwrap();
    // A point on several parts (2.1 on the skin and the lower teeth) is taken on the first.
    let mut points = BTreeMap::new();
    for p in &built.feature_points {
        points
            .entry(p.point.to_string())
            .or_insert((p.part.to_owned(), p.vertex));
    }
    (path, points)
}

/// A new config for the bare head, to be saved as `head.face.ron` in `dir`, with its eyeballs'
/// roles given (a bare OBJ says which part is which only by name).
fn bare_session(dir: &Path) -> (EditSession, BTreeMap<String, (String, u32)>) {
    let (obj, points) = builtin_obj(dir);
    let mut session = EditSession::for_mesh(&obj, &dir.join("head.face.ron"), "head").unwrap();
    let eyes = [
        (&points["3.5"].0, PartRole::LeftEye),
        (&points["3.6"].0, PartRole::RightEye),
    ];
    for (part, role) in eyes {
        session
            .apply("role", |c, m| ops::set_part_role(c, m, part, role))
            .unwrap();
    }
    (session, points)
}

fn place(session: &mut EditSession, points: &BTreeMap<String, (String, u32)>, names: &[&str]) {
    for name in names {
        let (part, vertex) = points[*name].clone();
        session
            .apply("place", |c, m| {
                ops::assign_point(c, m, fp(name), &part, vertex)
            })
            .unwrap();
    }
}

fn position(session: &EditSession, point: &str) -> [f32; 3] {
    ops::point_position(session.config(), session.meshes(), fp(point)).unwrap()
}

#[test]
fn assigning_keeps_the_standard_order_and_refuses_bad_vertices() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["8.3", "2.1", "4.1"]);
    let order: Vec<&str> = session
        .config()
        .feature_points
        .iter()
        .map(|p| p.point.as_str())
        .collect();
    assert_eq!(order, ["2.1", "4.1", "8.3"]);
    // Placing again on the same part moves the point, it does not add one.
    let part = points["2.1"].0.clone();
    session
        .apply("move", |c, m| ops::assign_point(c, m, fp("2.1"), &part, 7))
        .unwrap();
    assert_eq!(session.config().feature_points.len(), 3);
    assert_eq!(session.config().feature_points[0].vertex, 7);

    let count = session.meshes().part_mesh(&part).unwrap().2.vertices.len();
    let err = session
        .apply("bad", |c, m| {
            ops::assign_point(c, m, fp("2.2"), &part, count as u32)
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        format!("part `{part}` has {count} vertices; vertex {count} is not one of them")
    );
    let err = session
        .apply("bad", |c, m| ops::assign_point(c, m, fp("2.2"), "hair", 0))
        .unwrap_err();
    assert_eq!(err, EditError::UnknownPart("hair".into()));
    assert_eq!(session.config().feature_points.len(), 3, "nothing changed");
}

#[test]
fn mirroring_places_the_twin_at_the_mirror_image() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["8.3", "4.3", "3.1"]);
    for (left, right) in [("8.3", "8.4"), ("4.3", "4.4"), ("3.1", "3.2")] {
        let (twin, count) = session
            .apply("mirror", |c, m| ops::mirror_point(c, m, fp(left)))
            .unwrap();
        assert_eq!((twin, count), (fp(right), 1));
        let [x, y, z] = position(&session, left);
        let got = position(&session, right);
        assert!(
            distance(got, [-x, y, z]) < 1e-3,
            "{right} at {got:?}, the image of {left} is {:?}",
            [-x, y, z]
        );
        // The head is built symmetric: the twin lands where its construction put it.
        assert_eq!(
            session
                .config()
                .feature_points
                .iter()
                .find(|p| p.point == right)
                .unwrap()
                .vertex,
            points[right].1,
            "{right}"
        );
    }
    let err = session
        .apply("mirror", |c, m| ops::mirror_point(c, m, fp("2.1")))
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "feature point 2.1 is on the face's midline: it has no left/right twin"
    );
}

#[test]
fn mirror_all_completes_points_and_zones_with_the_twin_faps() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["4.1", "4.3", "4.5", "2.1"]);
    session
        .apply("zones", |c, m| {
            ops::auto_zones(c, m, &Zone::Geodesic(15.0), &[], false)
        })
        .unwrap();
    let report = session.apply("mirror", ops::mirror_all).unwrap();
    assert_eq!((report.points, report.zones), (3, 3));
    let brows = &session
        .config()
        .regions
        .iter()
        .find(|r| r.name == "brows")
        .unwrap();
    let faps = |point: &str| -> Vec<u32> {
        brows
            .points
            .iter()
            .find(|p| p.point == point)
            .unwrap()
            .influences
            .iter()
            .map(|i| i.fap)
            .collect()
    };
    // raise_l_i_eyebrow 31 and squeeze_l_eyebrow 37 on 4.1; their right twins 32 and 38 on 4.2.
    assert_eq!(faps("4.1"), [31, 37]);
    assert_eq!(faps("4.2"), [32, 38]);
    assert_eq!(faps("4.4"), [34]);
    assert_eq!(faps("4.6"), [36]);
    // A second run finds nothing left to do.
    let again = session.apply("mirror", ops::mirror_all).unwrap();
    assert_eq!((again.points, again.zones), (0, 0));
}

#[test]
fn zones_by_radius_and_geodesic_grow_shrink_and_paint() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["2.1"]);
    let (part_name, centre) = points["2.1"].clone();
    let (_, mesh, part) = session.meshes().part_mesh(&part_name).unwrap();
    let by_radius = part.within_radius(mesh, centre, 20.0);
    let by_geodesic = part.within_geodesic(mesh, centre, 20.0);
    // The top of the head, far from the chin.
    let far = (0..part.vertices.len() as u32)
        .max_by(|a, b| {
            let y = |v: u32| part.position(mesh, v).unwrap()[1];
            y(*a).total_cmp(&y(*b))
        })
        .unwrap();
    assert!(!by_radius.contains(&far));
    let count = |s: &EditSession| {
        ops::zone_vertices(s.config(), s.meshes(), "mouth", fp("2.1"))
            .unwrap()
            .len()
    };
    session
        .apply("r", |c, m| {
            ops::set_zone(c, m, "mouth", fp("2.1"), Zone::Radius(20.0))
        })
        .unwrap();
    assert_eq!(count(&session), by_radius.len());
    session
        .apply("g", |c, m| {
            ops::set_zone(c, m, "mouth", fp("2.1"), Zone::Geodesic(20.0))
        })
        .unwrap();
    assert_eq!(count(&session), by_geodesic.len());
    assert!(by_geodesic.len() < by_radius.len());

    // A rule grows by 20%.
    session
        .apply("grow", |c, m| ops::grow_zone(c, m, "mouth", fp("2.1"), 1))
        .unwrap();
    let region = &session.config().regions[0];
    assert_eq!(region.points[0].zone, Zone::Geodesic(24.0));

    // Painting turns it into a list; a list grows by a ring of neighbours and shrinks back.
    let before = count(&session);
    session
        .apply("paint", |c, m| {
            ops::paint_zone(c, m, "mouth", fp("2.1"), &[far], true)
        })
        .unwrap();
    assert_eq!(count(&session), before + 1);
    session
        .apply("paint", |c, m| {
            ops::paint_zone(c, m, "mouth", fp("2.1"), &[far], false)
        })
        .unwrap();
    assert_eq!(count(&session), before);
    let listed = count(&session);
    session
        .apply("grow", |c, m| ops::grow_zone(c, m, "mouth", fp("2.1"), 1))
        .unwrap();
    let grown = ops::zone_vertices(session.config(), session.meshes(), "mouth", fp("2.1")).unwrap();
    assert!(grown.len() > listed);
    session
        .apply("shrink", |c, m| {
            ops::grow_zone(c, m, "mouth", fp("2.1"), -1)
        })
        .unwrap();
    let shrunk =
        ops::zone_vertices(session.config(), session.meshes(), "mouth", fp("2.1")).unwrap();
    assert!(shrunk.len() < grown.len() && shrunk.contains(&centre));
    assert!(shrunk.iter().all(|v| grown.contains(v)));

    let err = session
        .apply("bad", |c, m| {
            ops::set_zone(c, m, "mouth", fp("2.1"), Zone::Radius(-1.0))
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "a zone's distance must be a positive number, found -1"
    );
}

/// Vertices of a zone of the upper lip's middle (8.1) that lie on the lower lip: below the
/// lower lip's inner contour (2.3) and within the mouth's width.
fn lower_lip_vertices(zone: &Zone, session: &mut EditSession, part: &str) -> usize {
    session
        .apply("zone", |c, m| {
            ops::set_zone(c, m, "mouth", fp("8.1"), zone.clone())
        })
        .unwrap();
    let vertices =
        ops::zone_vertices(session.config(), session.meshes(), "mouth", fp("8.1")).unwrap();
    let (_, mesh, found) = session.meshes().part_mesh(part).unwrap();
    let lower = position(session, "2.3");
    let half_width = 0.5 * distance(position(session, "8.3"), position(session, "8.4"));
    vertices
        .iter()
        .map(|&v| found.position(mesh, v).unwrap())
        .filter(|p| p[1] < lower[1] && p[0].abs() < half_width)
        .count()
}

#[test]
fn a_geodesic_zone_of_the_upper_lip_does_not_take_the_lower_lip() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["8.1", "8.2", "2.3", "8.3", "8.4"]);
    let part = points["8.1"].0.clone();
    // Far enough to reach the lower lip in a straight line, not around the mouth's corners.
    let reach = 1.5 * distance(position(&session, "8.1"), position(&session, "8.2"));
    let straight = lower_lip_vertices(&Zone::Radius(reach), &mut session, &part);
    let along_skin = lower_lip_vertices(&Zone::Geodesic(reach), &mut session, &part);
    println!(
        "upper lip zone of {reach:.1} mm: {straight} lower-lip vertices by radius, {along_skin} by geodesic"
    );
    assert!(
        straight > 20,
        "the radius reaches across the mouth: {straight}"
    );
    assert_eq!(along_skin, 0);
}

#[test]
fn a_geodesic_zone_on_the_makehuman_lips() {
    let Some(config) = xface_tests::shared_file("data/meshes/makehuman-head/anny_head_neutral.obj")
        .map(|_| Path::new(env!("CARGO_MANIFEST_DIR")).join("data/makehuman-head.face.ron"))
    else {
        skip("../shared/data/meshes/makehuman-head is absent");
        return;
    };
    let mut session = EditSession::open(&config, None).unwrap();
    session
        .apply("clear", |c, _| {
            c.regions.clear();
            Ok(())
        })
        .unwrap();
    let reach = 1.5 * distance(position(&session, "8.1"), position(&session, "8.2"));
    let straight = lower_lip_vertices(&Zone::Radius(reach), &mut session, "default");
    let along_skin = lower_lip_vertices(&Zone::Geodesic(reach), &mut session, "default");
    println!(
        "MakeHuman upper lip zone of {reach:.3} dm: {straight} lower-lip vertices by radius, {along_skin} by geodesic"
    );
    assert!(straight > 5, "{straight}");
    assert_eq!(along_skin, 0);
}

#[test]
fn undo_and_redo_walk_the_edits_back_and_forth() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    let mut states: Vec<FaceConfig> = vec![session.config().clone()];
    place(&mut session, &points, &["2.1"]);
    states.push(session.config().clone());
    session
        .apply("zone", |c, m| {
            ops::set_zone(c, m, "mouth", fp("2.1"), Zone::Radius(10.0))
        })
        .unwrap();
    states.push(session.config().clone());
    session
        .apply("deformer", |c, _| {
            ops::set_deformer(c, "mouth", "rbf", "(support: 2.0)")
        })
        .unwrap();
    states.push(session.config().clone());
    // A failed edit leaves no step and no change.
    assert!(
        session
            .apply("bad params", |c, _| ops::set_deformer(
                c,
                "mouth",
                "rbf",
                "(support: "
            ))
            .is_err()
    );
    assert_eq!(session.config(), &states[3]);
    assert_eq!(session.undo_label(), Some("deformer"));

    for expected in states[..3].iter().rev() {
        assert!(session.undo().is_some());
        assert_eq!(session.config(), expected);
    }
    assert_eq!(
        session.undo_label(),
        Some("role"),
        "what came before: the eyeballs' roles"
    );
    for expected in &states[1..] {
        assert!(session.redo().is_some());
        assert_eq!(session.config(), expected);
    }
    assert_eq!(session.redo(), None);

    // A run of edits of one field (a slider dragged) is one step.
    for weight in [0.1, 0.2, 0.3] {
        let mut edited = session.config().clone();
        edited.regions[0].points[0].influences[0].weight = weight;
        session.replace("weight", edited);
    }
    assert_eq!(session.undo_label(), Some("weight"));
    session.undo();
    assert_eq!(session.config(), &states[3]);
}

#[test]
fn saving_round_trips_is_stable_and_never_replaces_a_file_unasked() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["2.1", "8.3"]);
    session
        .apply("zones", |c, m| {
            ops::auto_zones(c, m, &Zone::Geodesic(12.0), &[], true)
        })
        .unwrap();
    session
        .apply("capture", |c, _| {
            ops::capture_pose(
                c,
                "aah",
                MorphCategory::Viseme,
                &BTreeMap::from([(3, 300.0), (4, 0.0)]),
            );
            Ok(())
        })
        .unwrap();
    assert!(session.is_dirty());
    let path = session.save(false).unwrap();
    assert!(!session.is_dirty());
    let first = std::fs::read_to_string(&path).unwrap();
    let back = ConfigFile::read(&path).unwrap();
    assert!(back.problems.is_empty());
    assert_eq!(&back.config, session.config());
    assert_eq!(
        back.config.morph_targets[0].source,
        MorphSource::Faps(BTreeMap::from([(3, 300.0)])),
        "zeros are left out"
    );
    // Saving what was read gives the same bytes: the file is stable under the editor.
    let mut reopened = EditSession::open(&path, None).unwrap();
    reopened.save(false).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), first);
    assert_eq!(to_ron(&back.config), first);

    // A new config does not replace a file that is there.
    let (mut fresh, _) = bare_session(dir.path());
    let err = fresh.save(false).unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "{} already exists; pass --force to replace it",
            path.display()
        )
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), first);
    let err = fresh.save_as(&path, false).unwrap_err();
    assert!(matches!(err, SessionError::Write(_)), "{err}");
}

#[test]
fn a_save_writes_a_new_file_and_renames_it_over_the_old() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["2.1"]);
    let path = session.save(false).unwrap();
    let old_text = std::fs::read_to_string(&path).unwrap();
    let mut old = std::fs::File::open(&path).unwrap();
    place(&mut session, &points, &["8.3"]);
    session.save(false).unwrap();
    // The handle opened before still reads the whole old file: it was replaced by a rename,
    // not truncated and rewritten in place, so a crash mid-save cannot leave half a file.
    let mut read = String::new();
    old.read_to_string(&mut read).unwrap();
    assert_eq!(read, old_text);
    assert!(std::fs::read_to_string(&path).unwrap().contains("\"8.3\""));
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["head.face.ron", "head.obj"],
        "no temporary file is left"
    );
}

#[test]
fn fields_the_editor_does_not_know_are_never_dropped_silently() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["2.1"]);
    let path = session.save(false).unwrap();
    let text = std::fs::read_to_string(&path).unwrap().replacen(
        "    name: \"head\",\n",
        "    name: \"head\",\n    colour: \"blue\",\n",
        1,
    );
    std::fs::write(&path, &text).unwrap();

    let mut session = EditSession::open(&path, None).unwrap();
    place(&mut session, &points, &["8.3"]);
    let err = session.save(false).unwrap_err();
    let message = err.to_string();
    assert!(
        message.starts_with(&format!(
            "{} has fields this editor does not know; saving would drop them, so it was not saved.",
            path.display()
        )),
        "{message}"
    );
    assert!(
        message.contains(&format!("{}:5:5: unknown field `colour`", path.display())),
        "{message}"
    );
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        text,
        "the file is untouched"
    );
    // Saved elsewhere it is written (the original keeps the field).
    let other = dir.path().join("other.face.ron");
    session.save_as(&other, false).unwrap();
    assert!(ConfigFile::read(&other).unwrap().problems.is_empty());
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
}

#[test]
fn comments_are_dropped_only_when_confirmed() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    place(&mut session, &points, &["2.1"]);
    let path = session.save(false).unwrap();
    let text = format!(
        "// tuned by hand\n{}",
        std::fs::read_to_string(&path).unwrap()
    );
    std::fs::write(&path, &text).unwrap();
    let mut session = EditSession::open(&path, None).unwrap();
    place(&mut session, &points, &["8.3"]);
    let err = session.save(false).unwrap_err();
    assert!(
        matches!(err, SessionError::WouldDropComments { count: 1, .. }),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    session.save(true).unwrap();
    assert!(
        !std::fs::read_to_string(&path)
            .unwrap()
            .contains("tuned by hand")
    );
}

#[test]
fn fdp_commands_run_the_editor_operations_headless() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, points) = bare_session(dir.path());
    let left = [
        "2.1", "2.2", "9.15", "3.1", "3.3", "3.5", "8.3", "4.1", "4.3", "4.5",
    ];
    place(&mut session, &points, &left);
    session.save(false).unwrap();

    let (ok, out, err) = xface(
        &["fdp", "mirror", "head.face.ron", "-o", "mirrored.face.ron"],
        dir.path(),
    )
    .parts();
    assert!(ok, "{err}");
    assert_eq!(
        out.trim(),
        "wrote mirrored.face.ron: 7 feature points and 0 zones mirrored"
    );
    let mirrored = ConfigFile::read(&dir.path().join("mirrored.face.ron")).unwrap();
    // The head is built symmetric, so each twin lands on the vertex its construction chose,
    // the pupil's on the other eyeball.
    for right in ["3.2", "3.4", "3.6", "8.4", "4.2", "4.4", "4.6"] {
        let placed = mirrored
            .config
            .feature_points
            .iter()
            .find(|p| p.point == right)
            .map(|p| (p.part.clone(), p.vertex));
        assert_eq!(placed.as_ref(), Some(&points[right]), "{right}");
    }
    // The FAPU from the points: the built-in head's own (README: ES0 62, MNS0 15.3, MW0 56.4).
    let (ok, out, err) = xface(&["fdp", "fapu", "mirrored.face.ron"], dir.path()).parts();
    assert!(ok, "{err}");
    let values: BTreeMap<&str, f32> = out
        .lines()
        .filter_map(|l| {
            let mut words = l.split_whitespace();
            Some((words.next()?, words.next()?.parse().ok()?))
        })
        .collect();
    assert!((values["ES0"] - 62.0).abs() < 0.05, "{out}");
    assert!((values["MNS0"] - 15.333).abs() < 0.01, "{out}");
    assert!((values["MW0"] - 56.415).abs() < 0.01, "{out}");
    // Without the pupils the FAPU cannot be computed, and the error says why.
    let (ok, _, err) = xface(
        &["fdp", "fapu", "head.face.ron", "-o", "x.face.ron"],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        err.contains("cannot compute ES0, MW0: feature points 3.6, 8.4 not defined"),
        "{err}"
    );
    assert!(!dir.path().join("x.face.ron").exists());

    let (ok, out, err) = xface(
        &[
            "fdp",
            "auto-zones",
            "mirrored.face.ron",
            "--geodesic",
            "15",
            "-o",
            "zoned.face.ron",
        ],
        dir.path(),
    )
    .parts();
    assert!(ok, "{err}");
    assert_eq!(
        out.lines().next().unwrap(),
        "wrote zoned.face.ron: 0 zones set, 16 added (new regions: mouth, eyes, eyes (left_eye), eyes (right_eye), brows)"
    );
    assert_eq!(
        out.lines().nth(1).unwrap(),
        "no FAP translates 9.15: no zone given"
    );
    // The outputs are never replaced unasked.
    let (ok, _, err) = xface(
        &[
            "fdp",
            "auto-zones",
            "mirrored.face.ron",
            "--radius",
            "15",
            "-o",
            "zoned.face.ron",
        ],
        dir.path(),
    )
    .parts();
    assert!(!ok);
    assert!(
        err.contains("zoned.face.ron already exists; pass --force to replace it"),
        "{err}"
    );
    let (ok, out, err) = xface(&["face", "check", "zoned.face.ron"], dir.path()).parts();
    assert!(ok, "{out}{err}");
}

#[test]
fn an_obj_morph_target_is_attached_only_with_the_face_s_vertices() {
    let dir = tempfile::tempdir().unwrap();
    let (mut session, _) = bare_session(dir.path());
    let built = generate("head", &HeadShape::default()).unwrap();
    let mut moved = built.mesh.positions.clone();
    moved[0][1] += 5.0;
    std::fs::create_dir(dir.path().join("targets")).unwrap();
    let target = dir.path().join("targets/raised.obj");
    std::fs::write(&target, to_obj(&built.mesh, &moved, "target")).unwrap();
    let loaded = xface_host::mesh::load_obj(&target).unwrap().mesh;
    let files = ["targets/raised.obj".to_owned()];
    session
        .apply("attach", |c, m| {
            ops::attach_target(
                c,
                m,
                "raised",
                MorphCategory::Modifier,
                &files,
                std::slice::from_ref(&loaded),
            )
        })
        .unwrap();
    let added = &session.config().morph_targets[0];
    assert_eq!(added.source, MorphSource::Meshes(files.to_vec()));
    assert_eq!(added.category, MorphCategory::Modifier);

    let mut short = loaded.clone();
    short.positions.pop();
    let count = loaded.positions.len();
    let err = session
        .apply("attach", |c, m| {
            ops::attach_target(c, m, "short", MorphCategory::Modifier, &files, &[short])
        })
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "targets/raised.obj: {} vertices, the face's mesh has {count}: a morph target must \
             have the same vertices in the same order",
            count - 1
        )
    );
    assert_eq!(session.config().morph_targets.len(), 1);
}

mod ui {
    //! The editor's widgets driven headlessly: egui_kittest presses its buttons, clicks in its
    //! 3D view and moves its sliders; the snapshot is drawn by egui's wgpu renderer (lavapipe
    //! here) and compared by egui_kittest with its threshold. Regenerate it with
    //! `UPDATE_SNAPSHOTS=1 cargo test -p xface-tests --test integration editor::ui`.

    use egui_kittest::Harness;
    use egui_kittest::kittest::Queryable;
    use xface_host::edit::ui::EditorApp;
    use xface_host::plugins::Registry;

    use super::*;

    /// A difference per pixel (egui_kittest's measure, 0..) above this counts.
    const SNAPSHOT_THRESHOLD: f32 = 2.0;
    /// At most this many pixels may differ by more.
    const SNAPSHOT_FAILING_PIXELS: usize = 50;

    fn harness(app: EditorApp) -> Harness<'static, EditorApp> {
        Harness::builder()
            .with_size([1280.0, 800.0])
            .wgpu()
            .build_ui_state(|ui, app: &mut EditorApp| app.show(ui), app)
    }

    /// Clicks the widget labelled `label` and lets the editor answer.
    fn press(harness: &mut Harness<'static, EditorApp>, label: &str) {
        harness.get_by_label(label).click();
        harness.run();
    }

    /// Sets the slider labelled `label` and lets the editor answer.
    fn slide(harness: &mut Harness<'static, EditorApp>, label: &str, value: f64) {
        harness
            .get_by_role_and_label(eframe::egui::Role::Slider, label)
            .set_value_accesskit(value);
        harness.run();
    }

    /// A press and release of the primary button at `at`.
    fn click(harness: &mut Harness<'static, EditorApp>, at: eframe::egui::Pos2) {
        use eframe::egui::{Event, Modifiers, PointerButton};
        harness.event(Event::PointerMoved(at));
        harness.run();
        for pressed in [true, false] {
            harness.event(Event::PointerButton {
                pos: at,
                button: PointerButton::Primary,
                pressed,
                modifiers: Modifiers::default(),
            });
            harness.run();
        }
    }

    fn largest_motion(app: &EditorApp, rest: &[[f32; 3]]) -> (usize, f32) {
        app.pose()
            .positions
            .iter()
            .zip(rest)
            .map(|(a, b)| distance(*a, *b))
            .enumerate()
            .fold(
                (0, 0.0),
                |best, (i, d)| if d > best.1 { (i, d) } else { best },
            )
    }

    #[test]
    fn the_editor_places_a_point_zones_it_and_previews_a_fap() {
        if !has_adapter() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let (session, points) = bare_session(dir.path());
        let app = EditorApp::new(session, Registry::with_builtins()).unwrap();
        let mut harness = harness(app);
        harness.run();
        assert!(!harness.state().preview_loaded(), "no FAPU yet");

        // Choose 2.1 in the list (it is marked as not placed) and click its vertex in the view.
        press(&mut harness, "[ ] 2.1");
        let (part, chin) = points["2.1"].clone();
        let at = harness.state().vertex_on_screen(&part, chin).unwrap();
        click(&mut harness, at);
        let placed = ops::placements(
            harness.state().session().config(),
            harness.state().session().meshes(),
            fp("2.1"),
        );
        assert_eq!(placed.len(), 1, "{}", harness.state().status());
        let (_, mesh, found) = harness.state().session().meshes().part_mesh(&part).unwrap();
        let off = distance(placed[0].position, found.position(mesh, chin).unwrap());
        assert!(
            off < 2.0,
            "the click landed {off} mm from the chin's vertex"
        );
        assert!(
            harness.query_by_label("[x] 2.1").is_some(),
            "now marked as placed"
        );

        // Its zone along the skin, then FAPU typed, and the preview loads.
        press(&mut harness, "Zone by geodesic");
        let zone = ops::zone_vertices(
            harness.state().session().config(),
            harness.state().session().meshes(),
            "mouth",
            fp("2.1"),
        )
        .unwrap();
        assert!(zone.len() > 100, "{}", zone.len());
        press(&mut harness, "FAPU");
        press(&mut harness, "Use typed");
        assert!(
            harness.state().preview_loaded(),
            "{:?}",
            harness.state().preview_problems()
        );

        // open_jaw moves the chin down, and only the zone.
        press(&mut harness, "Preview");
        let rest = harness.state().pose().positions.clone();
        let before = harness.state().picture().to_vec();
        slide(&mut harness, "3 open_jaw", 1000.0);
        let (moved_most, motion) = largest_motion(harness.state(), &rest);
        // 2 · 0.5 · 1000 · MNS0/1024 with the typed MNS0 of 1 mm.
        assert!((motion - 1000.0 / 1024.0).abs() < 0.05, "{motion}");
        let (_, _, skin) = harness.state().session().meshes().part_mesh(&part).unwrap();
        let moved: Vec<u32> = harness
            .state()
            .pose()
            .positions
            .iter()
            .zip(&rest)
            .enumerate()
            .filter(|(_, (a, b))| distance(**a, **b) > 1e-5)
            .map(|(v, _)| v as u32)
            .collect();
        let zone_global: Vec<u32> = zone.iter().map(|&l| skin.vertices[l as usize]).collect();
        assert!(
            moved.iter().all(|v| zone_global.contains(v)),
            "only the zone moves"
        );
        assert!(zone_global.contains(&(moved_most as u32)));
        let changed = before
            .chunks_exact(4)
            .zip(harness.state().picture().chunks_exact(4))
            .filter(|(a, b)| a != b)
            .count();
        assert!(changed > 50, "the picture changed in {changed} pixels");

        harness.snapshot_options(
            "editor-jaw-open",
            &egui_kittest::SnapshotOptions::new()
                .output_path(Path::new(env!("CARGO_MANIFEST_DIR")).join("golden"))
                .threshold(SNAPSHOT_THRESHOLD)
                .max_failed_pixels(SNAPSHOT_FAILING_PIXELS),
        );

        // Undo from the bar takes back the FAPU, then the zone.
        press(&mut harness, "Undo");
        assert!(!harness.state().preview_loaded());
        assert_eq!(harness.state().status(), "undid: typed FAPU");
    }

    /// The vertices `tests/data/makehuman-head.placement.ron` chose for these points (the
    /// clicks aim at them).
    const ANNY_CHIN: u32 = 1825;
    const ANNY_BROWS: [(&str, u32); 3] = [("4.1", 2479), ("4.3", 2492), ("4.5", 2475)];

    fn set_spin(harness: &mut Harness<'static, EditorApp>, label: &str, value: f64) {
        harness
            .get_by_role_and_label(eframe::egui::Role::SpinButton, label)
            .set_value_accesskit(value);
        harness.run();
    }

    /// The issue's "done when", driven through the widgets: from the bare MakeHuman mesh,
    /// place the chin and the brows by clicking (the right brow mirrored), give them zones along
    /// the skin, type the FAPU, see the jaw open and the brows raise on the sliders, save, and
    /// play a shared FAP file (fear.fap: open_jaw up to 713, brows up to 100) with the saved
    /// config through `xface render`.
    #[test]
    fn from_the_bare_makehuman_mesh_to_a_face_that_plays() {
        let (Some(obj), Some(fear)) = (
            xface_tests::shared_file("data/meshes/makehuman-head/anny_head_neutral.obj"),
            xface_tests::shared_file("data/xface/faps/fear.fap"),
        ) else {
            skip("../shared (MakeHuman head, fear.fap) is absent");
            return;
        };
        if !has_adapter() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let config = dir.path().join("anny.face.ron");
        let session = EditSession::open(&obj, Some(&config)).unwrap();
        let app = EditorApp::new(session, Registry::with_builtins()).unwrap();
        let mut harness = harness(app);
        harness.run();

        press(&mut harness, "[ ] 2.1");
        let at = harness
            .state()
            .vertex_on_screen("default", ANNY_CHIN)
            .unwrap();
        click(&mut harness, at);
        set_spin(&mut harness, "Distance", 0.45);
        press(&mut harness, "Zone by geodesic");

        harness.get_by_label_contains("4 brows").click();
        harness.run();
        set_spin(&mut harness, "Distance", 0.25);
        for (point, vertex) in ANNY_BROWS {
            press(&mut harness, &format!("[ ] {point}"));
            let at = harness.state().vertex_on_screen("default", vertex).unwrap();
            click(&mut harness, at);
            press(&mut harness, "Zone by geodesic");
            let twin = fp(point).twin().unwrap();
            press(&mut harness, &format!("[x] {twin}"));
            press(&mut harness, "Zone by geodesic");
        }
        let placed = ops::placed_points(harness.state().session().config());
        assert_eq!(placed.len(), 7, "{placed:?}: 2.1 and the six brow points");

        press(&mut harness, "FAPU");
        // Measured on the mesh (decimetres): the pupils are not on it, so ES0 and ENS0 are typed.
        for (unit, value) in [
            ("ES0", 0.698),
            ("IRISD0", 0.104),
            ("ENS0", 0.523),
            ("MNS0", 0.163),
            ("MW0", 0.666),
        ] {
            set_spin(&mut harness, unit, value);
        }
        press(&mut harness, "Use typed");
        assert!(
            harness.state().preview_loaded(),
            "{:?}",
            harness.state().preview_problems()
        );

        press(&mut harness, "Preview");
        let rest = harness.state().pose().positions.clone();
        harness
            .get_by_role_and_label(eframe::egui::Role::Slider, "3 open_jaw")
            .set_value_accesskit(700.0);
        harness.get_by_label_contains("FAP group 4").click();
        harness.run();
        slide(&mut harness, "33 raise_l_m_eyebrow", 100.0);
        let moved = |v: u32| {
            let (a, b) = (
                harness.state().pose().positions[v as usize],
                rest[v as usize],
            );
            [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
        };
        // A feature point moves by exactly the FAP: 700 · MNS0/1024 down, 100 · ENS0/1024 up.
        let chin = moved(ANNY_CHIN);
        assert!((chin[1] + 700.0 * 0.163 / 1024.0).abs() < 2e-3, "{chin:?}");
        let brow = moved(ANNY_BROWS[1].1);
        assert!((brow[1] - 100.0 * 0.523 / 1024.0).abs() < 2e-3, "{brow:?}");

        press(&mut harness, "Save •");
        assert_eq!(
            harness.state().status(),
            format!("saved {}", config.display())
        );
        assert!(ConfigFile::read(&config).unwrap().problems.is_empty());

        let (ok, out, err) = xface(
            &[
                "render",
                "--face",
                "anny.face.ron",
                "--fap",
                &fear.display().to_string(),
                "--size",
                "96x96",
                "-o",
                "frames",
            ],
            dir.path(),
        )
        .parts();
        assert!(ok, "{out}{err}");
        let frames = std::fs::read_dir(dir.path().join("frames"))
            .unwrap()
            .count();
        let sequence = xface_host::formats::fap::FapSequence::read_file(&fear).unwrap();
        assert_eq!(frames, sequence.frames.len(), "every frame of fear.fap");
    }

    /// The built-in head's own config in the editor (every region defined), saved once so
    /// that it is clean.
    fn builtin_config_app(dir: &Path) -> EditorApp {
        let path = dir.join("builtin.face.ron");
        let text = xface_host::builtin::HEAD_CONFIG.to_owned();
        let file = ConfigFile::parse(text, &path).unwrap();
        let mut session = EditSession::from_config(file);
        session.save(true).unwrap();
        EditorApp::new(session, Registry::with_builtins()).unwrap()
    }

    #[test]
    fn switching_a_region_s_deformer_changes_the_preview_at_once() {
        if !has_adapter() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let mut harness = harness(builtin_config_app(dir.path()));
        harness.run();
        assert!(
            harness.state().preview_loaded(),
            "{:?}",
            harness.state().preview_problems()
        );
        press(&mut harness, "Preview");
        slide(&mut harness, "3 open_jaw", 400.0);
        let raised_cosine = harness.state().pose().positions.clone();

        press(&mut harness, "Regions");
        // The jaw's region is open: it holds the selected point, 2.1.
        harness.get_all_by_label("Deformer").next().unwrap().click();
        harness.run();
        press(&mut harness, "rbf");
        let jaw = harness
            .state()
            .session()
            .config()
            .regions
            .iter()
            .find(|r| r.name == "jaw")
            .unwrap();
        assert_eq!(jaw.deformer, "rbf");
        assert_eq!(
            harness.state().session().undo_label(),
            Some("deformer of jaw: rbf ")
        );
        let rbf = harness.state().pose().positions.clone();
        let differ = raised_cosine
            .iter()
            .zip(&rbf)
            .filter(|(a, b)| distance(**a, **b) > 1e-3)
            .count();
        assert!(
            differ > 100,
            "{differ} vertices moved differently under rbf"
        );

        // The params get a field per parameter the deformer describes.
        harness
            .get_by_role_and_label(eframe::egui::Role::TextInput, "support")
            .focus();
        harness.run();
        harness
            .get_by_role_and_label(eframe::egui::Role::TextInput, "support")
            .type_text("30.0");
        harness.run();
        harness
            .get_all_by_label("Apply params")
            .next()
            .unwrap()
            .click();
        harness.run();
        let jaw = &harness.state().session().config().regions[0];
        assert_eq!(jaw.name, "jaw");
        assert_eq!(
            jaw.params.as_ref().map(|p| p.get_ron()),
            Some("(support: 30.0)")
        );
        assert!(
            harness.state().preview_loaded(),
            "{:?}",
            harness.state().preview_problems()
        );
    }

    #[test]
    fn a_fap_file_plays_through_the_preview() {
        if !has_adapter() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let mut harness = harness(builtin_config_app(dir.path()));
        harness.run();
        press(&mut harness, "Preview");
        let rest = harness.state().pose().positions.clone();
        // A minute of the jaw held open (FAP 3 at 300), so whenever the frame is drawn on a
        // busy machine, it shows the file playing.
        let hello = dir.path().join("jaw.fap");
        let mut mask = vec!["0"; 68];
        mask[2] = "1";
        let mut text = String::from("2.1 jaw 25 1500\n");
        for frame in 0..1500 {
            text.push_str(&format!("{}\n{frame} 300\n", mask.join(" ")));
        }
        std::fs::write(&hello, text).unwrap();
        harness
            .get_by_role_and_label(eframe::egui::Role::TextInput, "Play")
            .focus();
        harness.run();
        harness
            .get_by_role_and_label(eframe::egui::Role::TextInput, "Play")
            .type_text(&hello.display().to_string());
        harness.run();
        harness
            .get_by_role_and_label(eframe::egui::Role::Button, "Play")
            .click();
        harness.run_steps(1);
        assert_eq!(
            harness.state().status(),
            format!("playing {}", hello.display())
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
        harness.run_steps(2);
        let (_, motion) = largest_motion(harness.state(), &rest);
        // Decimetres: the chin drops by 300 MNS units, 4.8 mm.
        assert!(
            motion > 0.02,
            "the face moved {motion} dm; {}",
            harness.state().status()
        );
        press(&mut harness, "Stop");
    }

    #[test]
    fn quitting_with_unsaved_changes_asks_first() {
        if !has_adapter() {
            return;
        }
        use eframe::egui::{ViewportCommand, ViewportEvent, ViewportId};
        let dir = tempfile::tempdir().unwrap();
        let mut harness = harness(builtin_config_app(dir.path()));
        harness.run();
        let close = |harness: &mut Harness<'static, EditorApp>| {
            harness
                .input_mut()
                .viewports
                .entry(ViewportId::ROOT)
                .or_default()
                .events
                .push(ViewportEvent::Close);
            harness.step();
            let commands = &harness.output().viewport_output[&ViewportId::ROOT].commands;
            commands.contains(&ViewportCommand::CancelClose)
        };
        assert!(!close(&mut harness), "a clean config closes");
        press(&mut harness, "Point");
        harness.get_all_by_label("Unassign").next().unwrap().click();
        harness.run();
        assert!(harness.state().session().is_dirty());
        assert!(close(&mut harness), "the close is held back");
        harness.run();
        assert!(harness.query_by_label("Quit without saving").is_some());
        press(&mut harness, "Cancel");
        assert!(harness.query_by_label("Quit without saving").is_none());
        assert!(harness.state().session().is_dirty(), "nothing was lost");
    }

    #[test]
    fn capturing_the_slider_pose_makes_a_fap_target() {
        if !has_adapter() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let mut harness = harness(builtin_config_app(dir.path()));
        harness.run();
        press(&mut harness, "Preview");
        slide(&mut harness, "3 open_jaw", 250.0);
        press(&mut harness, "Morph targets");
        harness.get_by_label("Name").focus();
        harness.run();
        harness.get_by_label("Name").type_text("jaw_half");
        harness.run();
        press(&mut harness, "Capture the slider pose");
        let target = harness
            .state()
            .session()
            .config()
            .morph_targets
            .iter()
            .find(|t| t.name == "jaw_half")
            .cloned()
            .unwrap();
        assert_eq!(target.category, MorphCategory::Viseme);
        assert_eq!(
            target.source,
            MorphSource::Faps(BTreeMap::from([(3, 250.0)]))
        );
    }
}
