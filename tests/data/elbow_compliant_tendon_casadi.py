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
                         hermite_simpson, make_solver, parser, path_point, rigid_force_terms, run,
                         simpson, tendon_length, tendon_slope)

p = parser(__doc__)
p.add_argument("--start", choices=["plain", "convex"], default="plain",
               help="plain: a = e = 0.1 (default); convex: the solution of the problem made "
                    "convex (rigid tendons, first-order activation with tau = sqrt(15 ms 60 ms)), "
                    "solved here first, musco's way of starting")
args = p.parse_args()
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
if args.start == "convex":
    # The convex stand-in: rigid tendons (force A a + P, known A and P), tau da/dt = e - a.
    tau = np.sqrt(0.015 * 0.060)
    A = np.zeros((M, P)); Pf = np.zeros((M, P)); C = np.zeros(P)
    for j, t in enumerate(times):
        q, qd, required, passive = elbow_motion(t)
        C[j] = passive - required
        for i, m in enumerate(muscles):
            lmt, vmt, r = path_point(m[5], q, qd)
            A[i, j], Pf[i, j] = rigid_force_terms(m, lmt, vmt, beta=beta)
            C[j] += r * Pf[i, j]
            A[i, j] *= r
    ac = ca.SX.sym("a", M, P); ec = ca.SX.sym("e", M, P)
    Fc = [(ec[:, j] - ac[:, j]) / tau for j in range(P)]
    gc = hermite_simpson([ac[:, j] for j in range(P)], Fc, h)
    gc += [ca.dot(A[:, j], ac[:, j]) + C[j] for j in range(P)]
    convex = make_solver({"x": ca.vertcat(ca.vec(ac), ca.vec(ec)), "g": ca.vertcat(*gc),
                          "f": simpson([ca.sumsqr(ec[:, j]) for j in range(P)], h)}, args.tol)
    zc = np.array(convex(x0=0.1, lbx=0, ubx=1, lbg=0, ubg=0)["x"]).flatten()
    a0 = zc[:M * P].reshape((P, M)).T; e0 = zc[M * P:].reshape((P, M)).T
    # Each tendon starts at the rigid-tendon force and its central-difference rate (0 at t = 0).
    rigid = np.zeros((M, P))
    for j, t in enumerate(times):
        q, qd, _, _ = elbow_motion(t)
        for i, m in enumerate(muscles):
            lmt, vmt, r = path_point(m[5], q, qd)
            act, pas = rigid_force_terms(m, lmt, vmt, beta=beta)
            rigid[i, j] = (act * a0[i, j] + pas) / m[1]
    rate = np.zeros((M, P))
    for j in range(P):
        lo, hi = max(j - 1, 0), min(j + 1, P - 1)
        rate[:, j] = (rigid[:, hi] - rigid[:, lo]) / ((hi - lo) * 0.5 * h)
    rate[:, 0] = 0.0
    bounds["x0"] = np.concatenate([a0.flatten(order="F"), np.clip(rigid, 0, 5).flatten(order="F"),
                                   e0.flatten(order="F"), rate.flatten(order="F")])
sol, report = run(nlp, bounds, start, args, "elbow_compliant_tendon (Hermite-Simpson, 50 intervals)")
report.append(f"# start = {args.start}")
u = np.array(sol["x"]).flatten()[2 * M * P:3 * M * P].reshape((P, M))
emit(args, report, ["time"] + [m[0] for m in muscles],
     [[times[j]] + list(u[j]) for j in range(P)])
