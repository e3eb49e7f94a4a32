//! Many frames at once: the positions of frames × vertices in one array, for callers that want
//! arrays (metrics over a take, the Python package) rather than a pose per frame. Positions
//! only: a batch skips the normals, most of a frame's cost.

use xface_plugin_api::{FaceState, Vec3};

use super::playback::{FrameError, Step, play_state};
use crate::face::{Face, Pose};

impl Face {
    /// The positions of each of `states` (steps 1–3 of a frame, with the head's turn applied:
    /// where each vertex is in the scene, as an OBJ export writes it), one frame after another
    /// in `out`: frame `f`'s vertex `v` is `out[f · n + v]` for `n` vertices. `out` holds
    /// exactly `states.len() · n` positions (it panics otherwise), so a caller can hand it any
    /// memory, a numpy array's included; `pose` carries the work from frame to frame.
    ///
    /// Stops at the first frame a deformer failed on (its index in `states` and the region
    /// are in the error, every reason in `pose.failures`); `out` then holds the frames before
    /// it.
    pub fn deform_frames(
        &self,
        states: &[FaceState],
        pose: &mut Pose,
        out: &mut [Vec3],
    ) -> Result<(), FrameError> {
        let n = self.vertex_count();
        assert_eq!(
            out.len(),
            states.len() * n,
            "a batch holds frames × vertices"
        );
        for (frame, (state, slot)) in (0..).zip(states.iter().zip(out.chunks_exact_mut(n.max(1)))) {
            play_state(self, state, pose, frame, Step::Positions)?;
            self.write_world_positions(pose, slot);
        }
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use xface_plugin_api::{Expression, FapId, Viseme};

    use super::*;
    use crate::face::{LoadOptions, open_face};
    use crate::plugins::Registry;

    pub(crate) fn face() -> Face {
        open_face(None, &Registry::with_builtins(), &LoadOptions::default())
            .expect("the built-in face opens")
            .face
    }

    /// Every low-level FAP moving (the head's turn included), and a viseme and an
    /// expression in every third frame (morph targets).
    pub(crate) fn frames() -> Vec<FaceState> {
        (0..12)
            .map(|i| {
                let mut state = FaceState::new();
                for fap in FapId::all().filter(|f| !f.is_high_level()) {
                    state.faps.set(
                        fap,
                        200.0 * (0.4 * i as f32 + f32::from(fap.number())).sin(),
                    );
                }
                if i % 3 == 0 {
                    state.faps.set_viseme(Some(Viseme {
                        select1: 10,
                        select2: 4,
                        blend: 40,
                        define: false,
                    }));
                    state.faps.set_expression(Some(Expression {
                        select1: 1,
                        intensity1: 50,
                        ..Expression::default()
                    }));
                }
                state
            })
            .collect()
    }

    #[test]
    fn a_batch_holds_each_frames_world_positions_in_order() {
        let face = face();
        let (n, frames) = (face.vertex_count(), frames());
        let mut out = vec![[0.0; 3]; frames.len() * n];
        let mut pose = face.rest_pose();
        face.deform_frames(&frames, &mut pose, &mut out)
            .expect("every frame plays");
        let mut one = face.rest_pose();
        for (f, state) in frames.iter().enumerate() {
            face.deform_state(state, &mut one);
            assert!(one.head.is_some(), "the head turns");
            assert_eq!(
                &out[f * n..(f + 1) * n],
                &face.world_positions(&one)[..],
                "frame {f}"
            );
        }
        let (rest, viseme) = (face.rest_positions(), &out[..n]);
        let moved = |a: &[Vec3], b: &[Vec3]| a.iter().zip(b).filter(|(p, q)| p != q).count();
        let mut without = frames[0].clone();
        without.faps.set_viseme(None);
        without.faps.set_expression(None);
        face.deform_state(&without, &mut one);
        assert!(
            moved(viseme, &face.world_positions(&one)) > 100,
            "the viseme plays"
        );
        assert!(moved(viseme, rest) > 1000);
    }

    #[test]
    fn a_batch_stops_at_the_frame_a_deformer_failed_on() {
        let face = face();
        let mut frames = frames();
        frames[4]
            .faps
            .set(FapId::new(3).expect("open_jaw"), f32::INFINITY);
        let mut out = vec![[f32::NAN; 3]; frames.len() * face.vertex_count()];
        let mut pose = face.rest_pose();
        let error = face
            .deform_frames(&frames, &mut pose, &mut out)
            .unwrap_err();
        assert!(
            matches!(error, FrameError::Deformer { frame: 4, .. }),
            "{error}"
        );
        let written = 4 * face.vertex_count();
        assert!(out[..written].iter().flatten().all(|c| c.is_finite()));
        assert!(out[written..].iter().flatten().all(|c| c.is_nan()));
        assert!(!pose.failures.is_empty());
    }
}
