//! Morph targets and the rule that blends their channels into one face.
//!
//! A morph target is a shape by name in one channel (viseme, expression, modifier). It is given
//! either as FAP values — then it lands in FAP space, before the deformers, so every deformer
//! plays it — or as meshes, whose per-vertex offsets from rest are added after the deformers.
//!
//! **The blend rule**, the same for every *slot* (one FAP, or one vertex of a mesh target):
//! with the weights `w_i` of a channel's targets and their values `T_i` in that slot,
//! `S = Σ w_i·T_i` and the channel's *claim* on the slot `A = Σ |w_i|` over the targets that
//! move it (`T_i ≠ 0`):
//!
//! - visemes: `V = S / max(1, A)` (weights above 1 in total are averaged), claim `a_V = min(1, A)`;
//! - expressions add up: `E = S` (ARKit-style blendshapes and Xface's expressions alike);
//! - modifiers (blinks, gaze): `M = S / max(1, A)`, claim `a_M = min(1, A)`;
//!
//! and with `B` what the FAPs themselves (or the deformers, for a vertex) give the slot:
//!
//! `out = (B + V + E·(1 − (1 − β)·a_V))·(1 − a_M) + M`.
//!
//! So speech keeps the mouth legible: where a viseme fully claims a slot, an expression keeps
//! only the share β (default 0.3, Xface's lip-area rule `0.7·viseme + 0.3·expression`), and
//! where no viseme is active the expression shows in full. A modifier overrides what it claims
//! (a blink closes the lids whatever the expression holds them at, as Xface's eye channel
//! copies its vertices). Every term is continuous in the weights, so nothing jumps when a
//! channel fades in or out. FAP 1 and FAP 2 in a FAP stream become viseme and expression
//! weights (ISO/IEC 14496-2: `select1·blend/63 + select2·(1 − blend/63)`, and
//! `intensity/63` for each expression).

use std::collections::{BTreeMap, HashMap};

use xface_plugin_api::{FAP_COUNT, FaceState, FapFrame, FapId, Vec3};

use crate::config::{MorphCategory, MorphSource, MorphTargetConfig};
use crate::mesh::Mesh;

/// Names FAP 1 viseme numbers 1–14 may have in a config: ours, then Xface's aliases.
const VISEME_NAMES: [&[&str]; 14] = [
    &["p_b_m", "b"],
    &["f_v", "f"],
    &["T_D", "th"],
    &["t_d", "d"],
    &["k_g", "k"],
    &["tS_dZ_S", "ch"],
    &["s_z", "s"],
    &["n_l", "n"],
    &["r"],
    &["A", "aah"],
    &["e", "eh"],
    &["I", "i", "ee"],
    &["Q", "oh"],
    &["U", "q", "w"],
];

/// Names FAP 2 expression numbers 1–6 may have: ours, then Xface's aliases.
const EXPRESSION_NAMES: [&[&str]; 6] = [
    &["joy", "SmileClosed", "Smile"],
    &["sadness", "Sad"],
    &["anger", "Anger"],
    &["fear", "Fear"],
    &["disgust", "Disgust"],
    &["surprise", "Surprise"],
];

/// Tunable part of the blend rule.
#[derive(Clone, Copy, PartialEq, Debug)]
pub struct BlendRule {
    /// β: the share of an expression kept where a viseme fully claims a slot.
    pub expression_under_speech: f32,
}

impl Default for BlendRule {
    fn default() -> Self {
        BlendRule {
            expression_under_speech: 0.3,
        }
    }
}

/// One morph target, as the face plays it.
#[derive(Clone, Debug)]
struct Target {
    category: MorphCategory,
    /// FAP-defined: the FAPs it sets.
    faps: Vec<(FapId, f32)>,
    /// Mesh-defined: offsets from rest, by slot in [`MorphTargets::vertices`].
    deltas: Vec<(u32, Vec3)>,
}

/// The morph targets of a face.
#[derive(Clone, Debug, Default)]
pub struct MorphTargets {
    targets: Vec<Target>,
    names: Vec<String>,
    by_name: HashMap<String, usize>,
    visemes: [Option<usize>; 14],
    expressions: [Option<usize>; 6],
    /// Face vertices any mesh target moves, ascending.
    pub(super) vertices: Vec<u32>,
    /// The blend rule's parameters.
    pub rule: BlendRule,
}

