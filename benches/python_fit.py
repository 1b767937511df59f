"""Speed of the Python package's fits (a bench, not a test): `musco.fit` on a 20-point series
beside SciPy's `curve_fit` on the same points, and `musco.fit_groups` on 10,000 series beside
`musco fit --series-column` on the same batch as a CSV file (the batch of benches/fit.rs:
15–30 points per series, noise 1–3 % of F0, F0 = 1 or 300).

    pip install . scipy && cargo build --release && python benches/python_fit.py

Numbers are the best of several repeats (other work on the machine only slows a run).
"""

import os
import subprocess
import sys
import tempfile
import time
import timeit
from pathlib import Path

import numpy as np
import pandas as pd

import musco

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "datasets" / "synthetic_hill_F0-1_n20_noise1pct_seed1.csv"


def best(run, number, repeat=5):
    """The best time of one call of `run` [s] over `repeat` rounds of `number` calls."""
    return min(timeit.repeat(run, number=number, repeat=repeat)) / number


def single_fit():
    df = pd.read_csv(DATA, comment="#")
    v, f = df["velocity"].to_numpy(), df["force"].to_numpy()
    t_musco = best(lambda: musco.fit(v, f), 20_000)
    result = musco.fit(v, f)
    print(f"musco.fit, 20 points:        {t_musco * 1e6:8.2f} µs per call "
          f"(a = {result.a:.6g}, b = {result.b:.6g}, F0 = {result.f0:.6g})")
    try:
        from scipy.optimize import curve_fit
    except ImportError:
        print("scipy is not installed: pip install scipy for curve_fit's time")
        return

    def hill(v, a, b, f0):
        return b * (f0 + a) / (v + b) - a

    # curve_fit from musco's own start would flatter it; a user's usual guess: F0 = max(F),
    # a = F0/4, b = max(v)/4.
    p0 = [f.max() / 4, v.max() / 4, f.max()]
    t_scipy = best(lambda: curve_fit(hill, v, f, p0=p0), 500)
    popt, _ = curve_fit(hill, v, f, p0=p0)
    print(f"scipy curve_fit, 20 points:  {t_scipy * 1e6:8.2f} µs per call "
          f"(a = {popt[0]:.6g}, b = {popt[1]:.6g}, F0 = {popt[2]:.6g}); "
          f"musco is {t_scipy / t_musco:.0f}× faster")


def batch_frame():
    """The batch of benches/fit.rs (the same sizes and noise; NumPy's generator)."""
    rng = np.random.default_rng(100_000)
    frames = []
    for i in range(10_000):
        n = int(rng.integers(15, 31))
        sd = 0.01 + 0.02 * rng.random()
        f0 = 1.0 if i % 2 == 0 else 300.0
        a, b = 0.25 * f0, 2.5
        v = 9.0 * np.arange(n) / (n - 1)
        f = b * (f0 + a) / (v + b) - a + sd * f0 * rng.standard_normal(n)
        frames.append(pd.DataFrame({"dataset": i, "velocity": v, "force": f}))
    return pd.concat(frames, ignore_index=True)


def batch():
    binary = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "musco"
    df = batch_frame()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "batch_10000.csv"
        df.to_csv(path, index=False, float_format="%.17e")
        read = pd.read_csv(path)
        t_groups = best(lambda: musco.fit_groups(read, by="dataset"), 1, repeat=5)
        t_read_groups = best(
            lambda: musco.fit_groups(pd.read_csv(path), by="dataset"), 1, repeat=5
        )
        print(f"musco.fit_groups, 10,000 series:            {t_groups * 1e3:8.1f} ms")
        print(f"pandas.read_csv + musco.fit_groups:         {t_read_groups * 1e3:8.1f} ms")
        if not binary.exists():
            print(f"{binary} is missing: cargo build --release for the CLI's time")
            return
        for args, label in [
            (["--summary", str(Path(tmp) / "summary.csv"), "--force"], "--summary FILE"),
            (["--json"], "--json > /dev/null"),
        ]:
            def cli():
                subprocess.run(
                    [str(binary), "fit", str(path), "--series-column", "dataset", *args],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False,
                )
            t_cli = best(cli, 1, repeat=5)
            print(f"musco fit --series-column {label:<18} {t_cli * 1e3:8.1f} ms "
                  f"(fit_groups: {t_groups / t_cli:.2f}×, with read_csv: "
                  f"{t_read_groups / t_cli:.2f}×)")
        table = musco.fit_groups(read, by="dataset")
        assert len(table) == 10_000 and table["error"].isna().all()


if __name__ == "__main__":
    print(f"Python {sys.version.split()[0]}, musco {musco.__version__}, "
          f"{os.cpu_count()} CPUs, {time.strftime('%Y-%m-%d %H:%M')}")
    single_fit()
    batch()
