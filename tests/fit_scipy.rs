//! musco's optimum and standard errors against SciPy's `curve_fit` on the bundled data sets.
//!
//! Reference numbers made with `tests/reference/scipy_reference.py` (SciPy 1.17.1, NumPy 2.4.6):
//! `ssr_default` is the objective `curve_fit(method="lm")` reaches from the linearised start with
//! default settings (what a user gets); `params`/`stderr` are from a second `curve_fit` with the
//! analytic Jacobian and ftol = xtol = gtol = 1e-15, stderr = sqrt(diag(pcov)) with
//! absolute_sigma = False. The tests do not run Python.

// SciPy's numbers are kept exactly as printed (17 significant digits).
#![allow(clippy::excessive_precision, clippy::needless_range_loop)]

use std::path::Path;

use musco::fit::series::{fit_series, SeriesOptions};
use musco::fit::{FitOptions, ResidualKind};
use musco::io::dataset::{read_force_velocity, ColumnSelection};

struct Case {
    file: &'static str,
    velocity: &'static str,
    force: &'static str,
    series: Option<(&'static str, &'static str)>,
    shortening_negative: bool,
    residuals: ResidualKind,
    n: usize,
    ssr_default: f64,
    ssr: f64,
    params: [f64; 3],
    stderr: [f64; 3],
}

const CASES: [Case; 5] = [
    Case {
        file: "synthetic_hill_F0-1_n20_noise1pct_seed1.csv",
        velocity: "velocity",
        force: "force",
        series: None,
        shortening_negative: false,
        residuals: ResidualKind::Force,
        n: 20,
        ssr_default: 5.98266517205282801e-04,
        ssr: 5.98266517205278139e-04,
        params: [
            2.55811117953841760e-01,
            2.52033804667829475e+00,
            1.00374666784111399e+00,
        ],
        stderr: [
            7.65095171804736247e-03,
            5.53447372767751355e-02,
            5.17495922139429854e-03,
        ],
    },
    Case {
        file: "synthetic_hill_F0-300_n30_noise2pct_seed3.csv",
        velocity: "velocity",
        force: "force",
        series: None,
        shortening_negative: false,
        residuals: ResidualKind::Force,
        n: 30,
        ssr_default: 1.24988601289152052e+03,
        ssr: 1.24988601289063627e+03,
        params: [
            6.26614513267970281e+01,
            2.23797918603763391e+00,
            3.03304311318435168e+02,
        ],
        stderr: [
            6.62944748235806269e+00,
            1.60827812597759273e-01,
            5.44114145748684574e+00,
        ],
    },
    Case {
        file: "baratta_1995_cat_soleus_fig5g.csv",
        velocity: "velocity_mid_cm_per_s",
        force: "load_kg",
        series: None,
        shortening_negative: false,
        residuals: ResidualKind::Velocity,
        n: 8,
        ssr_default: 5.01584419981601748e-01,
        ssr: 5.01584419981560115e-01,
        params: [
            3.03287680921429859e+00,
            5.66352656202345628e+00,
            3.13218267161982089e+00,
        ],
        stderr: [
            1.41748552773764036e+00,
            2.88477436699149603e+00,
            3.35290691752417991e-01,
        ],
    },
    Case {
        file: "joyce_rack_westbury_1969_cat_soleus_fig5.csv",
        velocity: "velocity_mm_per_s",
        force: "force_kg_wt",
        series: Some(("stim_rate_pps", "35")),
        shortening_negative: true,
        residuals: ResidualKind::Force,
        n: 7,
        ssr_default: 8.89663118603412203e-04,
        ssr: 8.89663118601593020e-04,
        params: [
            3.60053683884888343e-01,
            3.31622346057550530e+01,
            2.07185164241867925e+00,
        ],
        stderr: [
            4.15108531160109859e-02,
            1.46147642395747268e+00,
            1.32718385225947810e-02,
        ],
    },
    Case {
        file: "brown_scott_loeb_1996_cat_soleus_fig8a_concentric.csv",
        velocity: "fascicle_velocity_L0_per_s",
        force: "force_norm",
        series: None,
        shortening_negative: true,
        residuals: ResidualKind::Force,
        n: 31,
        ssr_default: 4.53798827292742207e-02,
        ssr: 4.53798827292742138e-02,
        params: [
            1.07517561011729240e-01,
            5.78857866899532780e-01,
            1.04681945099935092e+00,
        ],
        stderr: [
            3.02888078345371382e-02,
            5.85222569397455400e-02,
            2.26536476885700853e-02,
        ],
    },
];

