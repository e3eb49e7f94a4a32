//! What the renderer draws, prepared on the CPU: render vertices (a face vertex with one
//! texture coordinate and colour; a face vertex whose corners differ in those is split), the
//! triangles as indices into them, the draws with their materials, and a camera that frames
//! the face.
//!
//! **Colour precedence** for a corner: a `map_Kd` texture (times `Kd` when given), else the
//! mesh's vertex colour, else the material's `Kd`, else the part role's default (skin, eyes,
//! teeth, tongue, hair, mouth). Colours are converted from sRGB to linear here; the render
//! target is sRGB.

use std::path::PathBuf;

use glam::{Mat4, Vec3};

use crate::config::PartRole;
use crate::face::{Face, Pose};

/// A corner's unchanging data.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct StaticVertex {
    /// Texture coordinates (0 without a texture).
    pub uv: [f32; 2],
    /// Linear base colour.
    pub color: [f32; 3],
}

/// A corner's per-frame data.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub(crate) struct DynamicVertex {
    /// Position in the head's frame.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
}

/// How a surface reflects light.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialDesc {
    /// Blinn-Phong specular strength.
    pub specular: f32,
    /// Blinn-Phong exponent, a whole number (the shader raises to it by squaring), at most
    /// [`MAX_SHININESS`].
    pub shininess: u32,
    /// How far light wraps past the terminator, reddened (0: not at all): light scattered
    /// under the skin, which softens its shading.
    pub scatter: f32,
    /// A diffuse texture, multiplied with the corner colours.
    pub texture: Option<PathBuf>,
}

/// Indices `first..first + count` drawn with material `material`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Draw {
    /// First index.
    pub first: u32,
    /// Number of indices (three per triangle).
    pub count: u32,
    /// Index into [`Scene::materials`].
    pub material: usize,
    /// Whether back faces may be culled: its part is wound consistently and faces outward
    /// ([`faces_outward`]), or the config says they are never seen and its triangles face
    /// outward ([`crate::config::PartConfig::one_sided`]).
    pub cull: bool,
}

/// The face prepared for drawing.
#[derive(Clone, Debug, Default)]
pub struct Scene {
    /// The face vertex of each render vertex.
    pub corners: Vec<u32>,
    /// Each render vertex's static data.
    pub statics: Vec<StaticVertex>,
    /// Three render vertices per triangle.
    pub indices: Vec<u32>,
    /// The draws, one per part surface.
    pub draws: Vec<Draw>,
    /// Materials used by the draws.
    pub materials: Vec<MaterialDesc>,
    /// Bounds of the face at rest (min, max).
    pub bounds: (Vec3, Vec3),
    /// What the default camera frames: the feature points at rest (brows to chin, ear to ear)
    /// with a margin, or the whole bounds for a face with few of them.
    pub framed: (Vec3, Vec3),
}

/// sRGB component to linear.
pub(crate) fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The largest [`MaterialDesc::shininess`]: the shader squares the highlight for each of its
/// eight bits.
pub const MAX_SHININESS: u32 = 255;

/// Default look of a part role: sRGB colour, specular strength, shininess, scatter.
fn role_look(role: PartRole, name: &str) -> ([f32; 3], f32, u32, f32) {
    match role {
        PartRole::Skin => ([0.87, 0.68, 0.57], 0.1, 16, 0.35),
        PartRole::LeftEye | PartRole::RightEye => ([0.95, 0.95, 0.93], 0.7, 90, 0.0),
        PartRole::UpperTeeth | PartRole::LowerTeeth => ([0.93, 0.90, 0.82], 0.4, 40, 0.2),
        PartRole::Tongue => ([0.76, 0.36, 0.38], 0.3, 30, 0.3),
        PartRole::Hair => ([0.22, 0.15, 0.10], 0.15, 12, 0.0),
        PartRole::Other if name.contains("mouth") => ([0.30, 0.08, 0.09], 0.05, 8, 0.0),
        PartRole::Other => ([0.70, 0.70, 0.70], 0.2, 20, 0.0),
    }
}

