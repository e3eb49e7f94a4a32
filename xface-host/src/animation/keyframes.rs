//! The keyframe blender: channels of keyframes, each key a weighted morph target and/or FAP
//! values, blended over time with Xface's smoothstep.
//!
//! **Rule:** at each key's time a channel is exactly that key's shape; between two keys it
//! moves from one to the next along `s = 3w² − 2w³` (`w` the fraction of the way in time):
//! weight `(1 − s)·w₁` on the first key's target and `s·w₂` on the second's, FAP values
//! `(1 − s)·a + s·b`. Before its first key a channel holds the first, after its last key the
//! last (Xface never applied a channel's final target; here it is held). Channels add up into
//! one [`FaceState`]; the face's blend rule ([`crate::face::morph`]) then decides how viseme,
//! expression and modifier weights combine. Speech tracks ([`LipSync`]) play alongside.

use xface_plugin_api::{AnimationSource, FaceState, FapId, SourceError, SourceTiming, smoothstep};

use super::lipsync::LipSync;
use crate::config::FaceConfig;

/// What a channel looks like at one key.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct Shape {
    /// A morph target and its weight (`None`: Rest).
    pub target: Option<(String, f32)>,
    /// FAP values (head rotations, for instance).
    pub faps: Vec<(FapId, f32)>,
}

impl Shape {
    /// Rest: no target, no FAP.
    pub fn rest() -> Shape {
        Shape::default()
    }

    /// A morph target at a weight.
    pub fn target(name: &str, weight: f32) -> Shape {
        Shape {
            target: Some((name.to_owned(), weight)),
            faps: Vec::new(),
        }
    }

    /// FAP values.
    pub(crate) fn faps(faps: Vec<(FapId, f32)>) -> Shape {
        Shape { target: None, faps }
    }

    fn add_to(&self, scale: f32, state: &mut FaceState) {
        if scale == 0.0 {
            return;
        }
        if let Some((name, w)) = &self.target {
            state.add_weight(name, scale * w);
        }
        for &(fap, value) in &self.faps {
            let before = state.faps.value_or_zero(fap);
            state.faps.set(fap, before + scale * value);
        }
    }
}

/// A keyframe: a shape at a time (seconds).
#[derive(Clone, PartialEq, Debug)]
pub struct Key {
    /// When.
    pub time: f64,
    /// What.
    pub shape: Shape,
}

/// A channel: keys in time order.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct Channel {
    /// A name for messages (`Expression`, `Eyes`, `Head`, …).
    pub name: String,
    keys: Vec<Key>,
}

impl Channel {
    /// A channel with no keys.
    pub fn new(name: &str) -> Channel {
        Channel {
            name: name.to_owned(),
            keys: Vec::new(),
        }
    }

    /// Adds a key; keys may come in any order (equal times keep their order).
    pub fn key(&mut self, time: f64, shape: Shape) -> &mut Channel {
        let at = self.keys.partition_point(|k| k.time <= time);
        self.keys.insert(at, Key { time, shape });
        self
    }

    /// The keys in time order.
    pub fn keys(&self) -> &[Key] {
        &self.keys
    }

    /// Time of the last key (0 without keys).
    pub(crate) fn end(&self) -> f64 {
        self.keys.last().map_or(0.0, |k| k.time)
    }

    /// Adds this channel's state at `time` to `state`.
    pub(crate) fn add_sample(&self, time: f64, state: &mut FaceState) {
        let after = self.keys.partition_point(|k| k.time <= time);
        match (
            after.checked_sub(1).map(|i| &self.keys[i]),
            self.keys.get(after),
        ) {
            (None, None) => {}
            (Some(only), None) | (None, Some(only)) => only.shape.add_to(1.0, state),
            (Some(a), Some(b)) => {
                let s = smoothstep((time - a.time) / (b.time - a.time)) as f32;
                a.shape.add_to(1.0 - s, state);
                b.shape.add_to(s, state);
            }
        }
    }
}

/// A keyframe animation: channels and speech tracks, and the notices from building it.
#[derive(Clone, Debug, Default)]
pub struct Timeline {
    /// The keyframe channels.
    pub channels: Vec<Channel>,
    /// Speech: lip-sync tracks with their start times.
    pub speech: Vec<(f64, LipSync)>,
    /// Length, when longer than the last key or speech (e.g. an `.anim` file's).
    pub length: f64,
    /// What was not found and fell back (reported once each).
    pub notices: Vec<String>,
}

impl Timeline {
    /// One of a config's morph targets at full weight, held (a viseme, an expression,
    /// `blink`, …): the face as that target shapes it.
    pub fn of_target(config: &FaceConfig, name: &str) -> Result<Timeline, SourceError> {
        let targets = &config.morph_targets;
        if !targets.iter().any(|t| t.name == name) {
            let names: Vec<&str> = targets.iter().map(|t| t.name.as_str()).collect();
            let known = if names.is_empty() {
                "none".to_owned()
            } else {
                names.join(", ")
            };
            return Err(SourceError::Input(format!(
                "the config has no morph target `{name}`; its targets are: {known}"
            )));
        }
        let mut channel = Channel::new(name);
        channel.key(0.0, Shape::target(name, 1.0));
        Ok(Timeline {
            channels: vec![channel],
            ..Timeline::default()
        })
    }

    /// Length in seconds: the last key, the end of the last speech, or `length`.
    pub fn duration(&self) -> f64 {
        let keys = self.channels.iter().map(Channel::end);
        let speech = self.speech.iter().map(|(start, s)| start + s.duration());
        keys.chain(speech).fold(self.length, f64::max)
    }
}

impl AnimationSource for Timeline {
    fn timing(&self) -> SourceTiming {
        SourceTiming {
            duration: Some(self.duration()),
            frame_rate: None,
        }
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        for channel in &self.channels {
            channel.add_sample(time, state);
        }
        for (start, speech) in &self.speech {
            speech.add_weights(time - start, state);
        }
        Ok(())
    }

    fn notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_blend_along_smoothstep_and_hold_at_the_ends() {
        let mut channel = Channel::new("Expression");
        channel
            .key(1.0, Shape::target("joy", 1.0))
            .key(0.0, Shape::rest())
            .key(2.0, Shape::target("sadness", 0.5));
        let sample = |t| {
            let mut state = FaceState::new();
            channel.add_sample(t, &mut state);
            (state.weight("joy"), state.weight("sadness"))
        };
        assert_eq!(sample(-1.0), (0.0, 0.0));
        assert_eq!(sample(0.5), (0.5, 0.0));
        let (joy, _) = sample(0.4);
        assert!((joy - 0.352).abs() < 1e-6, "{joy}");
        assert_eq!(sample(1.0), (1.0, 0.0));
        assert_eq!(sample(1.5), (0.5, 0.25));
        assert_eq!(sample(2.0), (0.0, 0.5));
        assert_eq!(sample(9.0), (0.0, 0.5), "the last key holds");
    }

    #[test]
    fn fap_keys_interpolate() {
        let yaw = FapId::new(49).unwrap();
        let mut channel = Channel::new("Head");
        channel
            .key(0.0, Shape::faps(vec![]))
            .key(1.0, Shape::faps(vec![(yaw, 1000.0)]));
        let mut state = FaceState::new();
        channel.add_sample(0.5, &mut state);
        assert_eq!(state.faps.get(yaw), Some(500.0));
    }
}
