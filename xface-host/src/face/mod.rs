//! A face ready to animate: its meshes, its regions bound to their deformers, its rigid parts.
//!
//! One frame, [`Face::deform`]:
//! 1. **Controls** — every FAP influence becomes a control displacement,
//!    `2·weight·FAP·FAPU·direction`, the same for every deformer ([`controls`]).
//! 2. **Deformers** — each region maps its controls to vertex displacements. Linear regions are
//!    fused at load into one sparse matrix over all vertices, laid out by blocks of
//!    consecutive vertices so this is one streamed SIMD product per frame (`face/product.rs`);
//!    the others run one by one. Displacements of overlapping regions add up.
//! 3. **Rigid parts** — the eyeballs turn about their pivots (FAPs 23–26), by the standard's
//!    angles and axes ([`rigid`]); the whole head's rotation (FAPs 48–50) is given as a
//!    transform ([`Pose::head`]), as a renderer wants it, not applied to every vertex.
//! 4. **Normals** — recomputed from the deformed triangles (Xface did not), only around the
//!    vertices the frame moved (`face/normals.rs`).
//!
//! **Invariant:** vertex indices here are the concatenation of the config's meshes in order,
//! each mesh's vertices in file order ([`Face::mesh_range`]).

pub mod bench;
mod build;
pub mod controls;
pub mod morph;
mod normals;
mod original;
mod product;
pub mod rigid;

use std::borrow::Cow;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::PathBuf;

use crate::config::FapConventions;
use glam::Mat3;
use xface_plugin_api::{BoundDeformer, DeformerError, FaceState, FapFrame, FapId, Vec3};

pub use build::{FaceLoadError, LoadOptions, LoadedFace, load_checked, load_face, open_face};

use crate::mesh::Mesh;
use controls::Control;
use morph::{MorphScratch, MorphTargets};
use normals::{NormalState, NormalUpdate};
use product::{FusedProduct, GroupLanes};
pub use rigid::Eye;
use rigid::Head;

/// A loaded face.
pub struct Face {
    /// The config's name for it.
    pub name: String,
    /// The rest meshes, in config order.
    pub meshes: Vec<Mesh>,
    /// Their files (`None` for a built-in mesh).
    pub mesh_files: Vec<Option<PathBuf>>,
    /// Every part of every mesh with its role (named parts first, in config order).
    pub parts: Vec<FacePart>,
    /// The regions, in config order.
    pub regions: Vec<BoundRegion>,
    /// The morph targets, and the rule that blends them.
    pub morphs: MorphTargets,
    controls: Vec<Control>,
    /// The face vertex of each control's feature point.
    control_vertices: Vec<u32>,
    /// Every placed feature point and its face vertex, in config order.
    feature_points: Vec<(crate::mpeg4::FeaturePointId, u32)>,
    /// The config's `stable_points`.
    pub stable_points: Vec<crate::mpeg4::FeaturePointId>,
    /// The face's FAPU.
    pub fapu: crate::mpeg4::Fapu,
    /// How it plays FAPs (under Xface's, every frame gets Xface's lip FAP copies first).
    pub conventions: FapConventions,
    /// How long one mesh unit is in millimetres, when the config says.
    pub millimetres_per_unit: Option<f64>,
    fused: FusedWeights,
    /// The same weights by block of vertices, as a frame streams them.
    product: FusedProduct,
    /// Indices into `regions` of the regions without linear weights.
    nonlinear: Vec<usize>,
    /// Face vertices that any frame may move (by a region, an eye or a morph target),
    /// ascending; every other vertex stays at rest.
    moving: Vec<u32>,
    /// The vertices the bending regions and eyes move and the product does not write: reset
    /// to rest before a frame adds to them.
    reset: Vec<u32>,
    /// The morph meshes' vertices in neither the product nor `reset`: reset after a frame the
    /// morph meshes moved.
    morph_reset: Vec<u32>,
    /// Tells this face's poses from another's.
    id: u64,
    eyes: Vec<Eye>,
    head: Option<Head>,
    rest: Vec<Vec3>,
    offsets: Vec<usize>,
    triangles: Vec<[u32; 3]>,
    normals: NormalUpdate,
}

/// How far the vertices of one region move per unit of one FAP's value ([`Face::unit_fields`]).
#[derive(Clone, Debug, PartialEq)]
pub struct UnitField {
    /// The FAP.
    pub fap: FapId,
    /// The region.
    pub region: String,
    /// (face vertex, displacement) for every vertex it moves, ascending.
    pub displacements: Vec<(u32, Vec3)>,
}

