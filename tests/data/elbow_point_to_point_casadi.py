"""Elbow point-to-point (problems/elbow-point-to-point.toml) by CasADi + IPOPT, independently of
musco: a hinge with inertia and gravity, three rigid-tendon DeGrooteFregly2016 muscles with
constant moment arms (l_MT = l_ref - r (theta - theta_ref)), De Groote 2016 activation as OpenSim
implements it, Hermite-Simpson (separated, midpoint controls = mean of neighbours), least
integral of sum e^2. Prints J and writes the excitations at the 2N+1 points.

Run: python tests/data/elbow_point_to_point_casadi.py > tests/data/elbow_point_to_point_casadi_hs50.csv
"""
import sys

import casadi as ca
import numpy as np
import time
_start = time.perf_counter()

N = 50; T = 0.6; h = T / N
inertia, gravity_moment = 0.065, 2.51
# name, Fmax, l_opt, l_ts, moment arm, l_ref (at theta_ref = 0.9 rad)
muscles = [("biceps", 625.0, 0.116, 0.272, 0.04, 0.388),
           ("brachialis", 987.0, 0.086, 0.054, 0.025, 0.140),
           ("triceps", 798.0, 0.134, 0.143, -0.02, 0.277)]
theta_ref, vmax, beta = 0.9, 10.0, 0.01
ta, td, bsm = 0.015, 0.060, 0.1
B = [[0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465],
     [0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188],
     [0.1, 1.0, 0.353553390593274, 0.0]]
d1, d2, d3, d4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912
def fl(l):
    return sum(b1 * ca.exp(-0.5 * (l - b2) ** 2 / (b3 + b4 * l) ** 2) for b1, b2, b3, b4 in B)
def fv(v):
    x = d2 * v + d3
    return d1 * ca.log(x + ca.sqrt(x * x + 1)) + d4
def fp(l):
    e0, k = 0.6, 4.0
    off = np.exp(k * (0.2 - 1) / e0)
    return (ca.exp(k * (l - 1) / e0) - off) / (np.exp(k) - off)
M = len(muscles)
def dyn(x, u):
    q, w = x[0], x[1]
    moment = -gravity_moment * ca.cos(q)
    rates = []
    for i, (_, fmax, lopt, lts, r, lref) in enumerate(muscles):
        a = x[2 + i]
        lmt = lref - r * (q - theta_ref); vmt = -r * w
        lt, vt = (lmt - lts) / lopt, vmt / (vmax * lopt)
        F = fmax * (a * fl(lt) * fv(vt) + fp(lt) + beta * vt)
        moment += r * F
        f = 0.5 * ca.tanh(bsm * (u[i] - a)); z = 0.5 + 1.5 * a
        rates.append(((f + 0.5) / (ta * z) + (0.5 - f) * z / td) * (u[i] - a))
    return ca.vertcat(w, moment / inertia, *rates)
P = 2 * N + 1
nx = 2 + M
X = ca.MX.sym("X", nx, P); U = ca.MX.sym("U", M, P)
F = [dyn(X[:, j], U[:, j]) for j in range(P)]
cons = []; J = 0
for k in range(N):
    a, mid, b = 2 * k, 2 * k + 1, 2 * k + 2
    cons.append(X[:, mid] - 0.5 * (X[:, a] + X[:, b]) - h / 8 * (F[a] - F[b]))
    cons.append(X[:, b] - X[:, a] - h / 6 * (F[a] + 4 * F[mid] + F[b]))
    cons.append(U[:, mid] - 0.5 * (U[:, a] + U[:, b]))
    J += h / 6 * (ca.sumsqr(U[:, a]) + 4 * ca.sumsqr(U[:, mid]) + ca.sumsqr(U[:, b]))
w = ca.vertcat(ca.vec(X), ca.vec(U))
xl = np.tile(np.array([[0.0], [-20.0]] + [[0.0]] * M), (1, P))
xu = np.tile(np.array([[2.0], [20.0]] + [[1.0]] * M), (1, P))
xl[:, 0] = xu[:, 0] = [0.3, 0.0] + [0.05] * M
xl[0, -1] = xu[0, -1] = 1.5; xl[1, -1] = xu[1, -1] = 0.0
# musco's "linear" guess: straight lines between boundary values, else midpoints.
x0 = 0.5 * (xl + xu)
x0[0, :] = np.linspace(0.3, 1.5, P); x0[1, :] = 0.0
x0[:, 0] = xl[:, 0]
lbw = np.concatenate([xl.flatten(order="F"), np.zeros(M * P)])
ubw = np.concatenate([xu.flatten(order="F"), np.ones(M * P)])
w0 = np.concatenate([x0.flatten(order="F"), 0.5 * np.ones(M * P)])
nlp = {"x": w, "f": J, "g": ca.vertcat(*cons)}
if "--time" in sys.argv:
    # Timing only, for benches/nonlinear.rs (`--time [--repeat R]`): twin_common.run solves this
    # nlp at tol 1e-12 (mu_min 1e-13) and 1e-9 and prints '# key = value' lines; the CSV above
    # was made by the plain run below.
    import twin_common
    _, report = twin_common.run(nlp, dict(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0), _start,
                                twin_common.parser(__doc__).parse_args(sys.argv[1:]),
                                "elbow-point-to-point (Hermite-Simpson, 50 intervals)")
    print("\n".join(report))
    sys.exit()
solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt": {"tol": 1e-12, "bound_relax_factor": 0.0,
                                                 "print_level": 0}, "print_time": False})
sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0)
wopt = np.array(sol["x"]).flatten()
u = wopt[nx * P:].reshape((P, M))
print("J", repr(float(sol["f"])), solver.stats()["return_status"], solver.stats()["iter_count"],
      file=sys.stderr)
print("time," + ",".join(m[0] for m in muscles))
for j in range(P):
    print(f"{j * T / (P - 1):.17g}," + ",".join(f"{v:.17g}" for v in u[j]))