/// One channel's sums in one slot.
#[derive(Clone, Copy, Default, Debug)]
struct Sums<T> {
    viseme: T,
    viseme_claim: f32,
    expression: T,
    modifier: T,
    modifier_claim: f32,
}

/// Reused per frame, so a frame allocates nothing.
#[derive(Clone, Debug, Default)]
pub(super) struct MorphScratch {
    weights: Vec<(usize, f32)>,
    faps: Vec<Sums<f32>>,
    vertices: Vec<Sums<Vec3>>,
}

impl MorphTargets {
    /// The targets of a config. `meshes` holds the loaded meshes of the mesh-defined ones, one
    /// per face mesh; `rest` and `offsets` place mesh vertices among the face's.
    pub(super) fn new(
        configs: &[MorphTargetConfig],
        meshes: &BTreeMap<String, Vec<Mesh>>,
        rest: &[Vec3],
        offsets: &[usize],
    ) -> MorphTargets {
        let mut all_deltas: Vec<Vec<(u32, Vec3)>> = Vec::new();
        let mut targets = Vec::new();
        for config in configs {
            let (faps, deltas) = match &config.source {
                MorphSource::Faps(values) => (
                    values
                        .iter()
                        .filter_map(|(&n, &v)| FapId::new(n).map(|f| (f, v)))
                        .filter(|(f, v)| !f.is_high_level() && *v != 0.0)
                        .collect(),
                    Vec::new(),
                ),
                MorphSource::Meshes(_) => (
                    Vec::new(),
                    mesh_deltas(meshes.get(&config.name), rest, offsets),
                ),
            };
            all_deltas.push(deltas);
            targets.push(Target {
                category: config.category,
                faps,
                deltas: Vec::new(),
            });
        }
        let mut vertices: Vec<u32> = all_deltas.iter().flatten().map(|&(v, _)| v).collect();
        vertices.sort_unstable();
        vertices.dedup();
        let slot: HashMap<u32, u32> = vertices
            .iter()
            .enumerate()
            .map(|(s, &v)| (v, s as u32))
            .collect();
        for (target, deltas) in targets.iter_mut().zip(all_deltas) {
            target.deltas = deltas.into_iter().map(|(v, d)| (slot[&v], d)).collect();
        }
        let names: Vec<String> = configs.iter().map(|c| c.name.clone()).collect();
        let by_name: HashMap<String, usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        let first_of = |aliases: &[&str]| aliases.iter().find_map(|a| by_name.get(*a).copied());
        MorphTargets {
            visemes: VISEME_NAMES.map(first_of),
            expressions: EXPRESSION_NAMES.map(first_of),
            targets,
            names,
            by_name,
            vertices,
            rule: BlendRule::default(),
        }
    }

    /// The targets' names, in config order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The mesh-defined targets: each one's name and (face vertex, offset from rest) for every
    /// vertex it moves.
    pub(crate) fn mesh_targets(&self) -> Vec<(&str, Vec<(u32, Vec3)>)> {
        self.targets
            .iter()
            .zip(&self.names)
            .filter(|(t, _)| !t.deltas.is_empty())
            .map(|(t, name)| {
                let deltas = t
                    .deltas
                    .iter()
                    .map(|&(slot, d)| (self.vertices[slot as usize], d))
                    .collect();
                (name.as_str(), deltas)
            })
            .collect()
    }

    /// The target FAP 1 viseme number `n` (1–14) plays, if the face has one.
    pub fn viseme_target(&self, n: u8) -> Option<&str> {
        let index = self.visemes.get(usize::from(n).checked_sub(1)?)?;
        index.map(|i| self.names[i].as_str())
    }

    /// The target FAP 2 expression number `n` (1–6) plays, if the face has one.
    pub fn expression_target(&self, n: u8) -> Option<&str> {
        let index = self.expressions.get(usize::from(n).checked_sub(1)?)?;
        index.map(|i| self.names[i].as_str())
    }