fn fit(case: &Case) -> musco::fit::HillFit {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets")
        .join(case.file);
    let selection = ColumnSelection {
        velocity: Some(case.velocity.into()),
        force: Some(case.force.into()),
        series: case.series.map(|(c, _)| c.to_string()),
        ..ColumnSelection::default()
    };
    let table = read_force_velocity(&path, &selection).unwrap();
    let data = match case.series {
        Some((_, label)) => table
            .series
            .iter()
            .find(|s| s.label.as_deref() == Some(label))
            .unwrap(),
        None => &table.series[0],
    };
    let options = SeriesOptions {
        fit: FitOptions {
            residuals: case.residuals,
            ..FitOptions::default()
        },
        shortening_negative: case.shortening_negative,
        ..SeriesOptions::default()
    };
    fit_series(&table, data, &options).fit.unwrap()
}

#[test]
fn objective_is_no_higher_than_curve_fit_and_standard_errors_agree() {
    for case in &CASES {
        let fit = fit(case);
        assert_eq!(fit.n, case.n, "{}", case.file);
        // No higher than what curve_fit gives by default, and equal to its converged optimum
        // to rounding.
        assert!(
            fit.ssr <= case.ssr_default * (1.0 + 1e-14),
            "{}: {} vs {}",
            case.file,
            fit.ssr,
            case.ssr_default
        );
        assert!(
            ((fit.ssr - case.ssr) / case.ssr).abs() < 1e-11,
            "{}: {} vs {}",
            case.file,
            fit.ssr,
            case.ssr
        );
        let p = [fit.constants.a, fit.constants.b, fit.constants.f0];
        for k in 0..3 {
            let dp = ((p[k] - case.params[k]) / case.params[k]).abs();
            assert!(
                dp < 1e-7,
                "{} param {k}: {} vs {} ({dp:e})",
                case.file,
                p[k],
                case.params[k]
            );
            let ds = ((fit.standard_errors[k] - case.stderr[k]) / case.stderr[k]).abs();
            assert!(
                ds < 1e-6,
                "{} stderr {k}: {} vs {} ({ds:e})",
                case.file,
                fit.standard_errors[k],
                case.stderr[k]
            );
        }
    }
}

#[test]
fn holzer_pooled_beats_curve_fit_within_the_positive_constants() {
    // curve_fit from the linearised start ends at a = −0.751, b = −12.4 (not a Hill curve) with
    // Σr² = 1.31025791877453424 (same script, case holzer_force); the best positive constants
    // fit better: the optimum drives a to its bound 0.
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("datasets/holzer_2023_human_gastrocnemius_medialis_in_vivo.csv");
    let selection = ColumnSelection {
        velocity: Some("gm_fascicle_velocity_mm_per_s".into()),
        ..ColumnSelection::default()
    };
    let table = read_force_velocity(&path, &selection).unwrap();
    let report = fit_series(&table, &table.series[0], &SeriesOptions::default());
    let fit = report.fit.unwrap();
    assert_eq!(fit.n, 121);
    assert!(fit.ssr < 1.31025791877453424, "{}", fit.ssr);
    assert!(fit.identifiability.at_bound[0] && !fit.identifiability.identifiable());
}
