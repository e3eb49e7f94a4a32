//! The default talking head: the MakeHuman head (`configs/makehuman-head/`, CC0) made ready to
//! talk.
//!
//! The skin is the file's, less the shoulder strip and the back of the mouth's pouch (below),
//! its vertices in the file's order. Generated and fitted to its feature points:
//! - **eyeballs** (white, iris, pupil) in the sockets, just behind the lids' margins;
//! - **the mouth**: the file's skin folds in behind the lips into a pouch; its first few
//!   millimetres stay as the inside of the lips and the rest is replaced by a cavity that the
//!   lower teeth and tongue can move in as the jaw opens (a pouch of skin would be dragged
//!   through them), with upper and lower teeth and a tongue;
//! - **colours** by vertex, each blended over a few millimetres so no edge is jagged: lips
//!   inside a smooth outline through the outer lip points (8.x), brows as soft bands through
//!   the brow points (4.x), the inside of the lips darkening toward the cavity;
//! - the **shoulder strip** trimmed, so the neck ends at the file's edge.
//!
//! Decimetres, the MPEG-4 face frame: +x the face's left, +y up, +z toward the viewer.

use std::collections::BTreeSet;
use std::path::Path;
use std::sync::OnceLock;

use xface_plugin_api::Vec3;

use super::parts::{BROWS, LIPS, MOUTH, PartsBuilder, SKIN, smoothstep};

/// Skin where blood shows through.
const ROSY: Vec3 = [0.86, 0.58, 0.52];
use super::{BuiltinError, BuiltinMesh, HeadShape};
use crate::mesh::{Mesh, Part, distance, parse_obj};

/// The head's mesh, carried in the binary.
const OBJ: &str = include_str!("../../../configs/makehuman-head/anny_head_neutral.obj");
/// Where [`OBJ`] is in the repository.
pub(crate) const OBJ_NAME: &str = "configs/makehuman-head/anny_head_neutral.obj";

/// The skin's feature points: found from the head's 52 ARKit blendshapes and its symmetry by
/// the rules of `tests/data/makehuman-head.placement.ron` (`xface face place`; a test keeps
/// them equal).
const SKIN_POINTS: [(&str, u32); 36] = [
    ("2.2", 521),
    ("2.3", 678),
    ("8.1", 514),
    ("8.2", 701),
    ("2.1", 1825),
    ("2.10", 1745),
    ("8.3", 3879),
    ("8.4", 1718),
    ("2.4", 2959),
    ("2.5", 753),
    ("8.5", 2722),
    ("8.6", 483),
    ("8.7", 2759),
    ("8.8", 523),
    ("2.6", 2783),
    ("2.7", 548),
    ("2.8", 2761),
    ("2.9", 525),
    ("3.1", 2274),
    ("3.2", 5),
    ("3.3", 4032),
    ("3.4", 1881),
    ("4.1", 2479),
    ("4.2", 219),
    ("4.3", 2492),
    ("4.4", 233),
    ("4.5", 2475),
    ("4.6", 215),
    ("5.1", 4007),
    ("5.2", 1856),
    ("5.3", 3982),
    ("5.4", 1829),
    ("9.3", 357),
    ("9.15", 386),
    ("9.1", 3800),
    ("9.2", 1634),
];

/// The centre of head rotation (7.1, the top of the spine), as the placement rules give it.
const HEAD_PIVOT: Vec3 = [0.0, 6.47425, 0.7252];
/// An adult eyeball is 23-24 mm across.
const EYE_RADIUS: f32 = 0.118;
/// How far the eyeball's front sits behind the nearer lid margin.
const EYE_GAP: f32 = 0.004;
/// How deep behind the inner lip line the inside of the lips reaches before the cavity.
const LIP_INSIDE: f32 = 0.07;
/// The shoulder strip: triangles this far out from the midline below the neck's top are
/// dropped with their vertices (the neck goes on down to the file's edge).
const NECK_HALF_WIDTH: f32 = 0.62;
const NECK_TOP: f32 = 6.0;
/// Ear vertices: this far out from the midline, above the jaw.
const EAR_X: f32 = 0.8;

