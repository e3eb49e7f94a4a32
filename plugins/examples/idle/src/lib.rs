//! `idle`: what a face does when nobody drives it — blinks at natural intervals, small gaze
//! saccades, a slow head sway — deterministic from a seed, as a dynamic animation source.
//!
//! - **Blinks**: intervals drawn uniformly from `blink_interval` (s); each closes in 50 ms and
//!   opens in 150 ms (Xface's `BlinkEyes` timing), as the weight of the `blink` targets.
//! - **Gaze**: every `saccade_interval` (s) the eyes jump (in 40 ms) to a new direction within
//!   `gaze_degrees` of straight ahead, as FAPs 23–26 (eyeball yaw and pitch).
//! - **Head sway**: a sum of two slow sines per axis, at most `sway_degrees`, as FAPs 48–50.
//!
//! Events come from a SplitMix64 generator (a dozen lines here rather than a dependency, so a
//! seed gives the same behaviour in every build), drawn in time order and kept, so sampling
//! at any times in any order gives the same face.

use std::f64::consts::TAU;

use serde::Deserialize;
use xface_plugin_api::{
    AnimationSource, FaceState, FapId, PluginInfo, SourceContext, SourceError, SourceFactory,
    SourceTiming, parse_params, smoothstep,
};

#[derive(Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields, default)]
struct IdleParams {
    seed: u64,
    blink: Vec<String>,
    blink_interval: (f64, f64),
    saccade_interval: (f64, f64),
    gaze_degrees: f64,
    sway_degrees: f64,
}

impl Default for IdleParams {
    fn default() -> Self {
        IdleParams {
            seed: 1,
            blink: vec!["blink".to_owned()],
            blink_interval: (2.0, 6.0),
            saccade_interval: (0.8, 2.5),
            gaze_degrees: 4.0,
            sway_degrees: 1.5,
        }
    }
}

/// The `idle` source factory.
pub struct Idle;

