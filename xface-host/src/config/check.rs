//! Checking a face config against its meshes and the MPEG-4 tables.

use std::collections::{BTreeMap, HashSet};
use std::path::PathBuf;

use xface_plugin_api::FapId;

use super::located_ron::Step;
use super::{ConfigFile, FapuConfig, MeshSource, MorphSource, PartRole, Problem, Zone};
use crate::diag::nearest;
use crate::mesh::{Mesh, ObjFile, load_obj, same_part};
use crate::mpeg4::{Fapu, FeaturePointId, fap_info};

/// What checking a config found: the meshes and parts, the FAPU, and every problem.
#[derive(Debug)]
pub struct FaceCheck {
    /// Each mesh of the config, in order.
    pub meshes: Vec<MeshStatus>,
    /// Every part: those the config names and those the loaded meshes have.
    pub parts: Vec<PartSummary>,
    /// The FAPU, given or computed, when they could be had.
    pub fapu: Option<Fapu>,
    /// The morph targets given as meshes, loaded (one mesh per config mesh), by name.
    pub morph_meshes: BTreeMap<String, Vec<Mesh>>,
    /// Everything that is wrong. A config with problems does not load.
    pub problems: Vec<Problem>,
    /// Things worth a look that do not stop the face from loading.
    pub warnings: Vec<Problem>,
}

/// A mesh of the config, loaded or not.
#[derive(Debug)]
pub enum MeshStatus {
    /// Loaded.
    Loaded {
        /// The path as the config writes it.
        file: String,
        /// The path resolved against the config's folder.
        path: PathBuf,
        /// The mesh.
        obj: ObjFile,
    },
    /// Generated: a built-in mesh.
    Generated {
        /// Its name, e.g. `head`.
        name: String,
        /// The mesh and the feature points its construction places.
        built: crate::builtin::BuiltinMesh,
    },
    /// Not loaded (missing, unsupported or broken; the reason is among the problems).
    NotLoaded {
        /// The path as the config writes it.
        file: String,
        /// The path resolved against the config's folder.
        path: PathBuf,
        /// Why, in a few words.
        reason: String,
    },
}

impl MeshStatus {
    /// The loaded mesh, if any.
    pub(crate) fn mesh(&self) -> Option<&Mesh> {
        match self {
            MeshStatus::Loaded { obj, .. } => Some(&obj.mesh),
            MeshStatus::Generated { built, .. } => Some(&built.mesh),
            MeshStatus::NotLoaded { .. } => None,
        }
    }

    /// The mesh file, for a mesh read from one.
    pub(crate) fn file_path(&self) -> Option<&std::path::Path> {
        match self {
            MeshStatus::Loaded { path, .. } => Some(path),
            MeshStatus::Generated { .. } | MeshStatus::NotLoaded { .. } => None,
        }
    }
}

impl FaceCheck {
    /// The vertices (part indices, ascending) of a feature point's zone on a part whose mesh is
    /// loaded: the zone's indices, or those its rule selects around vertex `centre`.
    pub(crate) fn zone_vertices(
        &self,
        part_name: &str,
        centre: u32,
        zone: &Zone,
    ) -> Option<Vec<u32>> {
        let (mesh_index, mesh, part) = self.part_mesh(part_name)?;
        Some(match zone {
            Zone::Indices(indices) => {
                let mut sorted = indices.clone();
                sorted.sort_unstable();
                sorted.dedup();
                sorted
            }
            Zone::Radius(radius) => part.within_radius(mesh, centre, *radius),
            Zone::Geodesic(limit) => part.within_geodesic(mesh, centre, *limit),
            Zone::MovedBy(target, fraction) => {
                let morph = self.morph_meshes.get(target)?.get(mesh_index)?;
                part.moved_by(mesh, morph, *fraction)
            }
        })
    }

