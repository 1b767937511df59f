"""Hanging mass (Moco exampleHangingMuscle, fixed T) by CasADi + IPOPT, Hermite-Simpson (separated,
midpoint controls = mean of neighbours), DeGrooteFregly2016 curves as OpenSim implements them.
Writes the excitation at the 2N+1 points and J."""
import casadi as ca, numpy as np, sys
import time
_start = time.perf_counter()
N = 50; T = 0.5; h = T / N
m, g = 0.5, 9.81
Fmax, lopt, lts, vmax, beta = 30.0, 0.10, 0.05, 10.0, 0.01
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
def dyn(x, u):
    pos, vel, a = x[0], x[1], x[2]
    lm, vm = pos - lts, vel
    lt, vt = lm / lopt, vm / (vmax * lopt)
    F = Fmax * (a * fl(lt) * fv(vt) + fp(lt) + beta * vt)
    f = 0.5 * ca.tanh(bsm * (u - a)); z = 0.5 + 1.5 * a
    dadt = ((f + 0.5) / (ta * z) + (0.5 - f) * z / td) * (u - a)
    return ca.vertcat(vel, g - F / m, dadt)
P = 2 * N + 1
X = ca.MX.sym("X", 3, P); U = ca.MX.sym("U", 1, P)
F = [dyn(X[:, j], U[0, j]) for j in range(P)]
cons = []; J = 0
for k in range(N):
    a, mid, b = 2 * k, 2 * k + 1, 2 * k + 2
    cons.append(X[:, mid] - 0.5 * (X[:, a] + X[:, b]) - h / 8 * (F[a] - F[b]))
    cons.append(X[:, b] - X[:, a] - h / 6 * (F[a] + 4 * F[mid] + F[b]))
    cons.append(U[0, mid] - 0.5 * (U[0, a] + U[0, b]))
    J += h / 6 * (U[0, a] ** 2 + 4 * U[0, mid] ** 2 + U[0, b] ** 2)
w = ca.vertcat(ca.vec(X), ca.vec(U))
lb = []; ub = []; w0 = []
xl = np.tile(np.array([[0.10], [-1.0], [0.0]]), (1, P)); xu = np.tile(np.array([[0.20], [1.0], [1.0]]), (1, P))
xl[:, 0] = xu[:, 0] = [0.15, 0.0, 0.14527117617992852]
xl[0, -1] = xu[0, -1] = 0.13; xl[1, -1] = xu[1, -1] = 0.0
x0 = 0.5 * (xl + xu)
lbw = np.concatenate([xl.flatten(order="F"), np.zeros(P)]); ubw = np.concatenate([xu.flatten(order="F"), np.ones(P)])
w0 = np.concatenate([x0.flatten(order="F"), 0.5 * np.ones(P)])
nlp = {"x": w, "f": J, "g": ca.vertcat(*cons)}
if "--time" in sys.argv:
    # Timing only, for benches/nonlinear.rs (`--time [--repeat R]`): twin_common.run solves this
    # nlp at tol 1e-12 (mu_min 1e-13) and 1e-9 and prints '# key = value' lines; the CSV above
    # was made by the plain run below.
    import twin_common
    _, report = twin_common.run(nlp, dict(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0), _start,
                                twin_common.parser(__doc__).parse_args(sys.argv[1:]),
                                "hanging-mass (Hermite-Simpson, 50 intervals)")
    print("\n".join(report))
    sys.exit()
solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt": {"tol": 1e-12, "bound_relax_factor": 0.0, "print_level": 0}, "print_time": False})
sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0)
wopt = np.array(sol["x"]).flatten()
u = wopt[3 * P:]
print("J", float(sol["f"]), solver.stats()["return_status"], solver.stats()["iter_count"], file=sys.stderr)
print("time,excitation")
for j in range(P):
    print(f"{j * T / (P - 1):.17g},{u[j]:.17g}")
