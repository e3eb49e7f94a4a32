//! The original Xface engine's per-frame deformation (xface-reference §3.2–3.3), rebuilt on a
//! face's linear weights: what `xface bench` times the frame against, in the same run on the
//! same core, so that the ratio does not drift with the machine's clock.
//!
//! As in Xface's `DeformableGeometry`, every vertex has eight `(weight, FAP)` slots, filled in
//! order into the first slot whose weight is zero (a vertex with eight drops the rest). A frame
//! copies the FAP values, then sets every vertex to its rest position plus
//! `direction[f] · (F[f] · w)` over its slots whose FAP is set and non-zero. The FAPU, the
//! influence weight and the falloff are folded into `w` (Xface scales `F` instead: the same
//! operations a slot).

use xface_plugin_api::{FapFrame, FapId, Vec3};
use xface_raised_cosine::XFACE_SLOTS;

use super::Face;

/// Slots per vertex (Xface's `MAXWEIGHT`).
const SLOTS: usize = XFACE_SLOTS as usize;

/// FAP-indexed tables hold 256 entries, so that a `u8` FAP number needs no bounds check, as
/// the original's C++ has none.
const TABLE: usize = 256;

/// A face's weights laid out as the original engine keeps them (module docs).
pub(super) struct OriginalEngine {
    rest: Vec<Vec3>,
    weights: Vec<[f32; SLOTS]>,
    faps: Vec<[u8; SLOTS]>,
    directions: Box<[Vec3; TABLE]>,
    /// Weights given a slot, and weights dropped for want of one.
    pub(super) slots: (usize, usize),
}

/// What a frame of the original engine writes into.
pub(super) struct OriginalPose {
    values: Box<[f32; TABLE]>,
    pub(super) positions: Vec<Vec3>,
}

impl OriginalEngine {
    /// The face's linear weights, one slot per (vertex, control) weight, in the fused
    /// product's group order.
    pub(super) fn new(face: &Face) -> OriginalEngine {
        let vertices = face.rest.len();
        let mut engine = OriginalEngine {
            rest: face.rest.clone(),
            weights: vec![[0.0; SLOTS]; vertices],
            faps: vec![[0; SLOTS]; vertices],
            directions: Box::new([[0.0; 3]; TABLE]),
            slots: (0, 0),
        };
        let w = &face.fused;
        for group in &w.groups {
            for &(row, weight) in &w.entries[group.entries.clone()] {
                for &c in &w.members[group.members.clone()] {
                    let control = &face.controls[c as usize];
                    let fap = control.fap.number();
                    engine.directions[usize::from(fap)] = control.direction;
                    engine.add(row as usize, fap, weight * control.scale);
                }
            }
        }
        engine
    }

    /// Xface's `addInfluence` for one vertex: the first slot whose weight is zero.
    fn add(&mut self, vertex: usize, fap: u8, weight: f32) {
        match self.weights[vertex].iter().position(|&w| w == 0.0) {
            Some(slot) => {
                self.weights[vertex][slot] = weight;
                self.faps[vertex][slot] = fap;
                self.slots.0 += 1;
            }
            None => self.slots.1 += 1,
        }
    }

    /// A pose at rest.
    pub(super) fn rest_pose(&self) -> OriginalPose {
        OriginalPose {
            values: Box::new([0.0; TABLE]),
            positions: self.rest.clone(),
        }
    }

    /// One frame (`frame` as the face plays it).
    pub(super) fn deform(&self, frame: &FapFrame, pose: &mut OriginalPose) {
        for fap in FapId::all() {
            pose.values[usize::from(fap.number())] = frame.value_or_zero(fap);
        }
        let vertices = self.rest.iter().zip(&self.weights).zip(&self.faps);
        for (((rest, weights), faps), out) in vertices.zip(&mut pose.positions) {
            *out = *rest;
            for (&fap, &weight) in faps.iter().zip(weights) {
                if fap == 0 {
                    continue;
                }
                let value = pose.values[usize::from(fap)];
                if value != 0.0 {
                    let direction = self.directions[usize::from(fap)];
                    let amount = value * weight;
                    (0..3).for_each(|k| out[k] += direction[k] * amount);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::face::test_frame as frame;
    use crate::face::{LoadOptions, open_face};
    use crate::plugins::Registry;

    /// On every vertex the product writes that lost no weight for want of a slot, the
    /// original's loop and the fused product agree to f32 rounding (the built-in face's eyes
    /// and morph targets are not in the original's loop, and this frame moves neither).
    #[test]
    fn the_original_loop_moves_the_product_rows_as_the_face_does() {
        let face = open_face(None, &Registry::with_builtins(), &LoadOptions::default())
            .unwrap()
            .face;
        let engine = OriginalEngine::new(&face);
        let frame = frame(&[(3, 400.0), (4, -120.0), (6, 90.0), (12, 80.0), (33, 150.0)]);
        let played = face.played(&frame);
        let mut pose = face.rest_pose();
        face.deform_played(&played, &mut pose);
        let mut original = engine.rest_pose();
        engine.deform(&played, &mut original);
        let size = face
            .rest
            .iter()
            .flatten()
            .fold(0.0f32, |m, c| m.max(c.abs()));
        // The weights each vertex asks a slot for: those with more than eight lose some.
        let mut wanted = vec![0usize; face.rest.len()];
        for group in &face.fused.groups {
            for &(row, _) in &face.fused.entries[group.entries.clone()] {
                wanted[row as usize] += group.members.len();
            }
        }
        let (mut moved, mut worst) = (0, 0.0f32);
        let kept = face
            .product
            .rows()
            .iter()
            .filter(|&&v| wanted[v as usize] <= SLOTS);
        for &v in kept {
            let (ours, theirs) = (pose.positions[v as usize], original.positions[v as usize]);
            worst = (0..3).fold(worst, |m, k| m.max((ours[k] - theirs[k]).abs()));
            moved += usize::from(ours != face.rest[v as usize]);
        }
        let over: usize = wanted.iter().map(|&n| n.saturating_sub(SLOTS)).sum();
        assert_eq!(engine.slots.1, over, "weights past eight slots are dropped");
        assert!(moved > 100, "the frame moves {moved} rows");
        assert!(
            worst <= 1e-6 * size,
            "{worst} against a face of size {size}"
        );
    }

    #[test]
    fn a_ninth_weight_finds_no_slot() {
        let face = open_face(None, &Registry::with_builtins(), &LoadOptions::default())
            .unwrap()
            .face;
        let mut engine = OriginalEngine::new(&face);
        let (kept, dropped) = engine.slots;
        for fap in 1..=9 {
            engine.add(0, fap, 0.5);
        }
        let vertex_slots = engine.faps[0].iter().filter(|&&f| f != 0).count();
        assert_eq!(vertex_slots, SLOTS);
        assert_eq!(engine.slots.0 + engine.slots.1, kept + dropped + 9);
        assert!(engine.slots.1 > dropped, "{:?}", engine.slots);
    }
}
