"""Hanging mass with a free final time (problems/hanging-mass-free-time.toml) by CasADi + IPOPT,
independently of musco: the problem of hanging_mass_casadi.py (a 0.5 kg mass on a vertical
slider held by one rigid-tendon DeGrooteFregly2016 muscle, from x = 0.15 m to 0.13 m at rest at
both ends, least integral of e^2; Hermite-Simpson with 50 intervals, midpoint excitations = mean
of neighbours) with the final time T a variable in [0.1, 0.6] s (h = T/50), solved
simultaneously with the trajectory (musco searches T by Brent's method around its SCP). The
start is at rest at x = 0.15 m: the activation holding the mass there, computed here from the
isometric balance a fL(1) fV(0) + fP(1) = m g / Fmax. IPOPT starts at T = 0.3 s and the
bounds' midpoints.

Run: python3 tests/data/hanging_mass_free_time_casadi.py --out tests/data/hanging_mass_free_time_casadi_hs50.csv
"""
import time

import casadi as ca
import numpy as np

from twin_common import (de_groote_rate, emit, fl, fp, fv, hermite_simpson, midpoint_controls,
                         parser, run, simpson)

args = parser(__doc__).parse_args()
start = time.perf_counter()
N = 50
m, g = 0.5, 9.81
Fmax, lopt, lts, vmax, beta = 30.0, 0.10, 0.05, 10.0, 0.01
a0 = float((m * g / Fmax - fp(0.10 / lopt)) / (fl(0.10 / lopt) * fv(0.0)))


def dyn(x, u):
    pos, vel, a = x[0], x[1], x[2]
    lt, vt = (pos - lts) / lopt, vel / (vmax * lopt)
    force = Fmax * (a * fl(lt) * fv(vt) + fp(lt) + beta * vt)
    return ca.vertcat(vel, g - force / m, de_groote_rate(u[0], a))


P = 2 * N + 1
X = ca.SX.sym("X", 3, P); U = ca.SX.sym("U", 1, P); T = ca.SX.sym("T")
h = T / N
Xs = [X[:, j] for j in range(P)]; Us = [U[:, j] for j in range(P)]
F = [dyn(X[:, j], U[:, j]) for j in range(P)]
cons = hermite_simpson(Xs, F, h) + midpoint_controls(Us, [0])
J = simpson([U[0, j] ** 2 for j in range(P)], h)
w = ca.vertcat(ca.vec(X), ca.vec(U), T)
xl = np.tile(np.array([[0.10], [-1.0], [0.0]]), (1, P)); xu = np.tile(np.array([[0.20], [1.0], [1.0]]), (1, P))
xl[:, 0] = xu[:, 0] = [0.15, 0.0, a0]
xl[0, -1] = xu[0, -1] = 0.13; xl[1, -1] = xu[1, -1] = 0.0
x0 = 0.5 * (xl + xu)
bounds = dict(x0=np.concatenate([x0.flatten(order="F"), 0.5 * np.ones(P), [0.3]]),
              lbx=np.concatenate([xl.flatten(order="F"), np.zeros(P), [0.1]]),
              ubx=np.concatenate([xu.flatten(order="F"), np.ones(P), [0.6]]), lbg=0, ubg=0)
nlp = {"x": w, "f": J, "g": ca.vertcat(*cons)}
sol, report = run(nlp, bounds, start, args, "hanging-mass-free-time (Hermite-Simpson, 50 intervals)")
wopt = np.array(sol["x"]).flatten()
Topt = float(wopt[-1])
report += [f"# final_time_s = {Topt!r}", f"# initial_activation = {a0!r}"]
u = wopt[3 * P:4 * P]
emit(args, report, ["time", "muscle"], [[j * Topt / (P - 1), u[j]] for j in range(P)])
