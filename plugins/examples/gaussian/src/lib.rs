//! `gaussian`: an example deformer plugin for Xface-rs, built as a dynamic library.
//!
//! Each FAP influence spreads its feature point's displacement over the point's zone with the
//! weight `exp(−d² / 2σ²) · (1 − (d/d_max)²)²`, where `d` is the distance from the point (with
//! the influence's falloff metric), `d_max` that of the farthest zone vertex and
//! `σ = sigma · d_max`. The second factor takes the bell exactly to 0 at the zone's edge, so
//! the region meets the still skin without a step. The weight is 1 at the point, so the point
//! moves by its control displacement, like under every deformer.
//!
//! Copy this crate to write your own: change the weights in `bind`, keep the rest.

use serde::Deserialize;
use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, LinearDeformer, PluginInfo, Region, SparseWeights,
    export_deformers, parse_params,
};

/// The deformer.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gaussian;

/// Its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaussianParams {
    /// Width of the bell as a fraction of the zone's radius.
    pub sigma: f32,
}

impl Default for GaussianParams {
    fn default() -> Self {
        GaussianParams { sigma: 0.4 }
    }
}

impl Deformer for Gaussian {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "gaussian",
            env!("CARGO_PKG_VERSION"),
            "example plugin: a Gaussian bell over each feature point's zone, tapered to 0 at its edge",
        )
        .param("sigma", "0.4", "width of the bell as a fraction of the zone's radius")
    }

    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let params: GaussianParams = parse_params(params)?;
        if !(params.sigma.is_finite() && params.sigma > 0.0) {
            return Err(DeformerError::param(
                "sigma",
                format!("must be above 0, found {}", params.sigma),
            ));
        }
        let mut rows: Vec<Vec<(u32, f32)>> = vec![Vec::new(); region.vertices.len()];
        for (i, influence) in region.influences.iter().enumerate() {
            let point = &region.points[influence.point as usize];
            let distance = |v: u32| {
                influence
                    .falloff
                    .distance(point.position, region.vertices[v as usize])
            };
            let d_max = point
                .zone
                .iter()
                .map(|&v| distance(v))
                .fold(0.0f32, f32::max);
            if d_max == 0.0 {
                // A zone at one distance from its point (a uniform falloff): it moves whole.
                point
                    .zone
                    .iter()
                    .for_each(|&v| rows[v as usize].push((i as u32, 1.0)));
                continue;
            }
            let sigma = params.sigma * d_max;
            for &v in &point.zone {
                let d = distance(v);
                let taper = (1.0 - (d / d_max).powi(2)).powi(2);
                rows[v as usize].push((i as u32, (-d * d / (2.0 * sigma * sigma)).exp() * taper));
            }
        }
        Ok(Box::new(LinearDeformer(SparseWeights::from_rows(
            region.influences.len(),
            rows,
        ))))
    }
}

export_deformers!(Gaussian);

#[cfg(test)]
mod tests {
    use xface_plugin_api::{ControlPoint, Falloff, InfluenceSpec};

    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults() {
        let info = Gaussian.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<GaussianParams>(&info),
            Ok(())
        );
    }

    #[test]
    fn the_point_moves_fully_and_the_edge_not_at_all() {
        let region = Region {
            name: "line".into(),
            vertices: vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            points: vec![ControlPoint {
                name: "2.1".into(),
                position: [0.0; 3],
                vertex: Some(0),
                zone: vec![0, 1, 2],
            }],
            influences: vec![InfluenceSpec {
                point: 0,
                falloff: Falloff::Spherical,
                weight: 0.5,
                fap: 3,
            }],
            ..Region::default()
        };
        let bound = Gaussian.bind(&region, Some("(sigma: 0.5)")).unwrap();
        let mut out = [[0.0; 3]; 3];
        bound.apply(&[[0.0, -2.0, 0.0]], &mut out).unwrap();
        assert_eq!(out[0], [0.0, -2.0, 0.0]);
        // d = 1, d_max = 2, sigma = 1: exp(-1/2) * (1 - 1/4)^2.
        assert!((out[1][1] + 2.0 * (-0.5f32).exp() * 0.5625).abs() < 1e-6);
        assert_eq!(out[2], [0.0; 3]);
        assert!(Gaussian.bind(&region, Some("(sigma: 0)")).is_err());
    }
}