/// A part of a face mesh and what it is.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct FacePart {
    /// Index of its mesh in [`Face::meshes`].
    pub mesh: usize,
    /// The part's name in the mesh.
    pub name: String,
    /// Its role (`Other` when the config does not name it).
    pub role: crate::config::PartRole,
    /// Its back faces are never seen ([`crate::config::PartConfig::one_sided`]).
    pub one_sided: bool,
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
    /// What its deformer was bound to: the region's rest geometry, points, zones and
    /// influences, indexed as the deformer saw them (region vertex `i` is face vertex
    /// `vertices[i]`).
    pub spec: xface_plugin_api::Region,
    /// The region's controls with a uniform falloff (by index within the region) and the zone
    /// each moves as a whole (region vertex indices).
    uniform_zones: Vec<(usize, Vec<u32>)>,
    bound: Box<dyn BoundDeformer>,
}

impl BoundRegion {
    /// The weights its deformer gave, for a linear deformer (row: region vertex, column:
    /// influence); `None` for one that computes every frame.
    pub fn linear_weights(&self) -> Option<xface_plugin_api::SparseWeights> {
        self.bound.linear_weights()
    }
}

/// All linear regions' weights in one matrix, stored by column (compressed columns), with
/// identical columns stored once: the controls of group `g` (`members[g.members]`) add their
/// displacements, and the sum moves face vertex `row` by `weight` times it for each
/// `(row, weight)` in `entries[g.entries]`. The FAPs that move one feature point with one
/// falloff (open_jaw, thrust_jaw and shift_jaw on the chin) share one group. A frame streams
/// the same weights by vertex block ([`product`]); this form gives the fields per FAP.
struct FusedWeights {
    groups: Vec<ColumnGroup>,
    members: Vec<u32>,
    entries: Vec<(u32, f32)>,
    /// The face vertices any column touches, ascending.
    rows: Vec<u32>,
}

/// A weight column: (face vertex, weight) pairs.
type Column = [(u32, f32)];

/// Controls with the same weight column.
struct ColumnGroup {
    members: Range<usize>,
    entries: Range<usize>,
}

impl FusedWeights {
    fn from_columns(controls: usize, columns: &BTreeMap<u32, Vec<(u32, f32)>>) -> FusedWeights {
        // Group the non-empty columns by their exact contents, in control order.
        let mut index: HashMap<Vec<(u32, u32)>, usize> = HashMap::new();
        let mut grouped: Vec<(Vec<u32>, &Column)> = Vec::new();
        for c in 0..controls as u32 {
            let Some(column) = columns.get(&c).filter(|column| !column.is_empty()) else {
                continue;
            };
            let key = column.iter().map(|&(r, w)| (r, w.to_bits())).collect();
            let g = *index.entry(key).or_insert_with(|| {
                grouped.push((Vec::new(), column));
                grouped.len() - 1
            });
            grouped[g].0.push(c);
        }
        let (mut groups, mut members, mut entries) = (Vec::new(), Vec::new(), Vec::new());
        for (controls, column) in grouped {
            let (m, e) = (members.len(), entries.len());
            members.extend(controls);
            entries.extend_from_slice(column);
            groups.push(ColumnGroup {
                members: m..members.len(),
                entries: e..entries.len(),
            });
        }
        let mut rows: Vec<u32> = entries.iter().map(|&(r, _)| r).collect();
        rows.sort_unstable();
        rows.dedup();
        FusedWeights {
            groups,
            members,
            entries,
            rows,
        }
    }

    /// The same weights laid out by block of vertices, for the frame's product.
    fn product(&self, rest: &[Vec3]) -> FusedProduct {
        let columns: Vec<&Column> = self
            .groups
            .iter()
            .map(|g| &self.entries[g.entries.clone()])
            .collect();
        FusedProduct::new(&columns, &self.rows, rest)
    }
}

