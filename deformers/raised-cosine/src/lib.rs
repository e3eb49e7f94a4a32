//! `raised-cosine`: Xface's deformation (Eq. 1 of the Xface paper), reproduced exactly.
//!
//! Each FAP influence spreads its feature point's displacement over the point's zone with the
//! weight `(1 + cos(π·d/d_max)) / 2`, where `d` is the distance of a zone vertex from the point
//! (Euclidean, or along one axis) and `d_max` that of the farthest zone vertex. Xface writes
//! the weight as `w·(1 + cos(π·d/d_max))` and multiplies by the FAP; the host's control
//! displacement is `2·w·FAP·FAPU·direction`, so the vertex moves by exactly what Xface computes
//! (`DeformableGeometry.cpp`, xface-reference §3.1–3.3). Influences add up, each independently.
//!
//! A `Uniform` falloff (not in Xface) gives every zone vertex the weight 1, for parts that follow
//! a feature point whole.
//!
//! Differences from Xface: no cap on influences per vertex unless
//! `max_influences_per_vertex` is set (8 reproduces Xface's slots, which keep the first eight
//! non-zero influences of a vertex in file order and drop the rest); a zone whose `d_max` is 0
//! is an error naming the feature point, where Xface computes NaN.

use serde::{Deserialize, Serialize};
use xface_plugin_api::{
    BoundDeformer, Deformer, DeformerError, Falloff, LinearDeformer, PluginInfo, Region,
    SparseWeights, parse_params,
};

/// The raised-cosine deformer.
#[derive(Clone, Copy, Debug, Default)]
pub struct RaisedCosine;

/// Parameters of [`RaisedCosine`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RaisedCosineParams {
    /// Keep at most this many non-zero influences per vertex (Xface: 8). `None`: no cap.
    pub max_influences_per_vertex: Option<u32>,
}

/// The influences Xface keeps per vertex (`MAXWEIGHT`, xface-reference §3.2).
pub const XFACE_SLOTS: u32 = 8;

impl RaisedCosineParams {
    /// Xface's own: eight slots per vertex.
    pub const XFACE: RaisedCosineParams = RaisedCosineParams {
        max_influences_per_vertex: Some(XFACE_SLOTS),
    };
}

impl Deformer for RaisedCosine {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "raised-cosine",
            env!("CARGO_PKG_VERSION"),
            "Xface's raised-cosine falloff (1 + cos(pi d / d_max)) / 2 over each feature point's zone, influences added independently",
        )
        .param("max_influences_per_vertex", "None", "keep at most this many non-zero influences per vertex, in config order; 8 reproduces Xface's slots")
    }

    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let params: RaisedCosineParams = parse_params(params)?;
        if params.max_influences_per_vertex == Some(0) {
            return Err(DeformerError::param(
                "max_influences_per_vertex",
                "must be at least 1 (or None for no cap)",
            ));
        }
        Ok(Box::new(LinearDeformer(weights(region, params)?)))
    }
}

/// The weight of every (vertex, influence) pair of a region.
pub fn weights(
    region: &Region,
    params: RaisedCosineParams,
) -> Result<SparseWeights, DeformerError> {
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
        if point.zone.is_empty() {
            continue;
        }
        let uniform = influence.falloff == Falloff::Uniform;
        if d_max == 0.0 && !uniform {
            return Err(DeformerError::Region(format!(
                "the zone of feature point {} (FAP {} influence, {:?} distance) has every vertex at distance 0 from the point, \
                 so the falloff is undefined; widen the zone or use another falloff",
                point.name, influence.fap, influence.falloff
            )));
        }
        for &v in &point.zone {
            let weight = if uniform {
                1.0
            } else {
                0.5 * (1.0 + (std::f32::consts::PI * distance(v) / d_max).cos())
            };
            let row = &mut rows[v as usize];
            // Xface's slots: an influence with zero weight never takes one.
            let full = params
                .max_influences_per_vertex
                .is_some_and(|cap| row.len() >= cap as usize);
            if weight * influence.weight != 0.0 && !full {
                row.push((i as u32, weight));
            }
        }
    }
    Ok(SparseWeights::from_rows(region.influences.len(), rows))
}

#[cfg(feature = "plugin")]
xface_plugin_api::export_deformers!(RaisedCosine);

