//! SCP on the bundled hanging-mass problems (Hermite–Simpson, 50 intervals), rigid and
//! compliant tendon, and the cost per SCP iteration against the mesh size.
//!
//! Run: `cargo bench --bench scp`. Reference (issue 5): OpenSim Moco 4.6, 1 thread, median
//! wall time of `study.solve()`: rigid 0.64 s, compliant 1.42 s.

use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use musco::ocp::{solve, Problem};

fn problem(name: &str) -> Problem {
    musco::ocp::problem::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("problems")
            .join(name),
    )
    .expect("bundled problem")
}

fn hanging_mass(c: &mut Criterion) {
    let mut group = c.benchmark_group("hanging_mass_hs50");
    group.sample_size(20);
    for name in ["hanging-mass.toml", "hanging-mass-compliant.toml"] {
        let p = problem(name);
        let solution = solve(&p).expect("solves");
        eprintln!(
            "{name}: J = {:.10e}, {} SCP iterations, Clarabel iterations per subproblem {:?}",
            solution.objective,
            solution.history.len(),
            solution
                .history
                .iter()
                .map(|h| h.qp_iterations)
                .collect::<Vec<_>>()
        );
        group.bench_function(name, |b| b.iter(|| solve(&p).expect("solves")));
    }
    group.finish();
}

fn per_iteration(c: &mut Criterion) {
    let mut group = c.benchmark_group("scp_time_per_iteration");
    group.sample_size(10);
    for intervals in [25, 50, 100, 200] {
        let mut p = problem("hanging-mass.toml");
        p.intervals = intervals;
        let iterations = solve(&p).expect("solves").history.len() as u32;
        group.bench_with_input(BenchmarkId::from_parameter(intervals), &p, |b, p| {
            b.iter_custom(|runs| {
                let start = std::time::Instant::now();
                for _ in 0..runs {
                    solve(p).expect("solves");
                }
                start.elapsed() / iterations
            })
        });
    }
    group.finish();
}

criterion_group!(benches, hanging_mass, per_iteration);
criterion_main!(benches);
