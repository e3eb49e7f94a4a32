//! A face and its animation as glTF 2.0, for Blender, three.js and any glTF viewer.
//!
//! Every linear region moves its vertices by `Σ value(FAP) · field` ([`Face::unit_fields`]), so
//! a face's motion is a sum of morph targets: one per FAP and region (`open_jaw@jaw`), holding
//! the displacement for [`FAP_TARGET_UNITS`] (1000) units of the FAP, with the FAP values over
//! 1000 as the morph weights, sampled at the animation's frame rate. The eyeballs are nodes about their pivots and the head a node about
//! its pivot, each with a rotation channel. The mesh-defined morph targets (visemes from OBJ,
//! ARKit blendshapes) are morph targets of their own (`mesh:NAME`), for a user to animate.
//!
//! **Where exactness ends:** the exporter plays every frame through [`Face::deform_state`] and
//! compares with what the morph targets and nodes give; what differs — regions whose deformer
//! has no linear weights, mesh targets blended by the morph rule — is *baked*: a morph target
//! per frame that needs one (`baked@frame_K`), weighted 1 on its frame only. The summary says
//! what was baked; with `bake: false` that is an error instead.
//!
//! **Layout:** a node `head` (at the head's pivot, turning) holds `face` (back by the pivot),
//! which holds one node per group of parts: `skin` (every part but the eyes) and one per eye (at
//! its pivot, turning; its vertices relative to the pivot). Vertices are the renderer's
//! ([`crate::render::scene::Scene`]): a face vertex whose corners differ in texture coordinate
//! or colour is split, with the same motion. Colours are `COLOR_0` (linear), textures embedded.

mod buffer;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{Mat3, Quat};
use gltf_json as json;
use json::validation::Checked;
use json::{Index, Root};
use xface_plugin_api::{FaceState, Vec3};

use crate::animation::sampling::Progress;
use crate::face::rigid::Head;
use crate::face::{Face, UnitField};
use crate::play::playback::{FrameError, Playback, Step, play_state};
use crate::render::scene::Scene;
use buffer::Builder;

/// The vertex attribute that names each vertex's face vertex (its index in the face's meshes,
/// in order, as `xface deform` writes them).
pub(crate) const FACE_VERTEX: &str = "_XFACE_VERTEX";

/// How many units of its FAP a FAP morph target holds: the weight is the FAP's value over
/// this. Not one unit, as the glTF weights would then be the FAP values themselves (hundreds),
/// and Blender clamps a shape key's value to ±10.
pub const FAP_TARGET_UNITS: f32 = 1000.0;

/// Why a face could not be exported.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GltfError {
    /// The animation is not a sum of morph targets and baking was not allowed.
    #[error(
        "the animation is not a sum of morph targets: {what} move vertices by up to {largest} mesh units more than the targets do (frame {frame}); export without --no-bake to bake them as per-frame morph targets"
    )]
    NotLinear {
        /// What moves nonlinearly (regions, or the mesh targets).
        what: String,
        /// The largest difference.
        largest: f32,
        /// The frame it is in.
        frame: usize,
    },
    /// Baking would pass [`crate::limits::MAX_BAKED_DISPLACEMENTS`].
    #[error(
        "baking {what} passes {limit} vertex displacements at frame {frame} (limits::MAX_BAKED_DISPLACEMENTS): export a shorter animation (--duration) or lower --fps"
    )]
    TooMuchToBake {
        /// The frame where it passed the limit.
        frame: usize,
        /// What moves nonlinearly.
        what: String,
        /// The limit.
        limit: usize,
    },
    /// Baking would make more morph weights than [`crate::limits::MAX_BAKED_WEIGHTS`]: each
    /// baked frame is a target, weighted in every frame.
    #[error(
        "baking {baked} of {frames} frames makes {frames} × {baked} morph weights per mesh, over {limit} (limits::MAX_BAKED_WEIGHTS): export a shorter animation (--duration) or lower --fps"
    )]
    TooManyBakedFrames {
        /// Frames baked so far.
        baked: usize,
        /// Frames in all.
        frames: usize,
        /// The limit.
        limit: usize,
    },
    /// A face with no triangle: glTF has no empty mesh (an accessor counts at least one).
    #[error("the face has no triangles to export (its meshes have {vertices} vertices in all)")]
    NothingToExport {
        /// Vertices of all its meshes.
        vertices: usize,
    },
    /// A frame could not be played (a deformer failed).
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] xface_plugin_api::SourceError),
    /// A file could not be read or written.
    #[error("{}: {reason}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
}

