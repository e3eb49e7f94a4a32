//! Loading a face: check the config, resolve zones, bind each region's deformer, fuse the
//! linear ones.

use std::collections::BTreeMap;
use std::path::Path;

use xface_plugin_api::{ControlPoint, DeformerError, FapId, InfluenceSpec, Region, Vec3};

use super::controls::{Control, Ignored};
use super::rigid::{Eye, Head};
use super::{BoundRegion, Face, FusedWeights};
use crate::config::{
    ConfigError, ConfigFile, DeformerChoice, FaceCheck, MeshStatus, PartRole, Problem,
    RegionConfig, Step, check_face,
};
use crate::mesh::{Mesh, Part, same_part};
use crate::mpeg4::FeaturePointId;
use crate::plugins::Registry;

use Step::{Field, Index};

/// Where a region's deformer was chosen.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum ChoiceSource {
    /// [`LoadOptions::deformer`] (the command line).
    Options,
    /// One of the config's `presets`.
    Preset,
    /// The config's `every_region`.
    EveryRegion,
    /// The region itself.
    Region,
}

/// Choices made when loading, beyond the config.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Use this deformer for every region (e.g. `xface … --deformer rbf`), ahead of the
    /// config's `every_region` and each region's own.
    pub deformer: Option<DeformerChoice>,
    /// Use the config's preset of this name for every region (`--preset rbf`), ahead of
    /// `every_region` and each region's own.
    pub preset: Option<String>,
    /// Apply `deformer` or `preset` only to the regions of these names (the others keep the
    /// config's choice); `None` is every region.
    pub regions: Option<Vec<String>>,
}

/// Why a face did not load: its config could not be read, or it has problems (every one).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FaceLoadError {
    /// The config could not be read or parsed.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The config was read and has problems.
    #[error("{name} does not load ({} problem{}):\n{}", problems.len(), if problems.len() == 1 { "" } else { "s" }, indented(problems))]
    Problems {
        /// The config, as [`crate::config::config_name`] names it.
        name: String,
        /// Every problem.
        problems: Vec<Problem>,
    },
}

fn indented(problems: &[Problem]) -> String {
    let lines: Vec<String> = problems.iter().map(|p| format!("  {p}")).collect();
    lines.join("\n")
}

/// A face loaded from its config, with the config and what is worth a look.
pub struct LoadedFace {
    /// The config the face was loaded from.
    pub file: ConfigFile,
    /// The face.
    pub face: Face,
    /// Things the face ignores or that look wrong but do not stop it.
    pub warnings: Vec<Problem>,
}

/// Reads a config (the built-in head's when `config` is `None`) and loads its face, or fails
/// with every problem found.
pub fn open_face(
    config: Option<&Path>,
    registry: &Registry,
    options: &LoadOptions,
) -> Result<LoadedFace, FaceLoadError> {
    let file = ConfigFile::read_or_builtin(config)?;
    let (face, warnings) = load_checked(&file, config, registry, options)?;
    Ok(LoadedFace {
        file,
        face,
        warnings,
    })
}

/// Loads the face of a config read already (`config` names it in messages): the face and its
/// warnings, or every problem.
pub fn load_checked(
    file: &ConfigFile,
    config: Option<&Path>,
    registry: &Registry,
    options: &LoadOptions,
) -> Result<(Face, Vec<Problem>), FaceLoadError> {
    let (check, face) = load_face(file, registry, options);
    match face {
        Some(face) => Ok((face, check.warnings)),
        None => Err(FaceLoadError::Problems {
            name: crate::config::config_name(config),
            problems: check.problems,
        }),
    }
}

