//! What the built-in heads share: a mesh built part by part, the inner parts a talking head
//! needs (eyeballs, dental arches, an ellipsoid tongue) and their colours.

use std::f32::consts::PI;

use xface_plugin_api::Vec3;

use super::PlacedPoint;
use crate::mesh::{Mesh, Part, Surface};
use crate::mpeg4::FeaturePointId;

pub(super) const SKIN: Vec3 = [0.87, 0.68, 0.57];
pub(super) const LIPS: Vec3 = [0.76, 0.44, 0.42];
pub(super) const BROWS: Vec3 = [0.33, 0.24, 0.17];
pub(super) const TEETH: Vec3 = [0.93, 0.91, 0.84];
pub(super) const TONGUE: Vec3 = [0.78, 0.38, 0.40];
pub(super) const MOUTH: Vec3 = [0.35, 0.10, 0.11];
const EYE_WHITE: Vec3 = [0.95, 0.94, 0.91];
const IRIS: Vec3 = [0.33, 0.22, 0.13];
const PUPIL: Vec3 = [0.04, 0.03, 0.03];

/// A mesh being built part by part, each part's vertices one block of the mesh's.
#[derive(Default)]
pub(super) struct PartsBuilder {
    pub positions: Vec<Vec3>,
    pub colours: Vec<Vec3>,
    /// Name, first vertex, triangles (mesh indices) of each part.
    pub parts: Vec<(&'static str, usize, Vec<[u32; 3]>)>,
    pub points: Vec<PlacedPoint>,
}

pub(super) fn id(point: &str) -> FeaturePointId {
    point
        .parse()
        .expect("built-in feature point names are valid")
}

impl PartsBuilder {
    pub(crate) fn vertex(&mut self, p: Vec3, colour: Vec3) -> u32 {
        self.positions.push(p);
        self.colours.push(colour);
        self.positions.len() as u32 - 1
    }

    /// Starts a part: the vertices made from now on are its own.
    pub(crate) fn begin(&mut self, part: &'static str) {
        self.parts.push((part, self.positions.len(), Vec::new()));
    }

    /// Places a feature point on a vertex (a mesh index) of `part`.
    pub(crate) fn place(&mut self, point: &str, part: &'static str, vertex: u32) {
        let first = self
            .parts
            .iter()
            .find(|(name, ..)| *name == part)
            .map_or(0, |(_, first, _)| *first);
        self.points.push(PlacedPoint {
            point: id(point),
            part,
            vertex: vertex - first as u32,
        });
    }

    pub(crate) fn triangles(&mut self, part: &'static str) -> &mut Vec<[u32; 3]> {
        let index = self
            .parts
            .iter()
            .position(|(name, ..)| *name == part)
            .unwrap_or(0);
        &mut self.parts[index].2
    }

    /// The vertices of `part` (mesh indices).
    pub(crate) fn vertices_of(&self, part: &'static str) -> std::ops::Range<u32> {
        let Some(index) = self.parts.iter().position(|(name, ..)| *name == part) else {
            return 0..0;
        };
        let end = self
            .parts
            .get(index + 1)
            .map_or(self.positions.len(), |p| p.1);
        self.parts[index].1 as u32..end as u32
    }

    /// A closed surface over the unit sphere (rings from +z to -z): `shape` gives the position
    /// and colour for each unit direction. Returns the +z pole.
    pub(crate) fn sphere(
        &mut self,
        part: &'static str,
        rings: usize,
        segments: usize,
        shape: &dyn Fn(Vec3) -> (Vec3, Vec3),
    ) -> u32 {
        let vertex = |b: &mut PartsBuilder, d: Vec3| {
            let (position, colour) = shape(d);
            b.vertex(position, colour)
        };
        let front = vertex(self, [0.0, 0.0, 1.0]);
        let mut previous: Vec<u32> = Vec::new();
        let mut triangles = Vec::new();
        for ring in 1..rings {
            let polar = PI * ring as f32 / rings as f32;
            let current: Vec<u32> = (0..segments)
                .map(|s| {
                    let azimuth = 2.0 * PI * s as f32 / segments as f32;
                    vertex(
                        self,
                        [
                            polar.sin() * azimuth.cos(),
                            polar.sin() * azimuth.sin(),
                            polar.cos(),
                        ],
                    )
                })
                .collect();
            join_rings(&mut triangles, front, &previous, &current);
            previous = current;
        }
        let back = vertex(self, [0.0, 0.0, -1.0]);
        for s in 0..segments {
            triangles.push([back, previous[(s + 1) % segments], previous[s]]);
        }
        self.triangles(part).extend(triangles);
        front
    }

