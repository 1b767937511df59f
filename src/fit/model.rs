//! The residual of one measured point for each error model, with its exact gradient in the
//! original constants (a, b, F0). All are built on Hill's eq. 3.1 `(v + b)(F + a) = b(F0 + a)`
//! as [`HillConstants`] evaluates it.

use serde::Serialize;

use crate::muscle::HillConstants;
use crate::numerics::roots::solve_bracketed;

use crate::numerics::dense::Vec3;

/// Which variable carries the measurement error.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ResidualKind {
    /// Force is measured at a set velocity (isokinetic trials): `r = F(v) − F`.
    #[default]
    Force,
    /// Velocity is measured under a set load (isotonic trials): `r = v(F) − v` with the
    /// inverse form `v(F) = b(F0 − F)/(F + a)`.
    Velocity,
    /// Both carry error: the signed distance to the curve in coordinates scaled by
    /// [`OrthogonalScales`].
    Orthogonal,
}

impl ResidualKind {
    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Force => "force",
            Self::Velocity => "velocity",
            Self::Orthogonal => "orthogonal",
        }
    }
}

/// Scales that make velocity and force comparable for orthogonal residuals: the distance is
/// measured in `(v/velocity, F/force)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrthogonalScales {
    /// Velocity scale (velocity units).
    pub velocity: f64,
    /// Force scale (force units).
    pub force: f64,
}

impl OrthogonalScales {
    /// The default: the ranges of the data (so both axes span one unit).
    pub fn from_ranges(velocity: &[f64], force: &[f64]) -> Self {
        let range = |x: &[f64]| {
            let (lo, hi) = x
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                    (lo.min(v), hi.max(v))
                });
            let r = hi - lo;
            if r > 0.0 {
                r
            } else {
                hi.abs().max(1.0)
            }
        };
        Self {
            velocity: range(velocity),
            force: range(force),
        }
    }
}

/// Residual of the point (v, F) and its gradient with respect to (a, b, F0); `None` where the
/// point lies outside the curve's domain (F ≤ −a for velocity residuals, behind the asymptotes
/// for orthogonal ones).
#[inline]
pub(crate) fn point_residual(
    kind: ResidualKind,
    hill: &HillConstants,
    scales: &OrthogonalScales,
    v: f64,
    force: f64,
) -> Option<(f64, Vec3)> {
    let HillConstants { a, b, f0 } = *hill;
    match kind {
        ResidualKind::Force => {
            // F(v) = (b F0 − a v)/(v + b) (eq. 3.1 solved for F).
            let d = v + b;
            if !(d > 0.0) {
                return None;
            }
            let inv = 1.0 / d;
            let model = (b * f0 - a * v) * inv;
            Some((model - force, [-v * inv, v * (f0 + a) * inv * inv, b * inv]))
        }
        ResidualKind::Velocity => {
            // v(F) = b(F0 − F)/(F + a) (eq. 3.1 solved for v).
            let d = force + a;
            if !(d > 0.0) {
                return None;
            }
            let inv = 1.0 / d;
            let model = b * (f0 - force) * inv;
            Some((model - v, [-model * inv, (f0 - force) * inv, b * inv]))
        }
        ResidualKind::Orthogonal => orthogonal_residual(hill, scales, v, force),
    }
}

/// Second derivatives of the residual with respect to (a, b, F0), in the order
/// (aa, ab, aF0, bb, bF0, F0F0); zero for orthogonal residuals (their Gauss–Newton matrix is
/// used as is).
#[inline]
pub(crate) fn point_second_derivatives(
    kind: ResidualKind,
    hill: &HillConstants,
    v: f64,
    force: f64,
) -> [f64; 6] {
    let HillConstants { a, b, f0 } = *hill;
    match kind {
        ResidualKind::Force => {
            let inv = 1.0 / (v + b);
            let ab = v * inv * inv;
            [0.0, ab, 0.0, -2.0 * v * (f0 + a) * inv * inv * inv, ab, 0.0]
        }
        ResidualKind::Velocity => {
            let inv = 1.0 / (force + a);
            let model = b * (f0 - force) * inv;
            [
                2.0 * model * inv * inv,
                -(f0 - force) * inv * inv,
                -b * inv * inv,
                0.0,
                inv,
                0.0,
            ]
        }
        ResidualKind::Orthogonal => [0.0; 6],
    }
}

