//! `rbf`: compactly supported radial basis functions, solved jointly for a region.
//!
//! The displacement field is `u(x) = Σₖ cₖ φ(|x − xₖ| / s)` with Wendland's C2 function
//! `φ(r) = (1 − r)⁴₊ (4r + 1)` (as in Kojekine et al. 2002), centres `xₖ` at the region's
//! feature points (those with influences) and at its anchors (the region's boundary by
//! default), and support radius `s`. The coefficients solve `Φ c = d` with `d` the points'
//! targets and 0 at the anchors, so every feature point lands exactly on its target and the
//! region fades into the still skin. `φ` is positive definite in 3-D, so the system has a
//! solution whenever the centres are distinct; near-coincident centres make it ill-conditioned,
//! which is reported with the two centres involved.
//!
//! The result is linear in the targets: binding precomputes `W = A Φ⁻¹` (restricted to the
//! feature points' columns), and a frame is one sparse product.

use nalgebra::{DMatrix, DVector};
use serde::Deserialize;
use xface_plugin_api::{
    Anchors, BoundDeformer, Deformer, DeformerError, LinearDeformer, PluginInfo, Region, Vec3,
    parse_params, point_weights_to_influences,
};

/// The RBF deformer.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rbf;

/// Parameters of [`Rbf`].
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RbfParams {
    /// Support radius in mesh units. `None`: the largest distance from a feature point to a
    /// vertex of its own zone, so every zone vertex is reached.
    pub support: Option<f32>,
    /// The vertices held still.
    pub anchors: Anchors,
}

/// Above this condition number the solve is not trusted (f64 keeps ~16 digits; the weights are
/// stored as f32).
const MAX_CONDITION: f64 = 1e10;

/// How close two of the region's edge vertices may be, as a fraction of the support, for both
/// to be anchors.
pub const BOUNDARY_SPACING: f64 = 0.02;

/// The most centres (feature points and anchors) a region's system may have: its dense solve
/// grows with their cube (1000 centres take seconds).
pub const MAX_CENTRES: usize = 1000;

/// The most sweeps of the SVD that checks the conditioning: it converges in a few dozen; a
/// system that has not by then is not one to trust.
const MAX_SVD_ITERATIONS: usize = 10_000;

/// Wendland's C2 function, `(1 − r)⁴₊ (4r + 1)`.
pub fn wendland_c2(r: f64) -> f64 {
    if r >= 1.0 {
        0.0
    } else {
        (1.0 - r).powi(4) * (4.0 * r + 1.0)
    }
}

fn distance(a: Vec3, b: Vec3) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    f64::from(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

impl Deformer for Rbf {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "rbf",
            env!("CARGO_PKG_VERSION"),
            "compactly supported RBF (Wendland C2) interpolating every feature point's target, anchored at the region's boundary",
        )
        .param("support", "None", "support radius in mesh units; None: the largest feature-point-to-zone-vertex distance")
        .param("anchors", "Boundary", "vertices held still: Boundary (the region's edge, thinned to 1/50 of the support apart), None, or Vertices([part indices])")
    }

    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let params: RbfParams = parse_params(params)?;
        Ok(Box::new(LinearDeformer(solve(region, &params)?)))
    }
}

/// A centre of the interpolation: a feature point or an anchor vertex.
struct Centre {
    position: Vec3,
    label: String,
}

fn support(region: &Region, params: &RbfParams) -> Result<f64, DeformerError> {
    if let Some(s) = params.support {
        if !(s.is_finite() && s > 0.0) {
            return Err(DeformerError::param(
                "support",
                format!("must be a distance above 0, found {s}"),
            ));
        }
        return Ok(f64::from(s));
    }
    let reach = region
        .points
        .iter()
        .flat_map(|p| {
            p.zone
                .iter()
                .map(move |&v| distance(p.position, region.vertices[v as usize]))
        })
        .fold(0.0, f64::max);
    if !reach.is_finite() {
        return Err(DeformerError::Region(format!(
            "region `{}`: a zone vertex is infinitely far from its feature point",
            region.name
        )));
    }
    if reach == 0.0 {
        return Err(DeformerError::Region(format!(
            "region `{}`: its zones are empty or have no extent, so there is no default support radius; set `support`",
            region.name
        )));
    }
    Ok(reach)
}