/// What to export.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GltfOptions {
    /// Bake what is not a sum of morph targets (else it is an error).
    pub bake: bool,
}

impl Default for GltfOptions {
    fn default() -> Self {
        GltfOptions { bake: true }
    }
}

/// An animation to export: the states of its frames, at `fps`.
#[derive(Clone, Copy, Debug)]
pub struct Frames<'a> {
    /// One state per frame.
    pub states: &'a [FaceState],
    /// Frames per second.
    pub fps: f64,
}

/// What an export holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GltfSummary {
    /// Morph targets of FAP fields (`fap@region`).
    pub fap_targets: usize,
    /// Mesh-defined morph targets (`mesh:NAME`).
    pub mesh_targets: usize,
    /// Frames of animation (0 without one).
    pub frames: usize,
    /// Frames per second of the animation.
    pub fps: f64,
    /// What was baked, when something was.
    pub baked: Option<Baked>,
    /// Vertices written (after splitting by texture coordinate and colour).
    pub vertices: usize,
    /// The largest morph weight of a FAP target, in magnitude (Blender clamps at 10).
    pub largest_weight: f32,
}

/// What could not be played by morph targets and was baked.
#[derive(Clone, Debug, PartialEq)]
pub struct Baked {
    /// What moves nonlinearly: the regions without linear weights, or the mesh targets.
    pub what: String,
    /// Frames that got a morph target of their own.
    pub frames: usize,
    /// Vertices those targets move.
    pub vertices: usize,
}

/// A glTF document ready to write.
pub struct Gltf {
    root: Root,
    bin: Vec<u8>,
    /// What it holds.
    pub summary: GltfSummary,
}

/// A group of parts drawn as one glTF mesh: the skin and the other parts, or one eye.
struct Group {
    name: String,
    /// Render vertices (indices into the scene's corners) of the group, in order.
    corners: Vec<u32>,
    /// Its primitives: local indices and the scene material.
    primitives: Vec<(Vec<u32>, usize)>,
    /// The eye (index into `Face::eyes`) it turns with.
    eye: Option<usize>,
}

/// A morph target of a group: its index among all targets and (local vertex, displacement)
/// entries.
type Target = (usize, Vec<(u32, Vec3)>);

/// A morph target over face vertices, before it is split into groups.
struct FaceTarget {
    name: String,
    displacements: HashMap<u32, Vec3>,
}

/// Exports a playback's face with every frame of its animation, at its frame rate.
pub fn export_playback(
    playback: &mut Playback,
    options: GltfOptions,
    progress: &mut dyn Progress,
) -> Result<Gltf, GltfError> {
    let fps = playback.timing().fps();
    let states = playback.sampler_mut().states()?;
    let frames = Frames {
        states: &states,
        fps,
    };
    build(playback.face(), Some(frames), options, progress)
}

