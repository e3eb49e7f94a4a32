//! FAP fitting: from a shape back to the FAP values that make it (`xface fit`).
//!
//! The map from FAP values to feature-point motion is measured on the face itself: each
//! low-level FAP is played alone, at a tenth of its reach, and the motion of every feature point
//! per unit of value is a column ([`Fitter::new`]) — the motion its controls ask for (the
//! standard's, [`FitMap::Standard`]), or what the face's deformers give ([`FitMap::Face`],
//! [`FitMap::Dense`]: for the fused linear deformers that is the map exactly; a nonlinear
//! deformer is linearised at rest). The head's turn (FAPs 48–50) is
//! not in it: the target's rigid motion is found first, by a trimmed Kabsch fit on the face's
//! *stable* points (the vertices and feature points no FAP moves, or the feature points
//! [`FitOptions::stable_points`] names), undone, and given back as FAPs 48–50 through
//! [`crate::mpeg4::angles`]. What remains is solved as bounded least squares
//! (an active-set method): every FAP within [`crate::mpeg4::FapInfo::range`], with a Tikhonov weight on
//! the values as shares of their span.

mod rigid;
pub mod sequence;
mod solver;
pub mod table;
mod target;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use xface_plugin_api::{FapFrame, FapId, Vec3};

use crate::face::Face;
use crate::mpeg4::angles::{Rotation, Turn, head_faps, turn_of_rotation};
use crate::mpeg4::{FapRange, FapUnit, FeaturePointId, fap_info};
use rigid::RigidMotion;
use solver::BoundedLeastSquares;
pub use target::{TargetError, TargetShape};

/// How a fit is made.
#[derive(Clone, Debug, PartialEq)]
pub struct FitOptions {
    /// The weight on the squared FAP values, each as a share of its range's span, against the
    /// squared residuals in MNS0.
    pub tikhonov: f64,
    /// The feature points the head's rigid motion is fitted on; `None` takes the config's
    /// `stable_points`, or without them the points and vertices no FAP moves.
    pub stable_points: Option<Vec<FeaturePointId>>,
    /// Fit and remove the head's rigid motion (FAPs 48–50); off, the target is taken as it is.
    pub rigid: bool,
    /// Which motion of the face the FAP values are fitted through.
    pub map: FitMap,
}

/// The map from FAP values to motion that a fit inverts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FitMap {
    /// The standard's: each feature point moves by its own controls (`2·w·FAP·FAPU` along the
    /// FAP's axis), whatever the deformers do around it. The values carry to any face and every
    /// deformer is asked for the same feature-point motion.
    #[default]
    Standard,
    /// The face's deformation at its feature points, as its config's deformers give it (where
    /// zones overlap, a point also moves with its neighbours' FAPs): the values that make this
    /// face's feature points reach the target.
    Face,
    /// The face's deformation at every vertex a FAP moves that the target gives: the values
    /// whose deformation of this face comes closest to the whole target.
    Dense,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            tikhonov: DEFAULT_TIKHONOV,
            stable_points: None,
            rigid: true,
            map: FitMap::default(),
        }
    }
}

/// The default Tikhonov weight: small enough that a FAP moving its point by a hundredth of
/// MNS0 is not pulled toward zero by more than a hundredth of its span.
pub const DEFAULT_TIKHONOV: f64 = 1e-6;

/// Why a fit could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The Tikhonov weight is negative or not a number.
    #[error("the Tikhonov weight must be 0 or more, found {0}")]
    Tikhonov(f64),
    /// No FAP moves a feature point of the face.
    #[error("face `{0}`: no FAP moves any of its feature points, so there is nothing to fit")]
    NothingMoves(String),
    /// A stable point named is not placed on the face.
    #[error("stable point {0} is not placed on face `{1}`")]
    UnplacedStablePoint(FeaturePointId, String),
    /// The target gives none of the feature points the map has.
    #[error("the target gives none of the face's {0} feature points")]
    NoFeaturePoints(usize),
    /// The target could not be read or does not fit the face.
    #[error(transparent)]
    Target(#[from] TargetError),
}

/// A feature point's distance from where the target has it, after the fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointResidual {
    /// The point.
    pub point: FeaturePointId,
    /// Its face vertex.
    pub vertex: u32,
    /// Fitted minus target, in the head's frame, in mesh units.
    pub residual: Vec3,
    /// The unit of the FAPs that move it (MNS for a point no FAP names).
    pub unit: FapUnit,
}