/// Generates the head (once; later calls clone it). It takes no shape parameters.
pub fn makehuman_head(shape: &HeadShape) -> Result<BuiltinMesh, BuiltinError> {
    if *shape != HeadShape::default() {
        return Err(BuiltinError::Shape(
            "the MakeHuman head takes no shape parameters (they shape the procedural head, `head`)"
                .to_owned(),
        ));
    }
    static HEAD: OnceLock<Result<BuiltinMesh, BuiltinError>> = OnceLock::new();
    HEAD.get_or_init(generate).clone()
}

fn generate() -> Result<BuiltinMesh, BuiltinError> {
    let file =
        parse_obj(OBJ, OBJ_NAME, Path::new(".")).map_err(|e| BuiltinError::Mesh(e.to_string()))?;
    let mesh = file.mesh;
    let part = mesh
        .parts
        .first()
        .filter(|p| p.vertices.len() == mesh.positions.len())
        .ok_or_else(|| BuiltinError::Mesh(format!("{OBJ_NAME}: expected one part")))?;
    let skin = Skin::new(&mesh, part);
    let mut geometry = PartsBuilder::default();
    geometry.begin("skin");
    let mouth = skin.mouth();
    // Only the vertices of the triangles kept stay, in the file's order.
    let triangles = skin.kept_triangles(&mouth);
    let mut kept = vec![false; skin.positions.len()];
    for &v in triangles.iter().flatten() {
        kept[v as usize] = true;
    }
    let mut renumbered = vec![None; skin.positions.len()];
    for (v, &p) in skin.positions.iter().enumerate() {
        if kept[v] {
            renumbered[v] = Some(geometry.vertex(p, skin.colour(v as u32, &mouth)));
        }
    }
    let new_number = |v: u32| {
        renumbered[v as usize].ok_or_else(|| {
            BuiltinError::Mesh(format!(
                "{OBJ_NAME}: vertex {v} is a feature point but hidden"
            ))
        })
    };
    let mut skin_triangles = Vec::with_capacity(triangles.len());
    for t in &triangles {
        skin_triangles.push([new_number(t[0])?, new_number(t[1])?, new_number(t[2])?]);
    }
    *geometry.triangles("skin") = skin_triangles;
    for (point, vertex) in SKIN_POINTS.into_iter().chain(skin.ear_points()) {
        geometry.place(point, "skin", new_number(vertex)?);
    }
    let eye_centres = [("3.1", "3.3"), ("3.2", "3.4")].map(|lids| skin.eye_centre(lids));
    geometry.eyeball("left_eye", "3.5", eye_centres[0], EYE_RADIUS);
    geometry.eyeball("right_eye", "3.6", eye_centres[1], EYE_RADIUS);
    skin.inside_of_the_mouth(&mut geometry);
    let (mesh, feature_points) = geometry.finish();
    let pairs = |pairs: &[(&str, &str)]| -> Result<Vec<(u32, u32)>, BuiltinError> {
        pairs
            .iter()
            .map(|&(upper, lower)| {
                Ok((
                    new_number(skin.point(upper))?,
                    new_number(skin.point(lower))?,
                ))
            })
            .collect()
    };
    Ok(BuiltinMesh {
        mesh,
        feature_points,
        eye_centres,
        lid_pairs: pairs(&[("3.1", "3.3"), ("3.2", "3.4")])?,
        lip_pairs: pairs(&[("2.2", "2.3"), ("2.6", "2.8"), ("2.7", "2.9")])?,
        upper_lids: [Vec::new(), Vec::new()],
        head_pivot: HEAD_PIVOT,
    })
}

/// The file's skin and what is found on it.
struct Skin<'m> {
    mesh: &'m Mesh,
    part: &'m Part,
    /// Rest positions by local vertex.
    positions: Vec<Vec3>,
    neighbours: Vec<Vec<u32>>,
}

/// The mouth as found on the skin: the inner lip line and, behind it, how deep each vertex of
/// the pouch lies and whether it is nearer the upper lip's edge than the lower's (`None` for
/// the rest of the skin).
struct Mouth {
    lip_line: BTreeSet<u32>,
    depth: Vec<Option<(f32, bool)>>,
}

