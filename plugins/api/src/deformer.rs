//! The deformer plugin interface: a factory that binds to a region once, and a bound deformer
//! that maps control displacements to vertex displacements every frame.
//!
//! Shapes, as in libigl's precompute/solve split:
//! - `bind(region, params)` runs once per region at load: `region.vertices` is `#V` rest
//!   positions, `region.points` the feature points, `region.influences` the `#I` control
//!   channels (one per FAP influence).
//! - `apply(influence_displacements, out)` runs per frame: `#I` control displacements in,
//!   `#V` vertex displacements out (overwritten, not added).
//!
//! The host computes the control displacements, the same way for every deformer: influence
//! `i` of feature point `p` moves `p` by `2·weight·FAP·FAPU·direction`. A deformer decides only
//! how that spreads over the region.

use std::fmt;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A point or displacement, `[x, y, z]`, in the MPEG-4 face frame (+x the face's left, +y up,
/// +z toward the viewer), in mesh units.
pub type Vec3 = [f32; 3];

/// How a raised-cosine falloff measures distance from its feature point (Xface's
/// `RaisedCosInfluence` types). Other deformers may ignore it.
#[repr(u8)]
#[derive(
    Clone, Copy, PartialEq, Eq, Hash, Debug, Default, Serialize, Deserialize, abi_stable::StableAbi,
)]
pub enum Falloff {
    /// Euclidean distance (`RaisedCosInfluenceSph`).
    #[default]
    Spherical,
    /// Distance along x only (`RaisedCosInfluenceWaveX`).
    AlongX,
    /// Distance along y only (`RaisedCosInfluenceWaveY`).
    AlongY,
    /// Distance along z only (`RaisedCosInfluenceWaveZ`).
    AlongZ,
    /// No falloff: every vertex of the zone moves with the point, as a part that follows a
    /// feature point whole (the lower teeth following the jaw). Not in Xface.
    Uniform,
}

impl Falloff {
    /// The distance between two points under this metric.
    pub fn distance(self, a: Vec3, b: Vec3) -> f32 {
        let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        match self {
            Falloff::Spherical => (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(),
            Falloff::AlongX => d[0].abs(),
            Falloff::AlongY => d[1].abs(),
            Falloff::AlongZ => d[2].abs(),
            Falloff::Uniform => 0.0,
        }
    }
}

/// A feature point of a region.
#[derive(Clone, PartialEq, Debug)]
pub struct ControlPoint {
    /// Its MPEG-4 name, e.g. `2.1`, for messages.
    pub name: String,
    /// Rest position.
    pub position: Vec3,
    /// Its vertex, as an index into [`Region::vertices`], when the region contains it.
    pub vertex: Option<u32>,
    /// Its zone of influence: indices into [`Region::vertices`], ascending.
    pub zone: Vec<u32>,
}

/// One FAP influence on a feature point: a control channel.
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Debug, abi_stable::StableAbi)]
pub struct InfluenceSpec {
    /// The feature point it moves: an index into [`Region::points`].
    pub point: u32,
    /// Distance metric for falloffs.
    pub falloff: Falloff,
    /// The config's weight (already part of the control displacement; given for deformers
    /// that, like Xface, treat zero-weight influences specially).
    pub weight: f32,
    /// The FAP number, 3 to 68 (for messages).
    pub fap: u8,
}

/// What a deformer binds to: the rest geometry of one region.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct Region {
    /// The region's name in the config, for messages.
    pub name: String,
    /// Rest positions of the region's vertices (the union of its zones).
    pub vertices: Vec<Vec3>,
    /// The part's triangles whose three corners are all region vertices, as indices into
    /// [`Region::vertices`] (for deformers that need the surface: harmonic or biharmonic
    /// weights, geodesic distances).
    pub triangles: Vec<[u32; 3]>,
    /// The region's feature points.
    pub points: Vec<ControlPoint>,
    /// The control channels, in config order.
    pub influences: Vec<InfluenceSpec>,
    /// Region vertices with an edge to a vertex of the part outside the region: where the
    /// deformation must fade to nothing. Indices into [`Region::vertices`].
    pub boundary: Vec<u32>,
    /// Each region vertex's index in its part, as the config counts vertices (file order), so
    /// params that name vertices can be read.
    pub part_vertices: Vec<u32>,
}

