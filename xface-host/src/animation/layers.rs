//! Several sources at once, bottom to top, each combined with what is below it by its mode.
//!
//! - [`LayerMode::Set`]: every FAP the layer sets replaces the value below; every morph weight
//!   it sets (non-zero) replaces the weight of that name below. What it leaves unset shows
//!   through. (HMI's "set a configuration".)
//! - [`LayerMode::Add`]: FAPs add to the value below (an absent FAP counts as 0); weights add.
//!
//! FAP 1 and FAP 2 of a layer replace those below under either mode. The layered source lasts
//! as long as its longest layer that ends, and takes the frame rate of its first layer that
//! has one.

use xface_plugin_api::{AnimationSource, FaceState, SourceError, SourceTiming};

/// How a layer combines with the layers below it.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum LayerMode {
    /// What the layer sets replaces what is below.
    Set,
    /// What the layer sets adds to what is below.
    Add,
}

/// Sources layered bottom to top.
pub struct Layered {
    layers: Vec<(Box<dyn AnimationSource>, LayerMode)>,
    scratch: FaceState,
}

impl Layered {
    /// No layers yet.
    pub fn new() -> Layered {
        Layered {
            layers: Vec::new(),
            scratch: FaceState::new(),
        }
    }

    /// Puts a source on top.
    pub fn push(&mut self, source: Box<dyn AnimationSource>, mode: LayerMode) {
        self.layers.push((source, mode));
    }

    /// Number of layers.
    pub fn len(&self) -> usize {
        self.layers.len()
    }

    /// True without layers.
    pub fn is_empty(&self) -> bool {
        self.layers.is_empty()
    }
}

impl Default for Layered {
    fn default() -> Self {
        Layered::new()
    }
}

/// Combines `layer` into `below` by `mode`.
pub(crate) fn combine(below: &mut FaceState, layer: &FaceState, mode: LayerMode) {
    for (fap, value) in layer.faps.low_level() {
        let value = match mode {
            LayerMode::Set => value,
            LayerMode::Add => below.faps.value_or_zero(fap) + value,
        };
        below.faps.set(fap, value);
    }
    if let Some(viseme) = layer.faps.viseme() {
        below.faps.set_viseme(Some(viseme));
    }
    if let Some(expression) = layer.faps.expression() {
        below.faps.set_expression(Some(expression));
    }
    for (name, w) in layer.weights() {
        match mode {
            LayerMode::Set => below.set_weight(name, w),
            LayerMode::Add => below.add_weight(name, w),
        }
    }
}

impl AnimationSource for Layered {
    fn timing(&self) -> SourceTiming {
        let timings: Vec<SourceTiming> = self.layers.iter().map(|(s, _)| s.timing()).collect();
        SourceTiming {
            duration: timings.iter().filter_map(|t| t.duration).reduce(f64::max),
            frame_rate: timings.iter().find_map(|t| t.frame_rate),
        }
    }

    fn sample(&mut self, time: f64, state: &mut FaceState) -> Result<(), SourceError> {
        for (source, mode) in &mut self.layers {
            self.scratch.clear();
            source.sample(time, &mut self.scratch)?;
            combine(state, &self.scratch, *mode);
        }
        Ok(())
    }

    fn seek(&mut self, time: f64) -> Result<(), SourceError> {
        self.layers.iter_mut().try_for_each(|(s, _)| s.seek(time))
    }

    fn reset(&mut self) -> Result<(), SourceError> {
        self.layers.iter_mut().try_for_each(|(s, _)| s.reset())
    }

    fn notices(&mut self) -> Vec<String> {
        self.layers
            .iter_mut()
            .flat_map(|(s, _)| s.notices())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use xface_plugin_api::FapId;

    fn state(faps: &[(u32, f32)], weights: &[(&str, f32)]) -> FaceState {
        let mut s = FaceState::new();
        for &(n, v) in faps {
            s.faps.set(FapId::new(n).unwrap(), v);
        }
        for &(name, w) in weights {
            s.set_weight(name, w);
        }
        s
    }

    #[test]
    fn set_replaces_what_it_sets_and_add_adds() {
        let below = state(&[(3, 100.0), (19, 50.0)], &[("joy", 1.0)]);
        let layer = state(&[(19, 500.0), (48, 10.0)], &[("blink", 0.5), ("joy", 0.2)]);
        let mut set = below.clone();
        combine(&mut set, &layer, LayerMode::Set);
        assert_eq!(set, {
            let mut s = state(&[(3, 100.0), (19, 500.0), (48, 10.0)], &[("joy", 0.2)]);
            s.set_weight("blink", 0.5);
            s
        });
        let mut add = below;
        combine(&mut add, &layer, LayerMode::Add);
        assert_eq!(add.faps.get(FapId::new(19).unwrap()), Some(550.0));
        assert_eq!(add.faps.get(FapId::new(48).unwrap()), Some(10.0));
        assert_eq!(add.faps.get(FapId::new(3).unwrap()), Some(100.0));
        assert!((add.weight("joy") - 1.2).abs() < 1e-6);
    }
}