/// Checks a config and, when it has no problems, loads the face. The check's problems then
/// include those found while binding the deformers (unknown names, bad params, degenerate
/// zones), and its warnings what the face ignores.
pub fn load_face(
    file: &ConfigFile,
    registry: &Registry,
    options: &LoadOptions,
) -> (FaceCheck, Option<Face>) {
    let mut check = check_face(file);
    if let Some(problem) = missing_preset(file, options) {
        check.problems.push(problem);
    }
    check.problems.extend(unknown_regions(file, options));
    if !check.problems.is_empty() {
        return (check, None);
    }
    let mut builder = Builder {
        file,
        check: &check,
        registry,
        options,
        problems: Vec::new(),
        warnings: Vec::new(),
    };
    let face = builder.build();
    let (problems, warnings) = (builder.problems, builder.warnings);
    check.problems.extend(problems);
    check.warnings.extend(warnings);
    let face = if check.problems.is_empty() {
        face
    } else {
        None
    };
    (check, face)
}

/// Region names in [`LoadOptions::regions`] that the config does not have.
fn unknown_regions(file: &ConfigFile, options: &LoadOptions) -> Vec<Problem> {
    let names: Vec<&str> = file
        .config
        .regions
        .iter()
        .map(|r| r.name.as_str())
        .collect();
    let asked = options.regions.iter().flatten();
    asked
        .filter(|name| !names.contains(&name.as_str()))
        .map(|name| Problem {
            location: None,
            path: String::new(),
            message: format!(
                "--region: the config has no region `{name}`{}; its regions are: {}",
                crate::diag::nearest(name, &names)
                    .map(|n| format!(" (did you mean `{n}`?)"))
                    .unwrap_or_default(),
                names.join(", ")
            ),
        })
        .collect()
}

/// `--preset NAME` when the config has no preset of that name.
fn missing_preset(file: &ConfigFile, options: &LoadOptions) -> Option<Problem> {
    let name = options.preset.as_ref()?;
    let presets = &file.config.presets;
    if presets.contains_key(name) {
        return None;
    }
    let known = if presets.is_empty() {
        "it defines none".to_owned()
    } else {
        let names: Vec<&str> = presets.keys().map(String::as_str).collect();
        format!("its presets are: {}", names.join(", "))
    };
    Some(Problem {
        location: None,
        path: String::new(),
        message: format!("--preset: the config has no preset `{name}`; {known}"),
    })
}

struct Builder<'a> {
    file: &'a ConfigFile,
    check: &'a FaceCheck,
    registry: &'a Registry,
    options: &'a LoadOptions,
    problems: Vec<Problem>,
    warnings: Vec<Problem>,
}

/// A part of the loaded face: its mesh and where the mesh's vertices start.
#[derive(Clone, Copy)]
struct PartRef<'m> {
    mesh: &'m Mesh,
    mesh_index: usize,
    part: &'m Part,
    offset: usize,
    role: PartRole,
    one_sided: bool,
}

impl PartRef<'_> {
    fn face_vertex(&self, local: u32) -> u32 {
        (self.offset + self.part.vertices[local as usize] as usize) as u32
    }
}

