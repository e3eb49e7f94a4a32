//! Xface-exact: a face brought from Xface (an OBJ without `o`/`g` lines and the `.fdp` written
//! for it, whose items say `affects="base_mesh"`) plays as the original engine computed it.
//!
//! The check is against an independent transcription of the engine, written here from
//! xface-reference §1 and §3.1–3.3 and fed the units and direction vectors of the reference's
//! FAP table (§10, read from `../shared/docs/xface-reference.md`, not from our own table): FAP
//! scaling by Xface's units, `adjustFAPs`' lip copies, raised-cosine weights
//! `coef·(cos(π·d/d_max) + 1)`, eight slots per vertex filled in file order by non-zero weights,
//! and `rest + Σ dir·F·w` per frame. Our side is the user's: `xface fdp import` and
//! `xface deform --all-frames`, default options, OBJ files read back.

use std::fmt::Write as _;
use std::path::Path;

use xface_host::config::fdp::import_fdp;
use xface_host::config::{ConfigFile, FapConventions, PathRebase};
use xface_host::face::{LoadOptions, load_face};
use xface_host::formats::fdp::read_fdp;
use xface_host::plugins::Registry;
use xface_plugin_api::{FapFrame, FapId};
use xface_tests::{shared_file, xface};

use super::quality::FAP_FILES;

/// alice's FAPU: ES0, IRISD0, ENS0, MNS0, MW0.
const FAPU: [f64; 5] = [69.0, 16.0, 51.0, 30.0, 50.0];
/// Largest difference allowed between the engine and us, in mesh units (mm) on a face 120 mm
/// wide: float precision (f32 sums of a few terms), a millionth of the face.
const TOLERANCE: f64 = 1e-4;

/// A 21 × 21 grid over ±60 mm with a dome of 20 mm, as an OBJ with no `o`/`g` line.
fn grid() -> (String, Vec<[f64; 3]>) {
    let mut positions = Vec::new();
    let mut obj = String::from("# a test face: no o or g line, so Xface calls it base_mesh\n");
    for row in 0..21 {
        for col in 0..21 {
            let (x, y) = (f64::from(col) * 6.0 - 60.0, f64::from(row) * 6.0 - 60.0);
            let z = 20.0 * (-(x * x + y * y) / (2.0 * 40.0 * 40.0)).exp();
            // Written as f32, so both sides start from the same numbers.
            let p = [x as f32, y as f32, z as f32].map(f64::from);
            writeln!(obj, "v {} {} {}", p[0] as f32, p[1] as f32, p[2] as f32).unwrap();
            positions.push(p);
        }
    }
    for row in 0..20 {
        for col in 0..20 {
            let v = |r: u32, c: u32| r * 21 + c + 1;
            let (a, b, c, d) = (
                v(row, col),
                v(row, col + 1),
                v(row + 1, col + 1),
                v(row + 1, col),
            );
            writeln!(obj, "f {a} {b} {c}\nf {a} {c} {d}").unwrap();
        }
    }
    (obj, positions)
}

/// The grid vertex at `(x, y)` mm.
fn at(x: i32, y: i32) -> u32 {
    (((y + 60) / 6) * 21 + (x + 60) / 6) as u32
}