impl Region {
    /// The feature points a solving deformer (one that fits every point at once) interpolates:
    /// those with an influence that is not [`Falloff::Uniform`]. A Uniform influence makes its
    /// zone follow the point whole, under any deformer ([`point_weights_to_influences`] adds
    /// it), so a point with only such influences is nothing to fit.
    pub fn solved_points(&self) -> Vec<u32> {
        (0..self.points.len() as u32)
            .filter(|&p| {
                self.influences
                    .iter()
                    .any(|i| i.point == p && i.falloff != Falloff::Uniform)
            })
            .collect()
    }

    /// Sums the control displacements of each feature point: where each point should move.
    pub fn point_targets(&self, influence_displacements: &[Vec3]) -> Vec<Vec3> {
        let mut targets = vec![[0.0; 3]; self.points.len()];
        for (influence, d) in self.influences.iter().zip(influence_displacements) {
            let target = &mut targets[influence.point as usize];
            (0..3).for_each(|k| target[k] += d[k]);
        }
        targets
    }

    /// The diagonal of the region's bounding box: its size, for tolerances and defaults.
    pub fn extent(&self) -> f32 {
        let positions = self
            .vertices
            .iter()
            .chain(self.points.iter().map(|p| &p.position));
        let mut low = [f32::INFINITY; 3];
        let mut high = [f32::NEG_INFINITY; 3];
        for p in positions {
            for k in 0..3 {
                low[k] = low[k].min(p[k]);
                high[k] = high[k].max(p[k]);
            }
        }
        if low[0] > high[0] {
            return 0.0;
        }
        ((high[0] - low[0]).powi(2) + (high[1] - low[1]).powi(2) + (high[2] - low[2]).powi(2))
            .sqrt()
    }
}

/// Which region vertices a deformer holds still, so the region blends into the skin around it:
/// a common parameter of deformers that solve for all control points at once.
#[derive(Clone, PartialEq, Eq, Debug, Default, Serialize, Deserialize)]
pub enum Anchors {
    /// The region's boundary ([`Region::boundary`]).
    #[default]
    Boundary,
    /// None.
    None,
    /// These vertices, as the config counts them in the part.
    Vertices(Vec<u32>),
}

impl Anchors {
    /// The anchored vertices as indices into [`Region::vertices`], minus those where a feature
    /// point of the region sits (a point that moves cannot also stay still), and keeping one of
    /// vertices that share a position (the two lips of a closed mouth): they would hold the
    /// same still target twice, which adds nothing and makes a solve singular.
    pub fn resolve(&self, region: &Region, param: &str) -> Result<Vec<u32>, DeformerError> {
        let mut anchors = match self {
            Anchors::Boundary => region.boundary.clone(),
            Anchors::None => Vec::new(),
            Anchors::Vertices(vertices) => vertices
                .iter()
                .map(|&v| {
                    region
                        .part_vertices
                        .iter()
                        .position(|&p| p == v)
                        .map(|i| i as u32)
                        .ok_or_else(|| {
                            DeformerError::param(
                                param,
                                format!("vertex {v} is not in region `{}`", region.name),
                            )
                        })
                })
                .collect::<Result<_, _>>()?,
        };
        anchors.retain(|a| !region.points.iter().any(|p| p.vertex == Some(*a)));
        anchors.sort_unstable();
        anchors.dedup();
        let mut kept: Vec<u32> = Vec::with_capacity(anchors.len());
        for a in anchors {
            let position = region.vertices[a as usize];
            if !kept
                .iter()
                .any(|&k| region.vertices[k as usize] == position)
            {
                kept.push(a);
            }
        }
        Ok(kept)
    }
}

/// A parameter of a deformer or source, for `xface plugins list` and editors.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct ParamInfo {
    /// Field name in the params RON.
    pub name: String,
    /// Default value, as RON.
    pub default: String,
    /// What it does.
    pub description: String,
}

impl ParamInfo {
    /// A parameter description.
    pub fn new(name: &str, default: &str, description: &str) -> ParamInfo {
        ParamInfo {
            name: name.to_owned(),
            default: default.to_owned(),
            description: description.to_owned(),
        }
    }
}

