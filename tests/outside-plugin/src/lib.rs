//! `outside-tent`: each influence moves its zone by `1 − d / d_max` of its displacement.

use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, LinearDeformer, PluginInfo, Region, SparseWeights,
};

/// The deformer.
pub struct Tent;

impl Deformer for Tent {
    fn info(&self) -> PluginInfo {
        PluginInfo::new("outside-tent", "0.1.0", "a linear falloff, built outside the workspace")
    }

    fn bind(&self, region: &Region, _: Option<&str>) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let mut rows = vec![Vec::new(); region.vertices.len()];
        for (i, influence) in region.influences.iter().enumerate() {
            let point = &region.points[influence.point as usize];
            let distance = |v: &u32| {
                influence
                    .falloff
                    .distance(point.position, region.vertices[*v as usize])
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

xface_plugin_api::export_deformers!(Tent);
