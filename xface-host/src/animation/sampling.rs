//! An animation sampled at a frame rate: the time side of playing, with no face in it.
//!
//! - [`Timing`]: a frame rate and a length, checked once; frame `k` is at `k / fps`.
//! - [`Sampler`]: a source sampled at those frames (clear → sample), the state reused.
//! - [`Recorded`]: states sampled once, played again.
//! - [`Progress`]: what long work tells its caller.
//!
//! [`crate::play`] puts a face under a sampler.
//!
//! **Invariant:** a [`Timing`] exists only with a frame rate from [`MIN_FPS`] to [`MAX_FPS`]
//! and a finite length of at most [`MAX_FRAMES`] frames, so every loop over its frames ends
//! and every frame time is finite.

use std::ops::Range;

use xface_plugin_api::{AnimationSource, FaceState, SourceError, SourceTiming};

/// The frame rate when neither the user nor the animation gives one.
pub const DEFAULT_FPS: f64 = 25.0;
pub use crate::limits::{MAX_FPS, MAX_FRAMES, MIN_FPS};

/// Why an animation cannot be played at the rate and length asked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TimingError {
    /// A frame rate out of range.
    #[error("the frame rate must be from {MIN_FPS} to {MAX_FPS} frames per second, found {0}")]
    FrameRate(f64),
    /// A length that is negative or not a number.
    #[error("the length must be a finite number of seconds, at least 0, found {0}")]
    Duration(f64),
    /// More frames than [`MAX_FRAMES`].
    #[error("{seconds} s at {fps} fps is over {MAX_FRAMES} frames")]
    TooLong {
        /// The length asked.
        seconds: f64,
        /// The frame rate.
        fps: f64,
    },
    /// The animation does not end and no length was given.
    #[error("the animation does not end; give it a length in seconds (--duration SECONDS)")]
    Endless,
    /// A frame past the last.
    #[error("frame {index} is not in the animation: it has frames 0 to {last} at {fps} fps")]
    NoSuchFrame {
        /// The frame asked for.
        index: u32,
        /// The last frame.
        last: u32,
        /// The frame rate.
        fps: f64,
    },
    /// A time outside the animation, or not a number.
    #[error("{time:?} s is not in the animation: it runs from 0 to {duration} s")]
    NoSuchTime {
        /// The time asked for.
        time: f64,
        /// The animation's length.
        duration: f64,
    },
}

/// A frame rate and a length, checked: what a playback's frames are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    fps: f64,
    duration: f64,
}

impl Timing {
    /// One frame at [`DEFAULT_FPS`]: the timing of nothing to play yet.
    pub const STILL: Timing = Timing {
        fps: DEFAULT_FPS,
        duration: 0.0,
    };

    /// `fps` frames per second for `duration` seconds.
    pub fn new(fps: f64, duration: f64) -> Result<Timing, TimingError> {
        if !(MIN_FPS..=MAX_FPS).contains(&fps) {
            return Err(TimingError::FrameRate(fps));
        }
        if !(duration.is_finite() && duration >= 0.0) {
            return Err(TimingError::Duration(duration));
        }
        if duration * fps > f64::from(MAX_FRAMES) {
            return Err(TimingError::TooLong {
                seconds: duration,
                fps,
            });
        }
        Ok(Timing { fps, duration })
    }

    /// The rate and length asked for, each else the source's own; [`DEFAULT_FPS`] when
    /// neither gives a rate.
    pub fn of(
        source: SourceTiming,
        fps: Option<f64>,
        duration: Option<f64>,
    ) -> Result<Timing, TimingError> {
        let fps = fps.or(source.frame_rate).unwrap_or(DEFAULT_FPS);
        let duration = duration.or(source.duration).ok_or(TimingError::Endless)?;
        Timing::new(fps, duration)
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Length in seconds.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Frames needed to cover the length: the animation ends within one frame after the last
    /// one; at least one.
    pub fn frame_count(&self) -> u32 {
        ((self.duration * self.fps - 1e-9).ceil().max(1.0)) as u32
    }

    /// Every frame index.
    pub fn frames(&self) -> Range<u32> {
        0..self.frame_count()
    }

    /// The time of frame `index`, in seconds.
    pub fn time_of(&self, index: u32) -> f64 {
        f64::from(index) / self.fps
    }

    /// The time of frame `index`, when the playback has that frame.
    pub(crate) fn frame_time(&self, index: u32) -> Result<f64, TimingError> {
        let last = self.frame_count() - 1;
        if index > last {
            return Err(TimingError::NoSuchFrame {
                index,
                last,
                fps: self.fps,
            });
        }
        Ok(self.time_of(index))
    }

    /// `time`, when it is within the playback: a number of seconds from 0 to the length.
    pub(crate) fn check_time(&self, time: f64) -> Result<f64, TimingError> {
        if !(0.0..=self.duration).contains(&time) {
            return Err(TimingError::NoSuchTime {
                time,
                duration: self.duration,
            });
        }
        Ok(time)
    }

    /// The time of a still (`xface render` to a PNG, `xface deform`). For an `endless`
    /// animation, whose timing only stands in for one, every frame and every time from 0 on is
    /// in it.
    pub fn still_time(&self, still: Still, endless: bool) -> Result<f64, TimingError> {
        match still {
            Still::Frame(index) if endless => Ok(self.time_of(index)),
            Still::Frame(index) => self.frame_time(index),
            Still::Time(time) if endless && time.is_finite() && time >= 0.0 => Ok(time),
            Still::Time(time) => self.check_time(time),
        }
    }

    /// The frame showing at `time`; a frame's own time ([`Timing::time_of`]) is that frame.
    pub fn frame_at(&self, time: f64) -> u32 {
        let frames = time.max(0.0) * self.fps;
        // `k / fps * fps` can come out a hair under `k` (at 23.976 fps, frame 29 did): a time
        // that close to a frame's start is that frame.
        let nearest = frames.round();
        let frame = if (frames - nearest).abs() < 1e-9 * nearest.max(1.0) {
            nearest
        } else {
            frames.floor()
        };
        frame.min(f64::from(u32::MAX)) as u32
    }
}

/// Where a still is taken from an animation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Still {
    /// A frame, from 0.
    Frame(u32),
    /// A time, in seconds.
    Time(f64),
}

