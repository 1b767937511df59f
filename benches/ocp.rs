//! Assembly and solve times of the minimal-effort problem, M ∈ {2, 6, 20} muscles ×
//! N ∈ {50, …, 1600} intervals, trapezoidal, ∫Σu² — the Python peer's problem
//! (the peers' cvxpy/CasADi script, not part of this repository): constant moment arms, rigid tendons,
//! θ = 30° + 70°·(1 − cos 2πt)/2, M = I·θ̈ + G·sin θ, first-order activation τ = 40 ms.
//!
//! `cargo bench --bench ocp` (filter e.g. `-- solve/M6`).
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

use musco::muscle::{
    ActiveForceLengthCurve, EccentricBranch, ForceVelocityCurve, GaussianForceLength,
    HillForceVelocity, HillTypeMuscle, MusclePath,
};
use musco::ocp::backend::clarabel as clarabel_adapter;
use musco::ocp::problem::kinematics::Trajectory;
use musco::ocp::problem::{Motion, PrescribedMotion, RequiredMoment, SolverOptions};
use musco::ocp::transcription::convex::{transcribe, MeshData};
use musco::ocp::{Boundary, Muscle, Objective, Problem, Scheme};

const GOLDEN: f64 = 0.618_033_988_749_894_9;

/// The peer's deterministic muscle set: φ(s) = frac(s + i·0.618034), alternating
/// flexor/extensor.
fn peer_problem(muscle_count: usize, intervals: usize) -> Problem {
    let theta_mid = 65f64.to_radians();
    let muscles = (0..muscle_count)
        .map(|i| {
            let phi = |s: f64| (s + i as f64 * GOLDEN).fract();
            let sign = if i % 2 == 0 { 1.0 } else { -1.0 };
            let moment_arm = sign * (0.02 + 0.03 * phi(0.1));
            let f_max = (2.0 / muscle_count as f64) * 1000.0 * (0.6 + 0.8 * phi(0.3));
            let optimal = 0.08 + 0.06 * phi(0.7);
            let stretch = 0.95 + 0.10 * phi(0.9);
            let mut model = HillTypeMuscle::new(f_max, optimal, 0.2);
            model.force_length =
                ActiveForceLengthCurve::Gaussian(GaussianForceLength { width: 0.45 });
            model.force_velocity = ForceVelocityCurve::Hill(HillForceVelocity {
                shape_factor: 4.0,
                eccentric: EccentricBranch {
                    plateau: 1.8,
                    slope_factor: 5.0,
                },
            });
            let path = MusclePath::ConstantMomentArm {
                moment_arm,
                length_at_reference: 0.2 + stretch * optimal,
                reference_angle: theta_mid,
            };
            Muscle::first_order(&format!("m{i}"), model, path, 0.04)
        })
        .collect();
    Problem {
        name: "peer".into(),
        description: String::new(),
        muscles,
        motion: Motion::Prescribed(PrescribedMotion {
            trajectory: Trajectory::Fourier {
                period: 1.0,
                mean: theta_mid,
                cosine: vec![-35f64.to_radians()],
                sine: vec![],
            },
            required_moment: RequiredMoment::Segment {
                inertia: 0.065 + 2.0 * 0.33 * 0.33,
                gravity_moment: (1.6 * 0.16 + 2.0 * 0.33) * 9.81,
                horizontal_angle: std::f64::consts::FRAC_PI_2,
            },
            passive_torque: None,
            groups: ["flexors".into(), "extensors".into()],
        }),
        coordinate: "/jointset/joint/angle".into(),
        initial_time: 0.0,
        final_time: 1.0,
        intervals,
        scheme: Scheme::Trapezoidal,
        objective: Objective::Effort { exponent: 2.0 },
        boundary: Boundary::Free,
        reserve: None,
        tracking: None,
        solver: SolverOptions::default(),
    }
}

const MUSCLES: [usize; 3] = [2, 6, 20];
const MESHES: [usize; 6] = [50, 100, 200, 400, 800, 1600];

fn assembly(c: &mut Criterion) {
    let mut group = c.benchmark_group("assembly");
    group
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for m in MUSCLES {
        for n in MESHES {
            let problem = peer_problem(m, n);
            group.bench_with_input(BenchmarkId::new(format!("M{m}"), n), &problem, |b, p| {
                b.iter(|| {
                    let data = MeshData::new(p).unwrap();
                    black_box(transcribe(p, &data))
                })
            });
        }
    }
    group.finish();
}

fn solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for m in MUSCLES {
        for n in MESHES {
            let problem = peer_problem(m, n);
            let data = MeshData::new(&problem).unwrap();
            let (program, _) = transcribe(&problem, &data);
            let check = clarabel_adapter::solve(&program, &problem.solver).unwrap();
            assert_eq!(
                check.status,
                musco::ocp::SolveStatus::Solved,
                "M = {m}, N = {n}"
            );
            group.bench_with_input(
                BenchmarkId::new(format!("M{m}"), n),
                &program,
                |b, program| {
                    b.iter(|| black_box(clarabel_adapter::solve(program, &problem.solver).unwrap()))
                },
            );
        }
    }
    group.finish();
}

fn total(c: &mut Criterion) {
    let mut group = c.benchmark_group("total");
    group
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for (m, n) in [(6, 400), (20, 1600)] {
        let problem = peer_problem(m, n);
        group.bench_with_input(BenchmarkId::new(format!("M{m}"), n), &problem, |b, p| {
            b.iter(|| black_box(musco::ocp::solve(p).unwrap()))
        });
    }
    group.finish();
}

criterion_group!(benches, assembly, solve, total);
criterion_main!(benches);
