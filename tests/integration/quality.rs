//! Measures of how well a face moves: triangles that turn over, how far vertices go, whether
//! the lips pass through each other — over the frames of the six Xface FAP files.

use xface_host::face::{Face, Pose};
use xface_host::formats::fap::FapSequence;
use xface_plugin_api::Vec3;
use xface_tests::shared_file;

/// The shared FAP files (in `../shared/data/xface/faps`).
pub const FAP_FILES: [&str; 6] = [
    "anger.fap",
    "disgust.fap",
    "fear.fap",
    "happy-for.fap",
    "hate.fap",
    "joy.fap",
];

pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub fn length(a: Vec3) -> f32 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

fn dot(a: Vec3, b: Vec3) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Twice the area of triangle `t` of `positions`, along its normal.
pub fn triangle_normal(positions: &[Vec3], t: [u32; 3]) -> Vec3 {
    let [a, b, c] = t.map(|v| positions[v as usize]);
    let (u, w) = (sub(b, a), sub(c, a));
    [
        u[1] * w[2] - u[2] * w[1],
        u[2] * w[0] - u[0] * w[2],
        u[0] * w[1] - u[1] * w[0],
    ]
}

/// The triangles of part `part` of the face's first mesh whose normal in `pose` turned more
/// than 90° from rest, as face vertex indices.
pub fn flipped_triangles(face: &Face, part: usize, pose: &Pose) -> Vec<[u32; 3]> {
    let part = &face.meshes[0].parts[part];
    let rest = &face.meshes[0].positions;
    part.triangles
        .iter()
        .map(|t| t.map(|v| part.vertices[v as usize]))
        .filter(|&t| {
            dot(
                triangle_normal(rest, t),
                triangle_normal(&pose.positions, t),
            ) < 0.0
        })
        .collect()
}

/// Over every frame of the six files: the triangles of a part that ever turn over, the most
/// in one frame, the largest displacement of any vertex, and how far the lower lip rises
/// through the upper at worst.
pub struct Sweep {
    pub flipped: Vec<[u32; 3]>,
    pub worst_flipped: usize,
    pub largest_move: f32,
    pub lip_overlap: f32,
}

/// Plays the six files on `face`, measuring triangles of `part` and the vertical overlap of
/// each (upper lip, lower lip) vertex pair. `None` (with a printed notice) without `../shared`.
pub fn sweep(face: &Face, part: usize, lip_pairs: &[(u32, u32)]) -> Option<Sweep> {
    let rest = &face.meshes[0].positions;
    let mut result = Sweep {
        flipped: Vec::new(),
        worst_flipped: 0,
        largest_move: 0.0,
        lip_overlap: f32::NEG_INFINITY,
    };
    let mut pose = face.rest_pose();
    for name in FAP_FILES {
        let path = shared_file(&format!("data/xface/faps/{name}"))?;
        let sequence = FapSequence::read_file(&path).unwrap();
        for frame in &sequence.frames {
            face.deform_positions(frame, &mut pose);
            let flipped = flipped_triangles(face, part, &pose);
            result.worst_flipped = result.worst_flipped.max(flipped.len());
            for t in flipped {
                if !result.flipped.contains(&t) {
                    result.flipped.push(t);
                }
            }
            for (p, r) in pose.positions.iter().zip(rest) {
                result.largest_move = result.largest_move.max(length(sub(*p, *r)));
            }
            for &(upper, lower) in lip_pairs {
                let overlap = pose.positions[lower as usize][1] - pose.positions[upper as usize][1];
                result.lip_overlap = result.lip_overlap.max(overlap);
            }
        }
    }
    Some(result)
}
