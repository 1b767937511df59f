"""Shared pieces of the CasADi + IPOPT twins of musco's nonlinear problems (tests/data/*_casadi.py).

Everything here is written from the published models, independently of musco's code: the
DeGrooteFregly2016 curves as OpenSim 4.6 implements them, De Groote (2016) activation,
Winters-Stark (1985) activation with its switching time constant, the separated
Hermite-Simpson defects, the prescribed elbow motion of problems/elbow_*.toml and its muscles,
and one way of calling IPOPT (exact Hessian, MUMPS, bound_relax_factor 0) and of writing the
result: `# key = value` comment lines, then a CSV of the excitations at the collocation points.

Command line of every twin (see `parser`): `--tol T` (default 1e-12; the run is repeated at
1e-9, the tolerance matching musco's KKT residual 1e-9, and both are reported), `--out FILE`
(the CSV; default stdout), `--time` (timing only: no CSV, `--repeat R` solves, medians
printed as `# key = value` lines, which benches/nonlinear.rs reads).
"""
import argparse
import sys
import time

import casadi as ca
import numpy as np

# ---- DeGrooteFregly2016Muscle curves (OpenSim 4.6) ---------------------------------------
B = [[0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465],
     [0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188],
     [0.1, 1.0, 0.353553390593274, 0.0]]
D1, D2, D3, D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912


def fl(l):
    """Active force-length, the three-Gaussian sum, at normalised fibre length l."""
    return sum(b1 * ca.exp(-0.5 * (l - b2) ** 2 / (b3 + b4 * l) ** 2) for b1, b2, b3, b4 in B)


def fv(v):
    """Force-velocity at the normalised *lengthening* velocity v (OpenSim's sign)."""
    x = D2 * v + D3
    return D1 * ca.log(x + ca.sqrt(x * x + 1)) + D4


def fp(l, e0=0.6):
    """Passive fibre force, kPE = 4, minimum normalised fibre length 0.2."""
    k = 4.0
    off = np.exp(k * (0.2 - 1) / e0)
    return (ca.exp(k * (l - 1) / e0) - off) / (np.exp(k) - off)


def tendon_stiffness(e0=0.049):
    """kT = ln((1 + c3)/c1)/e0 with c1 = c3 = 0.2."""
    return np.log(1.2 / 0.2) / e0


def tendon_length(f, e0=0.049):
    """Normalised tendon length at normalised tendon force f (inverse of 0.2 exp(kT(l-1)) - 0.2)."""
    return 1 + ca.log((f + 0.2) / 0.2) / tendon_stiffness(e0)


def tendon_slope(l, e0=0.049):
    """d f_T / d l_T at normalised tendon length l."""
    k = tendon_stiffness(e0)
    return 0.2 * k * ca.exp(k * (l - 1))


# ---- activation dynamics -----------------------------------------------------------------
def de_groote_rate(e, a, ta=0.015, td=0.060, b=0.1):
    """da/dt of De Groote et al. (2016) as OpenSim 4.6 computes it."""
    f = 0.5 * ca.tanh(b * (e - a))
    z = 0.5 + 1.5 * a
    return ((f + 0.5) / (ta * z) + (0.5 - f) * z / td) * (e - a)


def winters_stark_rates(u, n, psi, t1=0.030, ta=0.010, td=0.040):
    """Winters & Stark (1985): t1 dN/dt = u - N, tau dpsi/dt = N - psi with tau = ta while
    N > psi (calcium released), td otherwise; the active state is psi (linear h). The switch
    is written as it is defined, with if_else: each piece is linear, the rate is continuous
    (both pieces vanish at N = psi) and its derivative jumps there."""
    return (u - n) / t1, ca.if_else(n > psi, (n - psi) / ta, (n - psi) / td)


