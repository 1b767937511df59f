//! Why an infeasible problem is infeasible: the times at which the muscles cannot produce the
//! required moment, and which group falls short.
//!
//! Two checks, in order: the static capacity (every activation anywhere in its range), then
//! the capacity reachable from a fixed initial activation through the activation dynamics
//! (each stage driven at its bound, the trapezoidal recursion of [`crate::ocp::transcription::convex`]).

use crate::error::{fixed, number};
use crate::ocp::problem::{Boundary, Problem};
use crate::ocp::transcription::convex::{MeshData, MuscleMesh};

/// The moment arm of muscle `mesh` about coordinate `c` at point j (0 if it does not span c).
fn arm(mesh: &MuscleMesh, c: usize, j: usize) -> f64 {
    mesh.moment_arms
        .iter()
        .find(|(k, _)| *k == c)
        .map_or(0.0, |(_, r)| r[j])
}

/// The force range \[N·m or N\] of the muscles on coordinate `c` at each point when
/// activation i lies in `range[i][j]`.
fn capacity(data: &MeshData, c: usize, ranges: &[Vec<[f64; 2]>]) -> Vec<[f64; 2]> {
    (0..data.times.len())
        .map(|j| {
            let mut low = data.coordinates[c].passive[j];
            let mut high = low;
            for (mesh, range) in data.muscles.iter().zip(ranges) {
                let r = arm(mesh, c, j);
                let base = r * mesh.passive_force[j];
                let per_activation = r * mesh.active_force[j];
                let (a, b) = (per_activation * range[j][0], per_activation * range[j][1]);
                low += base + a.min(b);
                high += base + a.max(b);
            }
            [low, high]
        })
        .collect()
}

/// Describes, for every coordinate, the stretches of time where the required force lies
/// outside the capacity that `ranges` of activation give.
fn describe_all(
    problem: &Problem,
    data: &MeshData,
    ranges: &[Vec<[f64; 2]>],
    cause: &str,
) -> Option<String> {
    let texts: Vec<String> = (0..data.coordinates.len())
        .filter_map(|c| {
            let text = describe(problem, data, c, &capacity(data, c, ranges), cause)?;
            Some(if data.coordinates.len() == 1 {
                text
            } else {
                format!("coordinate `{}`: {text}", data.coordinates[c].label)
            })
        })
        .collect();
    (!texts.is_empty()).then(|| texts.join("; "))
}

/// Describes the stretches of time where coordinate `c`'s required force lies outside
/// `capacity`.
fn describe(
    problem: &Problem,
    data: &MeshData,
    c: usize,
    capacity: &[[f64; 2]],
    cause: &str,
) -> Option<String> {
    let points = data.times.len();
    let coordinate = &data.coordinates[c];
    // +1: more positive moment needed than available, −1: more negative.
    let shortfall: Vec<i8> = (0..points)
        .map(|j| {
            let required = coordinate.required[j];
            let tolerance = 1e-9 * (1.0 + required.abs());
            if required > capacity[j][1] + tolerance {
                1
            } else if required < capacity[j][0] - tolerance {
                -1
            } else {
                0
            }
        })
        .collect();
    let mut sentences = Vec::new();
    let mut j = 0;
    while j < points {
        if shortfall[j] == 0 {
            j += 1;
            continue;
        }
        let sign = shortfall[j];
        let start = j;
        while j < points && shortfall[j] == sign {
            j += 1;
        }
        let end = j - 1;
        // The worst point of the stretch.
        let worst = (start..=end)
            .max_by(|&a, &b| {
                let gap = |k: usize| {
                    if sign > 0 {
                        coordinate.required[k] - capacity[k][1]
                    } else {
                        capacity[k][0] - coordinate.required[k]
                    }
                };
                gap(a).total_cmp(&gap(b))
            })
            .unwrap_or(start);
        let group = &coordinate.groups[usize::from(sign <= 0)];
        let members: Vec<&str> = problem
            .muscles
            .iter()
            .zip(&data.muscles)
            .filter(|(_, mesh)| {
                let turning = arm(mesh, c, worst) * mesh.active_force[worst];
                if sign > 0 {
                    turning > 0.0
                } else {
                    turning < 0.0
                }
            })
            .map(|(m, _)| m.name.as_str())
            .collect();
        let when = if start == end {
            format!("at t = {:.3} s", data.times[start])
        } else {
            format!(
                "from t = {:.3} s to {:.3} s",
                data.times[start], data.times[end]
            )
        };
        let (verb, available) = if sign > 0 {
            ("at most", capacity[worst][1])
        } else {
            ("at least", capacity[worst][0])
        };
        let who = if members.is_empty() {
            format!("no muscle acts as one of the {group}, and the joint")
        } else {
            format!("the {group} ({})", members.join(", "))
        };
        sentences.push(format!(
            "{when} {who} can deliver {verb} {} N·m{cause}; {} N·m is required \
             (at t = {:.3} s)",
            fixed(available, 1),
            fixed(coordinate.required[worst], 1),
            data.times[worst]
        ));
    }
    if sentences.is_empty() {
        None
    } else {
        Some(sentences.join("; "))
    }
}

const ADVICE: &str = "; add a reserve actuator ([reserve] optimal_moment = …, weight = …) or \
                      make the muscles stronger";