    /// A loaded part by name, with its mesh and the mesh's index in the config.
    pub fn part_mesh(&self, part_name: &str) -> Option<(usize, &Mesh, &crate::mesh::Part)> {
        let summary = self.parts.iter().find(|p| same_part(&p.name, part_name))?;
        let mesh = self.meshes.get(summary.mesh)?.mesh()?;
        Some((summary.mesh, mesh, mesh.part(part_name)?))
    }
}

/// A part with its role and size.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct PartSummary {
    /// Name.
    pub name: String,
    /// Role (`Other` when the config does not name the part).
    pub role: PartRole,
    /// Its back faces are never seen ([`crate::config::PartConfig::one_sided`]).
    pub one_sided: bool,
    /// Index of its mesh in the config.
    pub mesh: usize,
    /// Vertex count, when the mesh is loaded.
    pub vertices: Option<usize>,
    /// Triangle count, when the mesh is loaded.
    pub triangles: Option<usize>,
}

/// Loads the meshes of a config and checks everything in it. Never stops at the first problem.
pub fn check_face(file: &ConfigFile) -> FaceCheck {
    let mut checker = Checker {
        file,
        problems: file.problems.clone(),
        warnings: Vec::new(),
    };
    let meshes = checker.meshes();
    let parts = checker.parts(&meshes);
    let placed = checker.feature_points(&meshes, &parts);
    let fapu = checker.fapu(&meshes, &parts);
    let morph_meshes = checker.morph_targets(&meshes);
    checker.regions(&meshes, &parts, &placed);
    checker.pivots();
    checker.phoneme_maps();
    checker.camera();
    if file.config.schema != super::SCHEMA_VERSION {
        let message = format!(
            "expected schema {}, found {}",
            super::SCHEMA_VERSION,
            file.config.schema
        );
        checker
            .problems
            .insert(0, file.problem(&[Step::Field("schema")], message));
    }
    let mut problems = checker.problems;
    problems.sort_by_key(|p| p.location.as_ref().map(|l| (l.line, l.column)));
    FaceCheck {
        meshes,
        parts,
        fapu,
        morph_meshes,
        problems,
        warnings: checker.warnings,
    }
}

struct Checker<'c> {
    file: &'c ConfigFile,
    problems: Vec<Problem>,
    warnings: Vec<Problem>,
}

use Step::{Field, Index};

/// A feature point placed on a part: (point, part name) → local vertex.
type Placed = BTreeMap<(FeaturePointId, String), u32>;

