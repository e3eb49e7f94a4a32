//! `ffd`: Sederberg–Parry free-form deformation, driven by direct manipulation.
//!
//! A trivariate Bernstein lattice of `(l+1)(m+1)(n+1)` control points spans the region's
//! bounding box (plus padding). A vertex at lattice coordinates `(s, t, u)` moves by
//! `Σ Bᵢˡ(s) Bⱼᵐ(t) Bₖⁿ(u) ΔPᵢⱼₖ`. The outer layer of the lattice is fixed; the interior
//! displacements `ΔP` are the minimal-norm solution that puts every feature point exactly on
//! its target (`F ΔP = T`, pseudo-inverse through an SVD), and of those, the one that moves the
//! anchors (the region's boundary by default) least:
//! `ΔP = (I − Q (G Q)⁺ G) F⁺ T` with `Q = I − F⁺F` the projector onto `F`'s null space and `G`
//! the anchors' basis rows. All of it is linear in `T`, so binding precomputes the weights.

use nalgebra::DMatrix;
use serde::Deserialize;
use xface_plugin_api::{
    Anchors, BoundDeformer, Deformer, DeformerError, LinearDeformer, PluginInfo, Region,
    SparseWeights, Vec3, parse_params, point_weights_to_influences,
};

/// The FFD deformer.
#[derive(Clone, Copy, Debug, Default)]
pub struct Ffd;

/// Parameters of [`Ffd`].
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FfdParams {
    /// Lattice cells along x, y and z (Bernstein degrees); the interior has
    /// `(l−1)(m−1)(n−1)` movable control points.
    pub lattice: (u32, u32, u32),
    /// Padding around the region's bounding box, as a fraction of its largest side.
    pub padding: f32,
    /// The vertices moved as little as possible.
    pub anchors: Anchors,
}

impl Default for FfdParams {
    fn default() -> Self {
        FfdParams {
            lattice: (8, 8, 4),
            padding: 0.1,
            anchors: Anchors::Boundary,
        }
    }
}

/// The most movable control points a lattice may have: the anchor solve grows with their cube
/// (a 9 × 9 × 9 lattice, 512, takes about a second a region).
pub const MAX_CONTROL_POINTS: usize = 512;

/// The most sweeps of the SVD of the feature points' basis.
const MAX_SVD_ITERATIONS: usize = 10_000;

/// Relative size below which a singular value counts as zero.
const RANK_TOLERANCE: f64 = 1e-9;

/// How much the anchor fit is damped, relative to its scale: lattice motion the anchors do not
/// constrain stays small instead of growing without bound.
const DAMPING: f64 = 1e-3;

impl Deformer for Ffd {
    fn info(&self) -> PluginInfo {
        PluginInfo::new(
            "ffd",
            env!("CARGO_PKG_VERSION"),
            "Sederberg-Parry free-form deformation; the lattice is solved so every feature point reaches its target, outer layer fixed",
        )
        .param("lattice", "(8, 8, 4)", "lattice cells along x, y, z (Bernstein degrees); more cells, more local")
        .param("padding", "0.1", "space around the region's bounding box, as a fraction of its largest side")
        .param("anchors", "Boundary", "vertices moved as little as possible: Boundary, None, or Vertices([part indices])")
    }

    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError> {
        let params: FfdParams = parse_params(params)?;
        Ok(Box::new(LinearDeformer(solve(region, &params)?)))
    }
}

/// The lattice box and degrees.
struct Lattice {
    low: [f64; 3],
    size: [f64; 3],
    degrees: [usize; 3],
}

