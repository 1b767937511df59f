//! The JSON form of a Hill fit, shared by `musco fit --json` and the `hill_fit` object of
//! `musco huxley`'s summary, and of a fitted series (one line of `musco fit --json`).

use serde_json::{json, Value};

use super::series::SeriesReport;
use super::HillFit;

fn pair(x: [f64; 2]) -> Value {
    json!([x[0], x[1]])
}

/// The JSON fields of a Hill fit (constants, derived c, v0 and a/F0 with standard errors and
/// 95 % intervals, verdict), as `musco fit --json` and `musco huxley --json` print them.
pub fn hill_fit_json(fit: &HillFit) -> Value {
    let HillFit {
        constants: c,
        standard_errors: se,
        ci95,
        ..
    } = *fit;
    json!({
        "residuals": fit.residuals.name(),
        "fixed_f0": fit.fixed_f0,
        "n": fit.n,
        "a": c.a, "b": c.b, "f0": c.f0,
        "c": fit.c.value, "v0": fit.v0.value, "a_over_f0": fit.curvature.value,
        "stderr": {"a": se[0], "b": se[1], "f0": se[2], "c": fit.c.standard_error,
                   "v0": fit.v0.standard_error, "a_over_f0": fit.curvature.standard_error},
        "ci95": {"a": pair(ci95[0]), "b": pair(ci95[1]), "f0": pair(ci95[2]),
                 "c": pair(fit.c.ci95), "v0": pair(fit.v0.ci95),
                 "a_over_f0": pair(fit.curvature.ci95)},
        "correlation": fit.correlation,
        "rmse": fit.rmse, "r2": fit.r2, "ssr": fit.ssr,
        "iterations": fit.iterations,
        "termination": fit.termination.describe(),
        "identifiable": fit.identifiability.identifiable(),
        "identifiability": fit.identifiability,
        "linear_trend": fit.linear_trend,
        "relative_gradient": fit.relative_gradient,
    })
}

/// The JSON object of one fitted series, as `musco fit --json` prints it: file, series, units,
/// lengthening points, warnings, the Hill fit's fields ([`hill_fit_json`]) or its error, and
/// the bootstrap and eccentric fits when asked for.
pub fn series_json(report: &SeriesReport) -> Value {
    let mut map = serde_json::Map::new();
    map.insert("file".into(), json!(report.file.display().to_string()));
    map.insert("series".into(), json!(report.series));
    map.insert(
        "units".into(),
        json!({"velocity": report.velocity_unit, "force": report.force_unit}),
    );
    map.insert(
        "n_lengthening".into(),
        json!(report.eccentric_velocity.len()),
    );
    map.insert("warnings".into(), json!(report.warnings));
    match &report.fit {
        Ok(fit) => {
            if let Value::Object(extra) = hill_fit_json(fit) {
                map.extend(extra);
            }
        }
        Err(reason) => {
            map.insert("error".into(), json!(reason));
            map.insert("identifiable".into(), json!(false));
        }
    }
    if let Some(b) = &report.bootstrap {
        map.insert("bootstrap".into(), json!(b));
    }
    if let Some(e) = &report.eccentric {
        map.insert(
            "eccentric".into(),
            match e {
                Ok(fit) => json!(fit),
                Err(reason) => json!({"error": reason}),
            },
        );
    }
    Value::Object(map)
}
