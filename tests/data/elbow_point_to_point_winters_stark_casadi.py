"""Elbow point-to-point with Winters-Stark activation
(problems/elbow-point-to-point-winters-stark.toml) by CasADi + IPOPT, independently of musco:
the predictive problem of elbow_point_to_point_casadi.py (a hinge with inertia 0.065 kg m^2 and
gravity moment 2.51 N m cos(theta), from theta = 0.3 rad to 1.5 rad in 0.6 s at rest at both
ends; biceps, brachialis, triceps with DeGrooteFregly2016 curves, rigid tendons, constant moment
arms, fibre damping 0.01) with Winters-Stark activation (eq. 3.6: tau1 = 30 ms, tau = 10 ms
while N_a > psi, 40 ms otherwise, active state psi, both stages starting at 0.05), least
integral of sum e^2. Hermite-Simpson: separated defects, midpoint excitations = mean of their
neighbours, Simpson's rule for J.

The switch is handled as in elbow_winters_stark_asymmetric_casadi.py (twin_common.mode_loop):
IPOPT does not converge on the if_else form (`--direct` reports that run); on fixed pieces, with
the sign of N_a - psi as inequality rows, it does, and pieces are flipped where a sign row asks
to be crossed. The answer is checked in the if_else form (kinked_max_residual).

Run: python3 tests/data/elbow_point_to_point_winters_stark_casadi.py --direct --out tests/data/elbow_point_to_point_winters_stark_casadi_hs50.csv
"""
import time

import casadi as ca
import numpy as np

from twin_common import (direct_kinked, emit, fl, fp, fv, hermite_simpson, midpoint_controls,
                         mode_loop, parser, simpson, winters_stark_on_mode, winters_stark_rates)

p = parser(__doc__)
p.add_argument("--direct", action="store_true", help="also run IPOPT on the if_else form")
args = p.parse_args()
start = time.perf_counter()
N = 50; T = 0.6; h = T / N
inertia, gravity_moment = 0.065, 2.51
# name, Fmax, l_opt, l_ts, moment arm, l_ref (at theta_ref = 0.9 rad)
muscles = [("biceps", 625.0, 0.116, 0.272, 0.04, 0.388),
           ("brachialis", 987.0, 0.086, 0.054, 0.025, 0.140),
           ("triceps", 798.0, 0.134, 0.143, -0.02, 0.277)]
theta_ref, vmax, beta = 0.9, 10.0, 0.01
M, P = len(muscles), 2 * N + 1
nx = 2 + 2 * M
X = ca.SX.sym("X", nx, P); U = ca.SX.sym("U", M, P)
S = ca.SX.sym("s", M, P); c = ca.SX.sym("c")


def dyn(x, u, rate):
    q, w = x[0], x[1]
    moment = -gravity_moment * ca.cos(q)
    ns, ps = [], []
    for i, (_, fmax, lopt, lts, r, lref) in enumerate(muscles):
        n, psi = x[2 + i], x[2 + M + i]
        lmt = lref - r * (q - theta_ref); vmt = -r * w
        lt, vt = (lmt - lts) / lopt, vmt / (vmax * lopt)
        moment += r * fmax * (psi * fl(lt) * fv(vt) + fp(lt) + beta * vt)
        dn, dpsi = rate(u[i], n, psi, i)
        ns.append(dn); ps.append(dpsi)
    return ca.vertcat(w, moment / inertia, *ns, *ps)


Xs = [X[:, j] for j in range(P)]
Us = [U[:, j] for j in range(P)]
J = simpson([ca.sumsqr(U[:, j]) for j in range(P)], h)


def constraints(rate_at):
    F = [dyn(X[:, j], U[:, j], lambda u, n, psi, i: rate_at(u, n, psi, i, j)) for j in range(P)]
    return ca.vertcat(*hermite_simpson(Xs, F, h), *midpoint_controls(Us, range(M)))


g_mode = constraints(lambda u, n, psi, i, j: winters_stark_on_mode(u, n, psi, S[i, j]))
g_kink = constraints(lambda u, n, psi, i, j: winters_stark_rates(u, n, psi))
d = ca.vec(X[2:2 + M, :] - X[2 + M:, :])
w = ca.vertcat(ca.vec(X), ca.vec(U))
nlp = {"x": w, "f": J, "p": ca.vertcat(ca.vec(S), c),
       "g": ca.vertcat(g_mode, c * (2 * ca.vec(S) - 1) * d)}
xl = np.tile(np.array([[0.0], [-20.0]] + [[0.0]] * 2 * M), (1, P))
xu = np.tile(np.array([[2.0], [20.0]] + [[1.0]] * 2 * M), (1, P))
xl[:, 0] = xu[:, 0] = [0.3, 0.0] + [0.05] * 2 * M
xl[0, -1] = xu[0, -1] = 1.5; xl[1, -1] = xu[1, -1] = 0.0
# musco's "linear" guess: straight lines between boundary values, else midpoints.
x0 = 0.5 * (xl + xu)
x0[0, :] = np.linspace(0.3, 1.5, P); x0[1, :] = 0.0
x0[:, 0] = xl[:, 0]
bounds = dict(x0=np.concatenate([x0.flatten(order="F"), 0.5 * np.ones(M * P)]),
              lbx=np.concatenate([xl.flatten(order="F"), np.zeros(M * P)]),
              ubx=np.concatenate([xu.flatten(order="F"), np.ones(M * P)]))
sol, report = mode_loop(nlp, ca.Function("d", [w], [d]), ca.Function("k", [w], [J, g_kink]),
                        bounds, g_mode.numel(), args,
                        "elbow-point-to-point-winters-stark (Hermite-Simpson, 50 intervals)", start)
if args.direct:
    status, iterations, objective = direct_kinked({"x": w, "f": J, "g": g_kink},
                                                  dict(lbg=0, ubg=0, **bounds), args.tol)
    report.append(f"# direct_if_else = {status} after {iterations} iterations, J = {objective!r}")
u = np.array(sol["x"]).flatten()[nx * P:].reshape((P, M))
emit(args, report, ["time"] + [m[0] for m in muscles],
     [[j * T / (P - 1)] + list(u[j]) for j in range(P)])
