"""Elbow with asymmetric Winters-Stark activation (problems/elbow_winters_stark_asymmetric.toml)
by CasADi + IPOPT, independently of musco: the prescribed periodic flexion-extension
theta = 65 deg - 35 deg cos(2 pi t) of elbow_effort_hermite_simpson.toml, four upper-arm muscles
(biceps long and short heads, brachialis, triceps long head; DeGrooteFregly2016 curves, rigid
tendons, no fibre damping, the triceps pennate) that must produce the moment the motion
requires at every collocation point, Winters-Stark activation (eq. 3.6: tau1 = 30 ms,
tau = 10 ms while N_a > psi, 40 ms otherwise, active state psi), every activation state
periodic, least integral of sum e^2. Hermite-Simpson with separated defects, excitations free
at the midpoints (musco's prescribed-motion transcription), Simpson's rule for J.

The switch. Written as defined, with casadi.if_else on N_a > psi, the rate is continuous and
piecewise linear (zero Hessian, a Jacobian that jumps on the switch): IPOPT does not converge on
it (`--direct` reports that run). The answer is found piece by piece (twin_common.mode_loop):
on fixed pieces with the sign of N_a - psi as inequality rows the problem is a convex QP, and
pieces are flipped where a sign row is active with a multiplier asking to cross. The result is
checked in the if_else form (kinked_max_residual).

Run: python3 tests/data/elbow_winters_stark_asymmetric_casadi.py --direct --out tests/data/elbow_winters_stark_asymmetric_casadi_hs50.csv
"""
import time

import casadi as ca
import numpy as np

from twin_common import (ARM_MUSCLES, direct_kinked, elbow_motion, emit, hermite_simpson,
                         mode_loop, parser, path_point, rigid_force_terms, simpson,
                         winters_stark_on_mode, winters_stark_rates)

p = parser(__doc__)
p.add_argument("--direct", action="store_true", help="also run IPOPT on the if_else form")
p.add_argument("--pieces-from", help="a musco solution CSV: start on its pieces (N_a > psi)")
args = p.parse_args()
start = time.perf_counter()
N, T = 50, 1.0
h = T / N
muscles = [m for m in ARM_MUSCLES if m[0] in ("biceps_long", "biceps_short", "brachialis",
                                              "triceps_long")]
M, P = len(muscles), 2 * N + 1
times = np.linspace(0.0, T, P)
A = np.zeros((M, P)); C = np.zeros(P)   # balance: sum_i A_i psi_i + C = 0
for j, t in enumerate(times):
    q, qd, required, passive = elbow_motion(t)
    C[j] = passive - required
    for i, m in enumerate(muscles):
        lmt, vmt, r = path_point(m[5], q, qd)
        active, pas = rigid_force_terms(m, lmt, vmt)
        A[i, j] = r * active
        C[j] += r * pas
n = ca.SX.sym("n", M, P); psi = ca.SX.sym("psi", M, P); e = ca.SX.sym("e", M, P)
s = ca.SX.sym("s", M, P); c = ca.SX.sym("c")
w = ca.vertcat(ca.vec(n), ca.vec(psi), ca.vec(e))
X = [ca.vertcat(n[:, j], psi[:, j]) for j in range(P)]
J = simpson([ca.sumsqr(e[:, j]) for j in range(P)], h)


def constraints(rate):
    F = []
    for j in range(P):
        rates = [rate(i, j) for i in range(M)]
        F.append(ca.vertcat(*[r[0] for r in rates], *[r[1] for r in rates]))
    g = hermite_simpson(X, F, h)
    g += [ca.dot(A[:, j], psi[:, j]) + C[j] for j in range(P)]
    g.append(X[P - 1] - X[0])  # periodic
    return ca.vertcat(*g)


g_mode = constraints(lambda i, j: winters_stark_on_mode(e[i, j], n[i, j], psi[i, j], s[i, j]))
g_kink = constraints(lambda i, j: winters_stark_rates(e[i, j], n[i, j], psi[i, j]))
d = ca.vec(n - psi)
nlp = {"x": w, "f": J, "p": ca.vertcat(ca.vec(s), c),
       "g": ca.vertcat(g_mode, c * (2 * ca.vec(s) - 1) * d)}
size = 3 * M * P
bounds = dict(x0=0.5 * np.ones(size), lbx=np.zeros(size), ubx=np.ones(size))
pieces = None
if args.pieces_from:
    import csv
    rows = list(csv.DictReader(open(args.pieces_from)))
    pieces = [float(rows[j][f"{m[0]}_excitation_state"]) > float(rows[j][f"{m[0]}_calcium"])
              for j in range(P) for m in muscles]  # the order of vec(n - psi)
sol, report = mode_loop(nlp, ca.Function("d", [w], [d]), ca.Function("k", [w], [J, g_kink]),
                        bounds, g_mode.numel(), args,
                        "elbow_winters_stark_asymmetric (Hermite-Simpson, 50 intervals)", start, pieces)
if args.direct:
    status, iterations, objective = direct_kinked({"x": w, "f": J, "g": g_kink},
                                                  dict(lbg=0, ubg=0, **bounds), args.tol)
    report.append(f"# direct_if_else = {status} after {iterations} iterations, J = {objective!r}")
u = np.array(sol["x"]).flatten()[2 * M * P:].reshape((P, M))
emit(args, report, ["time"] + [m[0] for m in muscles],
     [[times[j]] + list(u[j]) for j in range(P)])