impl Lattice {
    fn around(region: &Region, params: &FfdParams) -> Result<Lattice, DeformerError> {
        let (l, m, n) = params.lattice;
        if [l, m, n].iter().any(|&d| !(2..=20).contains(&d)) {
            return Err(DeformerError::param(
                "lattice",
                format!("each count of cells must be 2 to 20, found ({l}, {m}, {n})"),
            ));
        }
        let movable = ((l - 1) * (m - 1) * (n - 1)) as usize;
        if movable > MAX_CONTROL_POINTS {
            return Err(DeformerError::param(
                "lattice",
                format!(
                    "({l}, {m}, {n}) has {movable} movable control points; at most {MAX_CONTROL_POINTS} (xface_ffd::MAX_CONTROL_POINTS, e.g. (9, 9, 9)): the solve grows with their cube"
                ),
            ));
        }
        if !(params.padding.is_finite() && params.padding > 0.0) {
            return Err(DeformerError::param(
                "padding",
                format!(
                    "must be above 0 (so the region is inside the lattice), found {}",
                    params.padding
                ),
            ));
        }
        let mut low = [f64::INFINITY; 3];
        let mut high = [f64::NEG_INFINITY; 3];
        for p in region
            .vertices
            .iter()
            .chain(region.points.iter().map(|p| &p.position))
        {
            for k in 0..3 {
                low[k] = low[k].min(f64::from(p[k]));
                high[k] = high[k].max(f64::from(p[k]));
            }
        }
        let largest = (0..3).map(|k| high[k] - low[k]).fold(0.0, f64::max);
        if largest <= 0.0 || !largest.is_finite() {
            return Err(DeformerError::Region(format!(
                "region `{}` has no extent: its vertices all sit at one point",
                region.name
            )));
        }
        let pad = f64::from(params.padding) * largest;
        let size = [0, 1, 2].map(|k| high[k] - low[k] + 2.0 * pad);
        Ok(Lattice {
            low: [0, 1, 2].map(|k| low[k] - pad),
            size,
            degrees: [l as usize, m as usize, n as usize],
        })
    }

    /// Number of movable (interior) control points.
    fn interior(&self) -> usize {
        self.degrees.iter().map(|d| d - 1).product()
    }

    /// The basis values of a point for the interior control points, in lattice order.
    fn basis(&self, p: Vec3) -> Vec<f64> {
        let coordinate = |k: usize| (f64::from(p[k]) - self.low[k]) / self.size[k];
        let per_axis: [Vec<f64>; 3] = [0, 1, 2].map(|k| {
            (1..self.degrees[k])
                .map(|i| bernstein(self.degrees[k], i, coordinate(k)))
                .collect()
        });
        let mut values = Vec::with_capacity(self.interior());
        for bi in &per_axis[0] {
            for bj in &per_axis[1] {
                for bk in &per_axis[2] {
                    values.push(bi * bj * bk);
                }
            }
        }
        values
    }
}

/// The Bernstein polynomial `C(n, i) tⁱ (1 − t)ⁿ⁻ⁱ`.
pub fn bernstein(n: usize, i: usize, t: f64) -> f64 {
    let binomial = (0..i).fold(1.0, |c, k| c * (n - k) as f64 / (k + 1) as f64);
    binomial * t.powi(i as i32) * (1.0 - t).powi((n - i) as i32)
}

fn basis_matrix(lattice: &Lattice, points: &[Vec3]) -> DMatrix<f64> {
    let mut matrix = DMatrix::zeros(points.len(), lattice.interior());
    for (row, &p) in points.iter().enumerate() {
        for (column, value) in lattice.basis(p).into_iter().enumerate() {
            matrix[(row, column)] = value;
        }
    }
    matrix
}