/// An `.fdp` item: a feature point, its control vertex, its zone, its influences
/// `(0-based fap index, weight, type)`.
struct Item {
    name: &'static str,
    index: u32,
    indices: Vec<u32>,
    influences: Vec<(u32, f64, &'static str)>,
}

/// The zone: every vertex within `radius` (in x, y) of the control vertex, ascending.
fn zone(positions: &[[f64; 3]], index: u32, radius: f64) -> Vec<u32> {
    let p = positions[index as usize];
    (0..positions.len() as u32)
        .filter(|&v| {
            let q = positions[v as usize];
            (q[0] - p[0]).hypot(q[1] - p[1]) <= radius
        })
        .collect()
}

/// A mouth, lids, brows and cheeks: influences of most FAPs the Xface files move, zones that
/// overlap so that lip vertices carry more than eight non-zero influences, a zero weight and a
/// negative one, every falloff type.
fn items(positions: &[[f64; 3]]) -> Vec<Item> {
    use self::Kind::*;
    let spec: [Spec; 31] = [
        ("2.1", (0, -54), 24.0, &[(2, 0.3, Sph)]),
        ("2.10", (0, -60), 12.0, &[(16, 0.0, Sph)]),
        ("2.2", (0, -24), 15.0, &[(3, 0.25, WaveY), (15, 0.2, Sph)]),
        ("2.3", (0, -36), 15.0, &[(4, 0.33, WaveY), (14, -0.1, Sph)]),
        ("2.4", (12, -30), 15.0, &[(5, 0.25, Sph), (11, 0.2, Sph)]),
        ("2.5", (-12, -30), 15.0, &[(6, 0.3, Sph), (12, 0.25, Sph)]),
        ("2.6", (6, -24), 12.0, &[(7, 0.15, Sph)]),
        ("2.7", (-6, -24), 12.0, &[(8, 0.15, Sph)]),
        ("2.8", (6, -36), 12.0, &[(9, 0.2, Sph)]),
        ("2.9", (-6, -36), 12.0, &[(10, 0.3, Sph)]),
        ("8.1", (0, -18), 15.0, &[(50, 0.35, Sph)]),
        ("8.2", (0, -42), 15.0, &[(51, 0.4, Sph)]),
        ("8.3", (18, -30), 15.0, &[(52, 0.2, Sph), (58, 0.4, Sph)]),
        ("8.4", (-18, -30), 15.0, &[(53, 0.2, Sph), (59, 0.3, Sph)]),
        ("8.5", (6, -18), 12.0, &[(54, 0.25, Sph)]),
        ("8.6", (-6, -18), 12.0, &[(55, 0.25, Sph)]),
        ("8.7", (6, -42), 12.0, &[(56, 0.1, Sph)]),
        ("8.8", (-6, -42), 12.0, &[(57, 0.15, Sph)]),
        (
            "3.1",
            (18, 18),
            12.0,
            &[(18, 0.15, WaveX), (18, 0.05, WaveY)],
        ),
        (
            "3.2",
            (-18, 18),
            12.0,
            &[(19, 0.15, WaveY), (19, 0.2, WaveX)],
        ),
        ("3.3", (18, 12), 9.0, &[(20, 0.1, Sph)]),
        ("3.4", (-18, 12), 9.0, &[(21, 0.1, Sph)]),
        ("4.1", (12, 36), 15.0, &[(30, 0.9, Sph), (36, 0.3, Sph)]),
        ("4.2", (-12, 36), 15.0, &[(31, 0.9, Sph), (37, 0.3, Sph)]),
        ("4.3", (24, 36), 12.0, &[(32, 0.15, Sph)]),
        ("4.4", (-24, 36), 12.0, &[(33, 0.2, WaveZ)]),
        ("4.5", (36, 36), 12.0, &[(34, 0.25, Sph)]),
        ("4.6", (-36, 36), 12.0, &[(35, 0.25, Sph)]),
        ("5.1", (30, -12), 15.0, &[(38, 0.25, Sph)]),
        ("5.2", (-30, -12), 15.0, &[(39, 0.25, Sph)]),
        ("5.3", (30, 0), 12.0, &[(40, 0.3, Sph), (41, 0.3, Sph)]),
    ];
    spec.iter()
        .map(|(name, (x, y), radius, influences)| {
            let index = at(*x, *y);
            Item {
                name,
                index,
                indices: zone(positions, index, *radius),
                influences: influences
                    .iter()
                    .map(|(fap, weight, kind)| (*fap, *weight, kind.name()))
                    .collect(),
            }
        })
        .collect()
}

/// An item as written below: its name, its control vertex `(x, y)`, its zone's radius, its
/// influences.
type Spec = (&'static str, (i32, i32), f64, &'static [(u32, f64, Kind)]);

#[derive(Clone, Copy)]
enum Kind {
    Sph,
    WaveX,
    WaveY,
    WaveZ,
}

impl Kind {
    fn name(self) -> &'static str {
        match self {
            Kind::Sph => "RaisedCosInfluenceSph",
            Kind::WaveX => "RaisedCosInfluenceWaveX",
            Kind::WaveY => "RaisedCosInfluenceWaveY",
            Kind::WaveZ => "RaisedCosInfluenceWaveZ",
        }
    }
}