impl SourceFactory for Idle {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "idle",
            env!("CARGO_PKG_VERSION"),
            "idle behaviour: blinks at natural intervals, gaze saccades, slow head sway (deterministic from a seed)",
        )
        .param("seed", "1", "the random seed")
        .param("blink", "[\"blink\"]", "morph targets a blink drives")
        .param("blink_interval", "(2.0, 6.0)", "seconds between blinks, min and max")
        .param("saccade_interval", "(0.8, 2.5)", "seconds between gaze shifts")
        .param("gaze_degrees", "4.0", "largest gaze angle from straight ahead")
        .param("sway_degrees", "1.5", "largest head sway angle per axis")
    }

    fn create(
        &self,
        params: Option<&str>,
        context: &SourceContext,
    ) -> Result<Box<dyn AnimationSource>, SourceError> {
        let params: IdleParams = parse_params(params)?;
        for (name, (lo, hi)) in [
            ("blink_interval", params.blink_interval),
            ("saccade_interval", params.saccade_interval),
        ] {
            if !(lo > 0.0 && hi >= lo) {
                return Err(SourceError::param(
                    name,
                    format!("expected 0 < min <= max, found ({lo}, {hi})"),
                ));
            }
        }
        let missing: Vec<&String> = params
            .blink
            .iter()
            .filter(|b| !context.morph_targets.contains(b))
            .collect();
        let notices = if missing.is_empty() {
            Vec::new()
        } else {
            vec![format!(
                "idle: the face has no morph target {}; its blinks show nothing",
                missing
                    .iter()
                    .map(|m| format!("`{m}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            )]
        };
        Ok(Box::new(IdleSource::new(params, notices)))
    }
}

/// SplitMix64: a small, well-known generator with a fixed output for a seed.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..hi`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A gaze shift: when, and to which (yaw, pitch) in degrees.
#[derive(Clone, Copy)]
struct Saccade {
    time: f64,
    to: (f64, f64),
}

struct IdleSource {
    params: IdleParams,
    blink_rng: SplitMix,
    gaze_rng: SplitMix,
    blinks: Vec<f64>,
    saccades: Vec<Saccade>,
    sway_phases: [f64; 6],
    notices: Vec<String>,
}

const BLINK_CLOSE: f64 = 0.05;
const BLINK_OPEN: f64 = 0.15;
const SACCADE: f64 = 0.04;
/// FAP units per degree for rotations (AU = 1e-5 rad).
const AU_PER_DEGREE: f64 = std::f64::consts::PI / 180.0 / 1e-5;

impl IdleSource {
    fn new(params: IdleParams, notices: Vec<String>) -> IdleSource {
        let mut phases = SplitMix(params.seed ^ 0x5EED_5A11);
        let sway_phases = [(); 6].map(|_| phases.uniform(0.0, TAU));
        IdleSource {
            blink_rng: SplitMix(params.seed),
            gaze_rng: SplitMix(params.seed.wrapping_mul(31).wrapping_add(7)),
            blinks: Vec::new(),
            saccades: vec![Saccade {
                time: 0.0,
                to: (0.0, 0.0),
            }],
            sway_phases,
            params,
            notices,
        }
    }

    /// Draws events until they cover `time`.
    fn extend_to(&mut self, time: f64) {
        let (lo, hi) = self.params.blink_interval;
        while self.blinks.last().is_none_or(|&b| b <= time) {
            let previous = self.blinks.last().copied().unwrap_or(0.0);
            self.blinks.push(previous + self.blink_rng.uniform(lo, hi));
        }
        let (lo, hi) = self.params.saccade_interval;
        let g = self.params.gaze_degrees;
        while self.saccades.last().is_some_and(|s| s.time <= time) {
            let previous = self.saccades.last().map_or(0.0, |s| s.time);
            let at = previous + self.gaze_rng.uniform(lo, hi);
            let to = (
                self.gaze_rng.uniform(-g, g),
                self.gaze_rng.uniform(-g, g) * 0.5,
            );
            self.saccades.push(Saccade { time: at, to });
        }
    }

    fn blink_weight(&self, time: f64) -> f64 {
        let after = self.blinks.partition_point(|&b| b <= time);
        let Some(&start) = after.checked_sub(1).map(|i| &self.blinks[i]) else {
            return 0.0;
        };
        let t = time - start;
        if t < BLINK_CLOSE {
            smoothstep(t / BLINK_CLOSE)
        } else {
            1.0 - smoothstep((t - BLINK_CLOSE) / BLINK_OPEN)
        }
    }

    fn gaze(&self, time: f64) -> (f64, f64) {
        let after = self.saccades.partition_point(|s| s.time <= time);
        let i = after.saturating_sub(1);
        let now = self.saccades[i];
        let from = if i == 0 {
            now.to
        } else {
            self.saccades[i - 1].to
        };
        let s = smoothstep((time - now.time) / SACCADE);
        (
            from.0 + (now.to.0 - from.0) * s,
            from.1 + (now.to.1 - from.1) * s,
        )
    }

    fn sway(&self, axis: usize, time: f64) -> f64 {
        let periods = [[7.3, 11.9], [9.1, 13.7], [8.3, 17.1]][axis];
        let a = self.params.sway_degrees * 0.5;
        let p = &self.sway_phases[2 * axis..2 * axis + 2];
        a * ((TAU * time / periods[0] + p[0]).sin() + (TAU * time / periods[1] + p[1]).sin())
    }
}

impl AnimationSource for IdleSource {
    fn timing(&self) -> SourceTiming {
        SourceTiming::default()
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        let time = time.max(0.0);
        self.extend_to(time);
        let blink = self.blink_weight(time) as f32;
        for target in &self.params.blink {
            state.set_weight(target, blink);
        }
        let (yaw, pitch) = self.gaze(time);
        let set = |state: &mut FaceState, fap: u32, degrees: f64| {
            if let Some(fap) = FapId::new(fap) {
                state.faps.set(fap, (degrees * AU_PER_DEGREE) as f32);
            }
        };
        for (fap, degrees) in [(23, yaw), (24, yaw), (25, pitch), (26, pitch)] {
            set(state, fap, degrees);
        }
        for (axis, fap) in [48, 49, 50].into_iter().enumerate() {
            set(state, fap, self.sway(axis, time));
        }
        Ok(())
    }

    fn notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }
}

xface_plugin_api::export_plugin! {
    deformers: [],
    sources: [Idle],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults() {
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<IdleParams>(&Idle.info()),
            Ok(())
        );
    }
}