/// Precomputes the weights of a region: rows are vertices, columns influences.
pub fn solve(
    region: &Region,
    params: &RbfParams,
) -> Result<xface_plugin_api::SparseWeights, DeformerError> {
    let s = support(region, params)?;
    let active = region.solved_points();
    let mut centres: Vec<Centre> = active
        .iter()
        .map(|&p| {
            let point = &region.points[p as usize];
            Centre {
                position: point.position,
                label: format!("feature point {}", point.name),
            }
        })
        .collect();
    // The region's edge on a real mesh can have vertices a fraction of a millimetre apart,
    // which make the system singular: of the edge's vertices, those nearer than
    // `BOUNDARY_SPACING` of the support to a centre already taken are left out (held still
    // by their neighbour). Anchors the user lists are all taken.
    let thin = matches!(params.anchors, Anchors::Boundary);
    for v in params.anchors.resolve(region, "anchors")? {
        let position = region.vertices[v as usize];
        let crowded = || {
            centres
                .iter()
                .any(|c| distance(c.position, position) < BOUNDARY_SPACING * s)
        };
        if thin && crowded() {
            continue;
        }
        let label = format!(
            "anchor vertex {}",
            region.part_vertices.get(v as usize).copied().unwrap_or(v)
        );
        centres.push(Centre { position, label });
    }
    if active.is_empty() {
        let rows = vec![Vec::new(); region.vertices.len()];
        return Ok(point_weights_to_influences(region, rows));
    }

    let n = centres.len();
    if n > MAX_CENTRES {
        return Err(DeformerError::param(
            "anchors",
            format!(
                "region `{}` has {n} centres (feature points and anchors); at most {MAX_CENTRES} (xface_rbf::MAX_CENTRES): anchor fewer vertices",
                region.name
            ),
        ));
    }
    let phi = DMatrix::from_fn(n, n, |i, j| {
        wendland_c2(distance(centres[i].position, centres[j].position) / s)
    });
    if phi.iter().any(|v| !v.is_finite()) {
        return Err(DeformerError::Region(format!(
            "region `{}`: the RBF system has values that are not finite (a vertex too far away?)",
            region.name
        )));
    }
    check_conditioning(region, &phi, &centres)?;
    // Φ⁻¹ restricted to the feature points' columns: the anchors' targets are always 0.
    let lu = phi.lu();
    let mut inverse_columns = DMatrix::<f64>::zeros(n, active.len());
    for (column, _) in active.iter().enumerate() {
        let mut unit = DVector::<f64>::zeros(n);
        unit[column] = 1.0;
        let solved = lu.solve(&unit).ok_or_else(|| singular(region))?;
        inverse_columns.set_column(column, &solved);
    }

    let rows = region.vertices.iter().map(|&v| {
        let basis: Vec<(usize, f64)> = centres
            .iter()
            .enumerate()
            .filter_map(|(k, c)| {
                let w = wendland_c2(distance(v, c.position) / s);
                (w != 0.0).then_some((k, w))
            })
            .collect();
        active
            .iter()
            .enumerate()
            .filter_map(|(column, &point)| {
                let w: f64 = basis
                    .iter()
                    .map(|&(k, b)| b * inverse_columns[(k, column)])
                    .sum();
                (w != 0.0).then_some((point, w as f32))
            })
            .collect::<Vec<_>>()
    });
    Ok(point_weights_to_influences(region, rows))
}

fn singular(region: &Region) -> DeformerError {
    DeformerError::Region(format!(
        "region `{}`: the RBF system is singular",
        region.name
    ))
}