/// What a deformer or an animation source says about itself: the registry lists it, editors
/// show it, reports record it.
#[derive(Clone, PartialEq, Eq, Debug, Default)]
pub struct PluginInfo {
    /// Registry name, e.g. `raised-cosine`: lowercase, words joined by `-`.
    pub name: String,
    /// Version of the implementation.
    pub version: String,
    /// One line on what it does.
    pub description: String,
    /// Its parameters with their defaults.
    pub params: Vec<ParamInfo>,
}

impl PluginInfo {
    /// A plugin without parameters; add them with [`PluginInfo::param`].
    pub fn new(name: &str, version: &str, description: &str) -> PluginInfo {
        PluginInfo {
            name: name.to_owned(),
            version: version.to_owned(),
            description: description.to_owned(),
            params: Vec::new(),
        }
    }

    /// Adds a parameter: its field name, default (as RON) and what it does.
    pub fn param(mut self, name: &str, default: &str, description: &str) -> PluginInfo {
        self.params.push(ParamInfo::new(name, default, description));
        self
    }
}

/// Params text that does not parse or holds a bad value: the one params error of deformers and
/// sources alike.
#[derive(Clone, PartialEq, Eq, Debug)]
pub struct ParamsError {
    /// The parameter at fault, when one is.
    pub param: Option<String>,
    /// What is wrong.
    pub message: String,
    /// Line and column within the params text, when known (from 1).
    pub position: Option<(u32, u32)>,
}

impl ParamsError {
    /// An invalid value for `param`.
    pub fn param(param: &str, message: impl Into<String>) -> ParamsError {
        ParamsError {
            param: Some(param.to_owned()),
            message: message.into(),
            position: None,
        }
    }
}

impl fmt::Display for ParamsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.param {
            Some(param) => write!(f, "param `{param}`: {}", self.message),
            None => write!(f, "params: {}", self.message),
        }
    }
}

impl std::error::Error for ParamsError {}

/// Why a deformer cannot bind to a region.
#[derive(Clone, PartialEq, Eq, Debug)]
#[non_exhaustive]
pub enum DeformerError {
    /// The params are not valid for this deformer.
    Params(ParamsError),
    /// The region cannot be deformed this way (a degenerate zone, a singular system); the
    /// message names the feature points involved.
    Region(String),
    /// The deformer failed (a plugin panicked, an internal error).
    Failed(String),
}

impl DeformerError {
    /// An invalid value for `param`.
    pub fn param(param: &str, message: impl Into<String>) -> DeformerError {
        DeformerError::Params(ParamsError::param(param, message))
    }
}

impl From<ParamsError> for DeformerError {
    fn from(e: ParamsError) -> DeformerError {
        DeformerError::Params(e)
    }
}

impl fmt::Display for DeformerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DeformerError::Params(e) => e.fmt(f),
            DeformerError::Region(message) => f.write_str(message),
            DeformerError::Failed(message) => write!(f, "deformer failed: {message}"),
        }
    }
}

impl std::error::Error for DeformerError {}

/// Parses a deformer's or a source's params from RON, or gives the defaults when there are
/// none. Unknown fields are errors (put `#[serde(deny_unknown_fields, default)]` on the params
/// struct), and optional values may be written without `Some(…)`.
pub fn parse_params<T: DeserializeOwned + Default>(params: Option<&str>) -> Result<T, ParamsError> {
    let Some(text) = params else {
        return Ok(T::default());
    };
    let options =
        ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    options.from_str(text).map_err(|e| ParamsError {
        param: None,
        message: e.code.to_string(),
        position: Some((e.span.start.line as u32, e.span.start.col as u32)),
    })
}

/// A deformation method: says what it is, binds to regions.
pub trait Deformer: Send + Sync {
    /// Its name, version, description and parameters (asked once, when registered).
    fn info(&self) -> PluginInfo;
    /// Precomputes everything that depends on the rest geometry and the params.
    fn bind(
        &self,
        region: &Region,
        params: Option<&str>,
    ) -> Result<Box<dyn BoundDeformer>, DeformerError>;
}