/// The instants where the required moment is beyond what the muscles can deliver at any
/// activation within their excitation bounds, in words with a suggestion; `None` when every
/// instant is within reach.
pub fn static_shortfall(problem: &Problem, data: &MeshData) -> Option<String> {
    let points = data.times.len();
    let static_ranges: Vec<Vec<[f64; 2]>> = problem
        .muscles
        .iter()
        .map(|m| vec![m.excitation_bounds; points])
        .collect();
    describe_all(problem, data, &static_ranges, "").map(|text| text + ADVICE)
}

/// A sentence explaining the infeasibility, with a suggestion.
pub fn diagnose(problem: &Problem, data: &MeshData) -> String {
    let points = data.times.len();
    if let Some(text) = static_shortfall(problem, data) {
        return text;
    }
    if problem.boundary == Boundary::Periodic {
        let last = points - 1;
        for coordinate in &data.coordinates {
            let (first_angle, last_angle) = (coordinate.value[0], coordinate.value[last]);
            let (first_moment, last_moment) = (coordinate.required[0], coordinate.required[last]);
            let angle_gap = (first_angle - last_angle).abs();
            let moment_gap = (first_moment - last_moment).abs();
            if angle_gap > 1e-9 || moment_gap > 1e-9 * (1.0 + first_moment.abs()) {
                let which = if data.coordinates.len() == 1 {
                    String::new()
                } else {
                    format!(" (coordinate `{}`)", coordinate.label)
                };
                return format!(
                    "the boundary is periodic but the motion is not{which}: θ = {first_angle:.6} \
                     rad and M = {} N·m at t = {:.3} s, θ = {last_angle:.6} rad and \
                     M = {} N·m at t = {:.3} s, while the activations must be equal; \
                     use [boundary] kind = \"free\" or a periodic trajectory",
                    fixed(first_moment, 4),
                    data.times[0],
                    fixed(last_moment, 4),
                    data.times[last]
                );
            }
        }
    }
    if let Boundary::Fixed { activation } = problem.boundary {
        let reachable = reachable_ranges(problem, data, activation);
        if let Some(text) = describe_all(
            problem,
            data,
            &reachable,
            &format!(" with activations starting at {}", number(activation)),
        ) {
            return format!("{text}{ADVICE}, or free the initial activation");
        }
    }
    "no single instant is beyond the muscles' reach: the excitation bounds, the boundary \
     conditions and the activation dynamics conflict over time; try a free boundary or a \
     reserve actuator"
        .to_string()
}

/// The activation range reachable at each point from a fixed start, every stage driven at
/// its lower or upper excitation bound (trapezoidal recursion on the collocation points).
fn reachable_ranges(problem: &Problem, data: &MeshData, start: f64) -> Vec<Vec<[f64; 2]>> {
    let step = data.times[1] - data.times[0];
    problem
        .muscles
        .iter()
        .map(|muscle| {
            let bounds = muscle.excitation_bounds;
            let points = data.times.len();
            let mut ranges = vec![[start, start]; points];
            for (side, &bound) in bounds.iter().enumerate() {
                let mut input = vec![bound; points];
                for &tau in &muscle.stage_time_constants {
                    let a = tau / step;
                    let mut x = vec![start; points];
                    for k in 0..points - 1 {
                        let mean_input = 0.5 * (input[k] + input[k + 1]);
                        x[k + 1] = (mean_input + (a - 0.5) * x[k]) / (a + 0.5);
                    }
                    input = x;
                }
                for (range, value) in ranges.iter_mut().zip(&input) {
                    range[side] = *value;
                }
            }
            ranges
        })
        .collect()
}

/// Kinks of the muscle curves that the motion crosses: there the optimal excitation
/// τq̇ + q jumps, which Hermite–Simpson's continuous piecewise-quadratic excitation can only
/// fit with an oscillation (see `docs/transcription.md`). One sentence per muscle and kink.
pub fn crossed_kinks(problem: &Problem, data: &MeshData) -> Vec<String> {
    use crate::muscle::{ActiveForceLengthCurve, ForceVelocityCurve, PassiveForceLengthCurve};
    let mut warnings = Vec::new();
    for (muscle, mesh) in problem.muscles.iter().zip(&data.muscles) {
        let model = &muscle.model;
        let changes_sign = |values: &mut dyn Iterator<Item = f64>| {
            let values: Vec<f64> = values.collect();
            values.windows(2).any(|w| w[0] * w[1] < 0.0)
        };
        let normalized_length = |j: usize| {
            let projected = mesh.length[j] - model.tendon_slack_length;
            projected.hypot(model.fiber_width()) / model.optimal_fiber_length
        };
        let points = mesh.length.len();
        if let ForceVelocityCurve::Hill(hill) = &model.force_velocity {
            if hill.eccentric.slope_factor != 1.0
                && changes_sign(&mut mesh.velocity.iter().copied())
            {
                warnings.push(format!(
                    "muscle `{}`: the Hill force-velocity curve has a kink at v = 0 (eccentric \
                     slope_factor = {}) and the fibre velocity changes sign",
                    muscle.name,
                    number(hill.eccentric.slope_factor)
                ));
            }
        }
        if matches!(model.passive, PassiveForceLengthCurve::Exponential(_))
            && changes_sign(&mut (0..points).map(|j| normalized_length(j) - 1.0))
        {
            warnings.push(format!(
                "muscle `{}`: the exponential passive curve has a kink at the optimal fibre \
                 length, which the fibre crosses",
                muscle.name
            ));
        }
        if matches!(model.force_length, ActiveForceLengthCurve::Gordon1966(_)) {
            warnings.push(format!(
                "muscle `{}`: the Gordon (1966) force-length curve is piecewise linear",
                muscle.name
            ));
        }
    }
    warnings
}