/// Rejects a system too ill-conditioned to trust, naming the two closest centres.
fn check_conditioning(
    region: &Region,
    phi: &DMatrix<f64>,
    centres: &[Centre],
) -> Result<(), DeformerError> {
    let singular_values = phi
        .clone()
        .try_svd(false, false, f64::EPSILON, MAX_SVD_ITERATIONS)
        .ok_or_else(|| {
            DeformerError::Region(format!(
                "region `{}`: the RBF system's singular values did not converge",
                region.name
            ))
        })?
        .singular_values;
    let (largest, smallest) = (singular_values.max(), singular_values.min());
    let condition = if smallest > 0.0 {
        largest / smallest
    } else {
        f64::INFINITY
    };
    if condition <= MAX_CONDITION {
        return Ok(());
    }
    let mut closest = (f64::INFINITY, 0, 0);
    for i in 0..centres.len() {
        for j in i + 1..centres.len() {
            let d = distance(centres[i].position, centres[j].position);
            if d < closest.0 {
                closest = (d, i, j);
            }
        }
    }
    let (d, i, j) = closest;
    Err(DeformerError::Region(format!(
        "region `{}`: the RBF system is singular or ill-conditioned (condition number {condition:.3e}): {} and {} are {d} apart; \
         move one of them, or use fewer anchors or a smaller support",
        region.name, centres[i].label, centres[j].label
    )))
}

#[cfg(feature = "plugin")]
xface_plugin_api::export_deformers!(Rbf);

