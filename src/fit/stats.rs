//! Student's t quantile for confidence intervals: the t distribution function through the
//! regularised incomplete beta function (continued fraction, Press et al. 2007, "Numerical
//! Recipes", 3rd ed., §6.4), inverted with the bracketed Newton iteration of [`crate::numerics::roots`].

use crate::numerics::roots::solve_bracketed;

/// ln Γ(x) for x > 0 (Lanczos approximation, g = 7, n = 9; relative error < 1e-15).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x)Γ(1 − x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// Continued fraction of the incomplete beta function (modified Lentz).
fn beta_continued_fraction(a: f64, b: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..300 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        d = if d.abs() < TINY { TINY } else { d };
        c = 1.0 + aa / c;
        c = if c.abs() < TINY { TINY } else { c };
        d = 1.0 / d;
        let delta = d * c;
        h *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// Regularised incomplete beta function I_x(a, b).
fn incomplete_beta(a: f64, b: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let front =
        (ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln()).exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(a, b, x) / a
    } else {
        1.0 - front * beta_continued_fraction(b, a, 1.0 - x) / b
    }
}

/// P(T ≤ t) for Student's t with `dof` degrees of freedom.
pub fn student_t_cdf(t: f64, dof: f64) -> f64 {
    let tail = 0.5 * incomplete_beta(0.5 * dof, 0.5, dof / (dof + t * t));
    if t >= 0.0 {
        1.0 - tail
    } else {
        tail
    }
}

fn student_t_density(t: f64, dof: f64) -> f64 {
    (ln_gamma(0.5 * (dof + 1.0))
        - ln_gamma(0.5 * dof)
        - 0.5 * (dof * std::f64::consts::PI).ln()
        - 0.5 * (dof + 1.0) * (1.0 + t * t / dof).ln())
    .exp()
}

/// The `p`-quantile (0.5 < p < 1) of Student's t with `dof` ≥ 1 degrees of freedom; NaN when
/// `dof` is not positive.
pub fn student_t_quantile(p: f64, dof: f64) -> f64 {
    if !(dof > 0.0 && p > 0.5 && p < 1.0) {
        return f64::NAN;
    }
    solve_bracketed(
        |t| (student_t_cdf(t, dof) - p, student_t_density(t, dof)),
        0.0,
        1e7,
        1e-15,
    )
    .unwrap_or(f64::NAN)
}

/// Degrees of freedom up to this many have their 97.5 % quantile cached.
const CACHED_DOF: usize = 256;

/// The 97.5 % quantile of Student's t (the factor of a two-sided 95 % interval) for integer
/// `dof`; NaN for `dof` = 0. Cached, as every fit needs it and the inversion costs ~10 µs.
pub fn student_t_975(dof: usize) -> f64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static CACHE: [AtomicU64; CACHED_DOF] = [const { AtomicU64::new(0) }; CACHED_DOF];
    if dof == 0 {
        return f64::NAN;
    }
    if dof > CACHED_DOF {
        return student_t_quantile(0.975, dof as f64);
    }
    let slot = &CACHE[dof - 1];
    let bits = slot.load(Ordering::Relaxed);
    if bits != 0 {
        return f64::from_bits(bits);
    }
    // The computation is deterministic, so racing threads store the same value.
    let t = student_t_quantile(0.975, dof as f64);
    slot.store(t.to_bits(), Ordering::Relaxed);
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // Two-sided 95 % critical values (e.g. Abramowitz & Stegun 1964, table 26.10).
        for (dof, expected) in [
            (1.0, 12.706_204_736_174_7),
            (2.0, 4.302_652_729_749_46),
            (5.0, 2.570_581_835_636_31),
            (17.0, 2.109_815_577_833_32),
            (100.0, 1.983_971_518_523_55),
        ] {
            let t = student_t_quantile(0.975, dof);
            assert!(
                (t - expected).abs() < 1e-9 * expected,
                "dof {dof}: {t} vs {expected}"
            );
        }
        // dof = 2 has a closed form: t = (2p − 1)/sqrt(2p(1 − p)).
        let p: f64 = 0.9;
        let closed = (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt();
        assert!((student_t_quantile(p, 2.0) - closed).abs() < 1e-12);
        // The cached integer version is the same number.
        for dof in [1usize, 5, 17, 300] {
            assert_eq!(student_t_975(dof), student_t_quantile(0.975, dof as f64));
            assert_eq!(student_t_975(dof), student_t_975(dof));
        }
    }
}