impl PointResidual {
    /// The residual's length, in mesh units.
    pub fn distance(&self) -> f64 {
        let r = self.residual;
        f64::from(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
    }
}

/// The FAP values fitted to one target.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The values, FAPs 48–50 (the head's turn) among them when the rigid motion was fitted.
    pub faps: FapFrame,
    /// The head's turn.
    pub turn: Turn,
    /// What the rigid fit moved the head by besides the turn about its pivot, in mesh units:
    /// no FAP carries it.
    pub translation: Vec3,
    /// Whether the rigid motion was fitted (`false` with fewer than three stable points).
    pub rigid: bool,
    /// Each feature point of the target, with its residual.
    pub residuals: Vec<PointResidual>,
    /// The FAPs that ended on a bound of their range.
    pub at_bounds: Vec<FapId>,
    motion: RigidMotion,
}

impl Fit {
    /// A target position in the head's own frame (the fitted rigid motion undone), where the
    /// face's deformers put their vertices.
    pub fn in_head_frame(&self, position: Vec3) -> Vec3 {
        let p = self.motion.undo(vector(position));
        [p.x as f32, p.y as f32, p.z as f32]
    }

    /// The rigid motion fitted, `target ≈ rotation·rest + translation` (the identity when none
    /// was): what [`Fit::in_head_frame`] undoes.
    pub fn rigid_motion(&self) -> (Rotation, [f64; 3]) {
        let t = self.motion.translation;
        (rows(&self.motion.rotation), [t.x, t.y, t.z])
    }