/// How each face vertex moves, for the normals ([`normals`]): the product set of its row
/// it, and its rigid class — vertices with the same product rows (exactly), the same eye or
/// none, and no nonlinear region or morph target move as one body.
fn vertex_motion(
    fused: &FusedWeights,
    product: &FusedProduct,
    bending_regions: &[u32],
    morph_vertices: &[u32],
    eyes: &[Eye],
    vertex_count: usize,
) -> Vec<normals::Motion> {
    let mut rows: Vec<Vec<(u32, u32)>> = vec![Vec::new(); vertex_count];
    for (g, group) in fused.groups.iter().enumerate() {
        for &(row, weight) in &fused.entries[group.entries.clone()] {
            rows[row as usize].push((g as u32, weight.to_bits()));
        }
    }
    let mut motion = vec![
        normals::Motion {
            set: normals::NO_SET,
            class: 0,
            always: false,
            morph: false,
            eye: normals::NO_EYE,
        };
        vertex_count
    ];
    for (&v, &set) in product.rows().iter().zip(product.row_sets()) {
        motion[v as usize].set = set;
    }
    for (e, eye) in eyes.iter().enumerate() {
        for &v in &eye.vertices {
            motion[v as usize].eye = e as u32;
            motion[v as usize].always = true;
        }
    }
    for &v in bending_regions {
        motion[v as usize].always = true;
        motion[v as usize].class = normals::FREE;
    }
    for &v in morph_vertices {
        motion[v as usize].morph = true;
        motion[v as usize].class = normals::FREE;
    }
    let mut classes: HashMap<(Vec<(u32, u32)>, u32), u32> = HashMap::new();
    for (v, m) in motion.iter_mut().enumerate() {
        if m.class != normals::FREE {
            let next = classes.len() as u32;
            let key = (std::mem::take(&mut rows[v]), m.eye);
            m.class = *classes.entry(key).or_insert(next);
        }
    }
    motion
}

/// A new face's `id`: unique in the process, never 0 (a default [`Pose`]'s).
fn next_face_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Where a frame's geometry goes; reused from frame to frame so no frame allocates.
///
/// Positions and normals are in the head's own frame: the head's rotation (FAPs 48–50) is
/// [`Pose::head`], for a renderer to apply as a model matrix or [`Face::world_positions`] to
/// bake in.
#[derive(Clone, Debug, Default)]
pub struct Pose {
    /// Positions of every face vertex.
    pub positions: Vec<Vec3>,
    /// Unit normals of every face vertex.
    pub normals: Vec<Vec3>,
    /// The head's rotation and the point it turns about, when the face has a head pivot.
    pub head: Option<(Mat3, Vec3)>,
    /// Regions whose (plugin) deformer failed this frame, with why; they stay at rest.
    pub failures: Vec<(String, DeformerError)>,
    controls: Vec<Vec3>,
    /// Each weight group's displacement (the sum of its controls'), and whether it changed in
    /// the last frame.
    groups: Vec<Vec3>,
    moved: Vec<bool>,
    normal_state: NormalState,
    group_lanes: GroupLanes,
    /// The face it was sized for ([`Face`]'s `id`; 0 for none).
    face: u64,
    /// The morph meshes moved it in the last frame.
    morphed: bool,
    region: Vec<Vec3>,
    frame: FapFrame,
    morph: MorphScratch,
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

    /// Mesh `m` as OBJ text at rest: the file it was read from, or a built-in mesh written out.
    pub(crate) fn rest_obj(&self, m: usize) -> std::io::Result<String> {
        match &self.mesh_files[m] {
            Some(path) => crate::files::read_input_text(path),
            None => {
                let mesh = &self.meshes[m];
                let comment = format!("Xface-rs built-in mesh of face `{}`", self.name);
                Ok(crate::mesh::to_obj(mesh, &mesh.positions, &comment))
            }
        }
    }

    /// Every triangle of every part, as face vertex indices.
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of control channels (FAP influences).
    pub fn control_count(&self) -> usize {
        self.controls.len()
    }

    /// How the frame's work is laid out: the product's blocks and the normals' extent.
    pub fn frame_layout(&self) -> bench::FrameLayout {
        let (triangles, vertices) = self.normals.extent();
        bench::FrameLayout {
            fused_weights: self.fused.entries.len(),
            rows: self.product.rows().len(),
            lane_groups: self.product.pair_count(),
            lanes: product::LANES,
            product_bytes: self.product.bytes_per_frame(),
            normal_triangles: triangles,
            normal_vertices: vertices,
        }
    }

    /// Every feature point the config places, with its face vertex, in config order.
    pub fn feature_points(&self) -> &[(crate::mpeg4::FeaturePointId, u32)] {
        &self.feature_points
    }

    /// The face vertices a frame can move, ascending.
    pub(crate) fn moving(&self) -> &[u32] {
        &self.moving
    }

