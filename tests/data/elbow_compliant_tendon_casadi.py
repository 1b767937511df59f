"""Elbow with elastic tendons (problems/elbow_compliant_tendon.toml) by CasADi + IPOPT,
independently of musco: the prescribed flexion-extension theta = 65 deg - 35 deg cos(2 pi t) of
elbow_effort_hermite_simpson.toml, six upper-arm muscles (DeGrooteFregly2016 curves, fibre
damping 0.01, pennation by the constant-width model) with elastic De Groote-Fregly tendons
(strain 0.049 at one normalised force) in Moco's implicit form: the normalised tendon force fT
is a state in [0, 5], its rate dfT a control in [-1000, 1000] /s with dfT(0) = 0 (the tendon
starts at rest), and at every collocation point the tendon equilibrium
fT = (a fL + fP + beta v) cos(alpha) and the moment balance sum r Fmax fT + tau_passive = tau
hold. De Groote (2016) activation (tau_a 15 ms, tau_d 60 ms); the start is free (no periodic
or initial condition). Hermite-Simpson: separated defects of a and fT, excitations and dfT free
at the midpoints (musco's prescribed-motion transcription), least integral of sum e^2 by
Simpson's rule.

Run: python3 tests/data/elbow_compliant_tendon_casadi.py --out tests/data/elbow_compliant_tendon_casadi_hs50.csv
"""
import time

import casadi as ca
import numpy as np

from twin_common import (ARM_MUSCLES, de_groote_rate, elbow_motion, emit, fl, fp, fv,
                         hermite_simpson, parser, path_point, run, simpson, tendon_length,
                         tendon_slope)

args = parser(__doc__).parse_args()
start = time.perf_counter()
N, T = 50, 1.0
h = T / N
beta, vmax = 0.01, 10.0
muscles = ARM_MUSCLES
M, P = len(muscles), 2 * N + 1
times = np.linspace(0.0, T, P)
a = ca.SX.sym("a", M, P); fT = ca.SX.sym("fT", M, P)
e = ca.SX.sym("e", M, P); dfT = ca.SX.sym("dfT", M, P)
X = [ca.vertcat(a[:, j], fT[:, j]) for j in range(P)]
F = [ca.vertcat(*[de_groote_rate(e[i, j], a[i, j]) for i in range(M)], dfT[:, j])
     for j in range(P)]
g = hermite_simpson(X, F, h)
for j, t in enumerate(times):
    q, qd, required, passive = elbow_motion(t)
    balance = passive - required
    for i, (_, fmax, lopt, lts, alpha, path) in enumerate(muscles):
        lmt, vmt, r = path_point(path, q, qd)
        balance += r * fmax * fT[i, j]
        ltn = tendon_length(fT[i, j])
        vt = lts * dfT[i, j] / tendon_slope(ltn)
        proj = lmt - lts * ltn
        width = lopt * np.sin(alpha)
        lm = ca.sqrt(proj ** 2 + width ** 2)
        cos = proj / lm
        l, v = lm / lopt, (vmt - vt) * cos / (vmax * lopt)
        g.append(fT[i, j] - (a[i, j] * fl(l) * fv(v) + fp(l) + beta * v) * cos)
    g.append(balance)
J = simpson([ca.sumsqr(e[:, j]) for j in range(P)], h)
w = ca.vertcat(ca.vec(a), ca.vec(fT), ca.vec(e), ca.vec(dfT))
nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}
ones = np.ones(M * P)
lb_rate = -1000 * ones; ub_rate = 1000 * ones
lb_rate[:M] = ub_rate[:M] = 0.0  # dfT(0) = 0: the first point's M entries of vec(dfT)
# Start: activations and excitations 0.1, each tendon force in isometric balance there with
# the rigid-tendon fibre length (a plain, musco-independent guess).
f0 = np.zeros((M, P))
for j, t in enumerate(times):
    q, qd, _, _ = elbow_motion(t)
    for i, (_, fmax, lopt, lts, alpha, path) in enumerate(muscles):
        lmt, _, _ = path_point(path, q, qd)
        lm = np.hypot(lmt - lts, lopt * np.sin(alpha))
        f0[i, j] = max(float((0.1 * fl(lm / lopt) * fv(0) + fp(lm / lopt)) * (lmt - lts) / lm), 0.0)
bounds = dict(x0=np.concatenate([0.1 * ones, f0.flatten(order="F"), 0.1 * ones, 0 * ones]),
              lbx=np.concatenate([0 * ones, 0 * ones, 0 * ones, lb_rate]),
              ubx=np.concatenate([ones, 5 * ones, ones, ub_rate]), lbg=0, ubg=0)
sol, report = run(nlp, bounds, start, args, "elbow_compliant_tendon (Hermite-Simpson, 50 intervals)")
u = np.array(sol["x"]).flatten()[2 * M * P:3 * M * P].reshape((P, M))
emit(args, report, ["time"] + [m[0] for m in muscles],
     [[times[j]] + list(u[j]) for j in range(P)])