impl Scene {
    /// Prepares a face.
    pub fn new(face: &Face) -> Scene {
        let mut scene = Scene::default();
        let mut shared: std::collections::HashMap<(u32, [u32; 5]), u32> =
            std::collections::HashMap::new();
        for part_ref in &face.parts {
            let mesh = &face.meshes[part_ref.mesh];
            let Some(part) = mesh.part(&part_ref.name) else {
                continue;
            };
            let offset = face.mesh_range(part_ref.mesh).start as u32;
            let (role_color, specular, shininess, scatter) = role_look(part_ref.role, &part.name);
            let cull = if part_ref.one_sided {
                signed_volume(part, &mesh.positions) > 0.0
            } else {
                faces_outward(part, &mesh.positions)
            };
            let surfaces: Vec<(Option<usize>, usize, usize)> = if part.surfaces.is_empty() {
                vec![(None, 0, part.triangles.len())]
            } else {
                part.surfaces
                    .iter()
                    .map(|s| (s.material, s.first, s.count))
                    .collect()
            };
            for (material, first, count) in surfaces {
                let obj_material = material.and_then(|m| mesh.materials.get(m));
                let texture = obj_material.and_then(|m| m.diffuse_texture.clone());
                let kd = obj_material.and_then(|m| m.diffuse);
                let desc = MaterialDesc {
                    specular,
                    shininess,
                    scatter,
                    texture: texture.clone(),
                };
                let material = match scene.materials.iter().position(|m| *m == desc) {
                    Some(i) => i,
                    None => {
                        scene.materials.push(desc);
                        scene.materials.len() - 1
                    }
                };
                let start = scene.indices.len() as u32;
                for t in first..(first + count).min(part.triangles.len()) {
                    for (k, &local) in part.triangles[t].iter().enumerate() {
                        let mesh_vertex = part.vertices[local as usize] as usize;
                        let uv = part
                            .corner_uvs
                            .as_ref()
                            .and_then(|uvs| uvs.get(3 * t + k))
                            .copied()
                            .unwrap_or([0.0; 2]);
                        let vertex_color = mesh.colors.as_ref().and_then(|c| c.get(mesh_vertex));
                        let srgb = match (&texture, vertex_color, kd) {
                            (Some(_), _, Some(kd)) => kd,
                            (Some(_), _, None) => [1.0; 3],
                            (None, Some(&c), _) => c,
                            (None, None, Some(kd)) => kd,
                            (None, None, None) => role_color,
                        };
                        let vertex = StaticVertex {
                            uv,
                            color: srgb.map(srgb_to_linear),
                        };
                        let face_vertex = offset + mesh_vertex as u32;
                        let [u, v] = uv.map(f32::to_bits);
                        let [r, g, b] = vertex.color.map(f32::to_bits);
                        let index =
                            *shared
                                .entry((face_vertex, [u, v, r, g, b]))
                                .or_insert_with(|| {
                                    scene.corners.push(face_vertex);
                                    scene.statics.push(vertex);
                                    scene.statics.len() as u32 - 1
                                });
                        scene.indices.push(index);
                    }
                }
                let count = scene.indices.len() as u32 - start;
                if count > 0 {
                    scene.draws.push(Draw {
                        first: start,
                        count,
                        material,
                        cull,
                    });
                }
            }
        }
        scene.bounds = bounds(face.meshes.iter().flat_map(|m| m.positions.iter()));
        scene.framed = framed(face, scene.bounds);
        scene
    }

    /// Fills `out` (one entry per render vertex) from a pose, without allocating once sized.
    pub(crate) fn gather(&self, pose: &Pose, out: &mut Vec<DynamicVertex>) {
        out.resize(self.corners.len(), DynamicVertex::default());
        for (slot, &v) in out.iter_mut().zip(&self.corners) {
            slot.position = pose.positions[v as usize];
            slot.normal = pose.normals[v as usize];
        }
    }
}

/// The feature points' bounds, a fifth of their height added above and below (the brows and
/// the chin clear of the edges) and the whole face's depth; `whole` when there are fewer than
/// four points to go by.
fn framed(face: &Face, whole: (Vec3, Vec3)) -> (Vec3, Vec3) {
    let points: Vec<[f32; 3]> = face
        .regions
        .iter()
        .flat_map(|r| r.spec.points.iter().map(|p| p.position))
        .collect();
    if points.len() < 4 {
        return whole;
    }
    let (lo, hi) = bounds(points.iter());
    let pad = Vec3::new(0.0, 0.2 * (hi.y - lo.y), 0.0);
    let (lo, hi) = (lo - pad, hi + pad);
    (
        Vec3::new(lo.x, lo.y.max(whole.0.y), whole.0.z),
        Vec3::new(hi.x, hi.y.min(whole.1.y), whole.1.z),
    )
}