impl Mouth {
    fn depth(&self, v: u32) -> Option<f32> {
        self.depth[v as usize].map(|(depth, _)| depth)
    }
}

impl<'m> Skin<'m> {
    fn new(mesh: &'m Mesh, part: &'m Part) -> Skin<'m> {
        let positions = part
            .vertices
            .iter()
            .map(|&g| mesh.positions[g as usize])
            .collect();
        let mut neighbours = vec![Vec::new(); part.vertices.len()];
        for (a, b) in part.edges() {
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
        Skin {
            mesh,
            part,
            positions,
            neighbours,
        }
    }

    fn point(&self, name: &str) -> u32 {
        SKIN_POINTS
            .iter()
            .find(|(point, _)| *point == name)
            .map_or(0, |&(_, v)| v)
    }

    fn at(&self, name: &str) -> Vec3 {
        self.positions[self.point(name) as usize]
    }

    /// The shortest path along the skin's edges from one vertex to another.
    fn path(&self, from: u32, to: u32) -> Vec<u32> {
        let (_, previous) = self.part.shortest_paths(self.mesh, from, f32::INFINITY);
        let mut path = vec![to];
        while let Some(&last) = path.last().filter(|&&v| v != from) {
            let before = previous[last as usize];
            if before == last {
                break;
            }
            path.push(before);
        }
        path
    }

    /// The inner lip line (through the corners and the inner lip points, which lie on it) and
    /// the pouch behind it: the skin on the far side of that loop from the face.
    fn mouth(&self) -> Mouth {
        let line = |points: [&str; 5]| -> BTreeSet<u32> {
            let points = points.map(|p| self.point(p));
            points
                .windows(2)
                .flat_map(|pair| self.path(pair[0], pair[1]))
                .collect()
        };
        let upper_line = line(["2.4", "2.6", "2.2", "2.7", "2.5"]);
        let lower_line = line(["2.5", "2.9", "2.3", "2.8", "2.4"]);
        let lip_line: BTreeSet<u32> = upper_line.union(&lower_line).copied().collect();
        // Just behind the middle of the upper lip's inner edge: the deepest of its neighbours.
        let upper = self.point("2.2");
        let seed = self.neighbours[upper as usize]
            .iter()
            .copied()
            .filter(|v| !lip_line.contains(v))
            .min_by(|&a, &b| {
                self.positions[a as usize][2].total_cmp(&self.positions[b as usize][2])
            });
        let mut depth = vec![None; self.positions.len()];
        let mut queue: Vec<u32> = seed.into_iter().collect();
        let mut seen: BTreeSet<u32> = queue.iter().copied().collect();
        while let Some(v) = queue.pop() {
            let p = self.positions[v as usize];
            let nearest = |line: &BTreeSet<u32>| {
                line.iter()
                    .map(|&l| distance(p, self.positions[l as usize]))
                    .fold(f32::INFINITY, f32::min)
            };
            let (upper, lower) = (nearest(&upper_line), nearest(&lower_line));
            depth[v as usize] = Some((upper.min(lower), upper < lower));
            for &next in &self.neighbours[v as usize] {
                if !lip_line.contains(&next) && seen.insert(next) {
                    queue.push(next);
                }
            }
        }
        Mouth { lip_line, depth }
    }

    /// The skin's triangles without the shoulder strip, the deep pouch, and the pouch's
    /// triangles that join the inside of the upper lip to the lower's (they fold as the mouth
    /// opens; the cavity is behind them).
    fn kept_triangles(&self, mouth: &Mouth) -> Vec<[u32; 3]> {
        let hidden = |v: u32| {
            let p = self.positions[v as usize];
            let shoulder = p[0].abs() > NECK_HALF_WIDTH && p[1] < NECK_TOP;
            shoulder || mouth.depth(v).is_some_and(|d| d > LIP_INSIDE)
        };
        let sides = |t: &[u32; 3]| -> BTreeSet<bool> {
            t.iter()
                .filter_map(|&v| mouth.depth[v as usize].map(|(_, upper)| upper))
                .collect()
        };
        self.part
            .triangles
            .iter()
            .copied()
            .filter(|t| !t.iter().any(|&v| hidden(v)) && sides(t).len() < 2)
            .filter(|t| !self.sliver_between_the_lips(t))
            .collect()
    }

