//! A face ready to animate: its meshes, its regions bound to their deformers, its rigid parts.
//!
//! One frame, [`Face::deform`]:
//! 1. **Controls** — every FAP influence becomes a control displacement,
//!    `2·weight·FAP·FAPU·direction`, the same for every deformer ([`controls`]).
//! 2. **Deformers** — each region maps its controls to vertex displacements. Linear regions are
//!    fused at load into one sparse matrix over all vertices, so this is one product per frame;
//!    the others run one by one. Displacements of overlapping regions add up.
//! 3. **Rigid parts** — the eyeballs turn about their pivots (FAPs 23–26), then the whole head
//!    about its pivot (FAPs 48–50), by the standard's angles and axes ([`rigid`]).
//! 4. **Normals** — recomputed from the deformed triangles (Xface did not).
//!
//! **Invariant:** vertex indices here are the concatenation of the config's meshes in order,
//! each mesh's vertices in file order ([`Face::mesh_range`]).

mod build;
pub mod controls;
pub mod rigid;

use std::ops::Range;
use std::path::PathBuf;

use xface_plugin_api::{BoundDeformer, DeformerError, FapFrame, SparseWeights, Vec3};

pub use build::{LoadOptions, load_face};

use crate::mesh::Mesh;
use controls::Control;
use rigid::{Eye, Head};

/// A loaded face.
pub struct Face {
    /// The config's name for it.
    pub name: String,
    /// The rest meshes, in config order.
    pub meshes: Vec<Mesh>,
    /// Their files.
    pub mesh_files: Vec<PathBuf>,
    /// The regions, in config order.
    pub regions: Vec<BoundRegion>,
    controls: Vec<Control>,
    fused: FusedWeights,
    /// Indices into `regions` of the regions without linear weights.
    nonlinear: Vec<usize>,
    eyes: Vec<Eye>,
    head: Option<Head>,
    rest: Vec<Vec3>,
    offsets: Vec<usize>,
    triangles: Vec<[u32; 3]>,
}

/// A region bound to its deformer.
pub struct BoundRegion {
    /// Its name.
    pub name: String,
    /// The deformer's name.
    pub deformer: String,
    /// Its vertices, as face vertex indices.
    pub vertices: Vec<u32>,
    /// Its controls: a range of the face's controls.
    pub controls: Range<usize>,
    bound: Box<dyn BoundDeformer>,
}

/// All linear regions' weights in one matrix: `rows[i]` is the face vertex of compressed row
/// `i` of `weights`, whose columns are the face's controls.
struct FusedWeights {
    rows: Vec<u32>,
    weights: SparseWeights,
}

/// Where a frame's geometry goes; reused from frame to frame so no frame allocates.
#[derive(Clone, Debug, Default)]
pub struct Pose {
    /// Positions of every face vertex.
    pub positions: Vec<Vec3>,
    /// Unit normals of every face vertex.
    pub normals: Vec<Vec3>,
    /// Regions whose (plugin) deformer failed this frame, with why; they stay at rest.
    pub failures: Vec<(String, DeformerError)>,
    controls: Vec<Vec3>,
    region: Vec<Vec3>,
}

impl Face {
    /// Number of face vertices (all meshes).
    pub fn vertex_count(&self) -> usize {
        self.rest.len()
    }

    /// The face vertices of mesh `m`.
    pub fn mesh_range(&self, m: usize) -> Range<usize> {
        self.offsets[m]..self.offsets[m + 1]
    }

    /// Number of control channels (FAP influences).
    pub fn control_count(&self) -> usize {
        self.controls.len()
    }

    /// Stored entries of the fused matrix of the linear regions.
    pub fn fused_entries(&self) -> usize {
        self.fused.weights.stored()
    }

    /// A pose at rest, sized for this face.
    pub fn rest_pose(&self) -> Pose {
        let mut pose = Pose {
            positions: self.rest.clone(),
            normals: vec![[0.0; 3]; self.rest.len()],
            failures: Vec::new(),
            controls: vec![[0.0; 3]; self.controls.len()],
            region: Vec::with_capacity(
                self.regions
                    .iter()
                    .map(|r| r.vertices.len())
                    .max()
                    .unwrap_or(0),
            ),
        };
        self.update_normals(&mut pose);
        pose
    }

    /// Deforms the face for one frame: positions and normals.
    pub fn deform(&self, frame: &FapFrame, pose: &mut Pose) {
        self.deform_positions(frame, pose);
        self.update_normals(pose);
    }

    /// Steps 1–3 of a frame (controls, deformers, rigid parts), without the normals.
    pub fn deform_positions(&self, frame: &FapFrame, pose: &mut Pose) {
        if pose.positions.len() != self.rest.len() {
            *pose = self.rest_pose();
        }
        for (control, out) in self.controls.iter().zip(pose.controls.iter_mut()) {
            *out = control.displacement(frame);
        }
        pose.positions.copy_from_slice(&self.rest);
        pose.failures.clear();
        self.add_fused(pose);
        for &r in &self.nonlinear {
            let region = &self.regions[r];
            pose.region.clear();
            pose.region.resize(region.vertices.len(), [0.0; 3]);
            // A failing plugin leaves its region at rest for this frame and says so in
            // `failures`, rather than stopping playback.
            match region
                .bound
                .apply(&pose.controls[region.controls.clone()], &mut pose.region)
            {
                Ok(()) => {
                    for (&v, d) in region.vertices.iter().zip(&pose.region) {
                        let p = &mut pose.positions[v as usize];
                        (0..3).for_each(|k| p[k] += d[k]);
                    }
                }
                Err(e) => pose.failures.push((region.name.clone(), e)),
            }
        }
        for eye in &self.eyes {
            eye.apply(frame, &mut pose.positions);
        }
        if let Some(head) = &self.head {
            head.apply(frame, &mut pose.positions);
        }
    }

    fn add_fused(&self, pose: &mut Pose) {
        let w = &self.fused.weights;
        for (i, &row) in self.fused.rows.iter().enumerate() {
            let (start, end) = (w.row_starts[i] as usize, w.row_starts[i + 1] as usize);
            let mut sum = [0.0f32; 3];
            for (&c, &weight) in w.columns[start..end].iter().zip(&w.values[start..end]) {
                let d = pose.controls[c as usize];
                sum[0] += weight * d[0];
                sum[1] += weight * d[1];
                sum[2] += weight * d[2];
            }
            let p = &mut pose.positions[row as usize];
            p[0] += sum[0];
            p[1] += sum[1];
            p[2] += sum[2];
        }
    }

    /// Area-weighted vertex normals of the current positions.
    pub fn update_normals(&self, pose: &mut Pose) {
        pose.normals.iter_mut().for_each(|n| *n = [0.0; 3]);
        for t in &self.triangles {
            let [a, b, c] = t.map(|v| pose.positions[v as usize]);
            let (e1, e2) = (
                [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
                [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
            );
            let n = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            for &v in t {
                let slot = &mut pose.normals[v as usize];
                (0..3).for_each(|k| slot[k] += n[k]);
            }
        }
        for n in &mut pose.normals {
            let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            *n = if length > 0.0 {
                [n[0] / length, n[1] / length, n[2] / length]
            } else {
                [0.0, 0.0, 1.0]
            };
        }
    }
}