fn bounds<'a>(points: impl Iterator<Item = &'a [f32; 3]>) -> (Vec3, Vec3) {
    points.fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(Vec3::from(*p)), hi.max(Vec3::from(*p))),
    )
}

/// A perspective camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Where it is.
    pub eye: Vec3,
    /// What it looks at.
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// Looks at the face from the front (+z, the MPEG-4 face frame), its whole bounds in view
    /// with a margin, for an image of `aspect` = width / height.
    pub fn framing(bounds: (Vec3, Vec3), aspect: f32) -> Camera {
        let (lo, hi) = bounds;
        let centre = 0.5 * (lo + hi);
        let half = 0.5 * (hi - lo);
        let fov_y = 24f32.to_radians();
        let fit = half.y.max(half.x / aspect.max(1e-3)) * 1.04;
        let distance = fit / (0.5 * fov_y).tan() + half.z;
        Camera {
            eye: centre + Vec3::new(0.0, 0.0, distance),
            target: centre,
            fov_y,
        }
    }

    /// View and projection (wgpu's 0..1 depth), near and far planes around the face.
    pub fn view_projection(&self, aspect: f32, radius: f32) -> Mat4 {
        let distance = (self.eye - self.target).length();
        let near = (distance - 2.0 * radius).max(distance * 0.05);
        let far = distance + 2.0 * radius;
        let view = glam::camera::rh::view::look_at_mat4(self.eye, self.target, Vec3::Y);
        let projection =
            glam::camera::rh::proj::directx::perspective(self.fov_y, aspect, near, far);
        projection * view
    }
}

/// Whether `part` is a surface whose back faces are never seen from outside it: closed (every
/// edge between two of its triangles, vertices at one position taken as one), wound
/// consistently (each edge run once each way) and facing outward (a positive signed volume).
/// Anything else — an open flap such as an ear sheet, mixed or inward winding, as OBJ files from
/// anywhere may have — is drawn two-sided.
pub fn faces_outward(part: &crate::mesh::Part, positions: &[[f32; 3]]) -> bool {
    let at = |v: u32| Vec3::from(positions.get(v as usize).copied().unwrap_or_default());
    // Seams split vertices (one per UV); the surface is the same.
    let mut welded = std::collections::HashMap::new();
    let mut weld = |v: u32| {
        let key = at(v).to_array().map(f32::to_bits);
        let next = welded.len();
        *welded.entry(key).or_insert(next)
    };
    let corners: Vec<[usize; 3]> = part
        .triangles
        .iter()
        .map(|t| t.map(|local| weld(part.vertices[local as usize])))
        .collect();
    let mut edges = std::collections::HashSet::new();
    for t in &corners {
        for k in 0..3 {
            if !edges.insert((t[k], t[(k + 1) % 3])) {
                return false;
            }
        }
    }
    let closed = edges.iter().all(|&(a, b)| edges.contains(&(b, a)));
    closed && signed_volume(part, positions) > 0.0
}

/// Six times the signed volume `part`'s triangles enclose with the middle of its bounds:
/// positive when they face away from it (outward), open or not.
pub fn signed_volume(part: &crate::mesh::Part, positions: &[[f32; 3]]) -> f32 {
    let at = |v: u32| Vec3::from(positions.get(v as usize).copied().unwrap_or_default());
    let (low, high) = bounds(
        part.vertices
            .iter()
            .filter_map(|&v| positions.get(v as usize)),
    );
    let middle = (low + high) / 2.0;
    part.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|local| at(part.vertices[local as usize]) - middle);
            a.dot(b.cross(c))
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_camera_frames_the_bounds() {
        let bounds = (
            Vec3::new(-80.0, -120.0, -90.0),
            Vec3::new(80.0, 130.0, 110.0),
        );
        let camera = Camera::framing(bounds, 1.0);
        let view_projection = camera.view_projection(1.0, 160.0);
        for corner in [
            Vec3::new(-80.0, -120.0, 110.0),
            Vec3::new(80.0, 130.0, 110.0),
        ] {
            let clip = view_projection * corner.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            assert!(ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0, "{corner} -> {ndc}");
            assert!((0.0..1.0).contains(&ndc.z), "depth {}", ndc.z);
        }
        let top = view_projection * Vec3::new(0.0, 130.0, 10.0).extend(1.0);
        assert!(
            top.y / top.w > 0.8,
            "the face fills the frame: {}",
            top.y / top.w
        );
    }

    #[test]
    fn srgb_conversion_matches_the_standard() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_to_linear(0.5) - 0.214).abs() < 1e-3);
    }
}