#[cfg(test)]
mod tests {
    use xface_plugin_api::{ControlPoint, Falloff, InfluenceSpec};

    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults() {
        let info = Rbf.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<RbfParams>(&info),
            Ok(())
        );
    }

    /// A 9 x 9 grid of unit spacing; points at (4, 4) and (6, 4) with 3-unit zones; the region
    /// is the grid except its outer ring, which stays outside.
    fn region() -> Region {
        let mut vertices = Vec::new();
        let mut part_vertices = Vec::new();
        for y in 1..8 {
            for x in 1..8 {
                vertices.push([x as f32, y as f32, 0.0]);
                part_vertices.push(y * 9 + x);
            }
        }
        let index = |x: u32, y: u32| (y - 1) * 7 + (x - 1);
        let zone = |cx: f32, cy: f32| -> Vec<u32> {
            (0..vertices.len() as u32)
                .filter(|&v| distance(vertices[v as usize], [cx, cy, 0.0]) <= 3.0)
                .collect()
        };
        let boundary = (0..vertices.len() as u32)
            .filter(|&v| {
                let [x, y, _] = vertices[v as usize];
                x == 1.0 || y == 1.0 || x == 7.0 || y == 7.0
            })
            .collect();
        Region {
            name: "grid".into(),
            triangles: Vec::new(),
            points: vec![
                ControlPoint {
                    name: "2.2".into(),
                    position: [4.0, 4.0, 0.0],
                    vertex: Some(index(4, 4)),
                    zone: zone(4.0, 4.0),
                },
                ControlPoint {
                    name: "2.3".into(),
                    position: [6.0, 4.0, 0.0],
                    vertex: Some(index(6, 4)),
                    zone: zone(6.0, 4.0),
                },
            ],
            influences: vec![
                InfluenceSpec {
                    point: 0,
                    falloff: Falloff::Spherical,
                    weight: 0.5,
                    fap: 4,
                },
                InfluenceSpec {
                    point: 1,
                    falloff: Falloff::Spherical,
                    weight: 0.5,
                    fap: 5,
                },
                InfluenceSpec {
                    point: 1,
                    falloff: Falloff::AlongY,
                    weight: 0.2,
                    fap: 16,
                },
            ],
            vertices,
            boundary,
            part_vertices,
        }
    }

    fn apply(region: &Region, params: Option<&str>, controls: &[Vec3]) -> Vec<Vec3> {
        let bound = Rbf.bind(region, params).unwrap();
        let mut out = vec![[f32::NAN; 3]; region.vertices.len()];
        bound.apply(controls, &mut out).unwrap();
        out
    }

    #[test]
    fn wendland_c2_values() {
        assert_eq!(wendland_c2(0.0), 1.0);
        assert_eq!(wendland_c2(1.0), 0.0);
        assert_eq!(wendland_c2(2.0), 0.0);
        assert!((wendland_c2(0.5) - 0.0625 * 3.0).abs() < 1e-15);
    }

    #[test]
    fn feature_points_reach_their_targets_and_anchors_stay() {
        let region = region();
        let controls = [[0.0, -1.0, 0.0], [0.5, 1.0, 0.0], [0.0, 0.25, 1.0]];
        let out = apply(&region, None, &controls);
        let tolerance = 1e-5 * region.extent();
        let targets = region.point_targets(&controls);
        for (point, target) in region.points.iter().zip(&targets) {
            let moved = out[point.vertex.unwrap() as usize];
            for k in 0..3 {
                assert!(
                    (moved[k] - target[k]).abs() <= tolerance,
                    "{}: {moved:?} vs {target:?}",
                    point.name
                );
            }
        }
        for &b in &region.boundary {
            assert!(
                out[b as usize].iter().all(|c| c.abs() <= tolerance),
                "anchor {b} moved: {:?}",
                out[b as usize]
            );
        }
        // Between the points the field is smooth and in the points' direction.
        assert!(out[(4 - 1) * 7 + 4][1] > 0.0);
    }

    #[test]
    fn edge_vertices_a_hair_apart_are_one_anchor_unless_listed() {
        // A second vertex 10 µm from a corner of the edge, as real meshes have at seams.
        let mut region = region();
        let corner = region.boundary[0];
        let mut beside = region.vertices[corner as usize];
        beside[0] += 1e-5;
        region.vertices.push(beside);
        region.part_vertices.push(81);
        region.boundary.push(region.vertices.len() as u32 - 1);
        let controls = [[0.0, -1.0, 0.0], [0.5, 1.0, 0.0], [0.0, 0.25, 1.0]];
        let out = apply(&region, None, &controls);
        let tolerance = 1e-4 * region.extent();
        for &b in &region.boundary {
            assert!(out[b as usize].iter().all(|c| c.abs() <= tolerance), "{b}");
        }
        let listed = format!(
            "(anchors: Vertices([{}, 81]))",
            region.part_vertices[corner as usize]
        );
        let error = Rbf.bind(&region, Some(&listed)).err().unwrap().to_string();
        assert!(error.contains("singular or ill-conditioned"), "{error}");
    }

    #[test]
    fn is_linear() {
        let region = region();
        let x = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]];
        let y = [[0.5, -1.0, 0.0], [1.0, 1.0, 1.0], [-2.0, 0.0, 0.5]];
        let combined: Vec<Vec3> = x
            .iter()
            .zip(&y)
            .map(|(a, b)| {
                [
                    3.0 * a[0] + 0.5 * b[0],
                    3.0 * a[1] + 0.5 * b[1],
                    3.0 * a[2] + 0.5 * b[2],
                ]
            })
            .collect();
        let (fx, fy, fc) = (
            apply(&region, None, &x),
            apply(&region, None, &y),
            apply(&region, None, &combined),
        );
        for v in 0..region.vertices.len() {
            for k in 0..3 {
                assert!((fc[v][k] - (3.0 * fx[v][k] + 0.5 * fy[v][k])).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn coincident_centres_are_named() {
        let mut region = region();
        region.points[1].position = region.points[0].position;
        let err = Rbf.bind(&region, None).err().unwrap().to_string();
        assert!(
            err.starts_with("region `grid`: the RBF system is singular or ill-conditioned"),
            "{err}"
        );
        assert!(
            err.contains("feature point 2.2 and feature point 2.3 are 0 apart"),
            "{err}"
        );
    }

    #[test]
    fn params_are_checked() {
        let region = region();
        assert_eq!(
            Rbf.bind(&region, Some("(support: -1)"))
                .err()
                .unwrap()
                .to_string(),
            "param `support`: must be a distance above 0, found -1"
        );
        let err = Rbf
            .bind(&region, Some("(anchors: Vertices([0]))"))
            .err()
            .unwrap()
            .to_string();
        assert_eq!(err, "param `anchors`: vertex 0 is not in region `grid`");
        // Explicit anchors in part numbering: the corner (1, 1) is part vertex 10.
        let out = apply(
            &region,
            Some("(anchors: Vertices([10]), support: 4.0)"),
            &[[0.0, 1.0, 0.0], [0.0; 3], [0.0; 3]],
        );
        assert!(out[0][1].abs() < 1e-6);
    }
}