fn backquoted<'a>(names: impl IntoIterator<Item = &'a str>) -> String {
    names
        .into_iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn did_you_mean(name: &str, candidates: &[&str]) -> String {
    nearest(name, candidates)
        .map(|n| format!("; did you mean `{n}`?"))
        .unwrap_or_default()
}

impl Checker<'_> {
    /// The camera, if any, must look somewhere with a usable field of view.
    fn camera(&mut self) {
        let Some(camera) = &self.file.config.camera else {
            return;
        };
        if camera.eye == camera.target {
            self.report(
                &[Field("camera"), Field("target")],
                "the camera's target is where the camera is; it must look somewhere",
            );
        }
        let fov = camera.fov_degrees;
        if !(fov > 1.0 && fov < 170.0) {
            self.report(
                &[Field("camera"), Field("fov_degrees")],
                format!("expected a field of view between 1 and 170 degrees, found {fov}"),
            );
        }
    }

    fn report(&mut self, path: &[Step], message: impl Into<String>) {
        self.problems.push(self.file.problem(path, message));
    }

    fn meshes(&mut self) -> Vec<MeshStatus> {
        let mut statuses = Vec::new();
        for (i, mesh) in self.file.config.meshes.iter().enumerate() {
            let here = [Field("meshes"), Index(i), Field("source")];
            let name = match &mesh.source {
                MeshSource::File(name) => name,
                MeshSource::Builtin(name) => {
                    let shape = mesh.shape.unwrap_or_default();
                    match crate::builtin::generate(name, &shape) {
                        Ok(built) => statuses.push(MeshStatus::Generated {
                            name: name.clone(),
                            built,
                        }),
                        Err(e) => {
                            self.report(&here, e.to_string());
                            let reason = "not generated".to_owned();
                            statuses.push(MeshStatus::NotLoaded {
                                file: format!("built-in `{name}`"),
                                path: PathBuf::new(),
                                reason,
                            });
                        }
                    }
                    continue;
                }
            };
            let path = self.file.resolve(name);
            let not_loaded = |reason: &str| MeshStatus::NotLoaded {
                file: name.clone(),
                path: path.clone(),
                reason: reason.to_owned(),
            };
            if !path.is_file() {
                self.report(
                    &here,
                    format!(
                        "mesh file `{name}` not found (looked for {})",
                        path.display()
                    ),
                );
                statuses.push(not_loaded("not found"));
                continue;
            }
            let extension = path
                .extension()
                .and_then(|e| e.to_str())
                .unwrap_or("")
                .to_ascii_lowercase();
            if extension != "obj" {
                self.report(&here, format!("mesh file `{name}`: unsupported format `.{extension}`; only OBJ meshes are read (convert it, e.g. with Blender or MeshLab)"));
                statuses.push(not_loaded("unsupported format"));
                continue;
            }
            match load_obj(&path) {
                Ok(obj) => {
                    let warnings = obj.warnings.iter().map(|w| Problem {
                        location: None,
                        path: String::new(),
                        message: w.clone(),
                    });
                    self.warnings.extend(warnings);
                    statuses.push(MeshStatus::Loaded {
                        file: name.clone(),
                        path,
                        obj,
                    });
                }
                Err(e) => {
                    self.report(&here, format!("mesh file `{name}` could not be read: {e}"));
                    statuses.push(not_loaded("unreadable"));
                }
            }
        }
        statuses
    }

    fn parts(&mut self, meshes: &[MeshStatus]) -> Vec<PartSummary> {
        let mut parts: Vec<PartSummary> = Vec::new();
        for (m, mesh_config) in self.file.config.meshes.iter().enumerate() {
            let loaded = meshes[m].mesh();
            for (p, part) in mesh_config.parts.iter().enumerate() {
                let here = [
                    Field("meshes"),
                    Index(m),
                    Field("parts"),
                    Index(p),
                    Field("name"),
                ];
                if parts.iter().any(|known| known.name == part.name) {
                    self.report(&here, format!("part `{}` is named twice", part.name));
                    continue;
                }
                let found = loaded.map(|mesh| mesh.part(&part.name));
                if let (Some(mesh), Some(None)) = (loaded, found) {
                    let names: Vec<&str> = mesh.parts.iter().map(|p| p.name.as_str()).collect();
                    let message = format!(
                        "part `{}` is not in the mesh (its parts: {})",
                        part.name,
                        backquoted(names)
                    );
                    self.report(&here, message);
                }
                let found = found.flatten();
                parts.push(PartSummary {
                    name: part.name.clone(),
                    role: part.role,
                    one_sided: part.one_sided,
                    mesh: m,
                    vertices: found.map(|p| p.vertices.len()),
                    triangles: found.map(|p| p.triangles.len()),
                });
            }
            for part in loaded.iter().flat_map(|mesh| &mesh.parts) {
                if !parts
                    .iter()
                    .any(|known| known.mesh == m && part.answers_to(&known.name))
                {
                    let (vertices, triangles) =
                        (Some(part.vertices.len()), Some(part.triangles.len()));
                    parts.push(PartSummary {
                        name: part.name.clone(),
                        role: PartRole::Other,
                        one_sided: false,
                        mesh: m,
                        vertices,
                        triangles,
                    });
                }
            }
        }
        parts
    }

    /// Checks a part name; returns the part when the config knows it.
    fn part<'p>(
        &mut self,
        parts: &'p [PartSummary],
        name: &str,
        path: &[Step],
    ) -> Option<&'p PartSummary> {
        let found = parts.iter().find(|p| same_part(&p.name, name));
        if found.is_none() {
            let names: Vec<&str> = parts.iter().map(|p| p.name.as_str()).collect();
            let message = format!(
                "unknown part `{name}`{} (known parts: {})",
                did_you_mean(name, &names),
                backquoted(names)
            );
            self.report(path, message);
        }
        found
    }

    fn vertex_in_range(&mut self, part: &PartSummary, vertex: u32, path: &[Step]) {
        if let Some(count) = part.vertices.filter(|&count| vertex as usize >= count) {
            let message = format!(
                "vertex {vertex} is out of range: part `{}` has {count} vertices (0 to {})",
                part.name,
                count.saturating_sub(1)
            );
            self.report(path, message);
        }
    }

    fn feature_points(&mut self, meshes: &[MeshStatus], parts: &[PartSummary]) -> Placed {
        let mut placed = Placed::new();
        for (i, fp) in self.file.config.feature_points.iter().enumerate() {
            let here = |field| [Field("feature_points"), Index(i), Field(field)];
            let id = match fp.point.parse::<FeaturePointId>() {
                Ok(id) => Some(id),
                Err(e) => {
                    self.report(&here("point"), e.to_string());
                    None
                }
            };
            let part = self.part(parts, &fp.part, &here("part")).cloned();
            if let Some(part) = &part {
                self.vertex_in_range(part, fp.vertex, &here("vertex"));
            }
            if let (Some(id), Some(part)) = (id, part)
                && placed.insert((id, part.name.clone()), fp.vertex).is_some()
            {
                let message = format!("feature point {id} is placed on part `{}` twice", part.name);
                self.report(&here("point"), message);
            }
        }
        self.builtin_placement(meshes, parts, &placed);
        placed
    }

    /// Warns where a feature point on a built-in mesh is not where the generator puts it (a
    /// moved point, or a config written for another shape, whose vertices differ).
    fn builtin_placement(&mut self, meshes: &[MeshStatus], parts: &[PartSummary], placed: &Placed) {
        for (i, fp) in self.file.config.feature_points.iter().enumerate() {
            let Some(part) = parts.iter().find(|p| same_part(&p.name, &fp.part)) else {
                continue;
            };
            let (Some(MeshStatus::Generated { name, built }), Ok(id)) =
                (meshes.get(part.mesh), fp.point.parse::<FeaturePointId>())
            else {
                continue;
            };
            if placed.get(&(id, part.name.clone())) != Some(&fp.vertex) {
                continue;
            }
            let generated = built
                .feature_points
                .iter()
                .find(|g| g.point == id && g.part == part.name)
                .map(|g| g.vertex);
            if generated == Some(fp.vertex) {
                continue;
            }
            let shape = self.file.config.meshes[part.mesh].shape.unwrap_or_default();
            let instead = generated.map_or_else(
                || "does not place it on this part".to_owned(),
                |v| format!("places it on vertex {v}"),
            );
            let message = format!(
                "feature point {id} is on vertex {} of `{}`, but the built-in `{name}` (width {}, seed {}) {instead}; \
                 `xface builtin points {name} --width {} --seed {}` prints where it places every point",
                fp.vertex, part.name, shape.width, shape.seed, shape.width, shape.seed
            );
            let at = [Field("feature_points"), Index(i), Field("vertex")];
            self.warnings.push(self.file.problem(&at, message));
        }
    }

    fn fapu(&mut self, meshes: &[MeshStatus], parts: &[PartSummary]) -> Option<Fapu> {
        match &self.file.config.fapu {
            FapuConfig::Explicit(fapu) => {
                let values = [
                    ("es0", fapu.es0),
                    ("irisd0", fapu.irisd0),
                    ("ens0", fapu.ens0),
                    ("mns0", fapu.mns0),
                    ("mw0", fapu.mw0),
                ];
                let mut ok = true;
                for (name, value) in values {
                    if !(value.is_finite() && value > 0.0) {
                        self.report(
                            &[Field("fapu"), Index(0), Field(name)],
                            format!("expected a FAPU distance above 0 for `{name}`, found {value}"),
                        );
                        ok = false;
                    }
                }
                ok.then_some(*fapu)
            }
            FapuConfig::Computed => {
                if meshes.iter().any(|m| m.mesh().is_none()) {
                    return None;
                }
                let position = |id: FeaturePointId| self.feature_point_position(meshes, parts, id);
                match Fapu::from_feature_points(position) {
                    Ok(fapu) => {
                        let bad: Vec<String> = fapu
                            .named()
                            .into_iter()
                            .filter(|(_, v)| !(v.is_finite() && *v > 0.0))
                            .map(|(name, v)| format!("{name} = {v}"))
                            .collect();
                        if bad.is_empty() {
                            return Some(fapu);
                        }
                        self.report(
                            &[Field("fapu")],
                            format!(
                                "the FAPU computed from the feature points must be distances above 0, found {} (feature points that coincide?)",
                                bad.join(", ")
                            ),
                        );
                        None
                    }
                    Err(e) => {
                        self.report(&[Field("fapu")], e.to_string());
                        None
                    }
                }
            }
        }
    }

    /// Rest position of a feature point, preferring its place on the skin.
    fn feature_point_position(
        &self,
        meshes: &[MeshStatus],
        parts: &[PartSummary],
        id: FeaturePointId,
    ) -> Option<[f32; 3]> {
        let mut candidates: Vec<(&PartSummary, u32)> = self
            .file
            .config
            .feature_points
            .iter()
            .filter(|fp| fp.point.parse::<FeaturePointId>().ok() == Some(id))
            .filter_map(|fp| {
                let part = parts.iter().find(|p| same_part(&p.name, &fp.part))?;
                Some((part, fp.vertex))
            })
            .collect();
        candidates.sort_by_key(|(part, _)| part.role != PartRole::Skin);
        candidates.into_iter().find_map(|(part, vertex)| {
            let mesh = meshes[part.mesh].mesh()?;
            mesh.part(&part.name)?.position(mesh, vertex)
        })
    }

    fn regions(&mut self, _meshes: &[MeshStatus], parts: &[PartSummary], placed: &Placed) {
        let mut names = HashSet::new();
        for (r, region) in self.file.config.regions.iter().enumerate() {
            let here = |field| [Field("regions"), Index(r), Field(field)];
            if !names.insert(region.name.as_str()) {
                self.report(
                    &here("name"),
                    format!("region `{}` is defined twice", region.name),
                );
            }
            if region.deformer.trim().is_empty() {
                self.report(
                    &here("deformer"),
                    "expected a deformer name such as `raised-cosine`, found an empty name",
                );
            }
            let part = self.part(parts, &region.part, &here("part")).cloned();
            let mut seen = HashSet::new();
            for (z, zone_point) in region.points.iter().enumerate() {
                let at = |field| {
                    [
                        Field("regions"),
                        Index(r),
                        Field("points"),
                        Index(z),
                        Field(field),
                    ]
                };
                let id = match zone_point.point.parse::<FeaturePointId>() {
                    Ok(id) => id,
                    Err(e) => {
                        self.report(&at("point"), e.to_string());
                        continue;
                    }
                };
                if !seen.insert(id) {
                    self.report(
                        &at("point"),
                        format!(
                            "feature point {id} appears twice in region `{}`",
                            region.name
                        ),
                    );
                }
                if part
                    .as_ref()
                    .is_some_and(|part| !placed.contains_key(&(id, part.name.clone())))
                {
                    let message = format!(
                        "feature point {id} is not placed on part `{}`: add it to `feature_points`",
                        region.part
                    );
                    self.report(&at("point"), message);
                }
                if let Some(part) = &part {
                    self.zone(part, &zone_point.zone, &at("zone"));
                }
                for (k, influence) in zone_point.influences.iter().enumerate() {
                    let path = [
                        Field("regions"),
                        Index(r),
                        Field("points"),
                        Index(z),
                        Field("influences"),
                        Index(k),
                    ];
                    self.influence(id, influence.fap, influence.weight, &path);
                }
            }
        }
    }

    fn zone(&mut self, part: &PartSummary, zone: &Zone, path: &[Step]) {
        match zone {
            Zone::Indices(indices) => {
                let Some(count) = part.vertices else { return };
                let outside: Vec<String> = indices
                    .iter()
                    .filter(|&&i| i as usize >= count)
                    .map(ToString::to_string)
                    .collect();
                if !outside.is_empty() {
                    let shown = outside
                        .iter()
                        .take(5)
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", ");
                    let more = if outside.len() > 5 {
                        format!(" and {} more", outside.len() - 5)
                    } else {
                        String::new()
                    };
                    let message = format!(
                        "zone indices {shown}{more} are out of range: part `{}` has {count} vertices",
                        part.name
                    );
                    self.report(path, message);
                }
            }
            Zone::Radius(d) | Zone::Geodesic(d) => {
                if !(d.is_finite() && *d > 0.0) {
                    self.report(path, format!("expected a zone distance above 0, found {d}"));
                }
            }
            Zone::MovedBy(target, fraction) => {
                let config = &self.file.config;
                let known = config.morph_targets.iter().find(|t| t.name == *target);
                match known.map(|t| &t.source) {
                    None => {
                        let names: Vec<&str> = config.morph_targets.iter().map(|t| t.name.as_str()).collect();
                        let message = format!(
                            "zone: unknown morph target `{target}`{}",
                            did_you_mean(target, &names)
                        );
                        self.report(path, message);
                    }
                    Some(MorphSource::Faps(_)) => self.report(
                        path,
                        format!("zone: morph target `{target}` is defined by FAPs; a zone needs one given as meshes"),
                    ),
                    Some(MorphSource::Meshes(_)) => {}
                }
                if !(*fraction > 0.0 && *fraction <= 1.0) {
                    let message = format!(
                        "zone: expected a fraction of the largest motion above 0 and at most 1, found {fraction}"
                    );
                    self.report(path, message);
                }
            }
        }
    }

    fn influence(&mut self, point: FeaturePointId, fap: u32, weight: f32, path: &[Step]) {
        let mut at = path.to_vec();
        at.push(Field("fap"));
        match FapId::new(fap) {
            None => self.report(&at, format!("expected a FAP number 3 to 68, found {fap}")),
            Some(id) if id.is_high_level() => self.report(
                &at,
                format!("expected a low-level FAP 3 to 68, found {fap}: FAP 1 and FAP 2 select visemes and expressions (morph targets), they move no feature point"),
            ),
            Some(id) => {
                let info = fap_info(id);
                if !info.feature_points.contains(&point) {
                    let moves: Vec<String> = info.feature_points.iter().map(ToString::to_string).collect();
                    let message = format!("{id} ({}) moves feature point {} in MPEG-4, not {point}", info.name, moves.join(", "));
                    self.warnings.push(self.file.problem(&at, message));
                }
            }
        }
        if !weight.is_finite() {
            let mut at = path.to_vec();
            at.push(Field("weight"));
            self.report(&at, format!("expected a finite weight, found {weight}"));
        }
    }

    fn pivots(&mut self) {
        let pivots = &self.file.config.pivots;
        for (name, pivot) in [
            ("left_eye", pivots.left_eye),
            ("right_eye", pivots.right_eye),
            ("jaw", pivots.jaw),
            ("head", pivots.head),
        ] {
            if pivot.is_some_and(|p| p.iter().any(|c| !c.is_finite())) {
                self.report(&[Field("pivots"), Field(name)], "expected a finite point");
            }
        }
    }

    /// Checks the morph targets and loads the meshes of those given as meshes.
    fn morph_targets(&mut self, meshes: &[MeshStatus]) -> BTreeMap<String, Vec<Mesh>> {
        let mut loaded = BTreeMap::new();
        let mut names = HashSet::new();
        for (t, target) in self.file.config.morph_targets.iter().enumerate() {
            let here = |field| [Field("morph_targets"), Index(t), Field(field)];
            if !names.insert(target.name.as_str()) {
                self.report(
                    &here("name"),
                    format!("morph target `{}` is defined twice", target.name),
                );
            }
            match &target.source {
                MorphSource::Meshes(files) => {
                    if files.len() != meshes.len() {
                        let message = format!(
                            "morph target `{}` has {} mesh files; the face has {} meshes, and each needs its target",
                            target.name,
                            files.len(),
                            meshes.len()
                        );
                        self.report(&here("source"), message);
                    }
                    let mut target_meshes = Vec::new();
                    for (f, file) in files.iter().enumerate() {
                        let path = [
                            Field("morph_targets"),
                            Index(t),
                            Field("source"),
                            Index(0),
                            Index(f),
                        ];
                        let rest = meshes.get(f).and_then(MeshStatus::mesh);
                        target_meshes.extend(self.morph_mesh(&target.name, file, rest, &path));
                    }
                    if target_meshes.len() == files.len() && files.len() == meshes.len() {
                        loaded.insert(target.name.clone(), target_meshes);
                    }
                }
                MorphSource::Faps(values) => {
                    for (fap, value) in values {
                        let path = [Field("morph_targets"), Index(t), Field("source")];
                        if FapId::new(*fap).is_none_or(FapId::is_high_level) {
                            self.report(
                                &path,
                                format!(
                                    "morph target `{}`: expected FAP numbers 3 to 68, found {fap}",
                                    target.name
                                ),
                            );
                        } else if !value.is_finite() {
                            self.report(
                                &path,
                                format!("morph target `{}`: FAP {fap} is {value}", target.name),
                            );
                        }
                    }
                }
            }
        }
        loaded
    }

    /// Loads the mesh of a morph target and checks it against its rest mesh.
    fn morph_mesh(
        &mut self,
        target: &str,
        file: &str,
        rest: Option<&Mesh>,
        path: &[Step],
    ) -> Option<Mesh> {
        let resolved = self.file.resolve(file);
        if !resolved.is_file() {
            self.report(
                path,
                format!(
                    "morph target `{target}`: mesh file `{file}` not found (looked for {})",
                    resolved.display()
                ),
            );
            return None;
        }
        let is_obj = resolved
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("obj"));
        if !is_obj {
            self.report(path, format!("morph target `{target}`: mesh file `{file}` is not OBJ; only OBJ meshes are read"));
            return None;
        }
        match (load_obj(&resolved), rest) {
            (Err(e), _) => {
                self.report(path, format!("morph target `{target}`: {e}"));
                None
            }
            (Ok(obj), Some(rest)) if obj.mesh.positions.len() != rest.positions.len() => {
                let message = format!(
                    "morph target `{target}`: `{file}` has {} vertices, the rest mesh {}; a target needs the same vertices in the same order",
                    obj.mesh.positions.len(),
                    rest.positions.len()
                );
                self.report(path, message);
                None
            }
            (Ok(obj), _) => Some(obj.mesh),
        }
    }

    fn phoneme_maps(&mut self) {
        let targets: Vec<&str> = self
            .file
            .config
            .morph_targets
            .iter()
            .map(|t| t.name.as_str())
            .collect();
        for (m, map) in self.file.config.phoneme_maps.iter().enumerate() {
            for viseme in map.visemes.values() {
                if !targets.contains(&viseme.as_str()) {
                    let message = format!(
                        "phoneme map `{}`/`{}` names morph target `{viseme}`, which the config does not define",
                        map.language, map.phoneme_set
                    );
                    self.report(
                        &[Field("phoneme_maps"), Index(m), Field("visemes")],
                        message,
                    );
                }
            }
        }
    }
}
