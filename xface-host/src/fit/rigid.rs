//! The head's rigid motion between two shapes: a Kabsch fit (the rotation and translation that
//! best map one set of points onto another), trimmed so that points a non-rigid motion moved
//! (a blendshape reaching past the FAP zones) do not pull it.

use nalgebra::{Matrix3, Vector3};

/// `q ≈ rotation·p + translation`.
#[derive(Clone, Copy, PartialEq, Debug)]
pub(super) struct RigidMotion {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl RigidMotion {
    pub(super) const IDENTITY: RigidMotion = RigidMotion {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    /// Where a target point is in the head's own frame: the motion undone.
    pub(super) fn undo(&self, q: Vector3<f64>) -> Vector3<f64> {
        self.rotation.transpose() * (q - self.translation)
    }
}

/// The share of points kept in each refit: the best-fitting four fifths.
const KEPT: f64 = 0.8;
/// Refits after the first.
const REFITS: usize = 3;

/// The rigid motion of `pairs` (rest, target), refitted on the best-fitting share; `None` with
/// fewer than three pairs or all on a line.
pub(super) fn fit_trimmed(pairs: &[(Vector3<f64>, Vector3<f64>)]) -> Option<RigidMotion> {
    let mut motion = kabsch(pairs)?;
    let keep = ((pairs.len() as f64 * KEPT).ceil() as usize).max(3);
    if keep >= pairs.len() {
        return Some(motion);
    }
    for _ in 0..REFITS {
        let mut by_error: Vec<(f64, usize)> = pairs
            .iter()
            .enumerate()
            .map(|(i, (p, q))| ((motion.rotation * p + motion.translation - q).norm(), i))
            .collect();
        by_error.sort_by(|a, b| a.0.total_cmp(&b.0));
        let kept: Vec<_> = by_error[..keep].iter().map(|&(_, i)| pairs[i]).collect();
        motion = kabsch(&kept)?;
    }
    Some(motion)
}

fn kabsch(pairs: &[(Vector3<f64>, Vector3<f64>)]) -> Option<RigidMotion> {
    if pairs.len() < 3 {
        return None;
    }
    let n = pairs.len() as f64;
    let p_mean = pairs.iter().map(|(p, _)| p).sum::<Vector3<f64>>() / n;
    let q_mean = pairs.iter().map(|(_, q)| q).sum::<Vector3<f64>>() / n;
    let mut covariance = Matrix3::zeros();
    for (p, q) in pairs {
        covariance += (q - q_mean) * (p - p_mean).transpose();
    }
    let svd = covariance.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    let mut singular = svd.singular_values;
    singular.as_mut_slice().sort_by(|a, b| b.total_cmp(a));
    if singular[1] <= 1e-12 * singular[0].max(1e-300) {
        return None;
    }
    let sign = (u * v_t).determinant().signum();
    let correction = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, sign));
    let rotation = u * correction * v_t;
    Some(RigidMotion {
        rotation,
        translation: q_mean - rotation * p_mean,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn a_turn_and_a_shift_come_back_even_with_a_fifth_of_the_points_moved() {
        let rotation = Rotation3::from_euler_angles(0.1, -0.2, 0.05).into_inner();
        let translation = Vector3::new(0.5, -1.0, 2.0);
        let pairs: Vec<_> = (0..50)
            .map(|i| {
                let f = f64::from(i);
                let p = Vector3::new(f.sin() * 3.0, (f * 0.7).cos() * 2.0, f * 0.1);
                let mut q = rotation * p + translation;
                if i % 7 == 0 {
                    q.y += 0.8; // a non-rigid motion
                }
                (p, q)
            })
            .collect();
        let motion = fit_trimmed(&pairs).unwrap();
        assert!((motion.rotation - rotation).amax() < 1e-9, "{motion:?}");
        assert!((motion.translation - translation).amax() < 1e-9);
        assert!(fit_trimmed(&pairs[..2]).is_none());
    }
}
