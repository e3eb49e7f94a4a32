//! Write a deformer in your own crate, register it statically, and compare it with Xface's
//! raised cosine on the same FAP input.
//!
//! ```sh
//! cargo run -p xface-host --example compare_own_deformer
//! ```

use std::sync::Arc;

use xface_host::compare::report::{summarise, table};
use xface_host::compare::{Contender, compare, load_contenders};
use xface_host::prelude::*;

/// A tent falloff: each influence moves its zone by `1 − d / d_max` of its displacement.
struct Tent;

impl Deformer for Tent {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "tent",
            "0.1.0",
            "linear falloff over each feature point's zone",
        )
    }

    fn bind(
        &self,
        region: &Region,
        _: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let mut rows = vec![Vec::new(); region.vertices.len()];
        for (i, influence) in region.influences.iter().enumerate() {
            let point = &region.points[influence.point as usize];
            let distance = |v: &u32| {
                let p = region.vertices[*v as usize];
                influence.falloff.distance(point.position, p)
            };
            let d_max = point.zone.iter().map(distance).fold(f32::EPSILON, f32::max);
            for v in &point.zone {
                rows[*v as usize].push((i as u32, 1.0 - distance(v) / d_max));
            }
        }
        let weights = SparseWeights::from_rows(region.influences.len(), rows);
        Ok(Box::new(LinearDeformer(weights)))
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut registry = Registry::with_builtins();
    registry.register_deformer(Arc::new(Tent), Origin::BuiltIn)?;

    // One animation, sampled once: every contender plays exactly these states.
    let fap = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/examples/hello.fap");
    let mut sampler = Sampler::of(open_fap(fap, Sampling::Hold)?, None, None)?;
    let states = sampler.states()?;

    let file = ConfigFile::read_or_builtin(None)?;
    let contenders = ["raised-cosine", "tent"].map(|name| Contender {
        label: name.to_owned(),
        choice: DeformerChoice::new(name, None).expect("no params"),
    });
    let loaded = load_contenders(&file, &registry, &contenders, None)?;
    let fps = sampler.timing().fps();
    let results = compare(loaded, &registry, &states, fps, 0, &|| {})?;
    let summary = summarise(&results, Vec::new(), Vec::new(), fps, &[], 0);
    print!("{}", table(&summary));
    Ok(())
}
