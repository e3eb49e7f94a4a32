//! What `xface compare` measures on one deformed frame, against the rest mesh, the frame's
//! feature-point targets and the reference deformer's frame.

use std::collections::BTreeSet;

use glam::Vec3;

use crate::face::Face;

/// The metrics of one frame under one deformer. Distances are in mesh units unless named
/// `_mns0` (divided by the face's MNS0).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FrameMetrics {
    /// Frame index.
    pub frame: u32,
    /// Its time in seconds.
    pub time: f64,
    /// Mean distance between where each region's deformer puts its feature points and where
    /// their controls ask ([`Face::feature_point_errors`]).
    pub fp_error_mean: f64,
    /// Largest such distance.
    pub fp_error_max: f64,
    /// RMS distance from the reference deformer's vertices (over the vertices either moves).
    pub diff_rms: f64,
    /// Largest distance from the reference's vertices.
    pub diff_max: f64,
    /// `diff_rms` in MNS0.
    pub diff_rms_mns0: f64,
    /// `diff_max` in MNS0.
    pub diff_max_mns0: f64,
    /// The region where the RMS difference is largest (empty when there is none).
    pub worst_region: String,
    /// RMS of the discrete Laplacian of the displacement field (umbrella operator over the
    /// mesh's edges): how unevenly neighbouring vertices move.
    pub laplacian_rms: f64,
    /// Triangles whose normal turned by more than 90° from rest.
    pub inverted: u32,
    /// Smallest triangle angle, degrees.
    pub min_angle_deg: f64,
    /// Largest relative change of a triangle's area, `|A/A₀ − 1|`.
    pub area_distortion_max: f64,
    /// Largest relative change of an edge's length, `|l/l₀ − 1|`.
    pub edge_distortion_max: f64,
    /// Largest relative change of the volume of a closed part (`|V/V₀ − 1|`; 0 without one).
    pub volume_change_max: f64,
    /// Time to deform this frame (FaceState → positions and normals), microseconds.
    pub apply_us: f64,
}

/// The rest mesh's measures the per-frame metrics compare with.
pub(crate) struct RestGeometry {
    triangles: Vec<[u32; 3]>,
    rest_normals: Vec<Vec3>,
    rest_areas: Vec<f32>,
    edges: Vec<(u32, u32, f32)>,
    neighbours: Vec<Vec<u32>>,
    closed_parts: Vec<(Vec<[u32; 3]>, f32)>,
    regions: Vec<(String, Vec<u32>)>,
    rest: Vec<Vec3>,
    mns0: f32,
}

