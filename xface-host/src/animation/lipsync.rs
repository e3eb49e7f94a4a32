//! Phonemes to visemes, with coarticulation and a minimum hold.
//!
//! 1. Each phoneme maps to a viseme through the face's table for the language and phoneme set;
//!    a symbol the table lacks plays Rest (reported once). Neighbouring phonemes with the same
//!    viseme join into one *segment*.
//! 2. **Minimum hold:** a segment shorter than `min_hold` grows about its centre, taking time
//!    from its neighbours in proportion to their own (half-)lengths, so a 30 ms plosive is
//!    not a one-frame flicker; the boundary between two segments always stays between their
//!    centres, so every phoneme's midpoint stays in its own segment.
//! 3. **Coarticulation** (Cohen–Massaro dominance, exponent 2): a segment's dominance is 1
//!    over its span and falls off outside as `exp(−(d/τ)²)`, `d` the distance to the span and
//!    `τ` the `coarticulation` time; the viseme weights at a time are the dominances
//!    normalised to sum to 1 (Rest takes its share and shows nothing). So within a segment its
//!    viseme is the strongest, and neighbours blend in over about `τ` on either side.
//!
//! Times are kept as the synthesiser gave them, in seconds (f64): the last phoneme plays in
//! full and nothing drifts against the audio (Xface truncated the total to whole seconds).

use xface_plugin_api::FaceState;

use crate::formats::phonemes::PhonemeTimeline;

/// Lip-sync settings.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct LipSyncOptions {
    /// Shortest time (s) a viseme segment is given, where its neighbours allow.
    pub min_hold: f64,
    /// τ (s): how far a viseme's dominance reaches beyond its own segment.
    pub coarticulation: f64,
    /// Weight of a fully dominant viseme.
    pub intensity: f32,
}

impl Default for LipSyncOptions {
    fn default() -> Self {
        LipSyncOptions {
            min_hold: 0.12,
            coarticulation: 0.04,
            intensity: 1.0,
        }
    }
}

/// One viseme held over a span of time.
#[derive(Clone, PartialEq, Debug)]
pub struct Segment {
    /// The viseme's morph target (`None`: Rest).
    pub viseme: Option<String>,
    /// Start of its span (s), after the minimum hold.
    pub start: f64,
    /// End of its span (s).
    pub end: f64,
}

/// A phoneme timeline turned into viseme weights over time.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct LipSync {
    segments: Vec<Segment>,
    duration: f64,
    options: Option<LipSyncOptions>,
}

impl LipSync {
    /// Maps `timeline` through `viseme_of` (symbol → target, `None` for Rest or unknown) and
    /// applies the hold and coarticulation.
    pub fn new(
        timeline: &PhonemeTimeline,
        mut viseme_of: impl FnMut(&str) -> Option<String>,
        options: LipSyncOptions,
    ) -> LipSync {
        let mut segments: Vec<Segment> = Vec::new();
        for phoneme in &timeline.phonemes {
            let viseme = viseme_of(&phoneme.symbol);
            match segments.last_mut() {
                Some(last) if last.viseme == viseme => last.end = phoneme.end,
                _ => segments.push(Segment {
                    viseme,
                    start: phoneme.start,
                    end: phoneme.end,
                }),
            }
        }
        hold(&mut segments, options.min_hold);
        LipSync {
            segments,
            duration: timeline.duration(),
            options: Some(options),
        }
    }

    /// The segments after the hold.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// End of the last phoneme (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Adds the viseme weights at `time` (s from the start of the speech) to `state`.
    pub fn add_weights(&self, time: f64, state: &mut FaceState) {
        let (Some(options), false) = (self.options, self.segments.is_empty()) else {
            return;
        };
        let tau = options.coarticulation.max(1e-6);
        let reach = 5.0 * tau;
        let time = time.clamp(0.0, self.duration);
        let here = self
            .segments
            .partition_point(|s| s.end <= time)
            .min(self.segments.len() - 1);
        let dominance = |s: &Segment| {
            let d = (s.start - time).max(time - s.end).max(0.0) / tau;
            (-d * d).exp()
        };
        let near = |i: &usize| {
            let s = &self.segments[*i];
            s.start - time <= reach && time - s.end <= reach
        };
        let first = (0..here).rev().take_while(near).last().unwrap_or(here);
        let last = (here + 1..self.segments.len())
            .take_while(near)
            .last()
            .unwrap_or(here);
        let window = &self.segments[first..=last];
        let total: f64 = window.iter().map(dominance).sum();
        for segment in window {
            if let Some(viseme) = &segment.viseme {
                let w = (dominance(segment) / total) as f32 * options.intensity;
                state.add_weight(viseme, w);
            }
        }
    }
}