/// A deformer bound to one region.
pub trait BoundDeformer: Send + Sync {
    /// Vertex displacements for control displacements: `influence_displacements` has one entry
    /// per [`Region::influences`], `out` one per [`Region::vertices`] (overwritten).
    fn apply(
        &self,
        influence_displacements: &[Vec3],
        out: &mut [Vec3],
    ) -> Result<(), DeformerError>;

    /// For a linear deformer, the matrix `W` with `out = W · influence_displacements` (the same
    /// scalar weights on x, y and z), so the host can fuse all regions into one product.
    fn linear_weights(&self) -> Option<SparseWeights> {
        None
    }
}

/// A sparse matrix in compressed rows: row `r` holds `columns[row_starts[r]..row_starts[r+1]]`
/// with `values` alongside.
#[derive(Clone, PartialEq, Debug, Default)]
pub struct SparseWeights {
    /// Number of columns.
    pub cols: usize,
    /// Start of each row in `columns`/`values`, plus the end: `rows + 1` entries.
    pub row_starts: Vec<u32>,
    /// Column of each stored entry.
    pub columns: Vec<u32>,
    /// Value of each stored entry.
    pub values: Vec<f32>,
}

impl SparseWeights {
    /// Builds a matrix from its rows, each a list of `(column, value)`; zeros are dropped.
    pub fn from_rows<R: IntoIterator<Item = (u32, f32)>>(
        cols: usize,
        rows: impl IntoIterator<Item = R>,
    ) -> SparseWeights {
        let mut weights = SparseWeights {
            cols,
            row_starts: vec![0],
            columns: Vec::new(),
            values: Vec::new(),
        };
        for row in rows {
            for (column, value) in row {
                if value != 0.0 {
                    weights.columns.push(column);
                    weights.values.push(value);
                }
            }
            weights.row_starts.push(weights.columns.len() as u32);
        }
        weights
    }

    /// Checks that this is a well-formed matrix of `rows` × `cols` with finite values: row
    /// starts from 0, never decreasing, ending at the number of entries; every column below
    /// `cols`. What a host asks of a plugin's weights before it uses them.
    pub fn validate(&self, rows: usize, cols: usize) -> Result<(), String> {
        if self.cols != cols || self.rows() != rows || self.row_starts.len() != rows + 1 {
            return Err(format!(
                "a {} × {} matrix ({} row starts), for {rows} vertices and {cols} influences",
                self.rows(),
                self.cols,
                self.row_starts.len()
            ));
        }
        if self.columns.len() != self.values.len() {
            return Err(format!(
                "{} columns but {} values",
                self.columns.len(),
                self.values.len()
            ));
        }
        if self.row_starts.first() != Some(&0)
            || self.row_starts.windows(2).any(|w| w[0] > w[1])
            || self.row_starts.last().map(|&e| e as usize) != Some(self.values.len())
        {
            return Err("row starts that are not 0, …, the number of entries in order".to_owned());
        }
        if let Some(c) = self.columns.iter().find(|&&c| c as usize >= cols) {
            return Err(format!("column {c}, past the {cols} influences"));
        }
        if let Some(i) = self.values.iter().position(|v| !v.is_finite()) {
            let row = self
                .row_starts
                .partition_point(|&start| start as usize <= i)
                - 1;
            return Err(format!(
                "the weight of vertex {row}, influence {}, is {}",
                self.columns[i], self.values[i]
            ));
        }
        Ok(())
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.row_starts.len().saturating_sub(1)
    }

    /// Number of stored entries.
    pub fn stored(&self) -> usize {
        self.values.len()
    }

    /// Row `r` as `(column, value)` pairs.
    pub fn row(&self, r: usize) -> impl Iterator<Item = (u32, f32)> + '_ {
        let (start, end) = (self.row_starts[r] as usize, self.row_starts[r + 1] as usize);
        self.columns[start..end]
            .iter()
            .copied()
            .zip(self.values[start..end].iter().copied())
    }

    /// `out = W · x`, with the same weights on each coordinate.
    pub fn apply(&self, x: &[Vec3], out: &mut [Vec3]) {
        for (r, slot) in out.iter_mut().enumerate().take(self.rows()) {
            let mut sum = [0.0f32; 3];
            for (c, w) in self.row(r) {
                let v = x[c as usize];
                sum[0] += w * v[0];
                sum[1] += w * v[1];
                sum[2] += w * v[2];
            }
            *slot = sum;
        }
    }
}