impl<'a> Builder<'a> {
    fn build(&mut self) -> Option<Face> {
        let meshes: Vec<&Mesh> = self
            .check
            .meshes
            .iter()
            .filter_map(MeshStatus::mesh)
            .collect();
        let mut offsets = vec![0];
        for mesh in &meshes {
            offsets.push(offsets[offsets.len() - 1] + mesh.positions.len());
        }
        let parts = self.parts(&meshes, &offsets);
        let rest: Vec<Vec3> = meshes
            .iter()
            .flat_map(|m| m.positions.iter().copied())
            .collect();
        let triangles: Vec<[u32; 3]> = parts
            .iter()
            .flat_map(|p| p.part.triangles.iter().map(|t| t.map(|v| p.face_vertex(v))))
            .collect();

        let mut controls = Vec::new();
        let mut control_vertices = Vec::new();
        let mut regions = Vec::new();
        // Per control, the face vertices it moves and by how much.
        let mut columns: BTreeMap<u32, Vec<(u32, f32)>> = BTreeMap::new();
        let mut nonlinear = Vec::new();
        for (r, config) in self.file.config.regions.iter().enumerate() {
            let Some(part) = find(&parts, &config.part) else {
                continue;
            };
            let first_control = controls.len();
            let Some((region, bound)) =
                self.bind_region(r, config, part, &mut controls, &mut control_vertices)
            else {
                controls.truncate(first_control);
                control_vertices.truncate(first_control);
                continue;
            };
            let vertices: Vec<u32> = region
                .part_vertices
                .iter()
                .map(|&l| part.face_vertex(l))
                .collect();
            let weights = bound.linear_weights();
            if let Some(Err(reason)) = weights
                .as_ref()
                .map(|w| w.validate(vertices.len(), region.influences.len()))
            {
                let message = format!(
                    "region `{}` (deformer `{}`): its weights are malformed: {reason}",
                    config.name,
                    self.choice(config).0.name
                );
                self.problems
                    .push(self.file.problem(&[Field("regions"), Index(r)], message));
                controls.truncate(first_control);
                control_vertices.truncate(first_control);
                continue;
            }
            match weights {
                Some(weights) => {
                    for (row, &v) in vertices.iter().enumerate() {
                        for (c, w) in weights.row(row) {
                            columns
                                .entry(c + first_control as u32)
                                .or_default()
                                .push((v, w));
                        }
                    }
                }
                None => nonlinear.push(regions.len()),
            }
            // Uniform influences move their whole zone, under every deformer alike.
            let uniform_zones = region
                .influences
                .iter()
                .enumerate()
                .filter(|(_, i)| i.falloff == xface_plugin_api::Falloff::Uniform)
                .map(|(c, i)| (c, region.points[i.point as usize].zone.clone()))
                .collect();
            regions.push(BoundRegion {
                name: config.name.clone(),
                deformer: self.choice(config).0.name.clone(),
                vertices,
                controls: first_control..controls.len(),
                spec: region,
                uniform_zones,
                bound,
            });
        }
        let fused = FusedWeights::from_columns(controls.len(), &columns);
        let eyes = self.eyes(&parts);
        let head = self.head(&parts);
        let bending_regions: Vec<u32> = nonlinear
            .iter()
            .flat_map(|&r: &usize| regions[r].vertices.iter().copied())
            .collect();
        let morphs = super::MorphTargets::new(
            &self.file.config.morph_targets,
            &self.check.morph_meshes,
            &rest,
            &offsets,
        );
        let mut moving: Vec<u32> = fused.rows.clone();
        moving.extend(&bending_regions);
        moving.extend(eyes.iter().flat_map(|e| e.vertices.iter().copied()));
        moving.extend(morphs.vertices.iter().copied());
        moving.sort_unstable();
        moving.dedup();
        let product = fused.product(&rest);
        // What the product does not write goes back to rest before a frame adds to it: every
        // frame what the bending regions and the eyes move, after a morphed frame the morph
        // meshes' vertices too.
        let mut reset: Vec<u32> = bending_regions.clone();
        reset.extend(eyes.iter().flat_map(|e| e.vertices.iter().copied()));
        reset.sort_unstable();
        reset.dedup();
        reset.retain(|v| fused.rows.binary_search(v).is_err());
        let mut morph_reset = morphs.vertices.clone();
        morph_reset.sort_unstable();
        morph_reset
            .retain(|v| fused.rows.binary_search(v).is_err() && reset.binary_search(v).is_err());
        let motion = super::vertex_motion(
            &fused,
            &product,
            &bending_regions,
            &morphs.vertices,
            &eyes,
            rest.len(),
        );
        let normals =
            super::NormalUpdate::new(&triangles, &rest, &motion, product.set_count(), eyes.len());
        Some(Face {
            name: self.file.config.name.clone(),
            meshes: meshes.into_iter().cloned().collect(),
            mesh_files: self
                .check
                .meshes
                .iter()
                .map(|m| m.file_path().map(Path::to_path_buf))
                .collect(),
            parts: parts
                .iter()
                .map(|p| super::FacePart {
                    mesh: p.mesh_index,
                    name: p.part.name.clone(),
                    role: p.role,
                    one_sided: p.one_sided,
                })
                .collect(),
            regions,
            morphs,
            controls,
            control_vertices,
            feature_points: self.placed_feature_points(&parts),
            stable_points: self.stable_points(),
            fapu: self.check.fapu?,
            conventions: self.file.config.fap_conventions,
            millimetres_per_unit: self.file.config.millimetres_per_unit,
            fused,
            product,
            nonlinear,
            moving,
            reset,
            morph_reset,
            id: super::next_face_id(),
            eyes,
            head,
            rest,
            offsets,
            triangles,
            normals,
        })
    }

