"""A notebook-style tour of musco from Python (docs/python.md walks through it): fit Hill's
constants to a bundled data set, plot the data with the fit and its 95 % band, then solve a
bundled optimal-control problem and plot its excitations.

    pip install . matplotlib
    python docs/python_example.py          # writes results/python_example.png

Each `# %%` starts a cell (Jupyter, VS Code and Spyder run them one by one).
"""

# %% Imports: the repository root holds the bundled data sets and problems.
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no window: the figure goes to a file
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import musco

ROOT = Path(__file__).resolve().parents[1]

# %% Fit: a measured force-velocity data set (Scott, Brown & Loeb 1996, cat soleus; the file
# has shortening negative and lengthening points, which the eccentric branch takes).
data = pd.read_csv(ROOT / "datasets" / "scott_brown_loeb_1996_cat_soleus_fig4a.csv", comment="#")
print(data.head())
velocity = [c for c in data.columns if "velocity" in c][0]
force = [c for c in data.columns if "force" in c][0]
fit = musco.fit(data[velocity], data[force], shortening_negative=True, eccentric=True)
print(fit)
print("a/F0 = {:.3f} ± {:.3f}, v0 = {:.3f} ± {:.3f}".format(
    fit.a_over_f0, fit.stderr["a_over_f0"], fit.v0, fit.stderr["v0"]))
print("identifiable:", fit.identifiable, fit.reasons)
for warning in fit.warnings:
    print("warning:", warning)
# The same object as `musco fit … --json` prints:
summary = fit.to_dict()
print({k: summary[k] for k in ["a", "b", "f0", "rmse", "identifiable"]})

# %% Many series at once: one row per group, fitted in parallel.
curves = pd.read_csv(
    ROOT / "datasets" / "fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv",
    comment="#",
)
table = musco.fit_groups(
    curves, by="series", velocity="shortening_velocity_L0_per_s", force="force_F_over_F0"
)
print(table[["n", "a", "b", "f0", "v0", "se_v0", "identifiable"]])

# %% Solve: minimal-effort excitations of six arm muscles moving the elbow with a load.
solution = musco.solve(ROOT / "problems" / "elbow_effort.toml")
print(solution, solution.summary["max_moment_error"])
frame = solution.to_dataframe()
print(frame.iloc[:3, :6])
# A coarser mesh through an override, as `--set mesh.intervals=40` does:
coarse = musco.solve(ROOT / "problems" / "elbow_effort.toml", set={"mesh.intervals": 40})
print("objective at 40 intervals:", coarse.objective, "at 100:", solution.objective)

# %% Plot: data, fit and 95 % band; the excitations and activations of the solution.
figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
shortening = np.linspace(0, fit.velocity.max() * 1.05, 200)
left.plot(fit.velocity, fit.force, "ko", label="shortening data")
left.plot(shortening, fit.predict(shortening), "C0", label="Hill fit")
lengthening = -np.asarray(data[velocity])
left.plot(lengthening[lengthening < 0], np.asarray(data[force])[lengthening < 0], "C3s",
          label="lengthening data (eccentric branch)")
left.set(xlabel=f"shortening velocity ({velocity})", ylabel=force,
         title=f"a = {fit.a:.3g}, b = {fit.b:.3g}, F0 = {fit.f0:.3g}")
left.legend(loc="upper right", fontsize=8)
for i, (muscle, trajectories) in enumerate(solution.muscles.items()):
    right.plot(solution.times, trajectories["excitation"], f"C{i}", label=muscle)
    right.plot(solution.times, trajectories["activation"], f"C{i}--")
right.set(xlabel="time [s]", ylabel="excitation (—), activation (--)",
          title=f"{solution.name}: {solution.status}")
right.legend(fontsize=8)
figure.tight_layout()
out = ROOT / "results"
out.mkdir(exist_ok=True)
figure.savefig(out / "python_example.png", dpi=100)
print("wrote", out / "python_example.png")

# %% Files: what `musco solve … --out results` writes (CSV, OpenSim .sto, summary JSON).
for path in solution.write(out, force=True):
    print("wrote", path)
sto = musco.read_sto(out / "elbow_effort_solution.sto")
print(sto.attrs["header"]["status"], sto.columns[:4].tolist())