/// Signed distance from (v, F) to the hyperbola in scaled coordinates x = v/s_v, y = F/s_F.
///
/// With u = x + β, w = y + α (β = b/s_v, α = a/s_F) the curve is u·w = k, k = β(F0/s_F + α);
/// the foot point (t, k/t) solves t⁴ − u t³ + k w t − k² = 0 between the vertical and horizontal
/// projections. The derivative of the distance with respect to a constant θ is
/// ∂G/∂θ / |∇G| at the foot point for the implicit curve G = (x + β)(y + α) − β(φ + α).
fn orthogonal_residual(
    hill: &HillConstants,
    scales: &OrthogonalScales,
    v: f64,
    force: f64,
) -> Option<(f64, Vec3)> {
    let (sv, sf) = (scales.velocity, scales.force);
    let (alpha, beta, phi) = (hill.a / sf, hill.b / sv, hill.f0 / sf);
    let (x, y) = (v / sv, force / sf);
    let (u, w) = (x + beta, y + alpha);
    let k = beta * (phi + alpha);
    if !(u > 0.0 && w > 0.0 && k > 0.0) {
        return None;
    }
    let g = u * w - k;
    let t = if g == 0.0 {
        u
    } else {
        let (lo, hi) = (u.min(k / w), u.max(k / w));
        solve_bracketed(
            |t| {
                let t2 = t * t;
                (
                    t2 * t2 - u * t2 * t + k * w * t - k * k,
                    4.0 * t2 * t - 3.0 * u * t2 + k * w,
                )
            },
            lo,
            hi,
            1e-16,
        )?
    };
    let (du, dw) = (u - t, w - k / t);
    let distance = (du * du + dw * dw).sqrt().copysign(g);
    let gradient_norm = (k * k / (t * t) + t * t).sqrt();
    let d_alpha = t - beta;
    let d_beta = k / t - alpha - phi;
    let d_phi = -beta;
    Some((
        distance,
        [
            d_alpha / (sf * gradient_norm),
            d_beta / (sv * gradient_norm),
            d_phi / (sf * gradient_norm),
        ],
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn finite_difference_check(kind: ResidualKind, v: f64, force: f64) {
        let hill = HillConstants::new(0.3, 2.2, 1.1).unwrap();
        let scales = OrthogonalScales {
            velocity: 8.0,
            force: 1.2,
        };
        let (_, grad) = point_residual(kind, &hill, &scales, v, force).unwrap();
        for j in 0..3 {
            let h = 1e-6;
            let mut p = [hill.a, hill.b, hill.f0];
            p[j] += h;
            let plus = HillConstants {
                a: p[0],
                b: p[1],
                f0: p[2],
            };
            p[j] -= 2.0 * h;
            let minus = HillConstants {
                a: p[0],
                b: p[1],
                f0: p[2],
            };
            let rp = point_residual(kind, &plus, &scales, v, force).unwrap().0;
            let rm = point_residual(kind, &minus, &scales, v, force).unwrap().0;
            let fd = (rp - rm) / (2.0 * h);
            assert!(
                (fd - grad[j]).abs() <= 1e-7 * (1.0 + grad[j].abs()),
                "{kind:?} ∂r/∂p{j}: exact {} vs FD {fd}",
                grad[j]
            );
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        for (v, f) in [(0.0, 1.0), (1.5, 0.35), (4.0, 0.05), (2.0, 0.6)] {
            finite_difference_check(ResidualKind::Force, v, f);
            finite_difference_check(ResidualKind::Velocity, v, f);
            finite_difference_check(ResidualKind::Orthogonal, v, f);
        }
    }

    #[test]
    fn second_derivatives_match_finite_differences_of_the_gradient() {
        let hill = HillConstants::new(0.3, 2.2, 1.1).unwrap();
        let scales = OrthogonalScales {
            velocity: 1.0,
            force: 1.0,
        };
        let pairs = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
        for kind in [ResidualKind::Force, ResidualKind::Velocity] {
            for (v, f) in [(0.5, 0.8), (3.0, 0.2)] {
                let exact = point_second_derivatives(kind, &hill, v, f);
                for (k, &(i, j)) in pairs.iter().enumerate() {
                    let h = 1e-6;
                    let mut p = [hill.a, hill.b, hill.f0];
                    p[j] += h;
                    let plus = HillConstants {
                        a: p[0],
                        b: p[1],
                        f0: p[2],
                    };
                    p[j] -= 2.0 * h;
                    let minus = HillConstants {
                        a: p[0],
                        b: p[1],
                        f0: p[2],
                    };
                    let gp = point_residual(kind, &plus, &scales, v, f).unwrap().1[i];
                    let gm = point_residual(kind, &minus, &scales, v, f).unwrap().1[i];
                    let fd = (gp - gm) / (2.0 * h);
                    assert!(
                        (fd - exact[k]).abs() < 1e-7 * (1.0 + fd.abs()),
                        "{kind:?} {i}{j}: {} vs {fd}",
                        exact[k]
                    );
                }
            }
        }
    }

    #[test]
    fn orthogonal_distance_is_the_distance_to_the_foot_point() {
        let hill = HillConstants::new(0.3, 2.2, 1.1).unwrap();
        let scales = OrthogonalScales {
            velocity: 1.0,
            force: 1.0,
        };
        let (v, f) = (1.0, 0.9);
        let (d, _) = point_residual(ResidualKind::Orthogonal, &hill, &scales, v, f).unwrap();
        // Brute-force minimum distance along the curve.
        let best = (0..200_000)
            .map(|i| {
                let vv = i as f64 * 5e-5;
                let ff = hill.force(vv);
                ((vv - v).powi(2) + (ff - f).powi(2)).sqrt()
            })
            .fold(f64::INFINITY, f64::min);
        assert!((d.abs() - best).abs() < 1e-8, "{d} vs {best}");
        // The point lies above the curve: (v + b)(F + a) > b(F0 + a), positive distance.
        assert!(hill.residual(v, f) > 0.0 && d > 0.0);
    }
}