    /// Whether a triangle is a sliver where the lips press together (at the slit's height,
    /// between the corners): thinner than a twentieth of its longest side, it turns over at
    /// the least motion of the lips, and nothing shows it.
    fn sliver_between_the_lips(&self, t: &[u32; 3]) -> bool {
        let (upper, lower, corner) = (self.at("2.2"), self.at("2.3"), self.at("2.4"));
        let slit = (upper[1] + lower[1]) / 2.0;
        let corners = t.map(|v| self.positions[v as usize]);
        let at_the_slit = corners
            .iter()
            .all(|p| (p[1] - slit).abs() < 0.01 && p[0].abs() < corner[0]);
        let [a, b, c] = corners.map(glam::Vec3::from);
        let longest = [a - b, b - c, c - a]
            .iter()
            .map(|e| e.length_squared())
            .fold(0.0, f32::max);
        let twice_area = (b - a).cross(c - a).length();
        at_the_slit && twice_area < 0.05 * longest
    }

    fn colour(&self, v: u32, mouth: &Mouth) -> Vec3 {
        let p = self.positions[v as usize];
        let inside = mouth
            .depth(v)
            .or(mouth.lip_line.contains(&v).then_some(0.0));
        if let Some(depth) = inside {
            // The slit goes on past the corners as a crease, where it is skin.
            let lips = mix(self.skin_tone(p), LIPS, self.before_the_corners(p));
            return mix(lips, MOUTH, smoothstep(0.0, LIP_INSIDE, depth));
        }
        let lips = self.lip_weight(p);
        let brows = [["4.1", "4.3", "4.5"], ["4.2", "4.4", "4.6"]]
            .map(|points| self.brow_weight(p, points));
        let brows = brows[0].max(brows[1]);
        mix(mix(self.skin_tone(p), LIPS, lips), BROWS, brows)
    }

    /// The skin's colour: a little warmer on the cheeks, the nose's tip and the ears, as blood
    /// shows there.
    fn skin_tone(&self, p: Vec3) -> Vec3 {
        let front = smoothstep(0.9, 1.1, p[2]);
        // The apple of the cheek: in from the cheekbone (5.3), seen from the front.
        let cheekbone = self.at("5.3");
        let apple = [cheekbone[0] - 0.1, cheekbone[1] - 0.03];
        let cheek = 1.0 - smoothstep(0.0, 0.3, (p[0].abs() - apple[0]).hypot(p[1] - apple[1]));
        let tip = 1.0 - smoothstep(0.0, 0.14, distance(p, self.at("9.3")));
        let ears = smoothstep(EAR_X - 0.1, EAR_X + 0.02, p[0].abs()) * smoothstep(6.6, 6.9, p[1]);
        let flush = (0.4 * cheek * front).max(0.4 * tip).max(0.4 * ears);
        mix(SKIN, ROSY, flush)
    }

    /// How much of the lips' colour a vertex takes: 1 inside a smooth closed curve through the
    /// outer lip points, fading to 0 over about 1.5 mm either side of it.
    fn lip_weight(&self, p: Vec3) -> f32 {
        let corner = self.at("8.3");
        let mouth_y = self.at("2.2")[1];
        if p[2] < corner[2] - 0.06 || (p[1] - mouth_y).abs() > 0.2 || p[0].abs() > corner[0] + 0.05
        {
            return 0.0;
        }
        let ring = ["8.1", "8.5", "8.3", "8.7", "8.2", "8.8", "8.4", "8.6"].map(|n| {
            let q = self.at(n);
            [q[0], q[1]]
        });
        let outline = closed_curve(&ring, 12);
        let d = signed_distance(&outline, [p[0], p[1]]);
        (1.0 - smoothstep(-0.008, 0.008, d)) * self.before_the_corners(p)
    }

