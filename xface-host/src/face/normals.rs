//! Vertex normals, recomputed only where a frame bent the face.
//!
//! A normal is the area-weighted sum of its triangles' normals, normalised. At load every
//! vertex gets a *class*: vertices of one class move as one rigid body (the same product rows,
//! no nonlinear region or morph target, the same eye or none). A triangle whose corners share a
//! class keeps its rest normal when its class only translates (teeth and tongue on the jaw,
//! the skin no FAP reaches), and turns with its eye when the class is an eye's; a vertex all of
//! whose triangles do so keeps its rest normal, or turns it with the eye — no triangle is
//! summed for it. Every other vertex is recomputed, and only in frames that moved one of its
//! triangles' corners: the product marks the sets of rows whose weight groups moved, and each
//! mark lists the triangles that depend on it, so a frame visits only the marked lists. Each
//! recomputed vertex sums its triangles in mesh order, as a full recompute does.

use fixedbitset::FixedBitSet;
use glam::{Mat3, Vec3A};
use multiversion::multiversion;
use xface_plugin_api::Vec3;

/// How one vertex moves, as far as its normal is concerned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Motion {
    /// The product set its row is in, or [`NO_SET`].
    pub set: u32,
    /// Its rigid class ([`FREE`] for a vertex that can bend on its own).
    pub class: u32,
    /// Moved outside the product in every frame (a nonlinear region, an eye).
    pub always: bool,
    /// Moved by a morph target's mesh.
    pub morph: bool,
    /// Its eye (index into the face's eyes), or [`NO_EYE`].
    pub eye: u32,
}

/// [`Motion::set`] of a vertex the product does not write.
pub(super) const NO_SET: u32 = u32::MAX;
/// [`Motion::class`] of a vertex that is no rigid body's.
pub(super) const FREE: u32 = u32::MAX;
/// [`Motion::eye`] of a vertex of no eye.
pub(super) const NO_EYE: u32 = u32::MAX;

/// A triangle whose normal a frame can change.
#[derive(Clone, Copy, Debug)]
struct Bending {
    /// Index into [`NormalUpdate::rest_triangle_normals`] (and a pose's triangle normals).
    triangle: u32,
    /// Its corners.
    corners: [u32; 3],
    /// Its corners' slots in [`NormalUpdate::vertices`] (the spare slot past its end for a
    /// corner that is not recomputed).
    slots: [u32; 3],
}

/// The normals of one face (module docs).
#[derive(Clone, Debug, Default)]
pub(super) struct NormalUpdate {
    /// Every vertex's normal at rest.
    pub(super) rest: Vec<Vec3>,
    /// The rest normal of every triangle of a recomputed vertex, in mesh order.
    rest_triangle_normals: Vec<Padded>,
    /// The triangles of recomputed vertices that can bend.
    bending: Vec<Bending>,
    /// For each flag, the bending triangles (indices into `bending`) that depend on it:
    /// `flag_triangles[flag_triangle_ends[f - 1]..flag_triangle_ends[f]]`.
    flag_triangle_ends: Vec<u32>,
    flag_triangles: Vec<u32>,
    /// The recomputed vertices, ascending.
    vertices: Vec<u32>,
    /// For each of `vertices`, its triangles (indices into `around`):
    /// `vertex_triangles[offsets[i]..offsets[i + 1]]`.
    vertex_triangle_offsets: Vec<u32>,
    vertex_triangles: Vec<u32>,
    /// For each eye, the vertices whose normal turns with it.
    turned: Vec<Vec<u32>>,
    /// Flags: the product's sets, then one never set, the morph meshes', every frame's.
    flag_count: usize,
}

/// A triangle normal padded to four lanes, so that summing one is one vector add.
type Padded = Vec3A;

/// A pose's side of the update.
#[derive(Clone, Debug, Default)]
pub(super) struct NormalState {
    triangle_normals: Vec<Padded>,
    /// One flag per set of the product, then the never-set flag, the morph meshes' and the
    /// every-frame flag: its positions changed since the normals were last updated.
    pub(super) pending: FixedBitSet,
    /// Everything is to redo (positions changed outside the flags' bookkeeping).
    pub(super) full: bool,
    /// Each eye's turn in the last frame.
    pub(super) eye_turns: Vec<Mat3>,
    /// Per recomputed vertex (and one spare): one of its triangles was redone.
    vertex_due: Vec<bool>,
    /// Per bending triangle: one of its flags is pending.
    triangle_due: Vec<bool>,
}