impl Still {
    /// The still `--frame` or `--time` asks for, if either does (`--frame` first).
    pub fn of(frame: Option<u32>, time: Option<f64>) -> Option<Still> {
        frame.map(Still::Frame).or(time.map(Still::Time))
    }
}

/// A source sampled at the frames of a [`Timing`]: the state is cleared, then the source fills
/// it, for every frame.
pub struct Sampler {
    source: Box<dyn AnimationSource>,
    timing: Timing,
    state: FaceState,
}

impl Sampler {
    /// Samples `source` at `timing`'s frames.
    pub fn new(source: Box<dyn AnimationSource>, timing: Timing) -> Sampler {
        Sampler {
            source,
            timing,
            state: FaceState::new(),
        }
    }

    /// Samples `source` at the rate and length asked for, each else the source's own
    /// ([`Timing::of`]).
    pub fn of(
        source: Box<dyn AnimationSource>,
        fps: Option<f64>,
        duration: Option<f64>,
    ) -> Result<Sampler, TimingError> {
        let timing = Timing::of(source.timing(), fps, duration)?;
        Ok(Sampler::new(source, timing))
    }

    /// The frames sampled.
    pub fn timing(&self) -> Timing {
        self.timing
    }

    /// The state at `time` seconds.
    pub(crate) fn state_at(&mut self, time: f64) -> Result<&FaceState, SourceError> {
        self.state.clear();
        self.source.sample(time, &mut self.state)?;
        Ok(&self.state)
    }

    /// The state of every frame, in order.
    pub fn states(&mut self) -> Result<Vec<FaceState>, SourceError> {
        let timing = self.timing;
        timing
            .frames()
            .map(|k| self.state_at(timing.time_of(k)).cloned())
            .collect()
    }

    /// Prepares to be sampled from `time` on (after a jump back or ahead).
    pub fn seek(&mut self, time: f64) -> Result<(), SourceError> {
        self.source.seek(time)
    }

    /// What the source fell back on, once each (drained).
    pub fn notices(&mut self) -> Vec<String> {
        self.source.notices()
    }
}

/// States sampled once, played again: frame `k` of `timing` is `states[k]` (the last for times
/// past the end), so several faces can play one sampling (a comparison's outputs).
pub struct Recorded {
    states: Vec<FaceState>,
    timing: Timing,
}

impl Recorded {
    /// `states`, one per frame of `timing`.
    pub fn new(states: Vec<FaceState>, timing: Timing) -> Recorded {
        Recorded { states, timing }
    }

    /// A sampler of the recording at its own frames.
    pub fn into_sampler(self) -> Sampler {
        let timing = self.timing;
        Sampler::new(Box::new(self), timing)
    }
}

impl AnimationSource for Recorded {
    fn timing(&self) -> SourceTiming {
        SourceTiming {
            duration: Some(self.timing.duration()),
            frame_rate: Some(self.timing.fps()),
        }
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        let last = self.states.len().saturating_sub(1);
        if let Some(recorded) = self
            .states
            .get((self.timing.frame_at(time) as usize).min(last))
        {
            state.clone_from(recorded);
        }
        Ok(())
    }
}

/// What long work tells its caller: how far it is, and what it fell back on.
pub trait Progress {
    /// `total` steps (frames) are about to be done.
    fn start(&mut self, total: u32) {
        let _ = total;
    }
    /// One more step was done.
    fn tick(&mut self) {}
    /// The steps are done.
    fn finish(&mut self) {}
    /// Something the user should hear about (e.g. ffmpeg missing).
    fn notice(&mut self, message: &str) {
        let _ = message;
    }
}

