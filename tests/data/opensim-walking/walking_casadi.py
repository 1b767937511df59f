"""exampleMocoInverse's discrete problem (3-D walking, 80 muscles, 29 free coordinates) by an
independent CasADi + IPOPT transcription. No OpenSim: it reads only the geometry on Moco's grid
(opensim_muscles_grid.csv: muscle-tendon length, lengthening speed, moment arms about the 29 free
coordinates; opensim_generalized_forces_grid.csv: the required generalized forces) and the
actuators (opensim_actuators.csv), all in this folder.

The problem (Moco 4.6's MocoInverse, read from its source; tests/data/README.md states it in full):
  grid      the 115 times of the grid CSVs: 57 Hermite-Simpson intervals on [0.48, 1.61] s
            (h = 1.13/57 s), mesh points t_0, t_2, ..., t_114 and midpoints t_1, t_3, ... in between
  variables a (80 activations), e (80 excitations), u (29 coordinate-actuator controls) at all
            115 points; midpoint controls are free (set_interpolate_control_mesh_interior_points(false))
  bounds    a, e in [min_control, max_control] of each muscle ([0.01, 1]); u in [min_control,
            max_control] of each coordinate actuator (pelvis and lumbar/arm +-1, reserves free)
  dynamics  De Groote activation da/dt = [(f+1/2)/(tau_a (1/2+3a/2)) + (1/2-f)(1/2+3a/2)/tau_d](e-a),
            f = tanh(b (e-a))/2, Hermite-Simpson separated form on every interval
  balance   at all 115 points, for every free coordinate j: sum_i r_ij F_i + F_opt,j u_j = tau_j,
            tau_j from opensim_generalized_forces_grid.csv (the patella's beta force folded into the knee:
            Moco poses 31 residuals with 2 free coupler multipliers, |lambda| < 0.05 << 1000, the same),
            F_i = F_max (a fL(x) fV(v) + beta v) cos(alpha), beta = fiber_damping (0.01), rigid tendon,
            passive force ignored,
            l_M = sqrt((l_MT - l_ts)^2 + (l_opt sin alpha_opt)^2), cos(alpha) = (l_MT - l_ts)/l_M,
            x = (l_M/l_opt - 1)/1.5 + 1, v = v_MT cos(alpha)/(v_max l_opt)
  initial   e(t_0) = a(t_0) for every muscle (MocoInitialActivationGoal, endpoint constraint)
  objective J = sum over intervals of h/6 (g_2k + 4 g_2k+1 + g_2k+2), g = sum of the squares of all
            109 controls (weight 1), not divided by the duration
Usage: python walking_casadi.py [--tol 1e-12] [--mu-min TOL/10] [--bound-slack 0] [--out CSV]
(writes walking_casadi_solution.csv next to this script by default; prints '# key = value' lines;
IPOPT: exact Hessian, MUMPS, bound_relax_factor 0, so the bounds hold exactly)."""
import argparse, csv, os, sys, time
import numpy as np
import casadi as ca

HERE = os.path.dirname(os.path.abspath(__file__))
ap = argparse.ArgumentParser(description="exampleMocoInverse's discrete problem by CasADi + IPOPT")
ap.add_argument("--tol", type=float, default=1e-12, help="IPOPT tol and constr_viol_tol (default 1e-12)")
ap.add_argument("--mu-min", type=float, default=None,
                help="IPOPT mu_min (default tol/10: IPOPT's own 1e-11 floor would leave ~5e-8 relative in J)")
ap.add_argument("--bound-slack", type=float, default=0.0,
                help="widen every finite bound b by this times max(1, |b|) (1e-8 reproduces what Moco's IPOPT, "
                     "bound_relax_factor 1e-8, returns; default 0: the exact bounds)")
ap.add_argument("--activation", choices=["de-groote-2016", "first-order"], default="de-groote-2016",
                help="De Groote activation (MocoInverse's; default) or musco's convex variant, "
                     "tau da/dt = e - a with tau = sqrt(tau_a tau_d)")