/// The `.fdp` XfaceEd would write for the grid: every item on `base_mesh`.
fn fdp_text(items: &[Item]) -> String {
    let [es0, irisd0, ens0, mns0, mw0] = FAPU;
    let mut text = format!(
        "<?xml version=\"1.0\"?>\n<xfdp>\n<head><file version=\"0.2\"/>\
         <fapu ES0=\"{es0}\" IRISD0=\"{irisd0}\" ENS0=\"{ens0}\" MNS0=\"{mns0}\" MW0=\"{mw0}\"/></head>\n\
         <source><entity alias=\"Rest\" category=\"Expression\"><mesh file=\"face.obj\" format=\"obj\"/></entity></source>\n"
    );
    for item in items {
        let indices: Vec<String> = item.indices.iter().map(u32::to_string).collect();
        writeln!(
            text,
            "<fdp affects=\"base_mesh\" index=\"{}\" name=\"{}\"><indices>{} </indices>",
            item.index,
            item.name,
            indices.join(" ")
        )
        .unwrap();
        for (fap, weight, kind) in &item.influences {
            writeln!(
                text,
                "<influence fap=\"{fap}\" type=\"{kind}\" weight=\"{weight}\"/>"
            )
            .unwrap();
        }
        text.push_str("</fdp>\n");
    }
    text.push_str("</xfdp>\n");
    text
}

/// §10 of the reference: each FAP's Xface unit (as the FDP number it divides by 1024, or AU)
/// and direction vector, by 0-based index.
struct XfaceTable {
    unit: [f64; 68],
    direction: [[f64; 3]; 68],
}

fn xface_table() -> Option<XfaceTable> {
    let text = std::fs::read_to_string(shared_file("docs/xface-reference.md")?).unwrap();
    let table = &text[text.find("## 10. FAP table").expect("§10")..];
    let mut unit = [0.0; 68];
    let mut direction = [[0.0; 3]; 68];
    let [es0, irisd0, ens0, mns0, mw0] = FAPU;
    for row in table.lines().filter(|l| l.starts_with("| ")) {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        let Ok(number) = cells[1].parse::<usize>() else {
            continue;
        };
        unit[number - 1] = match cells[4].split_whitespace().next() {
            Some("MNS") => mns0 / 1024.0,
            Some("MW") => mw0 / 1024.0,
            Some("IRISD") => irisd0 / 1024.0,
            Some("ES") => es0 / 1024.0,
            Some("ENS") => ens0 / 1024.0,
            Some("AU") => 1e-5,
            _ => 0.0,
        };
        let numbers: Vec<f64> = cells[6]
            .trim_matches(['(', ')'])
            .split(',')
            .map(|n| n.trim().parse().unwrap())
            .collect();
        direction[number - 1] = [numbers[0], numbers[1], numbers[2]];
    }
    Some(XfaceTable { unit, direction })
}

/// adjustFAPs (§1), 1-based pairs, in the engine's order: transcribed from the reference again
/// rather than taken from `mpeg4::XFACE_LIP_COPIES`, so that a slip in that table fails here.
const ADJUST: [(usize, usize); 18] = [
    (52, 5),
    (5, 52),
    (58, 11),
    (11, 58),
    (57, 10),
    (10, 57),
    (51, 4),
    (4, 51),
    (56, 9),
    (9, 56),
    (55, 8),
    (8, 55),
    (6, 53),
    (53, 6),
    (7, 54),
    (54, 7),
    (12, 59),
    (13, 60),
];

/// What the engine does, frame by frame: §1 scaling and adjusting, §3.1 weights, §3.2 slots
/// (`slots: None` for no cap), §3.3 the sum.
fn engine(
    rest: &[[f64; 3]],
    items: &[Item],
    table: &XfaceTable,
    frames: &[[f64; 68]],
    slots: Option<usize>,
) -> Vec<Vec<[f64; 3]>> {
    let mut slot: Vec<Vec<(f64, usize)>> = vec![Vec::new(); rest.len()];
    for item in items {
        let p = rest[item.index as usize];
        for &(fap, coef, kind) in &item.influences {
            let dist = |q: [f64; 3]| match kind {
                "RaisedCosInfluenceWaveX" => (q[0] - p[0]).abs(),
                "RaisedCosInfluenceWaveY" => (q[1] - p[1]).abs(),
                "RaisedCosInfluenceWaveZ" => (q[2] - p[2]).abs(),
                _ => ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2) + (q[2] - p[2]).powi(2)).sqrt(),
            };
            let d_max = item
                .indices
                .iter()
                .map(|&a| dist(rest[a as usize]))
                .fold(0.0, f64::max);
            for &a in &item.indices {
                let w =
                    coef * ((std::f64::consts::PI * dist(rest[a as usize]) / d_max).cos() + 1.0);
                let slots_of = &mut slot[a as usize];
                if w != 0.0 && slots.is_none_or(|cap| slots_of.len() < cap) {
                    slots_of.push((w, fap as usize));
                }
            }
        }
    }
    frames
        .iter()
        .map(|raw| {
            let mut f: Vec<f64> = (0..68).map(|i| raw[i] * table.unit[i]).collect();
            for (from, to) in ADJUST {
                if f[to - 1] == 0.0 && f[from - 1] != 0.0 {
                    f[to - 1] = f[from - 1];
                }
            }
            rest.iter()
                .zip(&slot)
                .map(|(r, slots)| {
                    let mut v = *r;
                    for &(w, fap) in slots {
                        if fap != 0 && f[fap] != 0.0 {
                            (0..3).for_each(|k| v[k] += table.direction[fap][k] * f[fap] * w);
                        }
                    }
                    v
                })
                .collect()
        })
        .collect()
}

