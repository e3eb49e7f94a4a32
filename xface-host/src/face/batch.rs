//! Many frames at once: the positions of frames × vertices in one array, for callers that want
//! arrays (metrics over a take, the Python package) rather than a pose per frame. Positions
//! only: a batch skips the normals, most of a frame's cost.

use xface_plugin_api::{FapFrame, Vec3};

use super::{Face, Pose};

impl Face {
    /// The positions of each of `frames` (steps 1–3 of a frame, in the head's frame), one
    /// frame after another in `out`: frame `f`'s vertex `v` is `out[f · n + v]` for `n`
    /// vertices. `out` is cleared first; its capacity is kept, so a caller that goes through a
    /// take in chunks allocates once. `pose` carries the work from frame to frame.
    ///
    /// Stops at the first frame a deformer failed on and returns its index in `frames`, with
    /// the reasons in `pose.failures`; `out` then holds the frames before it.
    pub fn deform_frames(
        &self,
        frames: &[FapFrame],
        pose: &mut Pose,
        out: &mut Vec<Vec3>,
    ) -> Result<(), usize> {
        out.clear();
        out.reserve(frames.len() * self.vertex_count());
        for (f, frame) in frames.iter().enumerate() {
            self.deform_positions(frame, pose);
            if !pose.failures.is_empty() {
                return Err(f);
            }
            out.extend_from_slice(&pose.positions);
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use xface_plugin_api::FapId;

    use super::*;
    use crate::face::{LoadOptions, open_face};
    use crate::plugins::Registry;

    pub(crate) fn face() -> Face {
        open_face(None, &Registry::with_builtins(), &LoadOptions::default())
            .expect("the built-in face opens")
            .face
    }

    pub(crate) fn frames() -> Vec<FapFrame> {
        (0..12)
            .map(|i| {
                let mut frame = FapFrame::new();
                for fap in FapId::all().filter(|f| !f.is_high_level()) {
                    frame.set(
                        fap,
                        200.0 * (0.4 * i as f32 + f32::from(fap.number())).sin(),
                    );
                }
                frame
            })
            .collect()
    }

    #[test]
    fn a_batch_holds_each_frames_positions_in_order() {
        let face = face();
        let (n, frames) = (face.vertex_count(), frames());
        let mut out = Vec::new();
        let mut pose = face.rest_pose();
        assert_eq!(face.deform_frames(&frames, &mut pose, &mut out), Ok(()));
        assert_eq!(out.len(), frames.len() * n);
        let mut one = face.rest_pose();
        for (f, frame) in frames.iter().enumerate() {
            face.deform_positions(frame, &mut one);
            assert_eq!(&out[f * n..(f + 1) * n], &one.positions[..], "frame {f}");
        }
    }

    #[test]
    fn a_batch_stops_at_the_frame_a_deformer_failed_on() {
        let face = face();
        let mut frames = frames();
        frames[4].set(FapId::new(3).expect("open_jaw"), f32::INFINITY);
        let (mut out, mut pose) = (Vec::new(), face.rest_pose());
        assert_eq!(face.deform_frames(&frames, &mut pose, &mut out), Err(4));
        assert_eq!(out.len(), 4 * face.vertex_count());
        assert!(!pose.failures.is_empty());
    }
}
