#!/usr/bin/env python3
"""Reference numbers for tests/fit_scipy.rs (run once by hand; the Rust tests do not need Python).

For each case: scipy.optimize.curve_fit(method="lm") from the linearised start, (1) with default
tolerances and finite-difference Jacobian (what a user gets: SSR_default), and (2) with the
analytic Jacobian and ftol = xtol = gtol = 1e-15 (the converged optimum: params, SSR and the
pcov-based standard errors sqrt(diag(pcov)), absolute_sigma=False).

Usage: python tests/reference/scipy_reference.py   (from the repository root; scipy, numpy)
"""
import numpy as np
import scipy
import scipy.optimize as so


def read(path, vcol, fcol, series_col=None, series=None, flip=False):
    rows = [l for l in open(path) if not l.lstrip().startswith("#")]
    header = rows[0].strip().split(",")
    data = [r.strip().split(",") for r in rows[1:] if r.strip()]
    if series_col is not None:
        data = [r for r in data if r[header.index(series_col)] == series]
    v = np.array([float(r[header.index(vcol)]) for r in data])
    f = np.array([float(r[header.index(fcol)]) for r in data])
    if flip:
        v = -v
    keep = v >= 0
    return v[keep], f[keep]


def force_model(v, a, b, F0):
    return (b * F0 - a * v) / (v + b)


def force_jac(v, a, b, F0):
    d = v + b
    return np.column_stack((-v / d, v * (F0 + a) / d**2, b / d))


def velocity_model(F, a, b, F0):
    return b * (F0 - F) / (F + a)


def velocity_jac(F, a, b, F0):
    d = F + a
    m = b * (F0 - F) / d
    return np.column_stack((-m / d, (F0 - F) / d, b / d))


def linear_guess(v, F):
    A = np.column_stack((-v, -F, np.ones_like(v)))
    (a, b, c), *_ = np.linalg.lstsq(A, v * F, rcond=None)
    return np.array([a, b, c / b])


CASES = [
    ("synthetic_F0_1_n20", "datasets/synthetic_hill_F0-1_n20_noise1pct_seed1.csv", "velocity", "force", None, None, False, "force"),
    ("synthetic_F0_300_n30", "datasets/synthetic_hill_F0-300_n30_noise2pct_seed3.csv", "velocity", "force", None, None, False, "force"),
    ("baratta_velocity", "datasets/baratta_1995_cat_soleus_fig5g.csv", "velocity_mid_cm_per_s", "load_kg", None, None, False, "velocity"),
    ("holzer_force", "datasets/holzer_2023_human_gastrocnemius_medialis_in_vivo.csv", "gm_fascicle_velocity_mm_per_s", "norm_muscle_force", None, None, False, "force"),
    ("joyce_35_force", "datasets/joyce_rack_westbury_1969_cat_soleus_fig5.csv", "velocity_mm_per_s", "force_kg_wt", "stim_rate_pps", "35", True, "force"),
    ("brown_8a_force", "datasets/brown_scott_loeb_1996_cat_soleus_fig8a_concentric.csv", "fascicle_velocity_L0_per_s", "force_norm", None, None, True, "force"),
]

print(f"# scipy {scipy.__version__}, numpy {np.__version__}")
for name, path, vcol, fcol, scol, sval, flip, kind in CASES:
    v, F = read(path, vcol, fcol, scol, sval, flip)
    p0 = linear_guess(v, F)
    if kind == "force":
        x, y, model, jac = v, F, force_model, force_jac
    else:
        x, y, model, jac = F, v, velocity_model, velocity_jac
    popt_d, _ = so.curve_fit(model, x, y, p0=p0, method="lm")
    ssr_d = float(np.sum((model(x, *popt_d) - y) ** 2))
    popt, pcov = so.curve_fit(model, x, y, p0=popt_d, jac=jac, method="lm",
                              ftol=1e-15, xtol=1e-15, gtol=1e-15, maxfev=100000)
    ssr = float(np.sum((model(x, *popt) - y) ** 2))
    se = np.sqrt(np.diag(pcov))
    print(f"{name}: n={len(v)} ssr_default={ssr_d:.17e} ssr={ssr:.17e}")
    print(f"  params=[{popt[0]:.17e}, {popt[1]:.17e}, {popt[2]:.17e}]")
    print(f"  stderr=[{se[0]:.17e}, {se[1]:.17e}, {se[2]:.17e}]")