    /// A pose at rest, sized for this face.
    pub fn rest_pose(&self) -> Pose {
        Pose {
            positions: self.rest.clone(),
            normals: self.normals.rest.clone(),
            head: None,
            failures: Vec::new(),
            controls: vec![[0.0; 3]; self.controls.len()],
            groups: vec![[0.0; 3]; self.fused.groups.len()],
            moved: vec![false; self.fused.groups.len()],
            normal_state: self.normals.rest_state(),
            group_lanes: GroupLanes::default(),
            face: self.id,
            morphed: false,
            region: Vec::with_capacity(
                self.regions
                    .iter()
                    .map(|r| r.vertices.len())
                    .max()
                    .unwrap_or(0),
            ),
            frame: FapFrame::new(),
            morph: MorphScratch::default(),
        }
    }

    /// Deforms the face for one frame: positions and normals.
    pub fn deform(&self, frame: &FapFrame, pose: &mut Pose) {
        self.deform_positions(frame, pose);
        self.update_normals(pose);
    }

    /// Deforms the face for what a source says: its FAPs blended with its morph-target
    /// weights ([`morph`] has the rule), then as [`Face::deform`].
    pub fn deform_state(&self, state: &FaceState, pose: &mut Pose) {
        self.deform_state_positions(state, pose);
        self.update_normals(pose);
    }

    /// [`Face::deform_state`] without the normals.
    pub(crate) fn deform_state_positions(&self, state: &FaceState, pose: &mut Pose) {
        let mut frame = std::mem::take(&mut pose.frame);
        let meshes = self.morphs.fap_frame(state, &mut pose.morph, &mut frame);
        self.deform_positions(&frame, pose);
        if meshes {
            self.morphs
                .add_meshes(&mut pose.morph, &self.rest, &mut pose.positions);
            pose.normal_state.pending.insert(self.morph_set());
            pose.morphed = true;
        }
        pose.frame = frame;
    }

    /// The FAP frame a state comes to once its FAP-defined morph targets are blended in
    /// (what [`Face::deform_state`] gives the deformers).
    pub fn state_faps(&self, state: &FaceState) -> FapFrame {
        let mut frame = FapFrame::new();
        self.morphs
            .fap_frame(state, &mut MorphScratch::default(), &mut frame);
        frame
    }

    /// Steps 1–3 of a frame (controls, deformers, rigid parts), without the normals.
    pub fn deform_positions(&self, frame: &FapFrame, pose: &mut Pose) {
        self.deform_played(&self.played(frame), pose);
    }