    /// Every part of every mesh with its role, in the check's order (meshes in config order,
    /// named parts first), so that everything summed over parts is summed in one order.
    fn parts<'m>(&self, meshes: &[&'m Mesh], offsets: &[usize]) -> Vec<PartRef<'m>> {
        let mut parts = Vec::new();
        for summary in &self.check.parts {
            let Some(mesh) = meshes.get(summary.mesh).copied() else {
                continue;
            };
            if let Some(part) = mesh.part(&summary.name) {
                parts.push(PartRef {
                    mesh,
                    mesh_index: summary.mesh,
                    part,
                    offset: offsets[summary.mesh],
                    role: summary.role,
                    one_sided: summary.one_sided,
                });
            }
        }
        parts
    }

    /// The deformer a region uses, and where that choice was made.
    fn choice(&self, config: &'a RegionConfig) -> (DeformerChoice, ChoiceSource) {
        let chosen = self
            .options
            .regions
            .as_ref()
            .is_none_or(|names| names.contains(&config.name));
        if let Some(choice) = self.options.deformer.as_ref().filter(|_| chosen) {
            return (choice.clone(), ChoiceSource::Options);
        }
        let preset = self.options.preset.as_ref().filter(|_| chosen);
        if let Some(choice) = preset.and_then(|name| self.file.config.presets.get(name)) {
            return (choice.clone(), ChoiceSource::Preset);
        }
        if let Some(choice) = &self.file.config.every_region {
            return (choice.clone(), ChoiceSource::EveryRegion);
        }
        let own = DeformerChoice {
            name: config.deformer.clone(),
            params: config.params.clone(),
        };
        (own, ChoiceSource::Region)
    }

    /// A problem with the deformer of region `r`, placed where its choice was made: the
    /// region, the config's `every_region`, or the command line (no place in the file).
    fn deformer_problem(
        &self,
        r: usize,
        source: ChoiceSource,
        in_params: Option<Option<(u32, u32)>>,
        message: String,
    ) -> Problem {
        let field = if in_params.is_some() {
            "params"
        } else {
            "name"
        };
        let path = match source {
            ChoiceSource::Options => {
                let flag = if in_params.is_some() {
                    "--params"
                } else {
                    "--deformer"
                };
                return Problem {
                    location: None,
                    path: String::new(),
                    message: format!("{flag}: {message}"),
                };
            }
            ChoiceSource::EveryRegion => vec![Field("every_region"), Field(field)],
            ChoiceSource::Preset => vec![Field("presets")],
            ChoiceSource::Region if in_params.is_some() => {
                vec![Field("regions"), Index(r), Field("params")]
            }
            ChoiceSource::Region => vec![Field("regions"), Index(r), Field("deformer")],
        };
        self.file
            .problem_within(&path, in_params.flatten(), message)
    }

    fn feature_point_vertex(&self, point: FeaturePointId, part: &str) -> Option<u32> {
        self.file
            .config
            .feature_points
            .iter()
            .find(|f| {
                same_part(&f.part, part) && f.point.parse::<FeaturePointId>().ok() == Some(point)
            })
            .map(|f| f.vertex)
    }

    /// Resolves a region's zones into a [`Region`] and binds its deformer.
    fn bind_region(
        &mut self,
        r: usize,
        config: &'a RegionConfig,
        part: PartRef<'_>,
        controls: &mut Vec<Control>,
        control_vertices: &mut Vec<u32>,
    ) -> Option<(Region, Box<dyn xface_plugin_api::BoundDeformer>)> {
        let mut zones: Vec<(ControlPoint, u32, Vec<u32>)> = Vec::new();
        for point in &config.points {
            let id: FeaturePointId = point.point.parse().ok()?;
            let centre = self.feature_point_vertex(id, &config.part)?;
            let zone = self
                .check
                .zone_vertices(&config.part, centre, &point.zone)?;
            let position = part.part.position(part.mesh, centre)?;
            zones.push((
                ControlPoint {
                    name: point.point.clone(),
                    position,
                    vertex: None,
                    zone: Vec::new(),
                },
                centre,
                zone,
            ));
        }
        let mut part_vertices: Vec<u32> = zones
            .iter()
            .flat_map(|(_, _, zone)| zone.iter().copied())
            .collect();
        part_vertices.sort_unstable();
        part_vertices.dedup();
        let region_index = |local: u32| part_vertices.binary_search(&local).ok().map(|i| i as u32);

        let mut region = Region {
            name: config.name.clone(),
            ..Region::default()
        };
        for (p, (mut point, centre, zone)) in zones.into_iter().enumerate() {
            point.vertex = region_index(centre);
            point.zone = zone.iter().filter_map(|&v| region_index(v)).collect();
            region.points.push(point);
            for (k, influence) in config.points[p].influences.iter().enumerate() {
                let fap = FapId::new(influence.fap)?;
                let fapu = self.check.fapu?;
                match Control::new(
                    fap,
                    influence.weight,
                    &fapu,
                    self.file.config.fap_conventions,
                ) {
                    Ok(control) => {
                        controls.push(control);
                        control_vertices.push(part.face_vertex(centre));
                        region.influences.push(InfluenceSpec {
                            point: p as u32,
                            falloff: influence.falloff,
                            weight: influence.weight,
                            fap: fap.number(),
                        });
                    }
                    Err(reason) => {
                        let why = match reason {
                            Ignored::Rotation => {
                                "it turns a rigid part (the eyes or the head), which no influence does under Mpeg4 conventions"
                            }
                            Ignored::Dilation => {
                                "pupil dilation moves no feature point under Mpeg4 conventions"
                            }
                            Ignored::HighLevel => "FAP 1 and FAP 2 drive morph targets",
                        };
                        let path = [
                            Field("regions"),
                            Index(r),
                            Field("points"),
                            Index(p),
                            Field("influences"),
                            Index(k),
                            Field("fap"),
                        ];
                        self.warnings.push(
                            self.file
                                .problem(&path, format!("{fap} influence ignored: {why}")),
                        );
                    }
                }
            }
        }
        region.vertices = part_vertices
            .iter()
            .filter_map(|&l| part.part.position(part.mesh, l))
            .collect();
        region.boundary = part
            .part
            .edges()
            .into_iter()
            .flat_map(|(a, b)| match (region_index(a), region_index(b)) {
                (Some(inside), None) | (None, Some(inside)) => Some(inside),
                _ => None,
            })
            .collect();
        region.boundary.sort_unstable();
        region.boundary.dedup();
        region.triangles = part
            .part
            .triangles
            .iter()
            .filter_map(|t| {
                Some([
                    region_index(t[0])?,
                    region_index(t[1])?,
                    region_index(t[2])?,
                ])
            })
            .collect();
        region.part_vertices = part_vertices;

        let (choice, source) = self.choice(config);
        let entry = match self.registry.deformer(&choice.name) {
            Ok(entry) => entry,
            Err(e) => {
                let problem = self.deformer_problem(
                    r,
                    source,
                    None,
                    format!("region `{}`: {e}", config.name),
                );
                self.problems.push(problem);
                return None;
            }
        };
        let params = choice.params.as_ref().map(|p| p.get_ron());
        let bound = entry.deformer.bind(&region, params).and_then(|bound| {
            // Try it once, so a deformer that cannot run fails here rather than mid-playback.
            let mut out = vec![[0.0; 3]; region.vertices.len()];
            bound
                .apply(&vec![[0.0; 3]; region.influences.len()], &mut out)
                .map(|()| bound)
        });
        match bound {
            Ok(bound) => Some((region, bound)),
            Err(e) => {
                let message = format!("region `{}` (deformer `{}`): {e}", config.name, choice.name);
                let in_params = match &e {
                    DeformerError::Params(e) => Some(e.position),
                    _ => None,
                };
                self.problems
                    .push(self.deformer_problem(r, source, in_params, message));
                None
            }
        }
    }

    fn eyes(&mut self, parts: &[PartRef<'_>]) -> Vec<Eye> {
        let pivots = &self.file.config.pivots;
        let mut eyes = Vec::new();
        for &part in parts {
            let name = &part.part.name;
            let (pivot, yaw, pitch, field) = match part.role {
                PartRole::LeftEye => (pivots.left_eye, 23, 25, "left_eye"),
                PartRole::RightEye => (pivots.right_eye, 24, 26, "right_eye"),
                _ => continue,
            };
            let vertices: Vec<u32> = (0..part.part.vertices.len() as u32)
                .map(|l| part.face_vertex(l))
                .collect();
            let pivot = pivot.unwrap_or_else(|| {
                let message = format!("part `{name}` has no pivot in `pivots.{field}`: it turns about the centre of its vertices");
                self.warnings.push(self.file.problem(&[Field("pivots")], message));
                centroid(part)
            });
            let fap = |n| FapId::new(n).expect("eye FAPs are in range");
            eyes.push(Eye {
                vertices,
                pivot,
                yaw: fap(yaw),
                pitch: fap(pitch),
            });
        }
        eyes
    }

    /// The config's stable points; a name that is no placed feature point is a problem.
    fn stable_points(&mut self) -> Vec<FeaturePointId> {
        let mut points = Vec::new();
        for (i, name) in self.file.config.stable_points.iter().enumerate() {
            let placed = name.parse::<FeaturePointId>().ok().filter(|id| {
                self.file
                    .config
                    .feature_points
                    .iter()
                    .any(|f| f.point.parse::<FeaturePointId>().ok() == Some(*id))
            });
            match placed {
                Some(id) => points.push(id),
                None => {
                    let message =
                        format!("stable point `{name}` is not a feature point the config places");
                    let problem = self
                        .file
                        .problem(&[Field("stable_points"), Index(i)], message);
                    self.problems.push(problem);
                }
            }
        }
        points
    }

    fn placed_feature_points(&self, parts: &[PartRef<'_>]) -> Vec<(FeaturePointId, u32)> {
        self.file
            .config
            .feature_points
            .iter()
            .filter_map(|f| {
                let point = f.point.parse::<FeaturePointId>().ok()?;
                let part = find(parts, &f.part)?;
                ((f.vertex as usize) < part.part.vertices.len())
                    .then(|| (point, part.face_vertex(f.vertex)))
            })
            .collect()
    }

    fn head(&mut self, parts: &[PartRef<'_>]) -> Option<Head> {
        if let Some(pivot) = self.file.config.pivots.head {
            return Some(Head { pivot });
        }
        let spine: FeaturePointId = "7.1".parse().expect("7.1 is a feature point");
        let placed = self
            .file
            .config
            .feature_points
            .iter()
            .find(|f| f.point.parse::<FeaturePointId>().ok() == Some(spine));
        let pivot = placed.and_then(|f| {
            let part = find(parts, &f.part)?;
            part.part.position(part.mesh, f.vertex)
        });
        if pivot.is_none() {
            let message = "the head has no pivot (`pivots.head` or feature point 7.1): FAPs 48-50 will not turn it";
            self.warnings
                .push(self.file.problem(&[Field("pivots")], message));
        }
        pivot.map(|pivot| Head { pivot })
    }
}

fn find<'m>(parts: &[PartRef<'m>], name: &str) -> Option<PartRef<'m>> {
    parts.iter().find(|p| p.part.answers_to(name)).copied()
}

fn centroid(part: PartRef<'_>) -> Vec3 {
    let count = part.part.vertices.len().max(1) as f32;
    let mut sum = [0.0; 3];
    for &v in &part.part.vertices {
        let p = part.mesh.positions[v as usize];
        (0..3).for_each(|k| sum[k] += p[k]);
    }
    sum.map(|s| s / count)
}