/// Precomputes the weights of a region: rows are vertices, columns influences.
pub fn solve(region: &Region, params: &FfdParams) -> Result<SparseWeights, DeformerError> {
    let lattice = Lattice::around(region, params)?;
    let active = region.solved_points();
    if active.is_empty() {
        return Ok(point_weights_to_influences(
            region,
            vec![Vec::new(); region.vertices.len()],
        ));
    }
    if active.len() > lattice.interior() {
        return Err(DeformerError::param(
            "lattice",
            format!(
                "{} movable control points cannot place {} feature points; use more cells",
                lattice.interior(),
                active.len()
            ),
        ));
    }
    let positions: Vec<Vec3> = active
        .iter()
        .map(|&p| region.points[p as usize].position)
        .collect();
    let f = basis_matrix(&lattice, &positions);
    if f.iter().any(|v| !v.is_finite()) {
        return Err(DeformerError::Region(format!(
            "region `{}`: the lattice basis has values that are not finite",
            region.name
        )));
    }
    let svd = f
        .clone()
        .try_svd(true, true, f64::EPSILON, MAX_SVD_ITERATIONS)
        .ok_or_else(|| {
            DeformerError::Region(format!(
                "region `{}`: the lattice solve did not converge",
                region.name
            ))
        })?;
    let largest = svd.singular_values.max();
    let smallest = svd.singular_values.min();
    if smallest <= RANK_TOLERANCE * largest {
        return Err(dependent_points(region, &active));
    }
    let f_pinv = svd
        .pseudo_inverse(RANK_TOLERANCE * largest)
        .map_err(|e| DeformerError::Failed(e.to_string()))?;

    let anchors = params.anchors.resolve(region, "anchors")?;
    let map = if anchors.is_empty() {
        f_pinv
    } else {
        let anchor_positions: Vec<Vec3> = anchors
            .iter()
            .map(|&v| region.vertices[v as usize])
            .collect();
        let g = basis_matrix(&lattice, &anchor_positions);
        let d = lattice.interior();
        let q = DMatrix::<f64>::identity(d, d) - &f_pinv * &f;
        // Within F's null space, move the anchors least; damped (μ = DAMPING · ‖GQ‖²) so that
        // lattice directions the anchors barely see are not amplified: minimise
        // ‖G ΔP‖² + μ ‖ΔP‖² subject to F ΔP = T, i.e. y = −(AᵀA + μI)⁻¹ Aᵀ G F⁺ T with A = GQ.
        let a = &g * &q;
        let normal = a.transpose() * &a;
        let mu = DAMPING * normal.norm().max(f64::MIN_POSITIVE);
        let damped = (normal + DMatrix::<f64>::identity(d, d) * mu)
            .cholesky()
            .ok_or_else(|| {
                DeformerError::Failed("the damped anchor system is not positive definite".into())
            })?;
        let correction = damped.solve(&(a.transpose() * &g));
        (DMatrix::<f64>::identity(d, d) - correction) * f_pinv
    };

    let vertex_basis = basis_matrix(&lattice, &region.vertices);
    let weights = vertex_basis * map;
    let rows = (0..region.vertices.len()).map(|v| {
        active
            .iter()
            .enumerate()
            .filter_map(|(column, &point)| {
                let w = weights[(v, column)] as f32;
                (w != 0.0).then_some((point, w))
            })
            .collect::<Vec<_>>()
    });
    Ok(point_weights_to_influences(region, rows))
}

/// The feature points cannot be placed independently (two coincide, or the lattice cannot
/// tell them apart): names the closest pair.
fn dependent_points(region: &Region, active: &[u32]) -> DeformerError {
    let mut closest = (f32::INFINITY, 0, 0);
    for (a, &i) in active.iter().enumerate() {
        for &j in &active[a + 1..] {
            let (p, q) = (
                region.points[i as usize].position,
                region.points[j as usize].position,
            );
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            if d < closest.0 {
                closest = (d, i, j);
            }
        }
    }
    let (d, i, j) = closest;
    DeformerError::Region(format!(
        "region `{}`: the lattice cannot move the feature points independently; the closest are {} and {}, {d} apart \
         (move them apart or use more lattice cells)",
        region.name, region.points[i as usize].name, region.points[j as usize].name
    ))
}

#[cfg(feature = "plugin")]
xface_plugin_api::export_deformers!(Ffd);

#[cfg(test)]
mod tests {
    use xface_plugin_api::{ControlPoint, Falloff, InfluenceSpec};

    use super::*;

    #[test]
    fn the_listed_param_defaults_are_the_defaults() {
        let info = Ffd.info();
        assert_eq!(
            xface_plugin_api::testing::check_param_defaults::<FfdParams>(&info),
            Ok(())
        );
    }

    /// A bumpy 9 x 9 grid; points at (4, 4) and (6, 5); the outer ring is the boundary.
    fn region() -> Region {
        let mut vertices = Vec::new();
        for y in 0..9 {
            for x in 0..9 {
                vertices.push([x as f32, y as f32, ((x * y) % 3) as f32 * 0.2]);
            }
        }
        let at = |x: usize, y: usize| (y * 9 + x) as u32;
        let boundary = (0..81u32)
            .filter(|v| [0, 8].contains(&(v % 9)) || [0, 8].contains(&(v / 9)))
            .collect();
        let everything: Vec<u32> = (0..81).collect();
        Region {
            name: "grid".into(),
            triangles: Vec::new(),
            points: vec![
                ControlPoint {
                    name: "8.3".into(),
                    position: vertices[at(4, 4) as usize],
                    vertex: Some(at(4, 4)),
                    zone: everything.clone(),
                },
                ControlPoint {
                    name: "8.4".into(),
                    position: vertices[at(6, 5) as usize],
                    vertex: Some(at(6, 5)),
                    zone: everything,
                },
            ],
            influences: vec![
                InfluenceSpec {
                    point: 0,
                    falloff: Falloff::Spherical,
                    weight: 0.5,
                    fap: 53,
                },
                InfluenceSpec {
                    point: 1,
                    falloff: Falloff::Spherical,
                    weight: 0.5,
                    fap: 54,
                },
            ],
            part_vertices: (0..81).collect(),
            vertices,
            boundary,
        }
    }