/// Fails unless `apply` was given one control displacement per influence and one slot per
/// vertex: the check every bound deformer makes first.
pub fn check_sizes(
    influences: usize,
    vertices: usize,
    influence_displacements: &[Vec3],
    out: &[Vec3],
) -> Result<(), DeformerError> {
    if influence_displacements.len() == influences && out.len() == vertices {
        return Ok(());
    }
    Err(DeformerError::Failed(format!(
        "expected {influences} control displacements and {vertices} vertices, got {} and {}",
        influence_displacements.len(),
        out.len()
    )))
}

/// A bound deformer given by its weights: what every linear deformer returns from `bind`.
pub struct LinearDeformer(pub SparseWeights);

impl BoundDeformer for LinearDeformer {
    fn apply(
        &self,
        influence_displacements: &[Vec3],
        out: &mut [Vec3],
    ) -> Result<(), DeformerError> {
        check_sizes(self.0.cols, self.0.rows(), influence_displacements, out)?;
        self.0.apply(influence_displacements, out);
        Ok(())
    }

    fn linear_weights(&self) -> Option<SparseWeights> {
        Some(self.0.clone())
    }
}

/// Expands per-point weights (a deformer that moves each vertex by a mix of the feature points'
/// targets) to per-influence weights: every influence of a point shares the point's weight,
/// but for [`Falloff::Uniform`] influences, which move the point's whole zone by weight 1.
pub fn point_weights_to_influences(
    region: &Region,
    rows: impl IntoIterator<Item = Vec<(u32, f32)>>,
) -> SparseWeights {
    let mut by_point: Vec<Vec<u32>> = vec![Vec::new(); region.points.len()];
    let mut uniform: Vec<Vec<(u32, f32)>> = vec![Vec::new(); region.vertices.len()];
    for (i, influence) in region.influences.iter().enumerate() {
        if influence.falloff == Falloff::Uniform {
            for &v in &region.points[influence.point as usize].zone {
                uniform[v as usize].push((i as u32, 1.0));
            }
        } else {
            by_point[influence.point as usize].push(i as u32);
        }
    }
    let expanded = rows.into_iter().enumerate().map(|(r, row)| {
        let mut whole = uniform.get(r).cloned().unwrap_or_default();
        whole.extend(
            row.into_iter()
                .flat_map(|(point, w)| by_point[point as usize].iter().map(move |&i| (i, w))),
        );
        whole
    });
    let mut weights = SparseWeights::from_rows(region.influences.len(), expanded);
    weights.cols = region.influences.len();
    weights
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_product() {
        let w = SparseWeights::from_rows(
            2,
            [vec![(0, 1.0), (1, 0.5)], vec![], vec![(1, 2.0), (0, 0.0)]],
        );
        assert_eq!(w.rows(), 3);
        assert_eq!(w.stored(), 3, "the zero is not stored");
        let mut out = [[9.0; 3]; 3];
        w.apply(&[[1.0, 2.0, 3.0], [2.0, 0.0, -2.0]], &mut out);
        assert_eq!(out, [[2.0, 2.0, 2.0], [0.0; 3], [4.0, 0.0, -4.0]]);
    }

    #[test]
    fn malformed_weights_are_named() {
        let good = SparseWeights::from_rows(2, [vec![(0, 1.0)], vec![(1, 0.5)]]);
        assert_eq!(good.validate(2, 2), Ok(()));
        assert_eq!(
            good.validate(3, 2).unwrap_err(),
            "a 2 × 2 matrix (3 row starts), for 3 vertices and 2 influences"
        );
        let mut bad = good.clone();
        bad.columns[1] = 7;
        assert_eq!(
            bad.validate(2, 2).unwrap_err(),
            "column 7, past the 2 influences"
        );
        let mut bad = good.clone();
        bad.row_starts = vec![0, 5, 2];
        assert!(bad.validate(2, 2).unwrap_err().starts_with("row starts"));
        let mut bad = good;
        bad.values[1] = f32::NAN;
        assert_eq!(
            bad.validate(2, 2).unwrap_err(),
            "the weight of vertex 1, influence 1, is NaN"
        );
    }

    #[test]
    fn point_targets_sum_the_influences() {
        let region = Region {
            points: vec![
                ControlPoint {
                    name: "2.1".into(),
                    position: [0.0; 3],
                    vertex: None,
                    zone: vec![],
                },
                ControlPoint {
                    name: "2.2".into(),
                    position: [0.0; 3],
                    vertex: None,
                    zone: vec![],
                },
            ],
            influences: vec![
                InfluenceSpec {
                    point: 1,
                    falloff: Falloff::Spherical,
                    weight: 1.0,
                    fap: 4,
                },
                InfluenceSpec {
                    point: 1,
                    falloff: Falloff::AlongY,
                    weight: 1.0,
                    fap: 17,
                },
                InfluenceSpec {
                    point: 0,
                    falloff: Falloff::Spherical,
                    weight: 1.0,
                    fap: 3,
                },
            ],
            ..Region::default()
        };
        let targets = region.point_targets(&[[0.0, -1.0, 0.0], [0.0, 0.0, 2.0], [1.0, 0.0, 0.0]]);
        assert_eq!(targets, [[1.0, 0.0, 0.0], [0.0, -1.0, 2.0]]);
        let w = point_weights_to_influences(&region, [vec![(1, 0.5)]]);
        assert_eq!(w.row(0).collect::<Vec<_>>(), [(0, 0.5), (1, 0.5)]);
    }

    #[test]
    fn a_uniform_influence_moves_its_whole_zone_and_is_not_solved_for() {
        let region = Region {
            vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
            points: vec![ControlPoint {
                name: "2.1".into(),
                position: [0.0; 3],
                vertex: Some(0),
                zone: vec![0, 2],
            }],
            influences: vec![
                InfluenceSpec {
                    point: 0,
                    falloff: Falloff::Uniform,
                    weight: 0.5,
                    fap: 3,
                },
                InfluenceSpec {
                    point: 0,
                    falloff: Falloff::Spherical,
                    weight: 0.5,
                    fap: 14,
                },
            ],
            ..Region::default()
        };
        assert_eq!(region.solved_points(), [0]);
        // A solver's weights for the point reach influence 1 only; influence 0 moves vertices
        // 0 and 2 (its zone) whole.
        let w = point_weights_to_influences(&region, [vec![(0, 1.0)], vec![(0, 0.25)], vec![]]);
        assert_eq!(w.row(0).collect::<Vec<_>>(), [(0, 1.0), (1, 1.0)]);
        assert_eq!(w.row(1).collect::<Vec<_>>(), [(1, 0.25)]);
        assert_eq!(w.row(2).collect::<Vec<_>>(), [(0, 1.0)]);
    }

    #[test]
    fn falloff_metrics() {
        let (a, b) = ([0.0, 0.0, 0.0], [3.0, -4.0, 12.0]);
        assert_eq!(Falloff::Spherical.distance(a, b), 13.0);
        assert_eq!(Falloff::AlongX.distance(a, b), 3.0);
        assert_eq!(Falloff::AlongY.distance(a, b), 4.0);
        assert_eq!(Falloff::AlongZ.distance(a, b), 12.0);
    }

    #[test]
    fn params_parse_with_positions() {
        #[derive(Deserialize, Default, Debug, PartialEq)]
        #[serde(deny_unknown_fields, default)]
        struct P {
            support: Option<f32>,
        }
        assert_eq!(parse_params::<P>(None), Ok(P::default()));
        assert_eq!(
            parse_params::<P>(Some("(support: Some(2.0))")),
            Ok(P { support: Some(2.0) })
        );
        assert_eq!(
            parse_params::<P>(Some("(support: 2.0)")),
            Ok(P { support: Some(2.0) })
        );
        let err = parse_params::<P>(Some("(suport: 2.0)")).unwrap_err();
        assert_eq!(err.position, Some((1, 2)));
        assert!(err.message.contains("suport"), "{}", err.message);
    }
}
