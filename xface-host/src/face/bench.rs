//! How long a face takes per frame: what `xface bench` prints, on any face and FAP frames.

use std::time::Instant;

use xface_plugin_api::FapFrame;

use super::Face;

/// Percentiles of per-frame times, in microseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Percentiles {
    /// The median.
    pub median: f64,
    /// The 10th percentile.
    pub p10: f64,
    /// The 90th percentile.
    pub p90: f64,
}

impl Percentiles {
    /// Of samples (sorted here); zeros when there are none.
    fn of(samples: &mut [f64]) -> Percentiles {
        samples.sort_by(f64::total_cmp);
        let at = |q: f64| {
            samples
                .get(((samples.len().saturating_sub(1)) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(0.0)
        };
        Percentiles {
            median: at(0.5),
            p10: at(0.1),
            p90: at(0.9),
        }
    }
}

/// The cost of a face's frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameCosts {
    /// Controls, deformers and rigid parts.
    pub deformation: Percentiles,
    /// The above, then the normals.
    pub whole: Percentiles,
    /// Frames timed.
    pub samples: usize,
}

/// Times every frame of `frames`, `passes` times over, after one untimed pass (so caches and
/// the allocator are warm).
pub fn time_frames(face: &Face, frames: &[FapFrame], passes: u32) -> FrameCosts {
    let mut pose = face.rest_pose();
    frames.iter().for_each(|f| face.deform(f, &mut pose));
    let samples = frames.len() * passes as usize;
    let (mut deformation, mut whole) = (Vec::with_capacity(samples), Vec::with_capacity(samples));
    for _ in 0..passes {
        for frame in frames {
            let start = Instant::now();
            face.deform_positions(frame, &mut pose);
            let deformed = Instant::now();
            face.update_normals(&mut pose);
            let done = Instant::now();
            deformation.push((deformed - start).as_secs_f64() * 1e6);
            whole.push((done - start).as_secs_f64() * 1e6);
        }
    }
    FrameCosts {
        deformation: Percentiles::of(&mut deformation),
        whole: Percentiles::of(&mut whole),
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_spread() {
        let mut samples: Vec<f64> = (0..=100).rev().map(f64::from).collect();
        let p = Percentiles::of(&mut samples);
        assert_eq!((p.p10, p.median, p.p90), (10.0, 50.0, 90.0));
        let none = Percentiles::of(&mut []);
        assert_eq!(none.median, 0.0);
    }
}
