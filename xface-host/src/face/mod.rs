//! A face ready to animate: its meshes, its regions bound to their deformers, its rigid parts.
//!
//! One frame, [`Face::deform`]:
//! 1. **Controls** — every FAP influence becomes a control displacement,
//!    `2·weight·FAP·FAPU·direction`, the same for every deformer ([`controls`]).
//! 2. **Deformers** — each region maps its controls to vertex displacements. Linear regions are
//!    fused at load into one sparse matrix over all vertices, so this is one product per frame;
//!    the others run one by one. Displacements of overlapping regions add up.
//! 3. **Rigid parts** — the eyeballs turn about their pivots (FAPs 23–26), by the standard's
//!    angles and axes ([`rigid`]); the whole head's rotation (FAPs 48–50) is given as a
//!    transform ([`Pose::head`]), as a renderer wants it, not applied to every vertex.
//! 4. **Normals** — recomputed from the deformed triangles (Xface did not), for the vertices
//!    a frame can move and their neighbours.
//!
//! **Invariant:** vertex indices here are the concatenation of the config's meshes in order,
//! each mesh's vertices in file order ([`Face::mesh_range`]).

pub mod bench;
mod build;
pub mod controls;
pub mod morph;
pub mod rigid;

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
    /// Indices into `regions` of the regions without linear weights.
    nonlinear: Vec<usize>,
    /// Face vertices that any frame may move (by a region or an eye), ascending: the only ones
    /// reset and rewritten per frame; every other vertex stays at rest.
    moving: Vec<u32>,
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
/// `(row, weight)` in `entries[g.entries]`. By column, so a frame skips every group whose FAPs
/// are zero or absent — most of them, in most frames; and the FAPs that move one feature point
/// with one falloff (open_jaw, thrust_jaw and shift_jaw on the chin) share one pass.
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
}

/// Which normals a frame can change, and the triangles they are summed from: the vertices of
/// every triangle that touches a moving vertex, and every triangle around those, with which of
/// its corners need it.
#[derive(Clone, Debug, Default)]
struct NormalUpdate {
    rest: Vec<Vec3>,
    vertices: Vec<u32>,
    triangles: Vec<([u32; 3], [bool; 3])>,
}

impl NormalUpdate {
    fn new(triangles: &[[u32; 3]], moving: &[u32], rest: &[Vec3]) -> NormalUpdate {
        let vertex_count = rest.len();
        let mut is_moving = vec![false; vertex_count];
        moving.iter().for_each(|&v| is_moving[v as usize] = true);
        let mut affected = vec![false; vertex_count];
        for t in triangles
            .iter()
            .filter(|t| t.iter().any(|&v| is_moving[v as usize]))
        {
            t.iter().for_each(|&v| affected[v as usize] = true);
        }
        let vertices = (0..vertex_count as u32)
            .filter(|&v| affected[v as usize])
            .collect();
        let around = triangles
            .iter()
            .filter(|t| t.iter().any(|&v| affected[v as usize]))
            .map(|&t| (t, t.map(|v| affected[v as usize])))
            .collect();
        NormalUpdate {
            rest: rest_normals(triangles, rest),
            vertices,
            triangles: around,
        }
    }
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

    /// Stored entries of the fused matrix of the linear regions.
    pub fn fused_entries(&self) -> usize {
        self.fused.entries.len()
    }

    /// Number of face vertices a frame can move.
    pub fn moving_vertices(&self) -> usize {
        self.moving.len()
    }

    /// Every feature point the config places, with its face vertex, in config order.
    pub fn feature_points(&self) -> &[(crate::mpeg4::FeaturePointId, u32)] {
        &self.feature_points
    }

    /// The face vertices a frame can move, ascending.
    pub fn moving(&self) -> &[u32] {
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
        let mut frame = std::mem::take(&mut pose.frame);
        let meshes = self.morphs.fap_frame(state, &mut pose.morph, &mut frame);
        self.deform_positions(&frame, pose);
        if meshes {
            self.morphs
                .add_meshes(&mut pose.morph, &self.rest, &mut pose.positions);
        }
        pose.frame = frame;
        self.update_normals(pose);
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
        match self.conventions {
            FapConventions::Xface => {
                let mut copy = frame.clone();
                crate::mpeg4::xface_lip_copies(&mut copy);
                self.deform_played(&copy, pose);
            }
            FapConventions::Mpeg4 => self.deform_played(frame, pose),
        }
    }