/// Grows segments shorter than `min_hold` about their centres: each boundary moves to where
/// it splits the two centres' distance in proportion to their half-widths.
fn hold(segments: &mut [Segment], min_hold: f64) {
    if segments.len() < 2 || min_hold <= 0.0 {
        return;
    }
    let centre: Vec<f64> = segments.iter().map(|s| 0.5 * (s.start + s.end)).collect();
    let half: Vec<f64> = segments
        .iter()
        .map(|s| 0.5 * (s.end - s.start).max(min_hold))
        .collect();
    for i in 0..segments.len() - 1 {
        let share = half[i] / (half[i] + half[i + 1]);
        let boundary = centre[i] + (centre[i + 1] - centre[i]) * share;
        segments[i].end = boundary;
        segments[i + 1].start = boundary;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::phonemes::Phoneme;

    fn timeline(phonemes: &[(&str, f64)]) -> PhonemeTimeline {
        let mut start = 0.0;
        PhonemeTimeline {
            phonemes: phonemes
                .iter()
                .map(|&(symbol, duration)| {
                    let p = Phoneme {
                        symbol: symbol.into(),
                        start,
                        end: start + duration,
                        pitch: Vec::new(),
                    };
                    start += duration;
                    p
                })
                .collect(),
        }
    }

    fn viseme(symbol: &str) -> Option<String> {
        (symbol != "pau").then(|| symbol.to_uppercase())
    }

    #[test]
    fn short_segments_grow_to_the_hold_and_keep_their_centres_inside() {
        let lips = LipSync::new(
            &timeline(&[("pau", 0.2), ("a", 0.15), ("t", 0.03), ("a", 0.15)]),
            viseme,
            LipSyncOptions::default(),
        );
        let s = lips.segments();
        assert_eq!(s.len(), 4);
        // t (30 ms, centre 0.365) between two 150 ms vowels: its half-width 60 ms against
        // their 75 ms gives boundaries 40 ms either side of its centre.
        assert!((s[2].start - 0.325).abs() < 1e-9, "{:?}", s[2]);
        assert!((s[2].end - 0.405).abs() < 1e-9, "{:?}", s[2]);
        assert_eq!(s[0].end, 0.2, "long neighbours keep their boundary");
        let mut state = FaceState::new();
        lips.add_weights(0.365, &mut state);
        assert!(state.weight("T") > state.weight("A"), "{state:?}");
        let total: f32 = state.weights().map(|(_, w)| w).sum();
        assert!((total - 1.0).abs() < 1e-5);
    }

    #[test]
    fn weights_are_continuous_and_rest_shows_nothing() {
        let lips = LipSync::new(
            &timeline(&[("pau", 0.5), ("a", 0.2), ("pau", 0.5)]),
            viseme,
            LipSyncOptions::default(),
        );
        let weight = |t: f64| {
            let mut state = FaceState::new();
            lips.add_weights(t, &mut state);
            state.weight("A")
        };
        assert_eq!(weight(0.0), 0.0);
        assert!(
            weight(0.6) > 0.99,
            "mid-vowel: the vowel, all but its neighbours' tails"
        );
        assert!((weight(0.5) - 0.5).abs() < 1e-6, "half at the boundary");
        let mut previous = weight(0.0);
        for i in 1..=1200 {
            let w = weight(f64::from(i) * 0.001);
            assert!(
                (w - previous).abs() < 0.05,
                "jump at {i} ms: {previous} -> {w}"
            );
            previous = w;
        }
    }
}