    /// An eyeball as its own part, looking down +z: white, with an iris of about half its
    /// radius and a pupil; its front pole carries the pupil's feature point.
    pub(crate) fn eyeball(&mut self, part: &'static str, pupil: &str, centre: Vec3, radius: f32) {
        self.begin(part);
        let colour = |direction: Vec3| match direction[2] {
            c if c > 0.985 => PUPIL,
            c if c > 0.87 => IRIS,
            _ => EYE_WHITE,
        };
        let front = self.sphere(part, 16, 24, &ellipsoid(centre, [radius; 3], colour));
        self.place(pupil, part, front);
    }

    /// A dental arch: a band of rectangular cross-section, `thickness` deep, swept along a
    /// circle of `radius` around `centre` (front at +z) from `top` to `bottom`. Returns the
    /// front-midline vertices at the top and bottom of its outer face.
    pub(crate) fn arch(
        &mut self,
        part: &'static str,
        centre: Vec3,
        radius: f32,
        [top, bottom]: [f32; 2],
        thickness: f32,
    ) -> (u32, u32) {
        const STEPS: usize = 24;
        let span = 80f32.to_radians();
        let mut sections = Vec::new();
        for s in 0..=STEPS {
            let angle = -span + 2.0 * span * s as f32 / STEPS as f32;
            let (sin, cos) = angle.sin_cos();
            let at = |r: f32, y: f32| [centre[0] + r * sin, y, centre[2] + r * cos];
            let corners = [
                at(radius, top),
                at(radius, bottom),
                at(radius - thickness, bottom),
                at(radius - thickness, top),
            ];
            sections.push(corners.map(|p| self.vertex(p, TEETH)));
        }
        let mut triangles = Vec::new();
        for s in 0..STEPS {
            for k in 0..4 {
                let (a, b) = (sections[s][k], sections[s][(k + 1) % 4]);
                let (c, d) = (sections[s + 1][k], sections[s + 1][(k + 1) % 4]);
                triangles.push([a, b, d]);
                triangles.push([a, d, c]);
            }
        }
        for (section, flip) in [(&sections[0], false), (&sections[STEPS], true)] {
            let (mut t1, mut t2) = (
                [section[0], section[2], section[1]],
                [section[0], section[3], section[2]],
            );
            if flip {
                t1.swap(1, 2);
                t2.swap(1, 2);
            }
            triangles.push(t1);
            triangles.push(t2);
        }
        self.triangles(part).extend(triangles);
        let front = &sections[STEPS / 2];
        (front[0], front[1])
    }

    /// An ellipsoid tongue as its own part, its tip (6.1) the front pole; 6.2 on its back
    /// (top), 6.3 and 6.4 its sides, and the jaw's point 2.1 on its underside, where it rests
    /// on the jaw.
    pub(crate) fn tongue(&mut self, centre: Vec3, radii: Vec3) {
        self.begin("tongue");
        let tip = self.sphere("tongue", 8, 16, &ellipsoid(centre, radii, |_| TONGUE));
        self.place("6.1", "tongue", tip);
        let vertices = self.vertices_of("tongue");
        let pick = |b: &PartsBuilder, score: &dyn Fn(Vec3) -> f32| -> u32 {
            vertices
                .clone()
                .max_by(|&a, &c| {
                    score(b.positions[a as usize]).total_cmp(&score(b.positions[c as usize]))
                })
                .unwrap_or(tip)
        };
        let off_middle = |p: Vec3| (p[2] - centre[2]).abs();
        let body = pick(self, &|p| p[1] - 0.05 * off_middle(p));
        let left = pick(self, &|p| p[0] - 0.2 * off_middle(p));
        let right = pick(self, &|p| -p[0] - 0.2 * off_middle(p));
        let underside = pick(self, &|p| -p[1] - 0.05 * off_middle(p));
        self.place("6.2", "tongue", body);
        self.place("2.1", "tongue", underside);
        self.place("6.3", "tongue", left);
        self.place("6.4", "tongue", right);
    }

