//! Case-resampling bootstrap of a Hill fit (Efron & Tibshirani 1993, "An Introduction to the
//! Bootstrap", ch. 9 and 13): refit on n points drawn with replacement, percentile intervals.
//! The generator is SplitMix64 (Steele, Lea & Flood 2014) with a fixed seed, so the intervals are
//! reproducible bit for bit.

use serde::Serialize;

use super::{fit_hill, FitOptions, HillFit, Points};

/// Percentile intervals from a bootstrap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BootstrapIntervals {
    /// Replicates drawn.
    pub replicates: usize,
    /// Replicates whose refit succeeded (degenerate resamples, e.g. all at one velocity, fail).
    pub successful: usize,
    /// The generator's seed.
    pub seed: u64,
    /// 2.5 % and 97.5 % percentiles of (a, b, F0).
    pub ci95: [[f64; 2]; 3],
    /// 2.5 % and 97.5 % percentiles of v0 = b·F0/a.
    pub v0_ci95: [f64; 2],
}

struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform index in 0..n (Lemire's multiply-shift; the bias is below 2⁻⁵⁰ for small n).
    fn index(&mut self, n: usize) -> usize {
        ((self.next() as u128 * n as u128) >> 64) as usize
    }
}

/// The p-quantile of sorted values (linear interpolation between order statistics).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = p * (sorted.len() - 1) as f64;
    let (lo, frac) = (h.floor() as usize, h - h.floor());
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + frac * (sorted[hi] - sorted[lo])
}

/// Refits `replicates` resamples of `points`, each started from `fit`'s optimum.
pub fn bootstrap(
    points: &Points,
    options: &FitOptions,
    fit: &HillFit,
    replicates: usize,
    seed: u64,
) -> BootstrapIntervals {
    let n = points.velocity.len();
    let mut rng = SplitMix64(seed);
    let (mut v, mut f, mut w) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut samples: [Vec<f64>; 4] = Default::default();
    let options = FitOptions {
        start: Some(fit.constants),
        ..*options
    };
    for _ in 0..replicates {
        for k in 0..n {
            let i = rng.index(n);
            v[k] = points.velocity[i];
            f[k] = points.force[i];
            w[k] = points.weights.map_or(1.0, |weights| weights[i]);
        }
        let resample = Points {
            velocity: &v,
            force: &f,
            weights: points.weights.map(|_| w.as_slice()),
        };
        if let Ok(refit) = fit_hill(&resample, &options) {
            if refit.termination.converged() {
                let c = refit.constants;
                samples[0].push(c.a);
                samples[1].push(c.b);
                samples[2].push(c.f0);
                samples[3].push(c.max_velocity());
            }
        }
    }
    for s in samples.iter_mut() {
        s.sort_by(f64::total_cmp);
    }
    let interval = |s: &[f64]| [quantile(s, 0.025), quantile(s, 0.975)];
    BootstrapIntervals {
        replicates,
        successful: samples[0].len(),
        seed,
        ci95: [
            interval(&samples[0]),
            interval(&samples[1]),
            interval(&samples[2]),
        ],
        v0_ci95: interval(&samples[3]),
    }
}