    /// [`Face::deform_positions`] of FAP values as they are played, without the conventions'
    /// adjustments (Xface's lip copies): what the fitter measures the map of FAPs with.
    pub(crate) fn deform_played(&self, frame: &FapFrame, pose: &mut Pose) {
        if pose.positions.len() != self.rest.len() || pose.controls.len() != self.controls.len() {
            *pose = self.rest_pose();
        }
        for (control, out) in self.controls.iter().zip(pose.controls.iter_mut()) {
            *out = control.displacement(frame);
        }
        for &v in &self.moving {
            pose.positions[v as usize] = self.rest[v as usize];
        }
        pose.failures.clear();
        self.add_fused(pose);
        for &r in &self.nonlinear {
            self.add_nonlinear(r, pose);
        }
        for eye in &self.eyes {
            eye.apply(frame, &mut pose.positions);
        }
        self.refuse_non_finite(pose);
        pose.head = self
            .head
            .as_ref()
            .map(|head| (Head::rotation(frame), head.pivot));
    }

    /// A moved vertex that is not finite (FAP values times weights past `f32`'s range) goes
    /// back to rest, and the first such vertex is a failure naming its region and deformer.
    fn refuse_non_finite(&self, pose: &mut Pose) {
        let mut first = None;
        for &v in &self.moving {
            let p = &mut pose.positions[v as usize];
            if !p.iter().all(|c| c.is_finite()) {
                first.get_or_insert((v, *p));
                *p = self.rest[v as usize];
            }
        }
        let Some((v, moved_to)) = first else { return };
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
    }

    fn add_fused(&self, pose: &mut Pose) {
        let w = &self.fused;
        for group in &w.groups {
            let mut d = [0.0f32; 3];
            for &c in &w.members[group.members.clone()] {
                let x = pose.controls[c as usize];
                (0..3).for_each(|k| d[k] += x[k]);
            }
            if d == [0.0; 3] {
                continue;
            }
            for &(row, weight) in &w.entries[group.entries.clone()] {
                let p = &mut pose.positions[row as usize];
                p[0] += weight * d[0];
                p[1] += weight * d[1];
                p[2] += weight * d[2];
            }
        }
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
    pub(crate) fn update_normals(&self, pose: &mut Pose) {
        if pose.normals.len() != self.rest.len() {
            pose.normals = self.normals.rest.clone();
        }
        for &v in &self.normals.vertices {
            pose.normals[v as usize] = [0.0; 3];
        }
        for (t, needs) in &self.normals.triangles {
            let n = triangle_normal(*t, &pose.positions);
            for (&v, _) in t.iter().zip(needs).filter(|(_, needs)| **needs) {
                let slot = &mut pose.normals[v as usize];
                (0..3).for_each(|k| slot[k] += n[k]);
            }
        }
        for &v in &self.normals.vertices {
            normalize(&mut pose.normals[v as usize]);
        }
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
    pub fn head_pivot(&self) -> Option<Vec3> {
        self.head.as_ref().map(|h| h.pivot)
    }

    /// The positions with the head's rotation applied: where each vertex is in the scene.
    pub fn world_positions(&self, pose: &Pose) -> Vec<Vec3> {
        match pose.head {
            Some((rotation, pivot)) => {
                let pivot = glam::Vec3::from(pivot);
                pose.positions
                    .iter()
                    .map(|&p| (pivot + rotation * (glam::Vec3::from(p) - pivot)).to_array())
                    .collect()
            }
            None => pose.positions.clone(),
        }
    }
}

/// A triangle's normal, as long as twice its area.
fn triangle_normal(t: [u32; 3], positions: &[Vec3]) -> Vec3 {
    let [a, b, c] = t.map(|v| positions[v as usize]);
    let (e1, e2) = (
        [b[0] - a[0], b[1] - a[1], b[2] - a[2]],
        [c[0] - a[0], c[1] - a[1], c[2] - a[2]],
    );
    [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ]
}

fn normalize(n: &mut Vec3) {
    let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    *n = if length > 0.0 {
        let inverse = 1.0 / length;
        [n[0] * inverse, n[1] * inverse, n[2] * inverse]
    } else {
        [0.0, 0.0, 1.0]
    };
}

/// The area-weighted unit normals of a mesh at rest.
fn rest_normals(triangles: &[[u32; 3]], positions: &[Vec3]) -> Vec<Vec3> {
    let mut normals = vec![[0.0; 3]; positions.len()];
    for &t in triangles {
        let n = triangle_normal(t, positions);
        for v in t {
            let slot = &mut normals[v as usize];
            (0..3).for_each(|k| slot[k] += n[k]);
        }
    }
    normals.iter_mut().for_each(normalize);
    normals
}