/// The largest coordinate difference between two sequences of positions.
fn largest_difference(a: &[Vec<[f64; 3]>], b: &[Vec<[f64; 3]>]) -> f64 {
    assert_eq!(a.len(), b.len(), "frame counts");
    a.iter()
        .zip(b)
        .flat_map(|(fa, fb)| fa.iter().zip(fb))
        .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
        .fold(0.0, f64::max)
}

/// A FAP file of these frames (1-based FAP → value; FAPs not named are masked out).
fn fap_file(frames: &[Vec<(usize, f64)>]) -> String {
    let mut text = format!("2.1 synthetic 25 {}\n", frames.len());
    for (k, frame) in frames.iter().enumerate() {
        let mask: Vec<&str> = (1..=68)
            .map(|f| {
                if frame.iter().any(|(n, _)| *n == f) {
                    "1"
                } else {
                    "0"
                }
            })
            .collect();
        let mut sorted = frame.clone();
        sorted.sort_by_key(|(n, _)| *n);
        let values: Vec<String> = sorted.iter().map(|(_, v)| v.to_string()).collect();
        writeln!(text, "{}\n{k} {}", mask.join(" "), values.join(" ")).unwrap();
    }
    text
}

/// The raw values of a FAP file's frames, FAP 1 and 2 left out (these files have none).
fn raw_frames(path: &Path) -> Vec<[f64; 68]> {
    let sequence = xface_host::formats::fap::FapSequence::read_file(path).unwrap();
    sequence
        .frames
        .iter()
        .map(|frame| {
            let mut raw = [0.0; 68];
            for (fap, value) in frame.low_level() {
                raw[fap.index()] = f64::from(value);
            }
            raw
        })
        .collect()
}

/// The OBJ frames `deform --all-frames` wrote, in order.
fn read_frames(folder: &Path) -> Vec<Vec<[f64; 3]>> {
    let mut files: Vec<_> = std::fs::read_dir(folder)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    files
        .iter()
        .map(|file| {
            std::fs::read_to_string(file)
                .unwrap()
                .lines()
                .filter_map(|l| l.strip_prefix("v "))
                .map(|l| {
                    let n: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                    [n[0], n[1], n[2]]
                })
                .collect()
        })
        .collect()
}

/// Frames that set one lip FAP at a time, then inner and outer together, then all at once.
fn lip_frames() -> Vec<Vec<(usize, f64)>> {
    let lips = [
        4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60,
    ];
    let mut frames: Vec<Vec<(usize, f64)>> = lips.iter().map(|&f| vec![(f, 1000.0)]).collect();
    frames.push(vec![(4, 300.0), (51, 500.0), (7, -200.0), (54, 400.0)]);
    frames.push(lips.iter().map(|&f| (f, 250.0)).collect());
    frames.push(vec![
        (3, 400.0),
        (19, 800.0),
        (20, 800.0),
        (31, 200.0),
        (41, 300.0),
    ]);
    frames
}

