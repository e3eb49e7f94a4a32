//! Least squares with a Tikhonov weight and bounds on every unknown: minimise
//! `‖M·u − c‖² + λ‖u‖²` with `lower ≤ u ≤ upper`, by a primal active-set method (the free
//! unknowns solved exactly with the others held at their bounds, stepping back to the first
//! bound crossed). The problem is convex, so the point where no bound wants to be let go is
//! the minimum.

use nalgebra::{DMatrix, DVector};

/// A prepared problem: the normal matrix of `M` and its bounds, for many right-hand sides.
pub(super) struct BoundedLeastSquares {
    /// `Mᵀ`, to form `Mᵀc`.
    transposed: DMatrix<f64>,
    /// `MᵀM + λI`.
    normal: DMatrix<f64>,
    lower: DVector<f64>,
    upper: DVector<f64>,
}

/// The most iterations: every unknown may meet a bound and be let go a few times.
fn iteration_limit(unknowns: usize) -> usize {
    4 * unknowns + 20
}

impl BoundedLeastSquares {
    pub(super) fn new(
        m: &DMatrix<f64>,
        tikhonov: f64,
        lower: DVector<f64>,
        upper: DVector<f64>,
    ) -> BoundedLeastSquares {
        let transposed = m.transpose();
        let mut normal = &transposed * m;
        for j in 0..normal.nrows() {
            normal[(j, j)] += tikhonov;
        }
        BoundedLeastSquares {
            transposed,
            normal,
            lower,
            upper,
        }
    }

    /// The bounded minimiser for the right-hand side `c`, and whether the active set settled
    /// within the iteration limit (it always has, so far; the last iterate is kept if not).
    pub(super) fn solve(&self, c: &DVector<f64>) -> (DVector<f64>, bool) {
        let g = &self.transposed * c;
        let n = g.len();
        let all: Vec<usize> = (0..n).collect();
        let mut x = self.clamped(solve_on(&self.normal, &g, &all, &DVector::zeros(n)));
        for _ in 0..iteration_limit(n) {
            let gradient = &self.normal * &x - &g;
            let free: Vec<usize> = (0..n).filter(|&j| !self.held(j, &x, &gradient)).collect();
            let y = solve_on(&self.normal, &g, &free, &x);
            match self.first_crossing(&x, &y, &free) {
                None => {
                    x = self.clamped(y);
                    let gradient = &self.normal * &x - &g;
                    if (0..n).all(|j| self.optimal(j, &x, &gradient)) {
                        return (x, true);
                    }
                }
                Some((alpha, j, bound)) => {
                    x = &x + (&y - &x) * alpha;
                    x[j] = bound;
                    x = self.clamped(x);
                }
            }
        }
        (x, false)
    }

    /// Unknown `j` sits on a bound that the gradient pushes it against.
    fn held(&self, j: usize, x: &DVector<f64>, gradient: &DVector<f64>) -> bool {
        (x[j] <= self.lower[j] && gradient[j] >= 0.0)
            || (x[j] >= self.upper[j] && gradient[j] <= 0.0)
    }

    fn optimal(&self, j: usize, x: &DVector<f64>, gradient: &DVector<f64>) -> bool {
        let tolerance = 1e-9 * (1.0 + self.normal[(j, j)].abs()) * (1.0 + x[j].abs());
        if x[j] <= self.lower[j] {
            gradient[j] >= -tolerance
        } else if x[j] >= self.upper[j] {
            gradient[j] <= tolerance
        } else {
            gradient[j].abs() <= tolerance.max(1e-9 * gradient.amax())
        }
    }

    /// Along `x → y`, the first bound a free unknown crosses: (the step's share, the unknown,
    /// the bound), or `None` when `y` is within bounds.
    fn first_crossing(
        &self,
        x: &DVector<f64>,
        y: &DVector<f64>,
        free: &[usize],
    ) -> Option<(f64, usize, f64)> {
        let mut first: Option<(f64, usize, f64)> = None;
        for &j in free {
            let bound = if y[j] < self.lower[j] {
                self.lower[j]
            } else if y[j] > self.upper[j] {
                self.upper[j]
            } else {
                continue;
            };
            let step = y[j] - x[j];
            let alpha = if step == 0.0 {
                0.0
            } else {
                ((bound - x[j]) / step).clamp(0.0, 1.0)
            };
            if first.is_none_or(|(a, _, _)| alpha < a) {
                first = Some((alpha, j, bound));
            }
        }
        first
    }

    fn clamped(&self, mut x: DVector<f64>) -> DVector<f64> {
        for j in 0..x.len() {
            x[j] = x[j].clamp(self.lower[j], self.upper[j]);
        }
        x
    }
}

/// The minimiser over the unknowns `free` with the others held at their values in `x`:
/// `H_FF·y_F = g_F − H_FB·x_B` (Cholesky, or the pseudo-inverse when `H_FF` is singular).
fn solve_on(h: &DMatrix<f64>, g: &DVector<f64>, free: &[usize], x: &DVector<f64>) -> DVector<f64> {
    let mut y = x.clone();
    if free.is_empty() {
        return y;
    }
    let k = free.len();
    let block = DMatrix::from_fn(k, k, |a, b| h[(free[a], free[b])]);
    let rhs = DVector::from_fn(k, |a, _| {
        let row = free[a];
        let held: f64 = (0..x.len())
            .filter(|j| !free.contains(j))
            .map(|j| h[(row, j)] * x[j])
            .sum();
        g[row] - held
    });
    let solved = match block.clone().cholesky() {
        Some(cholesky) => cholesky.solve(&rhs),
        None => block
            .svd(true, true)
            .solve(&rhs, 1e-12)
            .unwrap_or_else(|_| DVector::zeros(k)),
    };
    for (a, &j) in free.iter().enumerate() {
        y[j] = solved[a];
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(lower: [f64; 2], upper: [f64; 2]) -> BoundedLeastSquares {
        let m = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 1.0]);
        BoundedLeastSquares::new(
            &m,
            0.0,
            DVector::from_row_slice(&lower),
            DVector::from_row_slice(&upper),
        )
    }

    #[test]
    fn without_active_bounds_it_is_the_least_squares_solution() {
        let p = problem([-10.0, -10.0], [10.0, 10.0]);
        // Exactly u = (2, 3).
        let (u, settled) = p.solve(&DVector::from_row_slice(&[2.0, 3.0, 5.0]));
        assert!(settled);
        assert!(
            (u[0] - 2.0).abs() < 1e-12 && (u[1] - 3.0).abs() < 1e-12,
            "{u}"
        );
    }

    #[test]
    fn a_bound_holds_and_the_other_unknown_makes_up_for_it() {
        let p = problem([-10.0, -10.0], [1.0, 10.0]);
        let (u, settled) = p.solve(&DVector::from_row_slice(&[2.0, 3.0, 5.0]));
        assert!(settled);
        // u0 = 1; then u1 minimises (u1 − 3)² + (1 + u1 − 5)²: u1 = 3.5.
        assert_eq!(u[0], 1.0);
        assert!((u[1] - 3.5).abs() < 1e-12, "{u}");
    }

    #[test]
    fn tikhonov_shrinks_toward_zero() {
        let m = DMatrix::from_row_slice(1, 1, &[1.0]);
        let p = BoundedLeastSquares::new(
            &m,
            1.0,
            DVector::from_row_slice(&[-10.0]),
            DVector::from_row_slice(&[10.0]),
        );
        let (u, _) = p.solve(&DVector::from_row_slice(&[4.0]));
        assert!((u[0] - 2.0).abs() < 1e-12, "{u}");
    }
}