impl RestGeometry {
    /// Measures a face at rest.
    pub(crate) fn new(face: &Face) -> RestGeometry {
        let rest: Vec<Vec3> = face
            .rest_positions()
            .iter()
            .map(|&p| Vec3::from(p))
            .collect();
        let triangles = face.triangles().to_vec();
        let normal = |t: &[u32; 3]| triangle_cross(t, &rest);
        let rest_normals: Vec<Vec3> = triangles.iter().map(normal).collect();
        let rest_areas = rest_normals.iter().map(|n| 0.5 * n.length()).collect();
        let mut edge_set = BTreeSet::new();
        for t in &triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                edge_set.insert((a.min(b), a.max(b)));
            }
        }
        let mut neighbours = vec![Vec::new(); rest.len()];
        let edges = edge_set
            .into_iter()
            .map(|(a, b)| {
                neighbours[a as usize].push(b);
                neighbours[b as usize].push(a);
                (a, b, rest[a as usize].distance(rest[b as usize]))
            })
            .collect();
        let closed_parts = closed_parts(face)
            .into_iter()
            .map(|tris| {
                let volume = signed_volume(&tris, &rest);
                (tris, volume)
            })
            .filter(|(_, v)| v.abs() > 0.0)
            .collect();
        let regions = face
            .regions
            .iter()
            .map(|r| (r.name.clone(), r.vertices.clone()))
            .collect();
        RestGeometry {
            triangles,
            rest_normals,
            rest_areas,
            edges,
            neighbours,
            closed_parts,
            regions,
            rest,
            mns0: face.fapu.mns0,
        }
    }

    /// Fills the metrics that need only this deformer's frame: feature-point errors (from
    /// [`Face::feature_point_errors`]), smoothness and surface quality.
    pub(crate) fn measure(
        &self,
        positions: &[[f32; 3]],
        fp_errors: &[f32],
        out: &mut FrameMetrics,
    ) {
        let p = |v: u32| Vec3::from(positions[v as usize]);
        let errors: Vec<f64> = fp_errors.iter().map(|&e| f64::from(e)).collect();
        out.fp_error_mean = mean(&errors);
        out.fp_error_max = errors.iter().copied().fold(0.0, f64::max);
        out.laplacian_rms = self.laplacian_rms(positions);
        let (mut inverted, mut min_angle, mut area) = (0, f64::MAX, 0.0f64);
        for ((t, n0), &a0) in self
            .triangles
            .iter()
            .zip(&self.rest_normals)
            .zip(&self.rest_areas)
        {
            let n = triangle_cross(t, positions_as_vec3(positions));
            if a0 > 1e-12 && n.dot(*n0) <= 0.0 {
                inverted += 1;
            }
            if a0 > 1e-12 {
                area = area.max(f64::from((0.5 * n.length() / a0 - 1.0).abs()));
            }
            min_angle = min_angle.min(smallest_angle(t, positions));
        }
        out.inverted = inverted;
        out.min_angle_deg = if min_angle == f64::MAX {
            0.0
        } else {
            min_angle
        };
        out.area_distortion_max = area;
        out.edge_distortion_max = self
            .edges
            .iter()
            .filter(|e| e.2 > 1e-9)
            .map(|&(a, b, l0)| f64::from((p(a).distance(p(b)) / l0 - 1.0).abs()))
            .fold(0.0, f64::max);
        out.volume_change_max = self
            .closed_parts
            .iter()
            .map(|(tris, v0)| {
                f64::from((signed_volume(tris, positions_as_vec3(positions)) / v0 - 1.0).abs())
            })
            .fold(0.0, f64::max);
    }

    /// Fills the differences from the reference's frame, over `moving` vertices.
    pub(crate) fn compare(
        &self,
        positions: &[[f32; 3]],
        reference: &[[f32; 3]],
        moving: &[u32],
        out: &mut FrameMetrics,
    ) {
        let distance = |v: u32| {
            f64::from(Vec3::from(positions[v as usize]).distance(Vec3::from(reference[v as usize])))
        };
        let squares: Vec<f64> = moving.iter().map(|&v| distance(v).powi(2)).collect();
        out.diff_rms = mean(&squares).sqrt();
        out.diff_max = moving.iter().map(|&v| distance(v)).fold(0.0, f64::max);
        let mns0 = f64::from(self.mns0.max(f32::MIN_POSITIVE));
        out.diff_rms_mns0 = out.diff_rms / mns0;
        out.diff_max_mns0 = out.diff_max / mns0;
        let mut worst = (0.0, String::new());
        for (name, vertices) in &self.regions {
            let squares: Vec<f64> = vertices.iter().map(|&v| distance(v).powi(2)).collect();
            let rms = mean(&squares).sqrt();
            if rms > worst.0 {
                worst = (rms, name.clone());
            }
        }
        out.worst_region = worst.1;
    }

    fn laplacian_rms(&self, positions: &[[f32; 3]]) -> f64 {
        let displacement = |v: usize| Vec3::from(positions[v]) - self.rest[v];
        let mut sum = 0.0f64;
        let mut count = 0usize;
        for (v, around) in self.neighbours.iter().enumerate() {
            if around.is_empty() {
                continue;
            }
            let mean_around = around
                .iter()
                .map(|&u| displacement(u as usize))
                .sum::<Vec3>()
                / around.len() as f32;
            sum += f64::from((displacement(v) - mean_around).length_squared());
            count += 1;
        }
        (sum / count.max(1) as f64).sqrt()
    }
}

fn positions_as_vec3(positions: &[[f32; 3]]) -> &[Vec3] {
    // `[f32; 3]` and `Vec3` share a layout (glam guarantees `Vec3` is three packed f32s).
    bytemuck::cast_slice(positions)
}

fn triangle_cross(t: &[u32; 3], positions: &[Vec3]) -> Vec3 {
    let [a, b, c] = t.map(|v| positions[v as usize]);
    (b - a).cross(c - a)
}

fn smallest_angle(t: &[u32; 3], positions: &[[f32; 3]]) -> f64 {
    let [a, b, c] = t.map(|v| Vec3::from(positions[v as usize]));
    let angle = |p: Vec3, q: Vec3, r: Vec3| {
        let (u, w) = (q - p, r - p);
        let denominator = u.length() * w.length();
        if denominator <= 0.0 {
            0.0
        } else {
            f64::from(
                (u.dot(w) / denominator)
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees(),
            )
        }
    };
    angle(a, b, c).min(angle(b, c, a)).min(angle(c, a, b))
}

/// Six times the signed volume enclosed by triangles (divergence theorem), divided by 6.
fn signed_volume(triangles: &[[u32; 3]], positions: &[Vec3]) -> f32 {
    triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            a.dot(b.cross(c))
        })
        .sum::<f32>()
        / 6.0
}

/// The parts whose triangles close a surface: every edge shared by exactly two triangles.
fn closed_parts(face: &Face) -> Vec<Vec<[u32; 3]>> {
    let mut parts = Vec::new();
    for part_ref in &face.parts {
        let mesh = &face.meshes[part_ref.mesh];
        let Some(part) = mesh.part(&part_ref.name) else {
            continue;
        };
        let offset = face.mesh_range(part_ref.mesh).start as u32;
        let tris: Vec<[u32; 3]> = part
            .triangles
            .iter()
            .map(|t| t.map(|l| offset + part.vertices[l as usize]))
            .collect();
        let mut uses = std::collections::BTreeMap::new();
        for t in &tris {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *uses.entry((a.min(b), a.max(b))).or_insert(0u32) += 1;
            }
        }
        if !tris.is_empty() && uses.values().all(|&n| n == 2) {
            parts.push(tris);
        }
    }
    parts
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        0.0
    } else {
        values.iter().sum::<f64>() / values.len() as f64
    }
}
