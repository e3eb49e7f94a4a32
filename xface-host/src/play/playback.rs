//! An animation playing on a face, frame by frame: the one step every command, the server, the
//! window, `compare` and the editor's preview run.
//!
//! [`Playback`] is a [`Sampler`] and a face (clear → sample → deform), the pose reused, and the
//! audio that goes with it. [`Frames`] walks its frames in order: the loop over frames of a
//! video, an OBJ export and the server's player. [`play_state`] is the one frame step: every
//! loop over frames runs it (those of [`Frames`], a comparison's contenders in step, a glTF
//! export, [`Face::deform_frames`], the side-by-side video), so a frame a deformer failed on
//! is an error ([`FrameError`]) everywhere, never a region left at rest without a word.

use std::ops::Range;
use std::path::{Path, PathBuf};

use xface_plugin_api::{DeformerError, FaceState, SourceError};

use crate::animation::sampling::{Sampler, Timing};
use crate::face::{Face, Pose};

impl Sampler {
    /// Deforms `face` into `pose` for the state at `time`.
    pub fn deform(&mut self, time: f64, face: &Face, pose: &mut Pose) -> Result<(), SourceError> {
        let state = self.state_at(time)?;
        face.deform_state(state, pose);
        Ok(())
    }
}

/// A frame that could not be played.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// The animation could not be sampled.
    #[error(transparent)]
    Source(#[from] SourceError),
    /// A region's deformer failed on the frame (a NaN, a value past `f32`, an error of its
    /// own): drawn or written, its vertices would sit at rest.
    #[error("frame {frame}: region `{region}` could not be deformed: {error}")]
    Deformer {
        /// The frame.
        frame: u32,
        /// The region.
        region: String,
        /// Why.
        error: DeformerError,
    },
}

/// What a frame step makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// Positions only: what metrics, exports and batches read (the normals are most of a
    /// frame's cost).
    Positions,
    /// Positions and normals: what is drawn.
    Drawn,
}

/// Frame `frame` of an animation: `state` played on `face` into `pose` (steps 1–3 of a
/// frame, and the normals when `step` is [`Step::Drawn`]). Fails when a region's deformer
/// failed on it; `pose` then holds the frame with that region at rest.
pub fn play_state(
    face: &Face,
    state: &FaceState,
    pose: &mut Pose,
    frame: u32,
    step: Step,
) -> Result<(), FrameError> {
    match step {
        Step::Positions => face.deform_state_positions(state, pose),
        Step::Drawn => face.deform_state(state, pose),
    }
    check_failures(pose, frame)
}

/// Fails when a region's deformer failed on `pose`, frame `frame`.
pub fn check_failures(pose: &Pose, frame: u32) -> Result<(), FrameError> {
    match pose.failures.first() {
        Some((region, error)) => Err(FrameError::Deformer {
            frame,
            region: region.clone(),
            error: error.clone(),
        }),
        None => Ok(()),
    }
}

/// The most positions one [`Frames::next_batch`] holds, in bytes.
const BATCH_BYTES: usize = 64 * 1024 * 1024;

/// The frames of a playback still to play, in order. It holds only where it is, so the
/// playback is free between frames (a player publishes, renders and waits there).
#[derive(Clone, Debug)]
pub struct Frames {
    next: u32,
    end: u32,
}

impl Frames {
    /// Every frame of `timing`.
    pub fn all(timing: Timing) -> Frames {
        Frames::of(timing, 0..timing.frame_count())
    }

    /// Frames `range` of `timing` (what of it is in the timing).
    pub fn of(timing: Timing, range: Range<u32>) -> Frames {
        let end = range.end.min(timing.frame_count());
        Frames {
            next: range.start.min(end),
            end,
        }
    }

    /// Frames left to play.
    pub fn remaining(&self) -> u32 {
        self.end - self.next
    }

    /// The positions of the next frames played on `playback`'s face (no normals), one frame
    /// after another in `out` as [`Face::deform_frames`] lays them out (the head's turn
    /// applied): at most `most` frames, and no more than 64 MiB of positions. Returns the
    /// frames they are (empty after the last). The playback's own pose is left with the last
    /// frame's positions and the normals of the frame before; its next frame brings them up
    /// to date.
    pub fn next_batch(
        &mut self,
        playback: &mut Playback,
        most: u32,
        out: &mut Vec<xface_plugin_api::Vec3>,
    ) -> Result<Range<u32>, FrameError> {
        let n = playback.face.vertex_count();
        let frame_bytes = (n * std::mem::size_of::<xface_plugin_api::Vec3>()).max(1);
        let fit = u32::try_from(BATCH_BYTES / frame_bytes)
            .unwrap_or(u32::MAX)
            .max(1);
        let count = most.min(fit).min(self.remaining());
        let first = self.next;
        out.clear();
        out.resize(count as usize * n, [0.0; 3]);
        for (index, slot) in (first..first + count).zip(out.chunks_exact_mut(n.max(1))) {
            self.next = index + 1;
            let time = playback.timing().time_of(index);
            let state = playback.sampler.state_at(time)?;
            play_state(
                &playback.face,
                state,
                &mut playback.pose,
                index,
                Step::Positions,
            )?;
            playback.face.write_world_positions(&playback.pose, slot);
        }
        Ok(first..first + count)
    }