impl NormalUpdate {
    /// The update for a mesh's triangles and rest positions, with each vertex's motion and
    /// the number of product sets.
    pub(super) fn new(
        triangles: &[[u32; 3]],
        rest: &[Vec3],
        motion: &[Motion],
        sets: usize,
        eyes: usize,
    ) -> NormalUpdate {
        let class = |v: u32| motion[v as usize].class;
        let rigid =
            |t: &[u32; 3]| class(t[0]) != FREE && t.iter().all(|&v| class(v) == class(t[0]));
        let translated = |t: &[u32; 3]| rigid(t) && motion[t[0] as usize].eye == NO_EYE;
        // 0: keeps its rest normal, 1: turns with its eye, 2: recomputed.
        let mut kind = vec![0u8; rest.len()];
        for t in triangles {
            let k = if translated(t) {
                0
            } else if rigid(t) {
                1
            } else {
                2
            };
            t.iter()
                .for_each(|&v| kind[v as usize] = kind[v as usize].max(k));
        }
        let vertices: Vec<u32> = (0..rest.len() as u32)
            .filter(|&v| kind[v as usize] == 2)
            .collect();
        let mut slot = vec![u32::MAX; rest.len()];
        vertices
            .iter()
            .enumerate()
            .for_each(|(i, &v)| slot[v as usize] = i as u32);
        let around: Vec<[u32; 3]> = triangles
            .iter()
            .filter(|t| t.iter().any(|&v| slot[v as usize] != u32::MAX))
            .copied()
            .collect();
        let mut by_vertex: Vec<Vec<u32>> = vec![Vec::new(); vertices.len()];
        let mut bending = Vec::new();
        for (i, t) in around.iter().enumerate() {
            for &v in t.iter().filter(|&&v| slot[v as usize] != u32::MAX) {
                by_vertex[slot[v as usize] as usize].push(i as u32);
            }
            if !translated(t) {
                let set = |v: u32| match motion[v as usize].set {
                    NO_SET => sets as u32,
                    b => b,
                };
                let [a, b, c] = t.map(set);
                let extra = if t.iter().any(|&v| motion[v as usize].always) {
                    sets + 2
                } else if t.iter().any(|&v| motion[v as usize].morph) {
                    sets + 1
                } else {
                    sets
                };
                let mut flags = [a, b, c, extra as u32];
                flags.sort_unstable();
                bending.push((
                    flags,
                    Bending {
                        triangle: i as u32,
                        corners: *t,
                        slots: t.map(|v| slot[v as usize].min(vertices.len() as u32)),
                    },
                ));
            }
        }
        let mut turned = vec![Vec::new(); eyes];
        for (v, m) in motion.iter().enumerate() {
            if kind[v] == 1 && m.eye != NO_EYE {
                turned[m.eye as usize].push(v as u32);
            }
        }
        let mut by_flag: Vec<Vec<u32>> = vec![Vec::new(); sets + 3];
        for (i, (flags, _)) in bending.iter().enumerate() {
            let mut flags = flags.to_vec();
            flags.dedup();
            // The never-set flag (`sets`) stands for "no set": nothing to list.
            for f in flags.into_iter().filter(|&f| f as usize != sets) {
                by_flag[f as usize].push(i as u32);
            }
        }
        let (mut flag_triangle_ends, mut flag_triangles) = (Vec::new(), Vec::new());
        for list in by_flag {
            flag_triangles.extend(list);
            flag_triangle_ends.push(flag_triangles.len() as u32);
        }
        let mut update = NormalUpdate {
            rest: super::rest_normals(triangles, rest),
            rest_triangle_normals: around
                .iter()
                .map(|&t| super::triangle_normal(t, rest))
                .collect(),
            bending: bending.into_iter().map(|(_, t)| t).collect(),
            flag_triangle_ends,
            flag_triangles,
            vertices,
            turned,
            flag_count: sets + 3,
            ..NormalUpdate::default()
        };
        update.vertex_triangle_offsets.push(0);
        for list in by_vertex {
            update.vertex_triangles.extend(list);
            update
                .vertex_triangle_offsets
                .push(update.vertex_triangles.len() as u32);
        }
        update
    }

