//! How long a face takes per frame: what `xface bench` prints, on any face and FAP frames.

use std::time::Instant;

use xface_plugin_api::{FaceState, FapFrame};

use super::Face;
use super::original::OriginalEngine;

/// Percentiles of per-frame times, in microseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Percentiles {
    /// The median.
    pub median: f64,
    /// The 10th percentile.
    pub p10: f64,
    /// The 90th percentile.
    pub p90: f64,
}

impl Percentiles {
    /// Of samples (sorted here); zeros when there are none.
    fn of(samples: &mut [f64]) -> Percentiles {
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| {
            samples
                .get(((samples.len().saturating_sub(1)) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        Percentiles {
            median: at(0.5),
            p10: at(0.1),
            p90: at(0.9),
        }
    }
}

/// How a face's frame is laid out ([`Face::frame_layout`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FrameLayout {
    /// Entries of the fused weight matrix.
    pub fused_weights: usize,
    /// Vertices the product writes.
    pub rows: usize,
    /// (block, weight group) pairs the product streams, `lanes` weights each.
    pub lane_groups: usize,
    /// Rows per block.
    pub lanes: usize,
    /// Bytes the product reads per frame.
    pub product_bytes: usize,
    /// Triangles around moving vertices (the most a frame's normals redo).
    pub normal_triangles: usize,
    /// Vertices whose normal a frame can change.
    pub normal_vertices: usize,
}

/// The cost of a face's frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameCosts {
    /// Controls, deformers and rigid parts.
    pub deformation: Percentiles,
    /// The above, then the normals.
    pub whole: Percentiles,
    /// Normals: the whole frame's median less the deformation's.
    pub normals: f64,
    /// Per frame of a batch ([`Face::deform_frames`] over the whole file: world positions
    /// out, no normals).
    pub batch: Percentiles,
    /// Passes timed (one sample each: the pass's time over its frames).
    pub samples: usize,
    /// Triangles and vertex normals redone per frame, on average.
    pub normals_redone: (f64, f64),
    /// The original Xface engine's deformation of the same frames, rebuilt on this face's
    /// linear weights (eight slots a vertex, xface-reference §3.2–3.3) and timed in turn with
    /// the others: the reference the deformation is measured against.
    pub original: Percentiles,
    /// The original engine's weights given a slot, and those dropped for want of one.
    pub original_slots: (usize, usize),
}

/// Times `frames`, `passes` times over, after one untimed pass (so caches and the allocator
/// are warm). Each sample is one pass over every frame, timed by one pair of clock readings
/// and divided by the frame count: two readings cost tens of nanoseconds, a visible share of a
/// frame that costs a fraction of a microsecond. Deformation and whole frames are timed in
/// turn; the normals are the difference. A third pass in turn times the batch, a fourth the
/// original engine's loop.
pub fn time_frames(face: &Face, frames: &[FapFrame], passes: u32) -> FrameCosts {
    let mut pose = face.rest_pose();
    frames.iter().for_each(|f| face.deform(f, &mut pose));
    let per_frame =
        |elapsed: std::time::Duration| elapsed.as_secs_f64() * 1e6 / frames.len() as f64;
    let (mut deformation, mut whole, mut batch) = (Vec::new(), Vec::new(), Vec::new());
    let states: Vec<FaceState> = frames.iter().cloned().map(FaceState::from).collect();
    let mut out = vec![[0.0; 3]; states.len() * face.vertex_count()];
    let mut redone = (0usize, 0usize);
    let engine = OriginalEngine::new(face);
    let played: Vec<_> = frames.iter().map(|f| face.played(f).into_owned()).collect();
    let (mut original_pose, mut original) = (engine.rest_pose(), Vec::new());
    played
        .iter()
        .for_each(|f| engine.deform(f, &mut original_pose));
    for _ in 0..passes {
        let start = Instant::now();
        for frame in frames {
            face.deform_positions(frame, &mut pose);
        }
        deformation.push(per_frame(start.elapsed()));
        let start = Instant::now();
        for frame in frames {
            face.deform_positions(frame, &mut pose);
            let (triangles, vertices) = face.update_normals(&mut pose);
            redone = (redone.0 + triangles, redone.1 + vertices);
        }
        whole.push(per_frame(start.elapsed()));
        let start = Instant::now();
        // A frame a deformer fails on ends the batch early: that is timed too.
        let _ = face.deform_frames(&states, &mut pose, &mut out);
        batch.push(per_frame(start.elapsed()));
        let start = Instant::now();
        for frame in &played {
            engine.deform(frame, &mut original_pose);
        }
        original.push(per_frame(start.elapsed()));
    }
    let (deformation, whole) = (
        Percentiles::of(&mut deformation),
        Percentiles::of(&mut whole),
    );
    let count = (frames.len() * passes as usize).max(1) as f64;
    FrameCosts {
        deformation,
        whole,
        normals: whole.median - deformation.median,
        batch: Percentiles::of(&mut batch),
        samples: passes as usize,
        normals_redone: (redone.0 as f64 / count, redone.1 as f64 / count),
        original: Percentiles::of(&mut original),
        original_slots: engine.slots,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_spread() {
        let mut samples: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        let p = Percentiles::of(&mut samples);
        assert_eq!((p.p10, p.median, p.p90), (10.0, 50.0, 90.0));
        let none = Percentiles::of(&mut []);
        assert_eq!(none.median, 0.0);
    }
}