    /// Collects the state's weights (and those FAP 1 and FAP 2 ask for) by target index;
    /// names the face does not have are skipped.
    fn collect_weights(&self, state: &FaceState, out: &mut Vec<(usize, f32)>) {
        out.clear();
        for (name, w) in state.weights() {
            if let Some(&i) = self.by_name.get(name) {
                out.push((i, w));
            }
        }
        if let Some(v) = state.faps.viseme() {
            let blend = f32::from(v.blend.min(63)) / 63.0;
            for (select, w) in [(v.select1, blend), (v.select2, 1.0 - blend)] {
                let target = usize::from(select)
                    .checked_sub(1)
                    .and_then(|s| self.visemes.get(s).copied().flatten());
                if let Some(i) = target.filter(|_| w > 0.0) {
                    out.push((i, w));
                }
            }
        }
        if let Some(e) = state.faps.expression() {
            for (select, intensity) in [(e.select1, e.intensity1), (e.select2, e.intensity2)] {
                let target = usize::from(select)
                    .checked_sub(1)
                    .and_then(|s| self.expressions.get(s).copied().flatten());
                if let Some(i) = target.filter(|_| intensity > 0) {
                    out.push((i, f32::from(intensity.min(63)) / 63.0));
                }
            }
        }
    }

    /// The FAP frame the deformers get: the state's low-level FAPs blended with the
    /// FAP-defined targets' (module docs). Returns whether any mesh-defined target is active.
    pub(super) fn fap_frame(
        &self,
        state: &FaceState,
        scratch: &mut MorphScratch,
        frame: &mut FapFrame,
    ) -> bool {
        self.collect_weights(state, &mut scratch.weights);
        *frame = state.faps.clone();
        frame.set_viseme(None);
        frame.set_expression(None);
        if scratch.weights.is_empty() {
            return false;
        }
        scratch.faps.clear();
        scratch.faps.resize(FAP_COUNT, Sums::default());
        let mut meshes_active = false;
        for &(i, w) in &scratch.weights {
            let target = &self.targets[i];
            meshes_active |= !target.deltas.is_empty();
            for &(fap, value) in &target.faps {
                scratch.faps[fap.index()].add(target.category, w, value);
            }
        }
        for fap in FapId::all().filter(|f| !f.is_high_level()) {
            let sums = &scratch.faps[fap.index()];
            if sums.is_empty() {
                continue;
            }
            let base = frame.value_or_zero(fap);
            frame.set(fap, sums.blend(base, &self.rule));
        }
        meshes_active
    }

    /// Adds the mesh-defined targets to `positions` (already deformed), by the same rule, the
    /// deformers' displacement of each vertex counting as its base.
    pub(super) fn add_meshes(
        &self,
        scratch: &mut MorphScratch,
        rest: &[Vec3],
        positions: &mut [Vec3],
    ) {
        scratch.vertices.clear();
        scratch
            .vertices
            .resize(self.vertices.len(), Sums::default());
        for &(i, w) in &scratch.weights {
            let target = &self.targets[i];
            for &(slot, delta) in &target.deltas {
                scratch.vertices[slot as usize].add(target.category, w, delta);
            }
        }
        for (sums, &v) in scratch.vertices.iter().zip(&self.vertices) {
            if sums.is_empty() {
                continue;
            }
            let (p, r) = (&mut positions[v as usize], rest[v as usize]);
            for k in 0..3 {
                p[k] = r[k] + sums.component(k).blend(p[k] - r[k], &self.rule);
            }
        }
    }
}

/// Values a slot can hold: a FAP value or a vertex offset.
trait SlotValue: Copy + Default {
    fn add_scaled(&mut self, w: f32, value: Self);
    fn is_zero(&self) -> bool;
}

impl SlotValue for f32 {
    fn add_scaled(&mut self, w: f32, value: f32) {
        *self += w * value;
    }
    fn is_zero(&self) -> bool {
        *self == 0.0
    }
}

impl SlotValue for Vec3 {
    fn add_scaled(&mut self, w: f32, value: Vec3) {
        (0..3).for_each(|k| self[k] += w * value[k]);
    }
    fn is_zero(&self) -> bool {
        *self == [0.0; 3]
    }
}

