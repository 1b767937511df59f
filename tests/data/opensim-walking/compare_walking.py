"""Compare MocoInverse's walking solution (.sto) with the CasADi twin (walking_casadi_solution.csv),
both on the same 115-point grid, and recompute each one's moment balance in numpy from the grid
CSVs of this folder (no OpenSim, no CasADi). Prints '# key = value' lines.
Usage: python compare_walking.py MOCO.sto [CASADI.csv]"""
import csv, os, sys
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sto = sys.argv[1]
cas = sys.argv[2] if len(sys.argv) > 2 else os.path.join(HERE, "walking_casadi_solution.csv")
B = [(0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
     (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
     (0.1, 1.0, 0.353553390593274, 0.0)]
D1, D2, D3, D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912


def rows_of(path):
    with open(path, newline="") as f:
        return [r for r in csv.reader(f) if r and not r[0].startswith("#")]


# Moco's .sto: header lines up to 'endheader', then a tab-separated table
with open(sto) as f:
    lines = f.read().splitlines()
i0 = lines.index("endheader") + 1
mhead = lines[i0].split("\t")
mdata = np.array([[float(x) for x in l.split("\t")] for l in lines[i0 + 1:] if l.strip()])
mcol = {k: i for i, k in enumerate(mhead)}
meta = dict(l.split("=", 1) for l in lines[:i0 - 1] if "=" in l)

act = rows_of(os.path.join(HERE, "opensim_actuators.csv"))
h = {k: i for i, k in enumerate(act[0])}
mus = [r for r in act[1:] if r[h["kind"]] == "DeGrooteFregly2016Muscle"]
cas_ = [r for r in act[1:] if r[h["kind"]] == "CoordinateActuator"]
names = [r[0] for r in mus]; anames = [r[0] for r in cas_]
g = lambda k, rs=mus: np.array([float(r[h[k]]) for r in rs])
Fmax, lopt, lts, alpha0 = g("max_isometric_force"), g("optimal_fiber_length"), g("tendon_slack_length"), g("pennation_angle_at_optimal")
vmax, width, damping = g("max_contraction_velocity"), g("active_force_width_scale"), g("fiber_damping")
tau_a, tau_d, smooth = g("activation_time_constant"), g("deactivation_time_constant"), g("activation_dynamics_smoothing")
Fopt = g("optimal_force", cas_)

gf = rows_of(os.path.join(HERE, "opensim_generalized_forces_grid.csv"))
coords = gf[0][1:]
times = np.array([float(r[0]) for r in gf[1:]]); tau = np.array([[float(x) for x in r[1:]] for r in gf[1:]])
P, NC, NM = len(times), len(coords), len(names)
mrows = rows_of(os.path.join(HERE, "opensim_muscles_grid.csv"))
mc = {k: i for i, k in enumerate(mrows[0])}
lMT = np.zeros((P, NM)); vMT = np.zeros((P, NM)); R = np.zeros((P, NM, NC))
ti = {t: k for k, t in enumerate(times)}; mi = {n: i for i, n in enumerate(names)}
for r in mrows[1:]:
    k, i = ti[float(r[0])], mi[r[1]]
    lMT[k, i], vMT[k, i] = float(r[mc["length"]]), float(r[mc["lengthening_speed"]])
    R[k, i] = [float(r[mc["moment_arm_" + c]]) for c in coords]
A = np.zeros((NC, len(anames)))
for k, r in enumerate(cas_):
    A[coords.index(r[h["coordinate"]]), k] = Fopt[k]
lal = lMT - lts; lM = np.sqrt(lal ** 2 + (lopt * np.sin(alpha0)) ** 2); cosa = lal / lM
x = (lM / lopt - 1) / width + 1
fL = sum(b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2) for b1, b2, b3, b4 in B)
v = vMT * cosa / (vmax * lopt); t_ = D2 * v + D3; fV = D1 * np.log(t_ + np.sqrt(t_ * t_ + 1)) + D4
hs = times[2::2] - times[:-1:2]
wq = np.zeros(P)
for k in range(len(hs)):
    wq[2 * k] += hs[k] / 6; wq[2 * k + 1] += 2 * hs[k] / 3; wq[2 * k + 2] += hs[k] / 6


def check(tag, a, e, u):
    F = Fmax * (a * fL * fV + damping * v) * cosa
    bal = np.einsum("kij,ki->kj", R, F) + u @ A.T - tau
    J = float(wq @ ((e ** 2).sum(1) + (u ** 2).sum(1)))
    j = np.unravel_index(np.abs(bal).argmax(), bal.shape)
    print(f"# {tag}_objective_recomputed = {J!r}")
    print(f"# {tag}_max_moment_balance_error = {np.abs(bal).max():.3e} (t = {times[j[0]]:.6f}, {coords[j[1]]})")
    f = 0.5 * np.tanh(smooth * (e - a)); z = 0.5 + 1.5 * a
    ad = ((f + 0.5) / (tau_a * z) + (0.5 - f) * z / tau_d) * (e - a)
    d1 = a[1::2] - 0.5 * (a[:-1:2] + a[2::2]) - hs[:, None] / 8 * (ad[:-1:2] - ad[2::2])
    d2 = a[2::2] - a[:-1:2] - hs[:, None] / 6 * (ad[:-1:2] + 4 * ad[1::2] + ad[2::2])
    print(f"# {tag}_max_defect = {max(np.abs(d1).max(), np.abs(d2).max()):.3e} (Hermite {np.abs(d1).max():.3e}, Simpson {np.abs(d2).max():.3e})")
    print(f"# {tag}_max_initial_activation_error = {np.abs(e[0] - a[0]).max():.3e}")
    print(f"# {tag}_min_activation_minus_bound = {(a - g('min_control')).min():.3e}, min_excitation_minus_bound = {(e - g('min_control')).min():.3e}")
    return J


assert np.allclose(mdata[:, 0], times, rtol=0, atol=1e-13), "grids differ"
ma = mdata[:, [mcol[f"/forceset/{n}/activation"] for n in names]]
me = mdata[:, [mcol[f"/forceset/{n}"] for n in names]]
mu = mdata[:, [mcol[f"/forceset/{n}"] for n in anames]]
crows = rows_of(cas)
cc = {k: i for i, k in enumerate(crows[0])}
cd = np.array([[float(x) for x in r] for r in crows[1:]])
assert np.allclose(cd[:, 0], times, rtol=0, atol=1e-13)
caa = cd[:, [cc[n + "/activation"] for n in names]]
cae = cd[:, [cc[n + "/excitation"] for n in names]]
cau = cd[:, [cc[n] for n in anames]]
with open(cas) as f:
    cmeta = dict(l[2:].strip().split(" = ", 1) for l in f if l.startswith("# "))
Jm = float(meta["objective"]) if "objective" in meta else float("nan")
Jc = float(cmeta["objective"])
print(f"# moco_objective_header = {Jm!r} (the .sto rounds it)")
Jm2 = check("moco", ma, me, mu)
Jc2 = check("casadi", caa, cae, cau)
print(f"# casadi_objective = {Jc!r}")
print(f"# relative_difference (moco - casadi)/casadi = {(Jm2 - Jc) / Jc:.3e}")
ctl_m = np.hstack([me, mu]); ctl_c = np.hstack([cae, cau])
print(f"# rms_difference_excitations = {np.sqrt(((me - cae) ** 2).mean()):.3e}")
print(f"# max_difference_excitations = {np.abs(me - cae).max():.3e}")
print(f"# rms_difference_activations = {np.sqrt(((ma - caa) ** 2).mean()):.3e}")
print(f"# rms_difference_actuator_controls = {np.sqrt(((mu - cau) ** 2).mean()):.3e}")
print(f"# max_difference_actuator_controls = {np.abs(mu - cau).max():.3e}")
print(f"# rms_difference_all_109_controls = {np.sqrt(((ctl_m - ctl_c) ** 2).mean()):.3e}")
lam = [k for k in mhead if "lambda" in k]
if lam:
    print(f"# moco_multipliers = {', '.join(lam)}; max |lambda| = {np.abs(mdata[:, [mcol[k] for k in lam]]).max():.4g} (bounds +-1000)")