#[test]
fn an_imported_base_mesh_face_plays_the_engines_vertices_to_float_precision() {
    let Some(table) = xface_table() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (obj, rest) = grid();
    let items = items(&rest);
    std::fs::write(dir.path().join("face.obj"), obj).unwrap();
    std::fs::write(dir.path().join("face.fdp"), fdp_text(&items)).unwrap();
    let (ok, out, err) = xface(
        &["fdp", "import", "face.fdp", "-o", "face.face.ron"],
        dir.path(),
    )
    .parts();
    assert!(ok, "{err}");
    assert!(out.contains("conventions: Xface"), "{out}");

    let mut sequences = vec![("synthetic.fap".to_owned(), None)];
    for name in FAP_FILES {
        if let Some(path) = shared_file(&format!("data/xface/faps/{name}")) {
            sequences.push((name.to_owned(), Some(path)));
        }
    }
    std::fs::write(dir.path().join("synthetic.fap"), fap_file(&lip_frames())).unwrap();
    for (name, path) in sequences {
        let path = path.unwrap_or_else(|| dir.path().join(&name));
        let frames = dir.path().join(format!("{name}.frames"));
        let (ok, _, err) = xface(
            &[
                "deform",
                "--face",
                "face.face.ron",
                "--fap",
                path.to_str().unwrap(),
                "--all-frames",
                frames.to_str().unwrap(),
            ],
            dir.path(),
        )
        .parts();
        assert!(ok, "{name}: {err}");
        let raw = raw_frames(&path);
        let ours = read_frames(&frames);
        let expected = engine(&rest, &items, &table, &raw, Some(8));
        let difference = largest_difference(&ours, &expected);
        assert!(
            difference < TOLERANCE,
            "{name}: {difference} mm from the engine's vertices"
        );
        if name == "synthetic.fap" {
            // The check can fail: without the slots, the lips differ.
            let uncapped = engine(&rest, &items, &table, &raw, None);
            let slots = largest_difference(&uncapped, &expected);
            assert!(slots > 0.01, "the slots decide {slots} mm");
        }
    }
}

/// Loads the face of an `.fdp` (on the grid, written into `dir`) under `conventions`.
fn import(dir: &Path, items: &[Item], conventions: FapConventions) -> xface_host::face::Face {
    let (obj, _) = grid();
    std::fs::write(dir.join("face.obj"), obj).unwrap();
    let fdp = read_fdp(&fdp_text(items), "face.fdp").unwrap();
    let config = import_fdp(&fdp, "grid", &PathRebase::identity(), conventions).unwrap();
    let file = ConfigFile::from_config(config, &dir.join("face.face.ron"));
    let (check, face) = load_face(&file, &Registry::with_builtins(), &LoadOptions::default());
    face.unwrap_or_else(|| panic!("{:?}", check.problems))
}

/// How far vertex `v` moves (x, y, z) for one frame.
fn moved(face: &xface_host::face::Face, frame: &FapFrame, v: u32) -> [f32; 3] {
    let mut pose = face.rest_pose();
    face.deform(frame, &mut pose);
    let (p, r) = (
        pose.positions[v as usize],
        face.rest_positions()[v as usize],
    );
    [p[0] - r[0], p[1] - r[1], p[2] - r[2]]
}

fn frame(faps: &[(u32, f32)]) -> FapFrame {
    let mut frame = FapFrame::new();
    for &(f, v) in faps {
        frame.set(FapId::new(f).unwrap(), v);
    }
    frame
}

#[test]
fn xface_keeps_the_first_eight_non_zero_influences_of_a_vertex() {
    let dir = tempfile::tempdir().unwrap();
    let centre = at(0, 0);
    let far = at(12, 0);
    // Ten points on one vertex, each open_jaw (fap="2") with weight k/100, k = 1..10, zone
    // {centre, far}; before them one of weight 0, which takes no slot.
    let names = [
        "2.11", "2.1", "2.2", "2.3", "2.4", "2.5", "2.6", "2.7", "2.8", "2.9", "2.10",
    ];
    let items: Vec<Item> = names
        .iter()
        .enumerate()
        .map(|(k, name)| Item {
            name,
            index: centre,
            indices: vec![centre, far],
            influences: vec![(2, k as f64 / 100.0, "RaisedCosInfluenceSph")],
        })
        .collect();
    // FAP 3 = 1024 is MNS0 = 30 mm; at its own vertex an influence weighs 2·coef, so point k
    // moves the centre by 2·(k/100)·30 = 0.6·k mm down.
    let open = frame(&[(3, 1024.0)]);
    let xface = import(dir.path(), &items, FapConventions::Xface);
    // The first eight of file order: 0.6·(1 + … + 8) = 21.6 mm.
    let down = moved(&xface, &open, centre);
    assert!((down[1] + 21.6).abs() < 1e-4, "{down:?}");
    let mpeg4 = import(dir.path(), &items, FapConventions::Mpeg4);
    // All ten: 0.6·(1 + … + 10) = 33 mm.
    let down = moved(&mpeg4, &open, centre);
    assert!((down[1] + 33.0).abs() < 1e-4, "{down:?}");
}