    /// 1 between the outer lip corners, fading to 0 just past them (where the lips end in a
    /// point, which the lip outline rounds).
    fn before_the_corners(&self, p: Vec3) -> f32 {
        let corner = self.at("8.3")[0];
        1.0 - smoothstep(corner - 0.06, corner, p[0].abs())
    }

    /// How much of the brows' colour a vertex takes: a band along the parabola through the
    /// inner, middle and outer brow points, taller at the inner end, soft at its edges and ends.
    fn brow_weight(&self, p: Vec3, [inner, middle, outer]: [&str; 3]) -> f32 {
        let [a, b, c] = [inner, middle, outer].map(|n| self.at(n));
        if p[0] * a[0] <= 0.0 || p[2] < c[2] - 0.15 {
            return 0.0;
        }
        let t = (p[0] - a[0]) / (c[0] - a[0]);
        // Level beyond the end points, where the parabola would fall away.
        let x = p[0].clamp(a[0].min(c[0]), a[0].max(c[0]));
        let centre = parabola([a, b, c], x) + 0.012;
        let half = 0.05 + (0.03 - 0.05) * t.clamp(0.0, 1.0);
        // Soft across: the skin's rows here are 3-4 mm apart, about a brow's half height.
        let across = 1.0 - smoothstep(0.2 * half, 1.6 * half, (p[1] - centre).abs());
        let along = smoothstep(-0.12, 0.06, t) * (1.0 - smoothstep(0.88, 1.12, t));
        0.6 * across * along
    }

    /// The centre of an eyeball: in the middle of its socket across (the lids' highest and
    /// lowest points lie outward of it), half way between the lids' middles in height, its
    /// front just behind the nearer lid margin.
    fn eye_centre(&self, (upper, lower): (&str, &str)) -> Vec3 {
        let (u, l) = (self.at(upper), self.at(lower));
        let lids_z = u[2].min(l[2]);
        let height = (u[1] + l[1]) / 2.0;
        // The socket: the skin folded in behind the lids, well behind them and around the eye.
        let across = self
            .positions
            .iter()
            .filter(|p| {
                (p[0] - u[0]).abs() < 0.2
                    && (p[1] - height).abs() < 0.1
                    && (lids_z - 0.4..lids_z - 0.2).contains(&p[2])
            })
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(low, high), p| {
                (low.min(p[0]), high.max(p[0]))
            });
        let x = if across.0 < across.1 {
            (across.0 + across.1) / 2.0
        } else {
            (u[0] + l[0]) / 2.0
        };
        [x, height, lids_z - EYE_RADIUS - EYE_GAP]
    }

    /// The ears' points: top (10.1, 10.2), back (10.3, 10.4) and lobe (10.5, 10.6) of the
    /// vertices standing out from the side of the head; the right ear's mirror the left's.
    fn ear_points(&self) -> Vec<(&'static str, u32)> {
        let jaw = self.at("2.1")[1];
        let left: Vec<u32> = (0..self.positions.len() as u32)
            .filter(|&v| {
                let p = self.positions[v as usize];
                p[0] >= EAR_X && p[1] > jaw
            })
            .collect();
        let pick = |score: &dyn Fn(Vec3) -> f32| {
            left.iter()
                .copied()
                .max_by(|&a, &b| {
                    score(self.positions[a as usize]).total_cmp(&score(self.positions[b as usize]))
                })
                .unwrap_or(0)
        };
        let mut points = Vec::new();
        for (left_name, right_name, score) in [
            ("10.1", "10.2", &(|p: Vec3| p[1]) as &dyn Fn(Vec3) -> f32),
            ("10.3", "10.4", &|p: Vec3| -p[2]),
            ("10.5", "10.6", &|p: Vec3| -p[1]),
        ] {
            let v = pick(score);
            let p = self.positions[v as usize];
            points.push((left_name, v));
            points.push((right_name, self.nearest([-p[0], p[1], p[2]])));
        }
        points
    }

    fn nearest(&self, target: Vec3) -> u32 {
        (0..self.positions.len() as u32)
            .min_by(|&a, &b| {
                distance(self.positions[a as usize], target)
                    .total_cmp(&distance(self.positions[b as usize], target))
            })
            .unwrap_or(0)
    }

    /// Teeth, tongue and the cavity, fitted behind the lips: the teeth's fronts a lip's
    /// thickness behind the inner lip line, meeting at its height; the tongue on the floor
    /// behind the lower teeth; the cavity wide and deep enough for both as the jaw opens.
    fn inside_of_the_mouth(&self, geometry: &mut PartsBuilder) {
        let (upper_lip, lower_lip) = (self.at("2.2"), self.at("2.3"));
        let slit = (upper_lip[1] + lower_lip[1]) / 2.0;
        let front = upper_lip[2] - 0.085;
        for (name, [top, bottom], radius, front, [gum, edge]) in [
            (
                "upper_teeth",
                [slit + 0.105, slit - 0.004],
                0.25,
                front,
                ["9.8", "9.9"],
            ),
            (
                "lower_teeth",
                [slit + 0.004, slit - 0.1],
                0.235,
                front - 0.014,
                ["9.10", "9.11"],
            ),
        ] {
            geometry.begin(name);
            let (top_vertex, bottom_vertex) = geometry.arch(
                name,
                [0.0, 0.0, front - radius],
                radius,
                [top, bottom],
                0.06,
            );
            let (gum_vertex, edge_vertex) = if name == "upper_teeth" {
                (top_vertex, bottom_vertex)
            } else {
                (bottom_vertex, top_vertex)
            };
            geometry.place(gum, name, gum_vertex);
            geometry.place(edge, name, edge_vertex);
            if name == "lower_teeth" {
                // The jaw's feature point on the teeth, as Xface places it.
                geometry.place("2.1", name, gum_vertex);
            }
        }
        geometry.tongue([0.0, slit - 0.14, front - 0.25], [0.15, 0.05, 0.14]);
        geometry.cavity(
            [0.0, slit - 0.07, front - 0.37],
            [0.38, 0.26, 0.35],
            front - 0.17,
        );
    }
}