    /// The mouth's cavity as its own part, `mouth`: the back of an ellipsoid, open toward the
    /// lips (cut at `open_z`), its triangles facing inward.
    pub(crate) fn cavity(&mut self, centre: Vec3, radii: Vec3, open_z: f32) {
        const RINGS: usize = 10;
        const SEGMENTS: usize = 20;
        self.begin("mouth");
        let back = self.vertex([centre[0], centre[1], centre[2] - radii[2]], MOUTH);
        let limit = ((open_z - centre[2]) / radii[2]).clamp(-1.0, 1.0).acos();
        let mut previous: Vec<u32> = Vec::new();
        let mut triangles = Vec::new();
        for ring in 1..=RINGS {
            // Polar angle from the back (-z) toward the front, stopping at the opening.
            let polar = (PI - limit) * ring as f32 / RINGS as f32;
            let current: Vec<u32> = (0..SEGMENTS)
                .map(|s| {
                    let azimuth = 2.0 * PI * s as f32 / SEGMENTS as f32;
                    let d = [
                        polar.sin() * azimuth.cos(),
                        polar.sin() * azimuth.sin(),
                        -polar.cos(),
                    ];
                    self.vertex([0, 1, 2].map(|k| centre[k] + radii[k] * d[k]), MOUTH)
                })
                .collect();
            join_rings(&mut triangles, back, &previous, &current);
            previous = current;
        }
        self.triangles("mouth").extend(triangles);
    }

    /// The mesh, its parts in order, and the feature points placed.
    pub(crate) fn finish(self) -> (Mesh, Vec<PlacedPoint>) {
        let ends: Vec<usize> = self
            .parts
            .iter()
            .skip(1)
            .map(|p| p.1)
            .chain([self.positions.len()])
            .collect();
        let mut parts = Vec::new();
        for ((name, first, triangles), end) in self.parts.into_iter().zip(ends) {
            let vertices: Vec<u32> = (first as u32..end as u32).collect();
            let local: Vec<[u32; 3]> = triangles
                .iter()
                .map(|t| t.map(|v| v - first as u32))
                .collect();
            let count = local.len();
            parts.push(Part {
                name: name.to_owned(),
                vertices,
                triangles: local,
                corner_uvs: None,
                surfaces: vec![Surface {
                    material: None,
                    first: 0,
                    count,
                }],
            });
        }
        let mesh = Mesh {
            positions: self.positions,
            colors: Some(self.colours),
            parts,
            materials: Vec::new(),
        };
        (mesh, self.points)
    }
}

/// An ellipsoid `radii` around `centre`, coloured by direction.
pub(super) fn ellipsoid(
    centre: Vec3,
    radii: Vec3,
    colour: impl Fn(Vec3) -> Vec3,
) -> impl Fn(Vec3) -> (Vec3, Vec3) {
    move |d| ([0, 1, 2].map(|k| centre[k] + radii[k] * d[k]), colour(d))
}

/// Triangles joining a ring of vertices to the ring before it, or, for the first ring (no
/// `previous`), to the pole it circles.
fn join_rings(triangles: &mut Vec<[u32; 3]>, pole: u32, previous: &[u32], current: &[u32]) {
    let n = current.len();
    for s in 0..n {
        let t = (s + 1) % n;
        if previous.is_empty() {
            triangles.push([pole, current[s], current[t]]);
        } else {
            triangles.push([previous[s], current[s], current[t]]);
            triangles.push([previous[s], current[t], previous[t]]);
        }
    }
}

/// 0 below `edge0`, 1 above `edge1`, a smooth cubic between.
pub(super) fn smoothstep(edge0: f32, edge1: f32, x: f32) -> f32 {
    let t = ((x - edge0) / (edge1 - edge0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}