#[test]
fn under_xface_conventions_outer_lip_faps_move_the_inner_lip() {
    let dir = tempfile::tempdir().unwrap();
    let one = |name, (x, y), fap| Item {
        name,
        index: at(x, y),
        indices: vec![at(x, y), at(x + 12, y)],
        influences: vec![(fap, 0.5, "RaisedCosInfluenceSph")],
    };
    let items = vec![
        one("2.2", (0, -24), 3),   // lower_t_midlip, FAP 4: (0,-1,0), MNS
        one("2.5", (-12, -30), 6), // stretch_r_cornerlip, FAP 7: (-1,0,0), MW
        one("8.3", (18, -30), 58), // raise_l_cornerlip_o, FAP 59: (0,1,0), MNS
        one("2.4", (12, -30), 11), // raise_l_cornerlip, FAP 12: (0,1,0), MNS
    ];
    let xface = import(dir.path(), &items, FapConventions::Xface);
    let mpeg4 = import(dir.path(), &items, FapConventions::Mpeg4);
    let close = |a: [f32; 3], b: [f32; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-4);
    // At its own vertex an influence of weight 0.5 moves it by 2·0.5·FAP·unit = FAP·unit.
    // FAP 51 = 1000 alone: Xface copies it into FAP 4, so 2.2 moves down by
    // 1000·30/1024 = 29.296875 mm; by the standard nothing moves 2.2.
    let lower = frame(&[(51, 1000.0)]);
    assert!(close(
        moved(&xface, &lower, at(0, -24)),
        [0.0, -29.296875, 0.0]
    ));
    assert!(close(moved(&mpeg4, &lower, at(0, -24)), [0.0; 3]));
    // FAP 54 = 1000 alone: copied into FAP 7, the inner right corner 2.5 moves along −x by
    // 1000·50/1024 = 48.828125 mm.
    let stretch = frame(&[(54, 1000.0)]);
    assert!(close(
        moved(&xface, &stretch, at(-12, -30)),
        [-48.828125, 0.0, 0.0]
    ));
    assert!(close(moved(&mpeg4, &stretch, at(-12, -30)), [0.0; 3]));
    // 12 → 59 one way: FAP 12 = 1000 raises the outer corner 8.3 by 29.296875 mm…
    let raise = frame(&[(12, 1000.0)]);
    assert!(close(
        moved(&xface, &raise, at(18, -30)),
        [0.0, 29.296875, 0.0]
    ));
    // …but FAP 59 = 1000 leaves the inner corner 2.4 where it is.
    let outer = frame(&[(59, 1000.0)]);
    assert!(close(moved(&xface, &outer, at(12, -30)), [0.0; 3]));
    // Both set: nothing is copied (FAP 4 = 100 keeps its own value: 100·30/1024).
    let both = frame(&[(4, 100.0), (51, 1000.0)]);
    assert!(close(
        moved(&xface, &both, at(0, -24)),
        [0.0, -2.9296875, 0.0]
    ));
}

#[test]
fn an_imported_config_says_default_for_base_mesh_and_a_config_may_say_either() {
    let dir = tempfile::tempdir().unwrap();
    let (obj, rest) = grid();
    let items = items(&rest);
    std::fs::write(dir.path().join("face.obj"), obj).unwrap();
    let fdp = read_fdp(&fdp_text(&items), "face.fdp").unwrap();
    let config = import_fdp(&fdp, "grid", &PathRebase::identity(), FapConventions::Xface).unwrap();
    assert!(config.feature_points.iter().all(|f| f.part == "default"));
    assert_eq!(
        config.regions[0].params.as_ref().map(|p| p.get_ron()),
        Some("(max_influences_per_vertex:Some(8))")
    );
    // A config written by hand with Xface's name for the part loads the same face.
    let mut by_hand = config.clone();
    for point in &mut by_hand.feature_points {
        point.part = "base_mesh".to_owned();
    }
    for region in &mut by_hand.regions {
        region.part = "base_mesh".to_owned();
    }
    let registry = Registry::with_builtins();
    let load = |config| {
        let file = ConfigFile::from_config(config, &dir.path().join("face.face.ron"));
        let (check, face) = load_face(&file, &registry, &LoadOptions::default());
        face.unwrap_or_else(|| panic!("{:?}", check.problems))
    };
    let (a, b) = (load(config), load(by_hand));
    let open = frame(&[(3, 500.0), (51, 300.0)]);
    let (mut pa, mut pb) = (a.rest_pose(), b.rest_pose());
    a.deform(&open, &mut pa);
    b.deform(&open, &mut pb);
    assert_eq!(pa.positions, pb.positions);
    assert_ne!(pa.positions, a.rest_positions());
}