fn mix(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * t)
}

/// The y of the parabola through three points' (x, y), at `x`.
fn parabola([a, b, c]: [Vec3; 3], x: f32) -> f32 {
    let l = |xi: f32, xj: f32, xk: f32| (x - xj) * (x - xk) / ((xi - xj) * (xi - xk));
    a[1] * l(a[0], b[0], c[0]) + b[1] * l(b[0], a[0], c[0]) + c[1] * l(c[0], a[0], b[0])
}

/// A closed Catmull-Rom curve through `points`, `steps` samples per span.
fn closed_curve(points: &[[f32; 2]], steps: usize) -> Vec<[f32; 2]> {
    let n = points.len();
    let mut curve = Vec::with_capacity(n * steps);
    for i in 0..n {
        let [p0, p1, p2, p3] = [n - 1, 0, 1, 2].map(|k| points[(i + k) % n]);
        for s in 0..steps {
            let t = s as f32 / steps as f32;
            let (t2, t3) = (t * t, t * t * t);
            let blend = |k: usize| {
                0.5 * (2.0 * p1[k]
                    + (p2[k] - p0[k]) * t
                    + (2.0 * p0[k] - 5.0 * p1[k] + 4.0 * p2[k] - p3[k]) * t2
                    + (3.0 * p1[k] - p0[k] - 3.0 * p2[k] + p3[k]) * t3)
            };
            curve.push([blend(0), blend(1)]);
        }
    }
    curve
}

/// Distance from `p` to a closed polygon, negative inside.
fn signed_distance(polygon: &[[f32; 2]], p: [f32; 2]) -> f32 {
    let mut nearest = f32::INFINITY;
    let mut inside = false;
    for (i, &a) in polygon.iter().enumerate() {
        let b = polygon[(i + 1) % polygon.len()];
        let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
        let t = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1]).max(1e-12))
            .clamp(0.0, 1.0);
        let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
        nearest = nearest.min((d[0] * d[0] + d[1] * d[1]).sqrt());
        if (a[1] > p[1]) != (b[1] > p[1]) && p[0] < a[0] + (p[1] - a[1]) / (b[1] - a[1]) * ab[0] {
            inside = !inside;
        }
    }
    if inside { -nearest } else { nearest }
}