    /// The state of a pose at rest.
    pub(super) fn rest_state(&self) -> NormalState {
        NormalState {
            triangle_normals: self.rest_triangle_normals.clone(),
            pending: FixedBitSet::with_capacity(self.flag_count),
            full: false,
            eye_turns: vec![Mat3::IDENTITY; self.turned.len()],
            vertex_due: vec![false; self.vertices.len() + 1],
            triangle_due: vec![false; self.bending.len()],
        }
    }

    /// Number of triangles that can bend, and of the vertices recomputed from them.
    pub(super) fn extent(&self) -> (usize, usize) {
        (self.bending.len(), self.vertices.len())
    }

    /// Brings `normals` up to date with `positions`; returns how many triangles and vertex
    /// normals it recomputed.
    pub(super) fn update(
        &self,
        positions: &[Vec3],
        normals: &mut [Vec3],
        state: &mut NormalState,
    ) -> (usize, usize) {
        if state.full {
            state.pending.insert_range(..);
        }
        state.pending.insert(self.flag_count - 1);
        for flag in state.pending.ones() {
            let start = flag
                .checked_sub(1)
                .map_or(0, |f| self.flag_triangle_ends[f]);
            for &t in &self.flag_triangles[start as usize..self.flag_triangle_ends[flag] as usize] {
                state.triangle_due[t as usize] = true;
            }
        }
        let triangles = redo_triangles(
            &self.bending,
            &mut state.triangle_due,
            positions,
            &mut state.triangle_normals,
            &mut state.vertex_due,
        );
        state.full = false;
        state.pending.clear();
        let vertices = redo_vertices(
            &self.vertices,
            &self.vertex_triangle_offsets,
            &self.vertex_triangles,
            &state.triangle_normals,
            &mut state.vertex_due,
            normals,
        );
        let redone = (triangles, vertices);
        for (vertices, turn) in self.turned.iter().zip(&state.eye_turns) {
            let turn = glam::Mat3A::from(*turn);
            for &v in vertices {
                normals[v as usize] = (turn * Vec3A::from_array(self.rest[v as usize])).to_array();
            }
        }
        redone
    }
}

/// The normals of the due bending triangles, their corners marked due; how many.
#[multiversion(targets("x86_64+avx2+fma", "x86_64+sse4.1", "aarch64+neon"))]
fn redo_triangles(
    bending: &[Bending],
    triangle_due: &mut [bool],
    positions: &[Vec3],
    triangle_normals: &mut [Padded],
    vertex_due: &mut [bool],
) -> usize {
    let mut triangles = 0;
    for (t, due) in bending.iter().zip(triangle_due) {
        if std::mem::take(due) {
            triangle_normals[t.triangle as usize] = super::triangle_normal(t.corners, positions);
            for s in t.slots {
                vertex_due[s as usize] = true;
            }
            triangles += 1;
        }
    }
    triangles
}

/// Each due vertex's normal: its triangles' normals summed in mesh order, normalised; how
/// many.
#[multiversion(targets("x86_64+avx2+fma", "x86_64+sse4.1", "aarch64+neon"))]
fn redo_vertices(
    vertices: &[u32],
    offsets: &[u32],
    fans: &[u32],
    triangle_normals: &[Padded],
    vertex_due: &mut [bool],
    normals: &mut [Vec3],
) -> usize {
    let mut redone = 0;
    let spans = offsets.windows(2);
    for ((due, &v), span) in vertex_due.iter_mut().zip(vertices).zip(spans) {
        if !std::mem::take(due) {
            continue;
        }
        let mut sum = Vec3A::ZERO;
        for &t in &fans[span[0] as usize..span[1] as usize] {
            sum += triangle_normals[t as usize];
        }
        normals[v as usize] = super::normalized(sum);
        redone += 1;
    }
    redone
}