    /// `frame` as this face plays it: under Xface's conventions, with Xface's lip FAP copies.
    fn played<'a>(&self, frame: &'a FapFrame) -> Cow<'a, FapFrame> {
        match self.conventions {
            FapConventions::Xface => {
                let mut copy = frame.clone();
                crate::mpeg4::xface_lip_copies(&mut copy);
                Cow::Owned(copy)
            }
            FapConventions::Mpeg4 => Cow::Borrowed(frame),
        }
    }

    /// [`Face::deform_positions`] of FAP values as they are played, without the conventions'
    /// adjustments (Xface's lip copies): what the fitter measures the map of FAPs with.
    pub(crate) fn deform_played(&self, frame: &FapFrame, pose: &mut Pose) {
        if pose.face != self.id {
            *pose = self.rest_pose();
        }
        for (control, out) in self.controls.iter().zip(pose.controls.iter_mut()) {
            *out = control.displacement(frame);
        }
        for &v in &self.reset {
            pose.positions[v as usize] = self.rest[v as usize];
        }
        // The morph meshes' vertices go back to rest with the others.
        if std::mem::take(&mut pose.morphed) {
            for &v in &self.morph_reset {
                pose.positions[v as usize] = self.rest[v as usize];
            }
            pose.normal_state.pending.insert(self.morph_set());
        }
        pose.failures.clear();
        let mut finite = self.add_fused(pose);
        for &r in &self.nonlinear {
            self.add_nonlinear(r, pose);
        }
        for eye in &self.eyes {
            eye.apply(frame, &mut pose.positions);
        }
        for (eye, turn) in self.eyes.iter().zip(&mut pose.normal_state.eye_turns) {
            *turn = eye.rotation(frame);
        }
        // The eyes turn finite positions by angles of the frame's values.
        finite &= self.eyes.is_empty() || frame.low_level().all(|(_, v)| v.is_finite());
        if !finite && self.refuse_non_finite(pose) {
            pose.normal_state.full = true;
        }
        pose.head = self
            .head
            .as_ref()
            .map(|head| (Head::rotation(frame), head.pivot));
    }

    /// A moved vertex that is not finite (FAP values times weights past `f32`'s range) goes
    /// back to rest, and the first such vertex is a failure naming its region and deformer;
    /// whether there was one.
    fn refuse_non_finite(&self, pose: &mut Pose) -> bool {
        let mut first = None;
        for &v in &self.moving {
            let p = &mut pose.positions[v as usize];
            if !p.iter().all(|c| c.is_finite()) {
                first.get_or_insert((v, *p));
                *p = self.rest[v as usize];
            }
        }
        let Some((v, moved_to)) = first else {
            return false;
        };
        let region = self
            .regions
            .iter()
            .find(|r| r.vertices.binary_search(&v).is_ok());
        let (name, deformer) = region.map_or(("(an eye)", "rigid"), |r| {
            (r.name.as_str(), r.deformer.as_str())
        });
        let error = DeformerError::Failed(format!(
            "deformer `{deformer}` moved face vertex {v} to {moved_to:?} (FAP values times weights past the range of 32-bit floats)"
        ));
        pose.failures.push((name.to_owned(), error));
        true
    }

    /// The linear regions' rows: rest plus the product, with the sets it changed marked for
    /// the normals; whether they are certainly finite.
    fn add_fused(&self, pose: &mut Pose) -> bool {
        let w = &self.fused;
        let groups = w.groups.iter().zip(&mut pose.groups).zip(&mut pose.moved);
        for ((group, d), moved) in groups {
            let mut sum = [0.0f32; 3];
            for &c in &w.members[group.members.clone()] {
                let x = pose.controls[c as usize];
                (0..3).for_each(|k| sum[k] += x[k]);
            }
            *moved = sum != *d;
            *d = sum;
        }
        let within = self.product.apply(
            &pose.groups,
            &pose.moved,
            &mut pose.group_lanes,
            &mut pose.positions,
            &mut pose.normal_state.pending,
        );
        if !within {
            self.add_fused_by_column(pose);
        }
        within
    }

    /// The product again by column, skipping the groups that do not move: past the finite
    /// bound a block's zero weights times an infinite displacement would be NaN in rows the
    /// group does not touch, so only the rows it touches may overflow, and are named.
    fn add_fused_by_column(&self, pose: &mut Pose) {
        let w = &self.fused;
        self.product.reset(&self.rest, &mut pose.positions);
        for (group, d) in w.groups.iter().zip(&pose.groups) {
            if *d == [0.0; 3] {
                continue;
            }
            for &(row, weight) in &w.entries[group.entries.clone()] {
                let p = &mut pose.positions[row as usize];
                (0..3).for_each(|k| p[k] += weight * d[k]);
            }
        }
        pose.normal_state.full = true;
    }

    /// The normals' flag of the morph targets' meshes (after the product's sets and the
    /// never-set flag).
    fn morph_set(&self) -> usize {
        self.product.set_count() + 1
    }

    fn add_nonlinear(&self, r: usize, pose: &mut Pose) {
        let region = &self.regions[r];
        pose.region.clear();
        pose.region.resize(region.vertices.len(), [0.0; 3]);
        // A failing plugin leaves its region at rest for this frame and says so in
        // `failures`, rather than stopping playback.
        let result = region
            .bound
            .apply(&pose.controls[region.controls.clone()], &mut pose.region)
            .and_then(|()| {
                match pose
                    .region
                    .iter()
                    .position(|d| !d.iter().all(|c| c.is_finite()))
                {
                    Some(v) => Err(DeformerError::Failed(format!(
                        "deformer `{}` moved face vertex {} to {:?}",
                        region.deformer, region.vertices[v], pose.region[v]
                    ))),
                    None => Ok(()),
                }
            });
        match result {
            Ok(()) => {
                for (&v, d) in region.vertices.iter().zip(&pose.region) {
                    let p = &mut pose.positions[v as usize];
                    (0..3).for_each(|k| p[k] += d[k]);
                }
            }
            Err(e) => pose.failures.push((region.name.clone(), e)),
        }
    }

    /// How far each region's deformer puts its own feature points from where its controls
    /// ask, for the frame last deformed into `pose`: per region and feature point, the
    /// distance between the region's displacement of the point and its target — the sum of
    /// the point's control displacements plus those of the region's uniform influences whose
    /// zone holds it (a tongue tip riding on the jaw). Other regions' contributions are left
    /// out: overlapping regions add the same for every deformer, so this is the deformer's own
    /// accuracy.
    pub fn feature_point_errors(&self, pose: &Pose) -> Vec<f32> {
        let mut errors = Vec::new();
        let mut out = Vec::new();
        for region in &self.regions {
            out.clear();
            out.resize(region.vertices.len(), [0.0; 3]);
            if region
                .bound
                .apply(&pose.controls[region.controls.clone()], &mut out)
                .is_err()
            {
                continue;
            }
            for (v, target) in self.region_targets(region, pose) {
                let Ok(i) = region.vertices.binary_search(&v) else {
                    continue;
                };
                let d = out[i];
                let error = (0..3)
                    .map(|k| (d[k] - target[k]).powi(2))
                    .sum::<f32>()
                    .sqrt();
                errors.push(error);
            }
        }
        errors
    }

    /// Where the controls of the frame last deformed into `pose` ask each feature point's
    /// vertex to move, summed over regions (the standard's motion of the feature points, what
    /// every deformer is asked for): by face vertex, ascending.
    pub(crate) fn control_targets(&self, pose: &Pose) -> BTreeMap<u32, Vec3> {
        let mut all: BTreeMap<u32, Vec3> = BTreeMap::new();
        for region in &self.regions {
            for (v, d) in self.region_targets(region, pose) {
                let sum = all.entry(v).or_insert([0.0; 3]);
                (0..3).for_each(|k| sum[k] += d[k]);
            }
        }
        all
    }

    /// A region's own targets for its feature points: the sum of each point's control
    /// displacements plus those of the region's uniform influences whose zone holds it (a tongue
    /// tip riding on the jaw).
    fn region_targets(&self, region: &BoundRegion, pose: &Pose) -> BTreeMap<u32, Vec3> {
        let mut targets: BTreeMap<u32, Vec3> = BTreeMap::new();
        for c in region.controls.clone() {
            let target = targets.entry(self.control_vertices[c]).or_insert([0.0; 3]);
            (0..3).for_each(|k| target[k] += pose.controls[c][k]);
        }
        for (&v, target) in targets.iter_mut() {
            let Ok(i) = region.vertices.binary_search(&v) else {
                continue;
            };
            for (c, zone) in &region.uniform_zones {
                let own = self.control_vertices[region.controls.start + c] == v;
                if !own && zone.binary_search(&(i as u32)).is_ok() {
                    let d = pose.controls[region.controls.start + c];
                    (0..3).for_each(|k| target[k] += d[k]);
                }
            }
        }
        targets
    }

    /// The rest positions of every face vertex.
    pub fn rest_positions(&self) -> &[Vec3] {
        &self.rest
    }

    /// The face's size: the diagonal of its rest bounding box (1 for a face with no vertex).
    pub fn size(&self) -> f32 {
        let (lo, hi) = self.rest.iter().fold(
            (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY),
            |(lo, hi), &p| (lo.min(p.into()), hi.max(p.into())),
        );
        if self.rest.is_empty() {
            1.0
        } else {
            (hi - lo).length()
        }
    }

    /// Recomputes the normals a frame can have changed (area-weighted vertex normals).
    /// Returns how many triangles and vertex normals it redid.
    pub(crate) fn update_normals(&self, pose: &mut Pose) -> (usize, usize) {
        if pose.face != self.id {
            *pose = self.rest_pose();
        }
        self.normals
            .update(&pose.positions, &mut pose.normals, &mut pose.normal_state)
    }

    /// The FAP values the deformers and rigid parts play for a state: its FAPs blended with
    /// the FAP-defined morph targets, then (under Xface's conventions) Xface's lip copies.
    pub fn played_faps(&self, state: &FaceState) -> FapFrame {
        let mut frame = self.state_faps(state);
        if self.conventions == FapConventions::Xface {
            crate::mpeg4::xface_lip_copies(&mut frame);
        }
        frame
    }

    /// The linear regions' motion as fields: for each FAP and region, how far each face
    /// vertex moves per unit of the FAP's value. A frame of those regions is exactly
    /// `Σ value(FAP) · field`, summed over the fields, of the values [`Face::played_faps`]
    /// gives; nonlinear regions ([`Face::nonlinear_regions`]) have no field.
    pub fn unit_fields(&self) -> Vec<UnitField> {
        let region_of = |c: usize| self.regions.iter().position(|r| r.controls.contains(&c));
        let mut fields: BTreeMap<(FapId, usize), BTreeMap<u32, Vec3>> = BTreeMap::new();
        let w = &self.fused;
        for group in &w.groups {
            for &c in &w.members[group.members.clone()] {
                let control = &self.controls[c as usize];
                let Some(r) = region_of(c as usize) else {
                    continue;
                };
                let field = fields.entry((control.fap, r)).or_default();
                for &(row, weight) in &w.entries[group.entries.clone()] {
                    let d = field.entry(row).or_insert([0.0; 3]);
                    (0..3).for_each(|k| d[k] += weight * control.scale * control.direction[k]);
                }
            }
        }
        fields
            .into_iter()
            .map(|((fap, r), field)| UnitField {
                fap,
                region: self.regions[r].name.clone(),
                displacements: field.into_iter().filter(|(_, d)| *d != [0.0; 3]).collect(),
            })
            .filter(|f| !f.displacements.is_empty())
            .collect()
    }

    /// The regions whose deformer gives no linear weights (played one by one per frame).
    pub fn nonlinear_regions(&self) -> Vec<&str> {
        self.nonlinear
            .iter()
            .map(|&r| self.regions[r].name.as_str())
            .collect()
    }

    /// The eyeballs, turned about their pivots.
    pub fn eyes(&self) -> &[Eye] {
        &self.eyes
    }

    /// The centre the whole head turns about, when the face has one (feature point 7.1).
    pub(crate) fn head_pivot(&self) -> Option<Vec3> {
        self.head.as_ref().map(|h| h.pivot)
    }

    /// The positions with the head's rotation applied: where each vertex is in the scene.
    pub fn world_positions(&self, pose: &Pose) -> Vec<Vec3> {
        let mut world = vec![[0.0; 3]; pose.positions.len()];
        self.write_world_positions(pose, &mut world);
        world
    }

    /// [`Face::world_positions`] into `out`, as long as the pose's positions.
    pub(crate) fn write_world_positions(&self, pose: &Pose, out: &mut [Vec3]) {
        match pose.head {
            Some((rotation, pivot)) => {
                let pivot = glam::Vec3::from(pivot);
                for (world, &p) in out.iter_mut().zip(&pose.positions) {
                    *world = rigid::turned(pivot, rotation, p);
                }
            }
            None => out.copy_from_slice(&pose.positions),
        }
    }
}

