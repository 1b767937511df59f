"""Compliant hanging mass (problems/hanging-mass-compliant.toml) by CasADi + IPOPT: the rigid
script's problem (hanging_mass_casadi.py) with an elastic De Groote-Fregly 2016 tendon (strain
0.10 at one normalised force) in Moco's implicit form -- the normalised tendon force fT is a
state, its rate dfT an extra control in [-1000, 1000] /s, and the tendon equilibrium
fT = a*fL*fV + fP + beta*vM (no pennation) holds at every collocation point. Separated
Hermite-Simpson, midpoint excitations = mean of neighbours (dfT is a derivative, free at
midpoints, as in Moco), J = integral of e^2 by Simpson's rule.
The start is at rest at x = 0.15 m, computed here independently of musco: fT0 = m*g/Fmax, the
tendon length from the inverse tendon curve, the activation from the isometric fibre balance.
Writes J, the initial activation and IPOPT's status as comment lines, then the excitation at the
2N+1 points."""
import casadi as ca, numpy as np, sys
import time
_start = time.perf_counter()
N = 50; T = 0.5; h = T / N
m, g = 0.5, 9.81
Fmax, lopt, lts, vmax, beta = 30.0, 0.10, 0.05, 10.0, 0.01
ta, td, bsm = 0.015, 0.060, 0.1
eps0 = 0.10; kT = np.log(1.2 / 0.2) / eps0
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
def tendon_length(f):  # inverse of fT = 0.2*exp(kT*(l - 1)) - 0.2
    return 1 + ca.log((f + 0.2) / 0.2) / kT
def tendon_slope(l):
    return 0.2 * kT * ca.exp(kT * (l - 1))
def fiber(x, u):  # normalised fibre length and lengthening velocity
    pos, vel, fT = x[0], x[1], x[3]
    lT = tendon_length(fT)
    vT = lts * u[1] / tendon_slope(lT)
    return (pos - lts * lT) / lopt, (vel - vT) / (vmax * lopt)
def dyn(x, u):
    a, fT = x[2], x[3]
    f = 0.5 * ca.tanh(bsm * (u[0] - a)); z = 0.5 + 1.5 * a
    dadt = ((f + 0.5) / (ta * z) + (0.5 - f) * z / td) * (u[0] - a)
    return ca.vertcat(x[1], g - Fmax * fT / m, dadt, u[1])
def equilibrium(x, u):
    l, v = fiber(x, u)
    return x[3] - (x[2] * fl(l) * fv(v) + fp(l) + beta * v)
fT0 = m * g / Fmax
l0 = (0.15 - lts * float(tendon_length(fT0))) / lopt
a0 = float((fT0 - fp(l0)) / (fl(l0) * fv(0)))
P = 2 * N + 1
X = ca.MX.sym("X", 4, P); U = ca.MX.sym("U", 2, P)
F = [dyn(X[:, j], U[:, j]) for j in range(P)]
cons = [equilibrium(X[:, j], U[:, j]) for j in range(P)]; J = 0
for k in range(N):
    a, mid, b = 2 * k, 2 * k + 1, 2 * k + 2
    cons.append(X[:, mid] - 0.5 * (X[:, a] + X[:, b]) - h / 8 * (F[a] - F[b]))
    cons.append(X[:, b] - X[:, a] - h / 6 * (F[a] + 4 * F[mid] + F[b]))
    cons.append(U[0, mid] - 0.5 * (U[0, a] + U[0, b]))
    J += h / 6 * (U[0, a] ** 2 + 4 * U[0, mid] ** 2 + U[0, b] ** 2)
w = ca.vertcat(ca.vec(X), ca.vec(U))
xl = np.tile(np.array([[0.10], [-1.0], [0.0], [0.0]]), (1, P)); xu = np.tile(np.array([[0.20], [1.0], [1.0], [5.0]]), (1, P))
xl[:, 0] = xu[:, 0] = [0.15, 0.0, a0, fT0]
xl[0, -1] = xu[0, -1] = 0.13; xl[1, -1] = xu[1, -1] = 0.0
ul = np.tile(np.array([[0.0], [-1000.0]]), (1, P)); uu = np.tile(np.array([[1.0], [1000.0]]), (1, P))
x0 = np.tile(np.array([[0.15], [0.0], [a0], [fT0]]), (1, P))
u0 = np.tile(np.array([[a0], [0.0]]), (1, P))
lbw = np.concatenate([xl.flatten(order="F"), ul.flatten(order="F")])
ubw = np.concatenate([xu.flatten(order="F"), uu.flatten(order="F")])
w0 = np.concatenate([x0.flatten(order="F"), u0.flatten(order="F")])
nlp = {"x": w, "f": J, "g": ca.vertcat(*cons)}
if "--time" in sys.argv:
    # Timing only, for benches/nonlinear.rs (`--time [--repeat R]`): twin_common.run solves this
    # nlp at tol 1e-12 (mu_min 1e-13) and 1e-9 and prints '# key = value' lines; the CSV above
    # was made by the plain run below.
    import twin_common
    _, report = twin_common.run(nlp, dict(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0), _start,
                                twin_common.parser(__doc__).parse_args(sys.argv[1:]),
                                "hanging-mass-compliant (Hermite-Simpson, 50 intervals)")
    print("\n".join(report))
    sys.exit()
solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt": {"tol": 1e-12, "bound_relax_factor": 0.0, "print_level": 0, "sb": "yes"}, "print_time": False})
sol = solver(x0=w0, lbx=lbw, ubx=ubw, lbg=0, ubg=0)
wopt = np.array(sol["x"]).flatten()
u = wopt[4 * P::2]
stats = solver.stats()
print(f"# CasADi {ca.__version__} + IPOPT: {stats['return_status']} after {stats['iter_count']} iterations")
print(f"# J = {float(sol['f'])!r}")
print(f"# initial_activation = {a0!r}")
print("time,excitation")
for j in range(P):
    print(f"{j * T / (P - 1):.17g},{u[j]:.17g}")