ap.add_argument("--emg", action="store_true",
                help="add exampleMocoInverse's EMG tracking: 50 * integral of (e - s*EMG)^2 for soleus_r (0.77 soleus), "
                     "gasmed_r and gaslat_r (0.87 gastrocnemius), tibant_r (0.37 tibialis_anterior); the EMG "
                     "table through a quintic interpolating spline (scipy)")
ap.add_argument("--out", default=None,
                help="default walking_casadi_solution.csv (first-order: walking_casadi_convex_solution.csv)")
args = ap.parse_args()
TOL = args.tol
MU_MIN = args.mu_min if args.mu_min is not None else min(1e-11, TOL / 10)
OUT = args.out or os.path.join(HERE, "walking_casadi" + ("_convex" if args.activation == "first-order" else "")
                               + ("_emg" if args.emg else "") + "_solution.csv")

# De Groote et al. (2016) curves with OpenSim's constants (DeGrooteFregly2016Muscle.h)
B = [(0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
     (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
     (0.1, 1.0, 0.353553390593274, 0.0)]
D1, D2, D3, D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912


def f_L(lt, width):
    x = (lt - 1.0) / width + 1.0
    return sum(b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2) for b1, b2, b3, b4 in B)


def f_V(v):
    t = D2 * v + D3
    return D1 * np.log(t + np.sqrt(t * t + 1.0)) + D4


# ---- inputs -------------------------------------------------------------------------------
def read_csv(name):
    with open(os.path.join(HERE, name), newline="") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    return rows[0], rows[1:]


head, rows = read_csv("opensim_actuators.csv")
col = {k: i for i, k in enumerate(head)}
muscles = [r for r in rows if r[col["kind"]] == "DeGrooteFregly2016Muscle"]
cacts = [r for r in rows if r[col["kind"]] == "CoordinateActuator"]
def mcol(name, rs=muscles):
    return np.array([float(r[col[name]]) for r in rs])
names = [r[0] for r in muscles]
Fmax, lopt, lts = mcol("max_isometric_force"), mcol("optimal_fiber_length"), mcol("tendon_slack_length")
alpha0, vmax, width = mcol("pennation_angle_at_optimal"), mcol("max_contraction_velocity"), mcol("active_force_width_scale")
damping = mcol("fiber_damping")
tau_a, tau_d, smooth = mcol("activation_time_constant"), mcol("deactivation_time_constant"), mcol("activation_dynamics_smoothing")
emin, emax = mcol("min_control"), mcol("max_control")
assert all(r[col["ignore_passive_fiber_force"]] == "True" for r in muscles)
assert all(r[col["ignore_tendon_compliance"]] == "True" for r in muscles)
# OpenSim 4.6 reads the activation constants into function-static variables, so the first
# muscle's values hold for all; here every muscle has the same ones, so this is moot.
assert len(set(tau_a)) == len(set(tau_d)) == len(set(smooth)) == 1
ca_names = [r[0] for r in cacts]
ca_coord = [r[col["coordinate"]] for r in cacts]
Fopt = mcol("optimal_force", cacts)
umin, umax = mcol("min_control", cacts), mcol("max_control", cacts)

head, rows = read_csv("opensim_generalized_forces_grid.csv")
coords = head[1:]
times = np.array([float(r[0]) for r in rows])
tau = np.array([[float(x) for x in r[1:]] for r in rows])           # P x NC
P, NC, NM, NA = len(times), len(coords), len(names), len(ca_names)
head, rows = read_csv("opensim_muscles_grid.csv")
mc = {k: i for i, k in enumerate(head)}
lMT = np.zeros((P, NM)); vMT = np.zeros((P, NM)); R = np.zeros((P, NM, NC))
tindex = {t: k for k, t in enumerate(times)}; mindex = {n: i for i, n in enumerate(names)}
for r in rows:
    k, i = tindex[float(r[0])], mindex[r[1]]
    lMT[k, i] = float(r[mc["length"]]); vMT[k, i] = float(r[mc["lengthening_speed"]])
    R[k, i] = [float(r[mc["moment_arm_" + c]]) for c in coords]
A = np.zeros((NC, NA))                                               # actuator -> coordinate
for k, c in enumerate(ca_coord):
    A[coords.index(c), k] = Fopt[k]
assert (P - 1) % 2 == 0
N = (P - 1) // 2
hs = times[2::2] - times[0:-1:2]
assert np.allclose(times[1::2], 0.5 * (times[0:-1:2] + times[2::2]), rtol=0, atol=1e-12)

# ---- rigid-tendon muscle force per unit activation: F = p*a + q (numbers, fixed by the kinematics)
lMalong = lMT - lts                          # fibre length along the tendon
lM = np.sqrt(lMalong ** 2 + (lopt * np.sin(alpha0)) ** 2)
cosa = lMalong / lM
lt = lM / lopt
vt = vMT * cosa / (vmax * lopt)
p = Fmax * f_L(lt, width) * f_V(vt) * cosa                          # P x NM [N]
q = Fmax * damping * vt * cosa                                       # P x NM [N]

# ---- NLP --------------------------------------------------------------------------------
a = ca.SX.sym("a", NM, P); e = ca.SX.sym("e", NM, P); u = ca.SX.sym("u", NA, P)
def dadt(a, e):
    if args.activation == "first-order":
        return (e - a) / np.sqrt(tau_a[0] * tau_d[0])
    f = 0.5 * ca.tanh(smooth[0] * (e - a)); z = 0.5 + 1.5 * a
    return ((f + 0.5) / (tau_a[0] * z) + (0.5 - f) * z / tau_d[0]) * (e - a)
adot = dadt(a, e)
g = []
for k in range(N):
    i, m, j = 2 * k, 2 * k + 1, 2 * k + 2
    g.append(a[:, m] - 0.5 * (a[:, i] + a[:, j]) - hs[k] / 8 * (adot[:, i] - adot[:, j]))
    g.append(a[:, j] - a[:, i] - hs[k] / 6 * (adot[:, i] + 4 * adot[:, m] + adot[:, j]))
for k in range(P):
    F = ca.DM(p[k]) * a[:, k] + ca.DM(q[k])
    g.append(ca.mtimes(ca.DM(R[k].T), F) + ca.mtimes(ca.DM(A), u[:, k]) - ca.DM(tau[k]))
g.append(e[:, 0] - a[:, 0])
w_quad = np.zeros(P)
for k in range(N):
    w_quad[2 * k] += hs[k] / 6; w_quad[2 * k + 1] += 4 * hs[k] / 6; w_quad[2 * k + 2] += hs[k] / 6
J = ca.dot(ca.DM(w_quad), (ca.sum1(e ** 2) + ca.sum1(u ** 2)).T)
tracked = []                                                       # (muscle index, reference at the points)
if args.emg:
    from scipy.interpolate import make_interp_spline
    emg_path = os.path.join(HERE, "..", "..", "..", "datasets", "opensim-walking", "electromyography.sto")
    with open(emg_path) as f:
        lines = f.read().splitlines()
    start = lines.index("endheader") + 1
    labels = lines[start].split("\t")
    emg = np.array([[float(v) for v in l.split("\t")] for l in lines[start + 1:] if l.strip()])
    for muscle, column, scale in [("soleus_r", "soleus", 0.77), ("gasmed_r", "gastrocnemius", 0.87),
                                  ("gaslat_r", "gastrocnemius", 0.87), ("tibant_r", "tibialis_anterior", 0.37)]:
        spline = make_interp_spline(emg[:, 0], emg[:, labels.index(column)], k=5)
        tracked.append((names.index(muscle), scale * spline(times)))
    for i, ref in tracked:
        J = J + 50.0 * ca.dot(ca.DM(w_quad), ((e[i, :] - ca.DM(ref).T) ** 2).T)
x = ca.vertcat(ca.vec(a), ca.vec(e), ca.vec(u))
lbx = np.concatenate([np.tile(emin, P), np.tile(emin, P), np.tile(umin, P)])
ubx = np.concatenate([np.tile(emax, P), np.tile(emax, P), np.tile(umax, P)])
if args.bound_slack:
    fin = np.isfinite(lbx); lbx[fin] -= args.bound_slack * np.maximum(1, np.abs(lbx[fin]))
    fin = np.isfinite(ubx); ubx[fin] += args.bound_slack * np.maximum(1, np.abs(ubx[fin]))
x0 = np.concatenate([np.full(NM * P, 0.1), np.full(NM * P, 0.1), np.zeros(NA * P)])
t0 = time.time()
solver = ca.nlpsol("walk", "ipopt", {"x": x, "f": J, "g": ca.vertcat(*g)},
                   {"ipopt": {"tol": TOL, "constr_viol_tol": TOL, "bound_relax_factor": 0.0, "mu_min": MU_MIN,
                              "linear_solver": "mumps", "hessian_approximation": "exact",
                              "max_iter": 3000, "print_level": 5, "sb": "yes"},
                    "print_time": False})
t1 = time.time()
sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=0, ubg=0)
t2 = time.time()
st = solver.stats()
xo = np.array(sol["x"]).ravel()
ao = xo[:NM * P].reshape(P, NM); eo = xo[NM * P:2 * NM * P].reshape(P, NM); uo = xo[2 * NM * P:].reshape(P, NA)