    /// The next frame played on `playback`'s face (drawn: with its normals), or `None` after
    /// the last.
    pub fn next<'p>(
        &mut self,
        playback: &'p mut Playback,
    ) -> Option<Result<Frame<'p>, FrameError>> {
        if self.next >= self.end {
            return None;
        }
        let index = self.next;
        self.next += 1;
        Some(playback.frame(index))
    }
}

/// One frame of a playback.
#[derive(Clone, Copy, Debug)]
pub struct Frame<'p> {
    /// Its index, from 0.
    pub index: u32,
    /// Its time in seconds.
    pub time: f64,
    /// The face's geometry.
    pub pose: &'p Pose,
}

/// An animation playing on a face: its frames as poses, and the audio that goes with them.
pub struct Playback {
    sampler: Sampler,
    face: Face,
    pose: Pose,
    audio: Option<PathBuf>,
}

impl Playback {
    /// `sampler`'s animation on `face`, silent.
    pub fn new(face: Face, sampler: Sampler) -> Playback {
        Playback {
            pose: face.rest_pose(),
            face,
            sampler,
            audio: None,
        }
    }

    /// With this soundtrack (a WAV that starts with the animation).
    pub fn with_audio(mut self, wav: Option<PathBuf>) -> Playback {
        self.audio = wav;
        self
    }

    /// The soundtrack, if any.
    pub fn audio(&self) -> Option<&Path> {
        self.audio.as_deref()
    }

    /// Replaces the soundtrack.
    pub fn set_audio(&mut self, wav: Option<PathBuf>) {
        self.audio = wav;
    }

    /// The frames played.
    pub fn timing(&self) -> Timing {
        self.sampler.timing()
    }

    /// The face.
    pub fn face(&self) -> &Face {
        &self.face
    }

    /// Plays on another face from now on (e.g. another deformer); the pose starts at its rest.
    pub fn set_face(&mut self, face: Face) {
        self.pose = face.rest_pose();
        self.face = face;
    }

    /// The sampler.
    pub fn sampler_mut(&mut self) -> &mut Sampler {
        &mut self.sampler
    }

    /// Plays another animation from now on.
    pub fn set_sampler(&mut self, sampler: Sampler) {
        self.sampler = sampler;
    }

    /// The pose made last (the rest pose before any).
    pub fn pose(&self) -> &Pose {
        &self.pose
    }

    /// The face at `time` seconds.
    pub fn pose_at(&mut self, time: f64) -> Result<&Pose, SourceError> {
        self.sampler.deform(time, &self.face, &mut self.pose)?;
        Ok(&self.pose)
    }

    /// The face in `state` (one sampled before: [`Sampler::states`]).
    pub fn pose_of(&mut self, state: &FaceState) -> &Pose {
        self.face.deform_state(state, &mut self.pose);
        &self.pose
    }

    /// Frame `index`, drawn (with its normals); an error when a deformer failed on it.
    pub fn frame(&mut self, index: u32) -> Result<Frame<'_>, FrameError> {
        let time = self.timing().time_of(index);
        let state = self.sampler.state_at(time)?;
        play_state(&self.face, state, &mut self.pose, index, Step::Drawn)?;
        Ok(Frame {
            index,
            time,
            pose: &self.pose,
        })
    }

    /// What the source fell back on, once each (drained).
    pub fn notices(&mut self) -> Vec<String> {
        self.sampler.notices()
    }

    /// The face, given back.
    pub fn into_face(self) -> Face {
        self.face
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::animation::sampling::{Recorded, Timing};
    use crate::play::batch::tests::{face, frames};

    #[test]
    fn batches_of_a_playback_are_its_frames() {
        let face = face();
        let n = face.vertex_count();
        let states = frames();
        // The same face again, to turn each frame's pose into the world as a batch does.
        let world = crate::play::batch::tests::face();
        let timing = Timing::new(25.0, states.len() as f64 / 25.0).expect("a timing");
        let recorded = || Recorded::new(states.clone(), timing).into_sampler();
        let mut one_by_one = Playback::new(face, recorded());
        let mut expected = Vec::new();
        let mut frames = Frames::all(timing);
        while let Some(frame) = frames.next(&mut one_by_one) {
            expected.extend(world.world_positions(frame.expect("plays").pose));
        }
        let mut batched = Playback::new(one_by_one.into_face(), recorded());
        let (mut frames, mut out, mut all) = (Frames::all(timing), Vec::new(), Vec::new());
        let mut ranges = Vec::new();
        loop {
            let range = frames.next_batch(&mut batched, 5, &mut out).expect("plays");
            if range.is_empty() {
                break;
            }
            assert_eq!(out.len(), range.len() * n);
            all.extend_from_slice(&out);
            ranges.push(range);
        }
        assert_eq!(ranges, [0..5, 5..10, 10..12]);
        assert_eq!(all, expected);
    }
}