/// Exports a face, with its animation when given (each frame played once, with `progress`).
pub fn build(
    face: &Face,
    frames: Option<Frames<'_>>,
    options: GltfOptions,
    progress: &mut dyn Progress,
) -> Result<Gltf, GltfError> {
    let scene = Scene::new(face);
    if scene.indices.is_empty() || scene.corners.is_empty() {
        let vertices = face.meshes.iter().map(|m| m.positions.len()).sum();
        return Err(GltfError::NothingToExport { vertices });
    }
    let groups = groups(face, &scene);
    let fields = face.unit_fields();
    let mut targets: Vec<FaceTarget> = fields
        .iter()
        .map(|f| FaceTarget {
            name: field_name(f),
            displacements: f
                .displacements
                .iter()
                .map(|&(v, d)| (v, d.map(|c| c * FAP_TARGET_UNITS)))
                .collect(),
        })
        .collect();
    let mesh_targets = face.morphs.mesh_targets();
    targets.extend(mesh_targets.iter().map(|(name, deltas)| FaceTarget {
        name: format!("mesh:{name}"),
        displacements: deltas.iter().copied().collect(),
    }));
    let mut summary = GltfSummary {
        fap_targets: fields.len(),
        mesh_targets: mesh_targets.len(),
        ..GltfSummary::default()
    };
    let played = match frames {
        Some(frames) => {
            let played = play(
                face,
                &fields,
                frames,
                options,
                &mut targets,
                &mut summary,
                progress,
            );
            progress.finish();
            Some(played?)
        }
        None => None,
    };
    let mut builder = Builder::default();
    let materials = materials(&mut builder, &scene)?;
    let meshes: Vec<GroupNode> = groups
        .iter()
        .map(|group| group_node(&mut builder, face, &scene, group, &targets, &materials))
        .collect();
    summary.vertices = groups.iter().map(|g| g.corners.len()).sum();
    let nodes: Vec<Index<json::Node>> = meshes.iter().map(|m| m.node).collect();
    let pivot = face.head_pivot().unwrap_or([0.0; 3]);
    let face_node = builder.root.push(json::Node {
        name: Some("face".into()),
        translation: Some(pivot.map(|c| -c)),
        children: Some(nodes),
        ..Default::default()
    });
    let head = builder.root.push(json::Node {
        name: Some("head".into()),
        translation: Some(pivot),
        children: Some(vec![face_node]),
        ..Default::default()
    });
    let scene_index = builder.root.push(json::Scene {
        name: Some(face.name.clone()),
        nodes: vec![head],
        extensions: None,
        extras: Default::default(),
    });
    builder.root.scene = Some(scene_index);
    if let (Some(played), Some(frames)) = (played, frames) {
        animate(&mut builder, face, &meshes, head, &played, frames.fps);
    }
    builder.root.asset = json::Asset {
        generator: Some(format!("xface {}", env!("CARGO_PKG_VERSION"))),
        ..Default::default()
    };
    let length = builder.bin.len();
    builder.root.push(json::Buffer {
        byte_length: json::validation::USize64::from(length),
        name: None,
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    Ok(Gltf {
        root: builder.root,
        bin: builder.bin,
        summary,
    })
}

/// `open_jaw@jaw`: the FAP's name and the region.
fn field_name(field: &UnitField) -> String {
    format!(
        "{}@{}",
        crate::mpeg4::fap_info(field.fap).name,
        field.region
    )
}

/// The scene's draws grouped: those of an eye's vertices into its group, the rest into `skin`.
fn groups(face: &Face, scene: &Scene) -> Vec<Group> {
    let eye_of: HashMap<u32, usize> = face
        .eyes()
        .iter()
        .enumerate()
        .flat_map(|(i, eye)| eye.vertices.iter().map(move |&v| (v, i)))
        .collect();
    let mut groups: Vec<Group> = std::iter::once(None)
        .chain((0..face.eyes().len()).map(Some))
        .map(|eye| Group {
            name: eye.map_or_else(|| "skin".to_owned(), |i| format!("eye_{i}")),
            corners: Vec::new(),
            primitives: Vec::new(),
            eye,
        })
        .collect();
    let mut local: Vec<HashMap<u32, u32>> = vec![HashMap::new(); groups.len()];
    for draw in &scene.draws {
        let range = draw.first as usize..(draw.first + draw.count) as usize;
        // A draw's triangles go to the group of their first corner's vertex.
        let mut per_group: Vec<Vec<u32>> = vec![Vec::new(); groups.len()];
        for triangle in scene.indices[range].chunks_exact(3) {
            let vertex = scene.corners[triangle[0] as usize];
            let g = eye_of.get(&vertex).map_or(0, |i| i + 1);
            let group = &mut groups[g];
            for &c in triangle {
                let index = *local[g].entry(c).or_insert_with(|| {
                    group.corners.push(c);
                    group.corners.len() as u32 - 1
                });
                per_group[g].push(index);
            }
        }
        for (group, indices) in groups.iter_mut().zip(per_group) {
            if !indices.is_empty() {
                group.primitives.push((indices, draw.material));
            }
        }
    }
    groups.retain(|g| !g.primitives.is_empty());
    groups
}

/// Plays every frame: the weights of each target, and the per-frame targets of what the
/// targets do not give (added to `targets`, baked).
fn play(
    face: &Face,
    fields: &[UnitField],
    frames: Frames<'_>,
    options: GltfOptions,
    targets: &mut Vec<FaceTarget>,
    summary: &mut GltfSummary,
    progress: &mut dyn Progress,
) -> Result<Played, GltfError> {
    progress.start(u32::try_from(frames.states.len()).unwrap_or(u32::MAX));
    let rest = face.rest_positions();
    let size = face.size();
    let tolerance = 1e-6 * size;
    let mut pose = face.rest_pose();
    let mut weights = Vec::with_capacity(frames.states.len());
    let mut eye_turns = Vec::with_capacity(frames.states.len());
    let mut head_turns = Vec::with_capacity(frames.states.len());
    let mut baked: Vec<(usize, HashMap<u32, Vec3>)> = Vec::new();
    let mut largest = (0.0f32, 0usize);
    let mut baked_count = 0usize;
    for (frame, (k, state)) in (0..).zip(frames.states.iter().enumerate()) {
        // Positions only: the targets and the residual need no normals.
        play_state(face, state, &mut pose, frame, Step::Positions)?;
        let faps = face.played_faps(state);
        let values: Vec<f32> = fields.iter().map(|f| faps.value_or_zero(f.fap)).collect();
        let largest_value = values.iter().fold(0.0f32, |m, v| m.max(v.abs()));
        summary.largest_weight = summary.largest_weight.max(largest_value / FAP_TARGET_UNITS);
        let mut predicted = rest.to_vec();
        for (field, &value) in fields.iter().zip(&values) {
            if value != 0.0 {
                for &(v, d) in &field.displacements {
                    let p = &mut predicted[v as usize];
                    (0..3).for_each(|c| p[c] += value * d[c]);
                }
            }
        }
        let turns: Vec<Mat3> = face.eyes().iter().map(|eye| eye.rotation(&faps)).collect();
        let mut residual = HashMap::new();
        let eye_of = |v: u32| {
            face.eyes()
                .iter()
                .position(|e| e.vertices.binary_search(&v).is_ok())
        };
        for (v, (p, actual)) in predicted.iter().zip(&pose.positions).enumerate() {
            let v = v as u32;
            let mut difference = glam::Vec3::from(*actual) - glam::Vec3::from(*p);
            if let Some(i) = eye_of(v) {
                let pivot = glam::Vec3::from(face.eyes()[i].pivot);
                let turned = pivot + turns[i] * (glam::Vec3::from(*p) - pivot);
                difference = turns[i].transpose() * (glam::Vec3::from(*actual) - turned);
            }
            let length = difference.length();
            if length > tolerance {
                residual.insert(v, difference.to_array());
                if length > largest.0 {
                    largest = (length, k);
                }
            }
        }
        if !residual.is_empty() {
            baked_count += residual.len();
            if baked_count > crate::limits::MAX_BAKED_DISPLACEMENTS {
                return Err(GltfError::TooMuchToBake {
                    frame: k,
                    what: what_is_nonlinear(face),
                    limit: crate::limits::MAX_BAKED_DISPLACEMENTS,
                });
            }
            let (count, limit) = (frames.states.len(), crate::limits::MAX_BAKED_WEIGHTS);
            if (baked.len() + 1).saturating_mul(count) > limit {
                return Err(GltfError::TooManyBakedFrames {
                    baked: baked.len() + 1,
                    frames: count,
                    limit,
                });
            }
            baked.push((k, residual));
        }
        weights.push(values);
        progress.tick();
        eye_turns.push(turns);
        head_turns.push(Head::rotation(&faps));
    }
    let what = what_is_nonlinear(face);
    if !baked.is_empty() && !options.bake {
        return Err(GltfError::NotLinear {
            what,
            largest: largest.0,
            frame: largest.1,
        });
    }
    if !baked.is_empty() {
        let mut vertices: Vec<u32> = baked.iter().flat_map(|(_, r)| r.keys().copied()).collect();
        vertices.sort_unstable();
        vertices.dedup();
        summary.baked = Some(Baked {
            what,
            frames: baked.len(),
            vertices: vertices.len(),
        });
    }
    let fields_count = fields.len();
    let first_baked = targets.len();
    let baked_frames: Vec<usize> = baked.iter().map(|(k, _)| *k).collect();
    targets.extend(baked.into_iter().map(|(k, displacements)| FaceTarget {
        name: format!("baked@frame_{k}"),
        displacements,
    }));
    summary.frames = frames.states.len();
    summary.fps = frames.fps;
    Ok(Played {
        fields: fields_count,
        weights,
        eye_turns,
        head_turns,
        first_baked,
        baked_frames,
    })
}

/// A frame's weights and turns, and which targets are baked frames.
struct Played {
    /// How many targets are FAP fields (the first ones).
    fields: usize,
    /// Per frame, the value of each FAP field.
    weights: Vec<Vec<f32>>,
    /// Per frame, each eye's rotation.
    eye_turns: Vec<Vec<Mat3>>,
    /// Per frame, the head's rotation.
    head_turns: Vec<Mat3>,
    /// The index of the first baked target.
    first_baked: usize,
    /// The frame of each baked target.
    baked_frames: Vec<usize>,
}

impl Played {
    /// The weight of target `t` at frame `k`: its FAP's value over [`FAP_TARGET_UNITS`] for a
    /// field, 0 for a mesh
    /// target (left for the user to animate), 1 for the baked target of frame `k`.
    fn weight(&self, t: usize, k: usize) -> f32 {
        if t < self.fields {
            self.weights[k][t] / FAP_TARGET_UNITS
        } else if t < self.first_baked {
            0.0
        } else {
            f32::from(u8::from(self.baked_frames[t - self.first_baked] == k))
        }
    }
}

fn what_is_nonlinear(face: &Face) -> String {
    let regions = face.nonlinear_regions();
    if regions.is_empty() {
        "the mesh-defined morph targets, as the morph rule blends them,".to_owned()
    } else {
        format!(
            "regions {} (deformers without linear weights)",
            regions.join(", ")
        )
    }
}

/// One glTF material per scene material: base colour from the vertex colours (and texture),
/// no metal, a roughness from the renderer's shininess.
fn materials(
    builder: &mut Builder,
    scene: &Scene,
) -> Result<Vec<Index<json::Material>>, GltfError> {
    let mut out = Vec::new();
    for (i, material) in scene.materials.iter().enumerate() {
        let texture = match &material.texture {
            Some(path) => Some(texture(builder, path)?),
            None => None,
        };
        let roughness = (2.0 / (material.shininess as f32 + 2.0))
            .sqrt()
            .clamp(0.05, 1.0);
        out.push(builder.root.push(json::Material {
            name: Some(format!("material_{i}")),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_texture: texture.map(|index| json::texture::Info {
                    index,
                    tex_coord: 0,
                    extensions: None,
                    extras: Default::default(),
                }),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(roughness),
                ..Default::default()
            },
            double_sided: true,
            ..Default::default()
        }));
    }
    Ok(out)
}

/// An image file embedded as a texture (PNG or JPEG as it is; other formats as PNG).
fn texture(builder: &mut Builder, path: &Path) -> Result<Index<json::Texture>, GltfError> {
    let io = |reason: String| GltfError::Io {
        path: path.to_owned(),
        reason,
    };
    let bytes = crate::files::read_input(path).map_err(|e| io(e.to_string()))?;
    let (bytes, mime) = match image::guess_format(&bytes) {
        Ok(image::ImageFormat::Png) => (bytes, "image/png"),
        Ok(image::ImageFormat::Jpeg) => (bytes, "image/jpeg"),
        _ => {
            let decoded = image::load_from_memory(&bytes).map_err(|e| io(e.to_string()))?;
            let mut png = Vec::new();
            decoded
                .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
                .map_err(|e| io(e.to_string()))?;
            (png, "image/png")
        }
    };
    let view = builder.view(&bytes, None);
    let image = builder.root.push(json::Image {
        buffer_view: Some(view),
        mime_type: Some(json::image::MimeType(mime.to_owned())),
        name: path.file_name().map(|n| n.to_string_lossy().into_owned()),
        uri: None,
        extensions: None,
        extras: Default::default(),
    });
    Ok(builder.root.push(json::Texture {
        name: None,
        sampler: None,
        source: image,
        extensions: None,
        extras: Default::default(),
    }))
}

/// A group's node, with the targets (indices into all targets) its mesh has, in order.
struct GroupNode {
    node: Index<json::Node>,
    eye: Option<usize>,
    targets: Vec<usize>,
}

/// A group's mesh and node: rest positions (relative to its eye's pivot), normals, colours,
/// texture coordinates, its morph targets (those that move it), its primitives.
fn group_node(
    builder: &mut Builder,
    face: &Face,
    scene: &Scene,
    group: &Group,
    targets: &[FaceTarget],
    materials: &[Index<json::Material>],
) -> GroupNode {
    let pivot = group.eye.map_or([0.0; 3], |i| face.eyes()[i].pivot);
    let rest = face.rest_positions();
    let normals = face.rest_pose().normals;
    let face_vertex = |c: u32| scene.corners[c as usize] as usize;
    let positions: Vec<Vec3> = group
        .corners
        .iter()
        .map(|&c| {
            let p = rest[face_vertex(c)];
            [p[0] - pivot[0], p[1] - pivot[1], p[2] - pivot[2]]
        })
        .collect();
    let normals: Vec<Vec3> = group
        .corners
        .iter()
        .map(|&c| normals[face_vertex(c)])
        .collect();
    let colors: Vec<Vec3> = group
        .corners
        .iter()
        .map(|&c| scene.statics[c as usize].color)
        .collect();
    let uvs: Vec<[f32; 2]> = group
        .corners
        .iter()
        .map(|&c| scene.statics[c as usize].uv)
        .collect();
    let array = Some(json::buffer::Target::ArrayBuffer);
    let mut attributes = std::collections::BTreeMap::new();
    attributes.insert(
        Checked::Valid(json::mesh::Semantic::Positions),
        builder.vec3s(&positions, array),
    );
    attributes.insert(
        Checked::Valid(json::mesh::Semantic::Normals),
        builder.vec3s(&normals, array),
    );
    attributes.insert(
        Checked::Valid(json::mesh::Semantic::Colors(0)),
        builder.vec3s(&colors, array),
    );
    if scene.materials.iter().any(|m| m.texture.is_some()) {
        attributes.insert(
            Checked::Valid(json::mesh::Semantic::TexCoords(0)),
            builder.vec2s(&uvs),
        );
    }
    // Which face vertex each vertex is (the vertex of `xface deform`'s OBJ), exact as a float.
    let face_vertices: Vec<f32> = group
        .corners
        .iter()
        .map(|&c| face_vertex(c) as f32)
        .collect();
    attributes.insert(
        Checked::Valid(json::mesh::Semantic::Extras(FACE_VERTEX[1..].to_owned())),
        builder.scalars(&face_vertices, false, array),
    );

    let moved = group_targets(group, scene, targets);
    let morph_targets: Vec<json::mesh::MorphTarget> = moved
        .iter()
        .map(|(_, entries)| json::mesh::MorphTarget {
            positions: Some(builder.sparse_vec3s(positions.len(), entries)),
            normals: None,
            tangents: None,
        })
        .collect();
    let names: Vec<&str> = moved
        .iter()
        .map(|&(t, _)| targets[t].name.as_str())
        .collect();
    let primitives = group
        .primitives
        .iter()
        .map(|(indices, material)| json::mesh::Primitive {
            attributes: attributes.clone(),
            extensions: None,
            extras: Default::default(),
            indices: Some(builder.indices(indices)),
            material: materials.get(*material).copied(),
            mode: Checked::Valid(json::mesh::Mode::Triangles),
            targets: (!morph_targets.is_empty()).then(|| morph_targets.clone()),
        })
        .collect();
    let mesh = builder.root.push(json::Mesh {
        extensions: None,
        extras: target_names(&names),
        name: Some(group.name.clone()),
        primitives,
        weights: (!names.is_empty()).then(|| vec![0.0; names.len()]),
    });
    let node = builder.root.push(json::Node {
        name: Some(group.name.clone()),
        mesh: Some(mesh),
        translation: group.eye.map(|_| pivot),
        ..Default::default()
    });
    GroupNode {
        node,
        eye: group.eye,
        targets: moved.into_iter().map(|(t, _)| t).collect(),
    }
}

/// The targets that move a group, on its local vertices: (index in `targets`, entries), in
/// `targets`' order.
fn group_targets(group: &Group, scene: &Scene, targets: &[FaceTarget]) -> Vec<Target> {
    targets
        .iter()
        .enumerate()
        .filter_map(|(t, target)| {
            let entries: Vec<(u32, Vec3)> = group
                .corners
                .iter()
                .enumerate()
                .filter_map(|(local, &c)| {
                    let d = target.displacements.get(&scene.corners[c as usize])?;
                    Some((local as u32, *d))
                })
                .collect();
            (!entries.is_empty()).then_some((t, entries))
        })
        .collect()
}

/// `extras: {"targetNames": [...]}`, the names Blender and three.js give morph targets.
fn target_names(names: &[&str]) -> json::Extras {
    if names.is_empty() {
        return Default::default();
    }
    let text = serde_json::json!({ "targetNames": names }).to_string();
    serde_json::value::RawValue::from_string(text).ok()
}

/// The animation: each mesh node's morph weights, each eye's and the head's rotation.
fn animate(
    builder: &mut Builder,
    face: &Face,
    meshes: &[GroupNode],
    head: Index<json::Node>,
    played: &Played,
    fps: f64,
) {
    let times: Vec<f32> = (0..played.weights.len())
        .map(|k| (k as f64 / fps) as f32)
        .collect();
    let input = builder.scalars(&times, true, None);
    let mut animation = Channels::new(input);
    for mesh in meshes {
        if !mesh.targets.is_empty() {
            let weights: Vec<f32> = (0..played.weights.len())
                .flat_map(|k| mesh.targets.iter().map(move |&t| played.weight(t, k)))
                .collect();
            let output = builder.scalars(&weights, false, None);
            animation.add(
                mesh.node,
                json::animation::Property::MorphTargetWeights,
                output,
            );
        }
        if let Some(i) = mesh.eye {
            let turns: Vec<[f32; 4]> = played.eye_turns.iter().map(|t| quaternion(t[i])).collect();
            let output = builder.vec4s(&turns);
            animation.add(mesh.node, json::animation::Property::Rotation, output);
        }
    }
    if face.head_pivot().is_some() {
        let turns: Vec<[f32; 4]> = played.head_turns.iter().map(|&t| quaternion(t)).collect();
        let output = builder.vec4s(&turns);
        animation.add(head, json::animation::Property::Rotation, output);
    }
    builder.root.push(json::Animation {
        extensions: None,
        extras: Default::default(),
        channels: animation.channels,
        name: Some("animation".into()),
        samplers: animation.samplers,
    });
}

/// An animation's channels, each with its own sampler over the shared frame times.
struct Channels {
    input: Index<json::Accessor>,
    channels: Vec<json::animation::Channel>,
    samplers: Vec<json::animation::Sampler>,
}

impl Channels {
    fn new(input: Index<json::Accessor>) -> Channels {
        Channels {
            input,
            channels: Vec::new(),
            samplers: Vec::new(),
        }
    }

    fn add(
        &mut self,
        node: Index<json::Node>,
        path: json::animation::Property,
        output: Index<json::Accessor>,
    ) {
        self.samplers.push(json::animation::Sampler {
            input: self.input,
            interpolation: Checked::Valid(json::animation::Interpolation::Linear),
            output,
            extensions: None,
            extras: Default::default(),
        });
        self.channels.push(json::animation::Channel {
            sampler: Index::new(self.samplers.len() as u32 - 1),
            target: json::animation::Target {
                node,
                path: Checked::Valid(path),
                extensions: None,
                extras: Default::default(),
            },
            extensions: None,
            extras: Default::default(),
        });
    }
}

/// A rotation as glTF writes it: a unit quaternion, x, y, z, w.
fn quaternion(rotation: Mat3) -> [f32; 4] {
    Quat::from_mat3(&rotation).normalize().to_array()
}

impl Gltf {
    /// Writes the document: `.glb` as one binary file, anything else (`.gltf`) as JSON with
    /// its buffer beside it (`NAME.bin`). An existing file is replaced only when `replace`.
    /// Returns the files written.
    pub fn write(&self, path: &Path, replace: bool) -> Result<Vec<PathBuf>, GltfError> {
        let io = |path: &Path, reason: String| GltfError::Io {
            path: path.to_owned(),
            reason,
        };
        let binary = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"));
        if binary {
            let json = json::serialize::to_vec(&self.root).map_err(|e| io(path, e.to_string()))?;
            crate::files::write_atomic(path, &buffer::glb(&json, &self.bin), replace)
                .map_err(|e| io(path, e.to_string()))?;
            return Ok(vec![path.to_owned()]);
        }
        let bin_path = path.with_extension("bin");
        let mut root = self.root.clone();
        let uri = bin_path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned());
        if let Some(buffer) = root.buffers.first_mut() {
            buffer.uri = uri;
        }
        for file in [path, &bin_path] {
            crate::files::refuse_existing(file, replace).map_err(|e| io(file, e.to_string()))?;
        }
        let json = json::serialize::to_vec_pretty(&root).map_err(|e| io(path, e.to_string()))?;
        crate::files::write_atomic(&bin_path, &self.bin, replace)
            .map_err(|e| io(&bin_path, e.to_string()))?;
        crate::files::write_atomic(path, &json, replace).map_err(|e| io(path, e.to_string()))?;
        Ok(vec![path.to_owned(), bin_path])
    }

    /// The document's JSON.
    pub fn root(&self) -> &Root {
        &self.root
    }
}