    /// The root mean square of the feature points' residuals, in mesh units.
    pub fn rms_residual(&self) -> f64 {
        let n = self.residuals.len().max(1) as f64;
        (self
            .residuals
            .iter()
            .map(|r| r.distance().powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    }
}

/// A face's map from FAP values to feature-point motion, ready to fit targets.
pub struct Fitter<'f> {
    face: &'f Face,
    options: FitOptions,
    /// The FAPs fitted (those that move a feature point), the map's columns.
    faps: Vec<FapId>,
    ranges: Vec<FapRange>,
    /// Probed FAPs that move no feature point of the face.
    unmoving: Vec<FapId>,
    /// The face's feature points, the first of [`Fitter::rows`].
    points: Vec<(FeaturePointId, u32)>,
    /// The face vertices of the map's rows (three each): the feature points, then (fitting
    /// densely) every other vertex a FAP moves.
    rows: Vec<u32>,
    /// Mesh units per unit of FAP value, `3·rows × faps`.
    map: DMatrix<f64>,
    /// Face vertices no FAP moves, ascending.
    stable_vertices: Vec<u32>,
    /// Feature points the rigid motion is fitted on when the target has no stable vertices.
    stable_points: Vec<(FeaturePointId, u32)>,
    rank: usize,
    indistinct: Vec<Vec<FapId>>,
    /// The solver over every point, the common case.
    solver: BoundedLeastSquares,
}

/// The share of a FAP's reach each probe plays.
const PROBE_SHARE: f32 = 0.1;
/// A singular value below this share of the largest is a direction the map cannot see.
const RANK_TOLERANCE: f64 = 1e-6;

impl<'f> Fitter<'f> {
    /// Measures `face`'s map by playing each FAP alone.
    pub fn new(face: &'f Face, options: FitOptions) -> Result<Fitter<'f>, FitError> {
        if options.tikhonov.is_nan() || options.tikhonov < 0.0 {
            return Err(FitError::Tikhonov(options.tikhonov));
        }
        let points: Vec<(FeaturePointId, u32)> = face.feature_points().to_vec();
        let probes = probe_each_fap(face);
        let threshold = 1e-7 * f64::from(face.size());
        let mut moved = vec![false; face.vertex_count()];
        for Probe { displacements, .. } in &probes {
            for (&v, d) in face.moving().iter().zip(displacements) {
                if d.iter().any(|c| c.abs() > threshold) {
                    moved[v as usize] = true;
                }
            }
        }
        let mut rows: Vec<u32> = points.iter().map(|&(_, v)| v).collect();
        if options.map == FitMap::Dense {
            let is_point: std::collections::BTreeSet<u32> = rows.iter().copied().collect();
            rows.extend(
                face.moving()
                    .iter()
                    .copied()
                    .filter(|v| moved[*v as usize] && !is_point.contains(v)),
            );
        }
        let slot: std::collections::HashMap<u32, usize> = face
            .moving()
            .iter()
            .enumerate()
            .map(|(i, &v)| (v, i))
            .collect();
        let (mut faps, mut ranges, mut columns, mut unmoving) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for Probe {
            fap,
            range,
            displacements,
            targets,
        } in probes
        {
            let probe = f64::from(range.max * PROBE_SHARE);
            let column: Vec<f64> = rows
                .iter()
                .enumerate()
                .flat_map(|(row, v)| {
                    let d = if options.map == FitMap::Standard && row < points.len() {
                        targets.get(v).copied().unwrap_or([0.0; 3])
                    } else {
                        slot.get(v).map_or([0.0; 3], |&i| displacements[i])
                    };
                    d.map(|c| c / probe)
                })
                .collect();
            let moves_a_point = column[..3 * points.len()]
                .iter()
                .any(|d| d.abs() * probe > threshold);
            if moves_a_point {
                faps.push(fap);
                ranges.push(range);
                columns.push(column);
            } else {
                unmoving.push(fap);
            }
        }
        if faps.is_empty() {
            return Err(FitError::NothingMoves(face.name.clone()));
        }
        let map = DMatrix::from_fn(3 * rows.len(), faps.len(), |i, j| columns[j][i]);
        let stable_vertices: Vec<u32> = (0..face.vertex_count() as u32)
            .filter(|&v| !moved[v as usize])
            .collect();
        let named = options
            .stable_points
            .clone()
            .or_else(|| (!face.stable_points.is_empty()).then(|| face.stable_points.clone()));
        let stable_points = match &named {
            Some(named) => named
                .iter()
                .map(|&id| {
                    points
                        .iter()
                        .find(|(p, _)| *p == id)
                        .copied()
                        .ok_or_else(|| FitError::UnplacedStablePoint(id, face.name.clone()))
                })
                .collect::<Result<_, _>>()?,
            None => points
                .iter()
                .copied()
                .filter(|&(_, v)| !moved[v as usize])
                .collect(),
        };
        let mut fitter = Fitter {
            face,
            solver: BoundedLeastSquares::new(
                &DMatrix::zeros(0, 0),
                0.0,
                DVector::zeros(0),
                DVector::zeros(0),
            ),
            options,
            faps,
            ranges,
            unmoving,
            points,
            rows,
            map,
            stable_vertices,
            stable_points,
            rank: 0,
            indistinct: Vec::new(),
        };
        let all = vec![true; fitter.rows.len()];
        fitter.solver = fitter.solver_for(&all);
        (fitter.rank, fitter.indistinct) = fitter.rank_and_null_space();
        Ok(fitter)
    }

    /// The FAPs fitted: every low-level FAP but the head's turn that moves a feature point.
    pub fn faps(&self) -> &[FapId] {
        &self.faps
    }

    /// The FAPs that move none of the face's feature points (they are left at 0).
    pub fn unmoving(&self) -> &[FapId] {
        &self.unmoving
    }

    /// The rank of the map (of at most [`Fitter::faps`]`.len()`).
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// Groups of FAPs the map cannot tell apart: each group moves the feature points in a
    /// combination that some other combination of the same FAPs also gives. The Tikhonov weight
    /// shares their motion among them.
    pub fn indistinct(&self) -> &[Vec<FapId>] {
        &self.indistinct
    }

    /// The feature points the map has rows for.
    pub fn points(&self) -> &[(FeaturePointId, u32)] {
        &self.points
    }

    /// The face fitted on.
    pub(crate) fn face(&self) -> &Face {
        self.face
    }

    /// The FAP values that best make `target`.
    pub fn fit(&self, target: &TargetShape) -> Result<Fit, FitError> {
        let motion = self.rigid_motion(target);
        let rest = self.face.rest_positions();
        let wanted: Vec<Option<Vec3>> = (0..self.rows.len())
            .map(|row| self.target_of_row(target, row))
            .collect();
        if wanted[..self.points.len()].iter().all(Option::is_none) {
            return Err(FitError::NoFeaturePoints(self.points.len()));
        }
        let given: Vec<bool> = wanted.iter().map(Option::is_some).collect();
        let mns0 = f64::from(self.face.fapu.mns0);
        let mut displacement = DVector::zeros(3 * self.rows.len());
        for (row, q) in wanted.iter().enumerate() {
            if let Some(q) = q {
                let v = self.rows[row] as usize;
                let d = motion.map_or(vector(*q), |m| m.undo(vector(*q))) - vector(rest[v]);
                for k in 0..3 {
                    displacement[3 * row + k] = d[k];
                }
            }
        }
        let right_hand = &displacement / mns0;
        let built;
        let solver = if given.iter().all(|&g| g) {
            &self.solver
        } else {
            built = self.solver_for(&given);
            &built
        };
        let (shares, _) = solver.solve(&right_hand);
        let values: Vec<f64> = shares
            .iter()
            .zip(&self.ranges)
            .map(|(u, r)| u * f64::from(r.span()))
            .collect();
        let fitted = &self.map * DVector::from_row_slice(&values);
        let mut faps = FapFrame::new();
        let mut at_bounds = Vec::new();
        for ((&fap, &value), range) in self.faps.iter().zip(&values).zip(&self.ranges) {
            let value = value as f32;
            // What the solver leaves below a thousandth of a unit is rounding, not motion.
            if value.abs() >= 1e-3 {
                faps.set(fap, value);
                if value <= range.min || value >= range.max {
                    at_bounds.push(fap);
                }
            }
        }
        let turn = motion.map_or(Turn::default(), |m| turn_of_rotation(&rows(&m.rotation)));
        if motion.is_some() {
            for (fap, value) in head_faps(turn) {
                faps.set(fap, value);
            }
        }
        let residuals = self
            .points
            .iter()
            .enumerate()
            .filter(|&(row, _)| given[row])
            .map(|(row, &(point, vertex))| PointResidual {
                point,
                vertex,
                residual: [0, 1, 2]
                    .map(|k| (fitted[3 * row + k] - displacement[3 * row + k]) as f32),
                unit: point_unit(point),
            })
            .collect();
        let rigid = motion.is_some();
        let motion = motion.unwrap_or(RigidMotion::IDENTITY);
        Ok(Fit {
            faps,
            turn,
            translation: self.pivot_translation(&motion),
            rigid,
            residuals,
            at_bounds,
            motion,
        })
    }

    /// Where the target has the vertex of map row `row`: a feature point's place for the
    /// first rows, a vertex's for the others.
    fn target_of_row(&self, target: &TargetShape, row: usize) -> Option<Vec3> {
        match self.points.get(row) {
            Some(&(id, v)) => target.point(id, v),
            None => target.vertex(self.rows[row]),
        }
    }

    /// The rigid motion of the target's stable vertices (or points) from rest; `None` when it is
    /// not fitted or cannot be (fewer than three stable points, all on a line).
    fn rigid_motion(&self, target: &TargetShape) -> Option<RigidMotion> {
        if !self.options.rigid {
            return None;
        }
        let rest = self.face.rest_positions();
        let mut pairs: Vec<(Vector3<f64>, Vector3<f64>)> = Vec::new();
        if self.options.stable_points.is_none() && self.face.stable_points.is_empty() {
            pairs.extend(self.stable_vertices.iter().filter_map(|&v| {
                target
                    .vertex(v)
                    .map(|q| (vector(rest[v as usize]), vector(q)))
            }));
        }
        if pairs.len() < 3 {
            pairs = self
                .stable_points
                .iter()
                .filter_map(|&(id, v)| {
                    target
                        .point(id, v)
                        .map(|q| (vector(rest[v as usize]), vector(q)))
                })
                .collect();
        }
        rigid::fit_trimmed(&pairs)
    }

    /// The translation left once the turn is taken about the head's pivot (the origin for a
    /// face without one).
    fn pivot_translation(&self, motion: &RigidMotion) -> Vec3 {
        let pivot = self.face.head_pivot().map_or(Vector3::zeros(), vector);
        let t = motion.translation - pivot + motion.rotation * pivot;
        [t.x as f32, t.y as f32, t.z as f32]
    }

    /// The solver over the rows `given`, the map in MNS0 per span of each FAP.
    fn solver_for(&self, given: &[bool]) -> BoundedLeastSquares {
        let scaled = self.scaled_map(given);
        let lower = DVector::from_iterator(
            self.ranges.len(),
            self.ranges.iter().map(|r| f64::from(r.min / r.span())),
        );
        let upper = DVector::from_iterator(
            self.ranges.len(),
            self.ranges.iter().map(|r| f64::from(r.max / r.span())),
        );
        BoundedLeastSquares::new(&scaled, self.options.tikhonov, lower, upper)
    }

    /// The map with each column times its FAP's span and each row over MNS0: how far, in MNS0,
    /// each row's vertex moves when a FAP goes across its range; rows not `given` are zero.
    fn scaled_map(&self, given: &[bool]) -> DMatrix<f64> {
        let mns0 = f64::from(self.face.fapu.mns0);
        DMatrix::from_fn(self.map.nrows(), self.map.ncols(), |i, j| {
            if given[i / 3] {
                self.map[(i, j)] * f64::from(self.ranges[j].span()) / mns0
            } else {
                0.0
            }
        })
    }

    fn rank_and_null_space(&self) -> (usize, Vec<Vec<FapId>>) {
        let scaled = self.scaled_map(&vec![true; self.rows.len()]);
        let svd = scaled.svd(false, true);
        let Some(v_t) = svd.v_t else {
            return (0, Vec::new());
        };
        let largest = svd.singular_values.max();
        let mut rank = 0;
        let mut groups: Vec<Vec<FapId>> = Vec::new();
        for (i, &sigma) in svd.singular_values.iter().enumerate() {
            if sigma > RANK_TOLERANCE * largest {
                rank += 1;
                continue;
            }
            let row = v_t.row(i);
            let mut group: Vec<FapId> = (0..self.faps.len())
                .filter(|&j| row[j].abs() >= 0.2)
                .map(|j| self.faps[j])
                .collect();
            group.sort_unstable();
            if !group.is_empty() && !groups.contains(&group) {
                groups.push(group);
            }
        }
        // A direction the map cannot see may lie beyond the rows (more FAPs than rows).
        let missing = self.faps.len().saturating_sub(svd.singular_values.len());
        if missing > 0 && groups.is_empty() {
            groups.push(self.faps.clone());
        }
        groups.sort();
        (rank, groups)
    }
}

/// One FAP played alone at [`PROBE_SHARE`] of its reach.
struct Probe {
    fap: FapId,
    range: FapRange,
    /// The displacement of each of [`Face::moving`]'s vertices.
    displacements: Vec<[f64; 3]>,
    /// Where the controls ask each feature point's vertex to go ([`FitMap::Standard`]).
    targets: std::collections::HashMap<u32, [f64; 3]>,
}

/// Each low-level FAP but the head's turn, played alone.
fn probe_each_fap(face: &Face) -> Vec<Probe> {
    let rest = face.rest_positions();
    let mut pose = face.rest_pose();
    (1..=68u32)
        .filter_map(FapId::new)
        .filter(|f| !is_head_turn(*f))
        .filter_map(|fap| {
            let range = fap_info(fap).range()?;
            let mut frame = FapFrame::new();
            frame.set(fap, range.max * PROBE_SHARE);
            face.deform_played(&frame, &mut pose);
            let displacements = face
                .moving()
                .iter()
                .map(|&v| {
                    let (p, r) = (pose.positions[v as usize], rest[v as usize]);
                    [0, 1, 2].map(|k| f64::from(p[k] - r[k]))
                })
                .collect();
            let targets = face
                .control_targets(&pose)
                .into_iter()
                .map(|(v, d)| (v, d.map(f64::from)))
                .collect();
            Some(Probe {
                fap,
                range,
                displacements,
                targets,
            })
        })
        .collect()
}

fn is_head_turn(fap: FapId) -> bool {
    (48..=50).contains(&fap.number())
}

/// The unit of the first FAP that names `point`, MNS when none does.
fn point_unit(point: FeaturePointId) -> FapUnit {
    (3..=68u32)
        .filter_map(FapId::new)
        .map(fap_info)
        .find(|info| info.feature_points.contains(&point))
        .and_then(|info| info.unit)
        .unwrap_or(FapUnit::Mns)
}

fn vector(p: Vec3) -> Vector3<f64> {
    Vector3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))
}

fn rows(m: &Matrix3<f64>) -> Rotation {
    [0, 1, 2].map(|r| [0, 1, 2].map(|c| m[(r, c)]))
}