/// Progress nobody watches.
impl Progress for () {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_counts_cover_the_length() {
        let timing = Timing::new(25.0, 4.32).unwrap();
        assert_eq!(timing.frame_count(), 108);
        assert_eq!(timing.time_of(25), 1.0);
        assert_eq!(timing.frame_at(1.039), 25);
        assert_eq!(Timing::new(25.0, 0.0).unwrap().frame_count(), 1);
        assert_eq!(Timing::new(10.0, 0.25).unwrap().frame_count(), 3);
    }

    #[test]
    fn rates_and_lengths_out_of_range_are_refused() {
        assert_eq!(Timing::new(0.0, 1.0), Err(TimingError::FrameRate(0.0)));
        assert_eq!(
            Timing::new(1e-300, 1.0),
            Err(TimingError::FrameRate(1e-300))
        );
        assert!(matches!(
            Timing::new(f64::NAN, 1.0),
            Err(TimingError::FrameRate(_))
        ));
        assert_eq!(
            Timing::new(1001.0, 1.0),
            Err(TimingError::FrameRate(1001.0))
        );
        assert_eq!(
            Timing::new(25.0, f64::INFINITY),
            Err(TimingError::Duration(f64::INFINITY))
        );
        assert_eq!(Timing::new(25.0, -1.0), Err(TimingError::Duration(-1.0)));
        assert_eq!(
            Timing::new(1000.0, 1e4).unwrap_err().to_string(),
            "10000 s at 1000 fps is over 1000000 frames"
        );
        assert_eq!(
            Timing::new(-3.0, 1.0).unwrap_err().to_string(),
            "the frame rate must be from 0.01 to 1000 frames per second, found -3"
        );
    }

    #[test]
    fn a_still_must_be_a_frame_or_time_of_the_playback() {
        let timing = Timing::new(25.0, 4.0).unwrap();
        assert_eq!(timing.frame_time(99), Ok(3.96));
        assert_eq!(
            timing.frame_time(100).unwrap_err().to_string(),
            "frame 100 is not in the animation: it has frames 0 to 99 at 25 fps"
        );
        assert_eq!(timing.check_time(4.0), Ok(4.0));
        assert_eq!(timing.check_time(0.0), Ok(0.0));
        for (time, shown) in [(f64::NAN, "NaN"), (-1.0, "-1.0"), (1e300, "1e300")] {
            assert_eq!(
                timing.check_time(time).unwrap_err().to_string(),
                format!("{shown} s is not in the animation: it runs from 0 to 4 s")
            );
        }
    }

    #[test]
    fn every_frame_s_own_time_shows_that_frame() {
        for fps in [
            23.976, 24.0, 25.0, 29.97, 30.0, 60.0, 12.5, 7.0, 0.5, 1000.0,
        ] {
            let timing = Timing::new(fps, 4000.0 / fps).unwrap();
            for k in timing.frames() {
                assert_eq!(
                    timing.frame_at(timing.time_of(k)),
                    k,
                    "{fps} fps, frame {k}"
                );
            }
            assert_eq!(timing.frame_at(timing.time_of(10) + 0.5 / fps), 10);
            assert_eq!(timing.frame_at(timing.time_of(11) - 1e-6), 10);
        }
    }

    #[test]
    fn a_still_of_an_endless_animation_is_any_frame_or_time_from_0() {
        let stand_in = Timing::new(25.0, 0.0).unwrap();
        assert_eq!(stand_in.still_time(Still::Frame(50), true), Ok(2.0));
        assert_eq!(stand_in.still_time(Still::Time(7.5), true), Ok(7.5));
        assert!(stand_in.still_time(Still::Time(-1.0), true).is_err());
        assert!(stand_in.still_time(Still::Frame(50), false).is_err());
        assert_eq!(Still::of(Some(3), Some(1.0)), Some(Still::Frame(3)));
        assert_eq!(Still::of(None, Some(1.0)), Some(Still::Time(1.0)));
    }

    #[test]
    fn the_asked_rate_and_length_come_before_the_sources() {
        let file = SourceTiming {
            duration: Some(2.0),
            frame_rate: Some(30.0),
        };
        let timing = Timing::of(file, None, None).unwrap();
        assert_eq!((timing.fps(), timing.duration()), (30.0, 2.0));
        let timing = Timing::of(file, Some(10.0), Some(1.0)).unwrap();
        assert_eq!((timing.fps(), timing.duration()), (10.0, 1.0));
        let endless = SourceTiming::default();
        assert_eq!(Timing::of(endless, None, None), Err(TimingError::Endless));
        assert_eq!(
            Timing::of(endless, None, Some(3.0)).unwrap().fps(),
            DEFAULT_FPS
        );
    }
}