/// A triangle's normal, as long as twice its area.
#[inline]
fn triangle_normal(t: [u32; 3], positions: &[Vec3]) -> glam::Vec3A {
    let [a, b, c] = t.map(|v| glam::Vec3A::from_array(positions[v as usize]));
    (b - a).cross(c - a)
}

/// A frame of these (FAP number, value) pairs, for the tests.
#[cfg(test)]
fn test_frame(faps: &[(u32, f32)]) -> FapFrame {
    let mut frame = FapFrame::new();
    faps.iter()
        .for_each(|&(f, v)| frame.set(FapId::new(f).unwrap(), v));
    frame
}

/// `n` made unit length (+z for a zero vector).
#[inline]
fn normalized(n: glam::Vec3A) -> Vec3 {
    let length = n.length();
    if length > 0.0 {
        (n * (1.0 / length)).to_array()
    } else {
        [0.0, 0.0, 1.0]
    }
}

/// The area-weighted unit normals of a mesh at rest.
fn rest_normals(triangles: &[[u32; 3]], positions: &[Vec3]) -> Vec<Vec3> {
    let mut sums = vec![glam::Vec3A::ZERO; positions.len()];
    for &t in triangles {
        let n = triangle_normal(t, positions);
        t.iter().for_each(|&v| sums[v as usize] += n);
    }
    sums.into_iter().map(normalized).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plugins::Registry;

    fn builtin_face(deformer: Option<&str>) -> Face {
        let options = LoadOptions {
            deformer: deformer.map(|name| crate::config::DeformerChoice {
                name: name.to_owned(),
                params: None,
            }),
            ..LoadOptions::default()
        };
        open_face(None, &Registry::with_builtins(), &options)
            .expect("the built-in face opens")
            .face
    }

    /// Frames that move every low-level FAP along its own curve, switch groups of FAPs off
    /// and on (so whole blocks rest while others move), repeat a frame, and turn the eyes.
    fn frames() -> Vec<FapFrame> {
        (0..40)
            .map(|i| {
                let mut frame = FapFrame::new();
                for fap in FapId::all().filter(|f| !f.is_high_level()) {
                    let n = fap.number() as f32;
                    let on = (fap.number() + i / 8) % 3 != 0;
                    let t = (i.min(30)) as f32;
                    if on {
                        frame.set(fap, 300.0 * (0.3 * t + n).sin());
                    }
                }
                frame
            })
            .collect()
    }

    fn largest_difference(a: &[Vec3], b: &[Vec3]) -> f32 {
        a.iter()
            .zip(b)
            .flat_map(|(p, q)| (0..3).map(move |k| (p[k] - q[k]).abs()))
            .fold(0.0, f32::max)
    }

    /// The largest difference between the pose's normals and a full recompute from its
    /// positions: over vertices recomputed from their triangles, and over the eyes' (turned
    /// with their eye: the exact normal of a rigid turn, which a recompute from rotated `f32`
    /// positions reaches only to a few parts in a million).
    fn normal_differences(face: &Face, pose: &Pose) -> (f32, f32) {
        let full = rest_normals(&face.triangles, &pose.positions);
        let on_eye: Vec<bool> = (0..face.vertex_count() as u32)
            .map(|v| face.eyes.iter().any(|e| e.vertices.contains(&v)))
            .collect();
        let mut worst = (0.0f32, 0.0f32);
        for (v, (n, m)) in pose.normals.iter().zip(&full).enumerate() {
            let d = largest_difference(&[*n], &[*m]);
            let slot = if on_eye[v] {
                &mut worst.1
            } else {
                &mut worst.0
            };
            *slot = slot.max(d);
        }
        worst
    }

    #[test]
    fn normals_recomputed_where_the_frame_moved_equal_a_full_recompute() {
        for deformer in [None, Some("ffd")] {
            let face = builtin_face(deformer);
            let mut pose = face.rest_pose();
            for (i, frame) in frames().iter().enumerate() {
                face.deform(frame, &mut pose);
                let (bent, turned) = normal_differences(&face, &pose);
                assert!(
                    bent <= 1e-6 && turned <= 2e-5,
                    "{deformer:?} frame {i}: normals differ by {bent} (eyes {turned})"
                );
            }
            // Positions alone, then the normals: the flags wait for the update.
            face.deform_positions(&frames()[3], &mut pose);
            face.deform_positions(&frames()[3], &mut pose);
            face.update_normals(&mut pose);
            let (bent, turned) = normal_differences(&face, &pose);
            assert!(bent <= 1e-6 && turned <= 2e-5, "{bent} {turned}");
        }
    }

    #[test]
    fn the_streamed_product_gives_the_unit_fields_sum() {
        let face = builtin_face(None);
        let mut pose = face.rest_pose();
        let fields = face.unit_fields();
        let moved_by_eyes: Vec<u32> = face.eyes.iter().flat_map(|e| e.vertices.clone()).collect();
        for frame in frames().iter().step_by(7) {
            face.deform_positions(frame, &mut pose);
            let mut state = FaceState::new();
            state.faps = frame.clone();
            let played = face.played_faps(&state);
            let mut expected = face.rest.clone();
            for field in &fields {
                let value = played.value_or_zero(field.fap);
                for &(v, d) in &field.displacements {
                    (0..3).for_each(|k| expected[v as usize][k] += value * d[k]);
                }
            }
            for v in moved_by_eyes.iter().copied() {
                expected[v as usize] = pose.positions[v as usize];
            }
            let difference = largest_difference(&pose.positions, &expected);
            assert!(
                difference <= 1e-6 * face.size(),
                "positions differ by {difference} on a face {} across",
                face.size()
            );
        }
    }

    #[test]
    fn a_pose_of_another_face_is_resized_not_misread() {
        let (one, other) = (builtin_face(None), builtin_face(Some("rbf")));
        let mut pose = one.rest_pose();
        one.deform(&frames()[5], &mut pose);
        other.deform(&frames()[5], &mut pose);
        let mut fresh = other.rest_pose();
        other.deform(&frames()[5], &mut fresh);
        assert_eq!(pose.positions, fresh.positions);
        assert_eq!(pose.normals, fresh.normals);
    }

    #[test]
    fn values_past_the_float_range_are_refused_and_the_normals_stay_whole() {
        let face = builtin_face(None);
        let mut pose = face.rest_pose();
        face.deform(&frames()[2], &mut pose);
        let mut huge = FapFrame::new();
        huge.set(FapId::new(3).expect("open_jaw"), f32::INFINITY);
        face.deform(&huge, &mut pose);
        assert!(
            pose.failures[0]
                .1
                .to_string()
                .contains("past the range of 32-bit floats"),
            "{:?}",
            pose.failures
        );
        assert!(pose.positions.iter().flatten().all(|c| c.is_finite()));
        let (bent, turned) = normal_differences(&face, &pose);
        assert!(bent <= 1e-6 && turned <= 2e-5, "{bent} {turned}");
    }
}