impl<T: SlotValue> Sums<T> {
    fn add(&mut self, category: MorphCategory, w: f32, value: T) {
        if value.is_zero() {
            return;
        }
        match category {
            MorphCategory::Viseme => {
                self.viseme.add_scaled(w, value);
                self.viseme_claim += w.abs();
            }
            MorphCategory::Expression => self.expression.add_scaled(w, value),
            MorphCategory::Modifier => {
                self.modifier.add_scaled(w, value);
                self.modifier_claim += w.abs();
            }
        }
    }

    fn is_empty(&self) -> bool {
        self.viseme_claim == 0.0 && self.modifier_claim == 0.0 && self.expression.is_zero()
    }
}

impl Sums<Vec3> {
    fn component(&self, k: usize) -> Sums<f32> {
        Sums {
            viseme: self.viseme[k],
            viseme_claim: self.viseme_claim,
            expression: self.expression[k],
            modifier: self.modifier[k],
            modifier_claim: self.modifier_claim,
        }
    }
}

impl Sums<f32> {
    /// The rule of the module docs for one slot whose own value is `base`.
    fn blend(&self, base: f32, rule: &BlendRule) -> f32 {
        let viseme = self.viseme / self.viseme_claim.max(1.0);
        let speech = self.viseme_claim.min(1.0);
        let modifier = self.modifier / self.modifier_claim.max(1.0);
        let held = self.modifier_claim.min(1.0);
        let expression = self.expression * (1.0 - (1.0 - rule.expression_under_speech) * speech);
        (base + viseme + expression) * (1.0 - held) + modifier
    }
}

/// Offsets from rest of a mesh-defined target, as (face vertex, offset), for the vertices it
/// moves by more than a millionth of the face's size.
fn mesh_deltas(meshes: Option<&Vec<Mesh>>, rest: &[Vec3], offsets: &[usize]) -> Vec<(u32, Vec3)> {
    let Some(meshes) = meshes else {
        return Vec::new();
    };
    let size = rest
        .iter()
        .flat_map(|p| p.iter())
        .fold(0.0f32, |m, c| m.max(c.abs()))
        .max(f32::MIN_POSITIVE);
    let threshold = 1e-6 * size;
    let mut deltas = Vec::new();
    for (m, mesh) in meshes.iter().enumerate() {
        for (local, target) in mesh.positions.iter().enumerate() {
            let v = offsets[m] + local;
            let Some(r) = rest.get(v) else { continue };
            let d = [target[0] - r[0], target[1] - r[1], target[2] - r[2]];
            if d.iter().any(|c| c.abs() > threshold) {
                deltas.push((v as u32, d));
            }
        }
    }
    deltas
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sums(v: f32, a_v: f32, e: f32, m: f32, a_m: f32) -> Sums<f32> {
        Sums {
            viseme: v,
            viseme_claim: a_v,
            expression: e,
            modifier: m,
            modifier_claim: a_m,
        }
    }

    #[test]
    fn the_rule_slot_by_slot() {
        let rule = BlendRule::default();
        // Expression alone shows in full, on top of the FAP stream's own value.
        assert_eq!(sums(0.0, 0.0, 160.0, 0.0, 0.0).blend(40.0, &rule), 200.0);
        // A full viseme keeps 30 % of the expression.
        let speaking = sums(300.0, 1.0, 100.0, 0.0, 0.0).blend(0.0, &rule);
        assert!((speaking - 330.0).abs() < 1e-4, "{speaking}");
        // Half a viseme keeps 65 %.
        let half = sums(150.0, 0.5, 100.0, 0.0, 0.0).blend(0.0, &rule);
        assert!((half - 215.0).abs() < 1e-4, "{half}");
        // Two visemes weighted 1 each average.
        assert_eq!(sums(400.0, 2.0, 0.0, 0.0, 0.0).blend(0.0, &rule), 200.0);
        // A full blink overrides the lids whatever the expression says.
        assert_eq!(sums(0.0, 0.0, 150.0, 1024.0, 1.0).blend(0.0, &rule), 1024.0);
        // Half a blink: halfway between.
        assert_eq!(sums(0.0, 0.0, 150.0, 512.0, 0.5).blend(0.0, &rule), 587.0);
    }
}