# ---- checks recomputed in numpy ------------------------------------------------------------
Fo = p * ao + q
bal = np.einsum("kij,ki->kj", R, Fo) + uo @ A.T - tau                 # P x NC [N m or N]
ad = (lambda a, e: ((0.5 * np.tanh(smooth[0] * (e - a)) + 0.5) / (tau_a[0] * (0.5 + 1.5 * a)) +
                    (0.5 - 0.5 * np.tanh(smooth[0] * (e - a))) * (0.5 + 1.5 * a) / tau_d[0]) * (e - a))(ao, eo) \
    if args.activation == "de-groote-2016" else (eo - ao) / np.sqrt(tau_a[0] * tau_d[0])
dmax = 0.0
for k in range(N):
    i, m, j = 2 * k, 2 * k + 1, 2 * k + 2
    dmax = max(dmax, np.abs(ao[m] - 0.5 * (ao[i] + ao[j]) - hs[k] / 8 * (ad[i] - ad[j])).max(),
               np.abs(ao[j] - ao[i] - hs[k] / 6 * (ad[i] + 4 * ad[m] + ad[j])).max())
Jn = float(w_quad @ ((eo ** 2).sum(1) + (uo ** 2).sum(1)))
Jn += sum(50.0 * float(w_quad @ (eo[:, i] - ref) ** 2) for i, ref in tracked)
info = [("objective", repr(float(sol["f"]))), ("objective_numpy", repr(Jn)),
        ("activation", args.activation), ("emg_tracking", args.emg), ("ipopt_status", st["return_status"]), ("iterations", st["iter_count"]),
        ("tolerance", repr(TOL)), ("mu_min", repr(MU_MIN)), ("bound_relax_factor", "0"), ("bound_slack", repr(args.bound_slack)),
        ("build_time_s", f"{t1 - t0:.2f}"), ("solve_time_s", f"{t2 - t1:.2f}"),
        ("casadi", ca.__version__), ("grid_points", P), ("mesh_intervals", N),
        ("max_moment_balance_error", f"{np.abs(bal).max():.3e}"),
        ("max_defect", f"{dmax:.3e}"), ("max_initial_activation_error", f"{np.abs(eo[0] - ao[0]).max():.3e}"),
        ("at_lower_bound_1e-8", int((ao < emin + 1e-8).sum() + (eo < emin + 1e-8).sum()))]
for k, v in info:
    print(f"# {k} = {v}")
with open(OUT, "w", newline="") as f:
    for k, v in info:
        f.write(f"# {k} = {v}\n")
    w = csv.writer(f)
    w.writerow(["time"] + [n + "/activation" for n in names] + [n + "/excitation" for n in names] + ca_names)
    for k in range(P):
        w.writerow([repr(float(v)) for v in np.concatenate([[times[k]], ao[k], eo[k], uo[k]])])