# ---- separated Hermite-Simpson (Moco's CasOCHermiteSimpson) ------------------------------
def hermite_simpson(X, F, h):
    """The two defects of every interval; X is a list of the 2N+1 point state vectors (point
    2k a mesh point, 2k+1 the midpoint of interval k), F the rates there. Interval lengths
    may be symbolic (free final time)."""
    rows = []
    for k in range((len(X) - 1) // 2):
        a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
        rows.append(X[m] - 0.5 * (X[a] + X[b]) - h / 8 * (F[a] - F[b]))
        rows.append(X[b] - X[a] - h / 6 * (F[a] + 4 * F[m] + F[b]))
    return rows


def midpoint_controls(U, tied):
    """u_m = (u_k + u_k+1)/2 for the control indices in `tied` (Moco's default)."""
    rows = []
    for k in range((len(U) - 1) // 2):
        a, m, b = 2 * k, 2 * k + 1, 2 * k + 2
        for i in tied:
            rows.append(U[m][i] - 0.5 * (U[a][i] + U[b][i]))
    return rows


def simpson(g, h):
    """Simpson's rule over the 2N+1 point values g: weights h/6, 2h/3, h/6 per interval."""
    total = 0
    for k in range((len(g) - 1) // 2):
        total += h / 6 * (g[2 * k] + 4 * g[2 * k + 1] + g[2 * k + 2])
    return total


# ---- the prescribed elbow motion of problems/elbow_*.toml --------------------------------
DEG = np.pi / 180


def elbow_motion(t):
    """theta = 65 deg - 35 deg cos(2 pi t / 1 s), its speed, the moment the motion requires
    (I theta'' + g (m d + m_load d_load) cos(theta - 90 deg), forearm 1.6 kg at 0.16 m with
    I = 0.065 kg m^2, a 2 kg load at 0.33 m) and the passive joint torque
    -0.5 (theta - 70 deg) - 0.02 theta'."""
    w = 2 * np.pi
    q = 65 * DEG - 35 * DEG * np.cos(w * t)
    qd = 35 * DEG * w * np.sin(w * t)
    qdd = 35 * DEG * w * w * np.cos(w * t)
    inertia = 0.065 + 2.0 * 0.33 ** 2
    gravity = 9.81 * (1.6 * 0.16 + 2.0 * 0.33)
    required = inertia * qdd + gravity * np.cos(q - 90 * DEG)
    passive = -0.5 * (q - 70 * DEG) - 0.02 * qd
    return q, qd, required, passive


# name, F_max, l_opt, l_ts, pennation at optimal [rad], path: ("arm", r, l_ref at 65 deg) or
# ("line", origin, insertion at theta = 0) in the joint's plane.
ARM_MUSCLES = [
    ("biceps_long", 624.3, 0.1157, 0.2723, 0.0, ("arm", 0.040, 0.3880)),
    ("biceps_short", 435.56, 0.1321, 0.1923, 0.0, ("arm", 0.038, 0.3244)),
    ("brachialis", 987.26, 0.0858, 0.0535, 0.0, ("arm", 0.020, 0.1393)),
    ("brachioradialis", 261.33, 0.1726, 0.1097, 0.0, ("line", (0.01, 0.09), (0.0, -0.24))),
    ("triceps_long", 798.52, 0.134, 0.143, 0.209, ("arm", -0.020, 0.2743)),
    ("triceps_lateral", 624.3, 0.1138, 0.098, 0.157, ("arm", -0.020, 0.2104)),
]


def path_point(path, q, qd):
    """l_MT, v_MT (lengthening positive) and the moment arm r = -dl_MT/dtheta."""
    if path[0] == "arm":
        _, r, lref = path
        return lref - r * (q - 65 * DEG), -r * qd, r
    _, (ox, oy), (px, py) = path
    c, s = np.cos(q), np.sin(q)
    x, y = c * px - s * py, s * px + c * py
    length = np.hypot(x - ox, y - oy)
    r = (x * oy - y * ox) / length
    return length, -r * qd, r


def rigid_force_terms(muscle, lmt, vmt, beta=0.0, vmax=10.0):
    """A rigid tendon's force F = A a + P (numbers, the path being known): fibre length and
    pennation from the constant width l_opt sin(alpha_opt), fibre velocity v_MT cos(alpha)."""
    _, fmax, lopt, lts, alpha, _ = muscle
    width = lopt * np.sin(alpha)
    lm = np.hypot(lmt - lts, width)
    cos = (lmt - lts) / lm
    lt, vt = lm / lopt, vmt * cos / (vmax * lopt)
    active = fmax * float(fl(lt) * fv(vt)) * cos
    passive = fmax * (float(fp(lt)) + beta * vt) * cos
    return active, passive


# ---- IPOPT and output --------------------------------------------------------------------
def parser(doc):
    p = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tol", type=float, default=1e-12, help="IPOPT tol (default 1e-12)")
    p.add_argument("--out", help="write the CSV here (default: stdout)")
    p.add_argument("--time", action="store_true",
                   help="timing only: print medians of --repeat solves as '# key = value' lines")
    p.add_argument("--repeat", type=int, default=5, help="solves per tolerance with --time")
    return p


def make_solver(nlp, tol):
    opts = {"ipopt": {"tol": tol, "bound_relax_factor": 0.0, "print_level": 0, "sb": "yes",
                      "linear_solver": "mumps", "hessian_approximation": "exact"},
            "print_time": False, "expand": True}  # MX graphs (older twins) evaluated as SX
    if tol < 1e-10:
        # Below IPOPT's default barrier floor (mu_min 1e-11), as walking_casadi.py does: at the
        # floor the many excitations on their bounds keep the objective ~1e-9 relative high.
        opts["ipopt"]["mu_min"] = tol / 10
    return ca.nlpsol("s", "ipopt", nlp, opts)


def run(nlp, bounds, build_start, args, label):
    """Solves at args.tol and at 1e-9; returns the solution at args.tol and the report lines.
    bounds: dict of x0, lbx, ubx, lbg, ubg. Times: `solve_time_s` is the call solver(...);
    `total_time_s` adds building the expressions and nlpsol (from build_start)."""
    report = [f"# {label} by CasADi {ca.__version__} + IPOPT (exact Hessian, MUMPS, "
              f"bound_relax_factor 0)"]
    best = None
    expressions = time.perf_counter() - build_start
    for tol, suffix in ((args.tol, ""), (1e-9, "_tol1e-9")):
        t0 = time.perf_counter()
        solver = make_solver(nlp, tol)
        t1 = time.perf_counter()
        times = []
        for _ in range(args.repeat if args.time else 1):
            s0 = time.perf_counter()
            sol = solver(**bounds)
            times.append(time.perf_counter() - s0)
        stats = solver.stats()
        build = expressions + (t1 - t0)
        report += [f"# objective{suffix} = {float(sol['f'])!r}",
                   f"# status{suffix} = {stats['return_status']}",
                   f"# iterations{suffix} = {stats['iter_count']}",
                   f"# solve_time{suffix}_s = {float(np.median(times)):.6f}",
                   f"# total_time{suffix}_s = {build + float(np.median(times)):.6f}"]
        if suffix == "":
            best = sol
            report.append(f"# tol = {tol:g}")
    return best, report


def emit(args, report, columns, rows):
    """Writes the report and, unless timing only, the CSV (17 significant digits)."""
    out = open(args.out, "w") if args.out and not args.time else sys.stdout
    for line in report:
        print(line, file=out)
    if not args.time:
        print(",".join(columns), file=out)
        for row in rows:
            print(",".join(f"{v:.17g}" for v in row), file=out)
    if out is not sys.stdout:
        out.close()


# ---- Winters-Stark's switch by modes -----------------------------------------------------
TRACE = False
def winters_stark_on_mode(u, n, psi, s, t1=0.030, ta=0.010, td=0.040):
    """The Winters-Stark rates on a given piece: s = 1 the activating one (tau_a), s = 0 the
    deactivating one (tau_d); each is linear in the states."""
    return (u - n) / t1, (n - psi) * (s / ta + (1 - s) / td)


def mode_loop(nlp, switch, kinked, bounds, equalities, args, label, build_start, pieces=None):
    """Solves a problem whose Winters-Stark switches IPOPT cannot cross (see README) piece by
    piece. `nlp` has parameters p = [s (one per switching point), c] and constraints
    [equalities; c (2s - 1) d >= 0] with d = N_a - psi at the switching points, the function
    `switch(x)`; `kinked` is the same problem written with if_else (a Function x -> (f, g)),
    used to check the answer. Start: s = 1/2, c = 0 (smooth, linear dynamics, tau = 16 ms);
    then s = [d > 0] with the sign rows on, and every sign row that is active with a multiplier
    asking to cross (lam < -1e-12) has its piece flipped, until none does: a point of the
    piecewise-smooth problem at which no single switch helps. Reports the total of all
    IPOPT runs (time, iterations) and, as objective, the last one's. `pieces` (0/1 per
    switching point) replaces the smooth start: the loop then begins on those pieces."""
    report = [f"# {label} by CasADi {ca.__version__} + IPOPT (exact Hessian, MUMPS, "
              f"bound_relax_factor 0), Winters-Stark switch by modes (README)"]
    K = switch.size1_out(0)
    best = None
    expressions = time.perf_counter() - build_start
    for tol, suffix in ((args.tol, ""), (1e-9, "_tol1e-9")):
        t0 = time.perf_counter()
        solver = make_solver(nlp, tol)
        t1 = time.perf_counter()
        times = []
        for _ in range(args.repeat if args.time else 1):
            s0 = time.perf_counter()
            iterations, rounds = 0, 0
            flipped = np.zeros(K, dtype=bool)
            lbg = np.concatenate([np.zeros(equalities), np.zeros(K)])
            ubg = np.concatenate([np.zeros(equalities), np.inf * np.ones(K)])
            if pieces is None:
                s = 0.5 * np.ones(K)
                sol = solver(p=np.append(s, 0.0), lbg=lbg, ubg=ubg, **bounds)
                iterations += solver.stats()["iter_count"]
                s = (np.array(switch(sol["x"])).flatten() > 0).astype(float)
            else:
                s = np.array(pieces, dtype=float)
                sol = solver(p=np.append(s, 1.0), lbg=lbg, ubg=ubg, **bounds)
                iterations += solver.stats()["iter_count"]
            while rounds < 100:
                rounds += 1
                sol = solver(p=np.append(s, 1.0), lbg=lbg, ubg=ubg, x0=sol["x"],
                             lam_x0=sol["lam_x"], lam_g0=sol["lam_g"],
                             **{k: v for k, v in bounds.items() if k != "x0"})
                iterations += solver.stats()["iter_count"]
                lam = np.array(sol["lam_g"]).flatten()[equalities:]
                d = np.array(switch(sol["x"])).flatten()
                flip = (np.abs(d) < 1e-6) & (lam < -1e-13) & ~flipped
                if TRACE:
                    print(rounds, float(sol["f"]), solver.stats()["return_status"],
                          int(flip.sum()), file=sys.stderr)
                if not flip.any():
                    break
                s[flip] = 1 - s[flip]
                flipped |= flip
            times.append(time.perf_counter() - s0)
        stats = solver.stats()
        f, g = kinked(sol["x"])
        report += [f"# objective{suffix} = {float(sol['f'])!r}",
                   f"# status{suffix} = {stats['return_status']}",
                   f"# iterations{suffix} = {iterations}",
                   f"# mode_rounds{suffix} = {rounds}",
                   f"# kinked_objective{suffix} = {float(f)!r}",
                   f"# kinked_max_residual{suffix} = {float(ca.mmax(ca.fabs(g))):.3g}",
                   f"# solve_time{suffix}_s = {float(np.median(times)):.6f}",
                   f"# total_time{suffix}_s = {expressions + (t1 - t0) + float(np.median(times)):.6f}"]
        if suffix == "":
            best = sol
            report.append(f"# tol = {tol:g}")
    return best, report


def direct_kinked(nlp, bounds, tol):
    """IPOPT on the if_else form from the same start as mode_loop: (status, iterations, J)."""
    solver = make_solver(nlp, tol)
    sol = solver(**bounds)
    stats = solver.stats()
    return stats["return_status"], stats["iter_count"], float(sol["f"])