    fn apply(region: &Region, params: Option<&str>, controls: &[Vec3]) -> Vec<Vec3> {
        let bound = Ffd.bind(region, params).unwrap();
        let mut out = vec![[f32::NAN; 3]; region.vertices.len()];
        bound.apply(controls, &mut out).unwrap();
        out
    }

    #[test]
    fn bernstein_is_a_partition_of_unity() {
        for t in [0.0, 0.3, 0.71, 1.0] {
            let sum: f64 = (0..=5).map(|i| bernstein(5, i, t)).sum();
            assert!((sum - 1.0).abs() < 1e-12);
        }
        assert!((bernstein(2, 1, 0.5) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn feature_points_reach_their_targets() {
        let region = region();
        let controls = [[1.0, -0.5, 0.2], [0.0, 1.0, -1.0]];
        for params in [None, Some("(anchors: None)"), Some("(lattice: (4, 4, 2))")] {
            let out = apply(&region, params, &controls);
            let tolerance = 1e-5 * region.extent();
            for (point, target) in region.points.iter().zip(region.point_targets(&controls)) {
                let moved = out[point.vertex.unwrap() as usize];
                for k in 0..3 {
                    assert!(
                        (moved[k] - target[k]).abs() <= tolerance,
                        "{params:?} {}: {moved:?} vs {target:?}",
                        point.name
                    );
                }
            }
        }
    }

    #[test]
    fn anchors_hold_the_boundary_down() {
        let region = region();
        let controls = [[0.0, 2.0, 0.0], [0.0, 2.0, 0.0]];
        let boundary_motion = |out: &[Vec3]| {
            region
                .boundary
                .iter()
                .map(|&b| out[b as usize][1].abs())
                .fold(0.0f32, f32::max)
        };
        let anchored = boundary_motion(&apply(&region, None, &controls));
        let free = boundary_motion(&apply(&region, Some("(anchors: None)"), &controls));
        assert!(anchored < 0.5 * free, "anchored {anchored} vs free {free}");
    }

    #[test]
    fn is_linear() {
        let region = region();
        let (x, y) = (
            [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]],
            [[0.0, 0.5, 1.0], [-1.0, 0.0, 0.0]],
        );
        let combined: Vec<Vec3> = x
            .iter()
            .zip(&y)
            .map(|(a, b)| [a[0] - 2.0 * b[0], a[1] - 2.0 * b[1], a[2] - 2.0 * b[2]])
            .collect();
        let (fx, fy, fc) = (
            apply(&region, None, &x),
            apply(&region, None, &y),
            apply(&region, None, &combined),
        );
        for v in 0..region.vertices.len() {
            for k in 0..3 {
                assert!((fc[v][k] - (fx[v][k] - 2.0 * fy[v][k])).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn bad_params_and_coincident_points_are_errors() {
        let mut region = region();
        let message = |r: &Region, p| Ffd.bind(r, p).err().unwrap().to_string();
        assert_eq!(
            message(&region, Some("(lattice: (1, 4, 4))")),
            "param `lattice`: each count of cells must be 2 to 20, found (1, 4, 4)"
        );
        assert_eq!(
            message(&region, Some("(padding: 0)")),
            "param `padding`: must be above 0 (so the region is inside the lattice), found 0"
        );
        region.points[1].position = region.points[0].position;
        let err = message(&region, None);
        assert!(err.starts_with("region `grid`: the lattice cannot move the feature points independently; the closest are 8.3 and 8.4, 0 apart"), "{err}");
    }
}