#[cfg(test)]
mod tests {
    use xface_plugin_api::{ControlPoint, Falloff, InfluenceSpec};

    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults() {
        let info = RaisedCosine.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<RaisedCosineParams>(&info),
            Ok(())
        );
    }

    /// A feature point at the origin with zone vertices along x at 0, 1, 2 and 1.5 up in y.
    fn region(falloff: Falloff) -> Region {
        Region {
            name: "test".into(),
            triangles: Vec::new(),
            vertices: vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [0.0, 1.5, 0.0],
                [5.0, 5.0, 5.0],
            ],
            points: vec![ControlPoint {
                name: "2.1".into(),
                position: [0.0; 3],
                vertex: Some(0),
                zone: vec![0, 1, 2, 3],
            }],
            influences: vec![InfluenceSpec {
                point: 0,
                falloff,
                weight: 0.3,
                fap: 3,
            }],
            boundary: vec![4],
            part_vertices: vec![0, 1, 2, 3, 4],
        }
    }

    fn apply(region: &Region, params: Option<&str>, controls: &[[f32; 3]]) -> Vec<[f32; 3]> {
        let bound = RaisedCosine.bind(region, params).unwrap();
        let mut out = vec![[f32::NAN; 3]; region.vertices.len()];
        bound.apply(controls, &mut out).unwrap();
        out
    }

    #[test]
    fn matches_hand_computed_weights() {
        // Xface's alice: open_jaw = 315 with MNS0 = 30 and weight 0.3 moves the chin by
        // 315 * 30/1024 * 0.3 * 2 = 5.537 units down; the control carries that displacement.
        let chin: f32 = 315.0 * 30.0 / 1024.0 * 0.3 * 2.0;
        assert!((chin - 5.537_109).abs() < 1e-5);
        let out = apply(&region(Falloff::Spherical), None, &[[0.0, -chin, 0.0]]);
        // d_max = 2: d = 0 → 1, d = 1 → 0.5, d = 2 → 0, d = 1.5 → (1 + cos(3π/4)) / 2.
        let expected = [
            1.0,
            0.5,
            0.0,
            (1.0 + (0.75 * std::f32::consts::PI).cos()) / 2.0,
            0.0,
        ];
        for (v, w) in expected.iter().enumerate() {
            assert!(
                (out[v][1] + chin * w).abs() < 1e-6,
                "vertex {v}: {} vs {}",
                out[v][1],
                -chin * w
            );
            assert_eq!(out[v][0], 0.0);
        }
        assert_eq!(out[4], [0.0; 3], "a vertex outside the zone does not move");
    }

    #[test]
    fn axis_falloffs_measure_one_coordinate() {
        // Along y, d_max = 1.5: the vertices on the x axis are at d = 0 and move fully.
        let out = apply(&region(Falloff::AlongY), None, &[[1.0, 0.0, 0.0]]);
        assert_eq!(
            out.iter().map(|v| v[0]).collect::<Vec<_>>(),
            [1.0, 1.0, 1.0, 0.0, 0.0]
        );
    }

    #[test]
    fn a_uniform_falloff_moves_the_whole_zone() {
        let out = apply(&region(Falloff::Uniform), None, &[[0.0, 2.0, 0.0]]);
        assert_eq!(
            out.iter().map(|v| v[1]).collect::<Vec<_>>(),
            [2.0, 2.0, 2.0, 2.0, 0.0]
        );
    }

    #[test]
    fn is_linear() {
        let region = region(Falloff::Spherical);
        let (x, y) = ([1.0, -2.0, 0.5], [0.25, 3.0, -1.0]);
        let combined = [
            2.0 * x[0] - 3.0 * y[0],
            2.0 * x[1] - 3.0 * y[1],
            2.0 * x[2] - 3.0 * y[2],
        ];
        let (fx, fy, fc) = (
            apply(&region, None, &[x]),
            apply(&region, None, &[y]),
            apply(&region, None, &[combined]),
        );
        for v in 0..region.vertices.len() {
            for k in 0..3 {
                assert!((fc[v][k] - (2.0 * fx[v][k] - 3.0 * fy[v][k])).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn the_cap_keeps_the_first_non_zero_influences() {
        let mut region = region(Falloff::Spherical);
        region.influences = (0..4)
            .map(|k| InfluenceSpec {
                point: 0,
                falloff: Falloff::Spherical,
                weight: if k == 0 { 0.0 } else { 0.1 },
                fap: 3,
            })
            .collect();
        let controls = [
            [1.0, 0.0, 0.0],
            [10.0, 0.0, 0.0],
            [100.0, 0.0, 0.0],
            [1000.0, 0.0, 0.0],
        ];
        // A zero-weight influence is dropped (its control is 0 in the host anyway).
        assert_eq!(apply(&region, None, &controls)[0][0], 1110.0);
        // Cap 2: the zero-weight influence takes no slot; the first two others do.
        assert_eq!(
            apply(&region, Some("(max_influences_per_vertex: 2)"), &controls)[0][0],
            110.0
        );
    }

    #[test]
    fn degenerate_zone_and_bad_params_are_errors() {
        let mut region = region(Falloff::AlongZ);
        let err = RaisedCosine.bind(&region, None).err().unwrap();
        assert!(err.to_string().starts_with("the zone of feature point 2.1 (FAP 3 influence, AlongZ distance) has every vertex at distance 0"), "{err}");
        region.influences[0].falloff = Falloff::Spherical;
        let err = RaisedCosine
            .bind(&region, Some("(max_influences_per_vertex: 0)"))
            .err()
            .unwrap();
        assert_eq!(
            err.to_string(),
            "param `max_influences_per_vertex`: must be at least 1 (or None for no cap)"
        );
        let err = RaisedCosine
            .bind(&region, Some("(slots: 8)"))
            .err()
            .unwrap();
        assert!(
            matches!(&err, DeformerError::Params(e) if e.position == Some((1, 2))),
            "{err:?}"
        );
    }
}
