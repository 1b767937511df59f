"""Rigid-tendon elbow with De Groote activation (problems/elbow_de_groote_activation.toml) by
CasADi + IPOPT, independently of musco: the prescribed periodic flexion-extension
theta = 65 deg - 35 deg cos(2 pi t) of elbow_effort_hermite_simpson.toml, six upper-arm muscles
(DeGrooteFregly2016 curves, rigid tendons, no fibre damping, pennation of the triceps by the
constant-width model) that must produce the moment the motion requires at every collocation
point, De Groote (2016) activation (tau_a 15 ms, tau_d 60 ms, b = 0.1), activations periodic,
least integral of sum e^2. Hermite-Simpson: separated defects of the activations, excitations
free at the midpoints (musco's prescribed-motion transcription), Simpson's rule for J.

Run: python3 tests/data/elbow_de_groote_activation_casadi.py --out tests/data/elbow_de_groote_activation_casadi_hs50.csv
     (--intervals N for another mesh, --muscles K for the first K muscles, --time for timing)
"""
import time

import casadi as ca
import numpy as np

from twin_common import (ARM_MUSCLES, de_groote_rate, elbow_motion, emit, hermite_simpson,
                         parser, path_point, rigid_force_terms, run, simpson)

p = parser(__doc__)
p.add_argument("--intervals", type=int, default=50)
p.add_argument("--muscles", type=int, default=len(ARM_MUSCLES))
args = p.parse_args()
start = time.perf_counter()
N, T = args.intervals, 1.0
h = T / N
muscles = ARM_MUSCLES[:args.muscles]
M, P = len(muscles), 2 * N + 1
times = np.linspace(0.0, T, P)
A = np.zeros((M, P)); C = np.zeros(P)   # balance: sum_i A_i a_i + C = 0
for j, t in enumerate(times):
    q, qd, required, passive = elbow_motion(t)
    C[j] = passive - required
    for i, m in enumerate(muscles):
        lmt, vmt, r = path_point(m[5], q, qd)
        active, pas = rigid_force_terms(m, lmt, vmt)
        A[i, j] = r * active
        C[j] += r * pas
a = ca.SX.sym("a", M, P); e = ca.SX.sym("e", M, P)
X = [a[:, j] for j in range(P)]
F = [ca.vertcat(*[de_groote_rate(e[i, j], a[i, j]) for i in range(M)]) for j in range(P)]
g = hermite_simpson(X, F, h)
g += [ca.dot(A[:, j], a[:, j]) + C[j] for j in range(P)]
g.append(a[:, P - 1] - a[:, 0])  # periodic
J = simpson([ca.sumsqr(e[:, j]) for j in range(P)], h)
w = ca.vertcat(ca.vec(a), ca.vec(e))
nlp = {"x": w, "f": J, "g": ca.vertcat(*g)}
bounds = dict(x0=0.5 * np.ones(2 * M * P), lbx=np.zeros(2 * M * P), ubx=np.ones(2 * M * P),
              lbg=0, ubg=0)
sol, report = run(nlp, bounds, start, args,
                  f"elbow_de_groote_activation ({M} muscles, Hermite-Simpson, {N} intervals)")
u = np.array(sol["x"]).flatten()[M * P:].reshape((P, M))
emit(args, report, ["time"] + [m[0] for m in muscles],
     [[times[j]] + list(u[j]) for j in range(P)])
