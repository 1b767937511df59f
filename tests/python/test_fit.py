"""musco.fit, musco.fit_file and musco.fit_groups against `musco fit --json`, bit for bit."""

import numpy as np
import pandas as pd
import pytest

import musco
from conftest import DATASETS, ROOT, read_csv

# Every bundled data set with the flags datasets/README.md fits it with, as CLI arguments and
# as fit_file's keyword arguments.
DATASET_RUNS = [
    ("baratta_1995_cat_soleus_fig5g.csv",
     ["--force-column", "load_kg", "--velocity-column", "velocity_mid_cm_per_s", "--residuals", "velocity"],
     dict(force_column="load_kg", velocity_column="velocity_mid_cm_per_s", residuals="velocity")),
    ("brown_scott_loeb_1996_cat_soleus_fig8a_concentric.csv", ["--shortening-negative"],
     dict(shortening_negative=True)),
    ("brown_scott_loeb_1996_cat_soleus_fig9a_eccentric.csv",
     ["--shortening-negative", "--eccentric", "--f0", "1"],
     dict(shortening_negative=True, eccentric=True, f0=1.0)),
    ("fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv",
     ["--series-column", "series"], dict(series_column="series")),
    ("holzer_2023_human_gastrocnemius_medialis_in_vivo.csv",
     ["--velocity-column", "gm_fascicle_velocity_mm_per_s", "--series-column", "participant"],
     dict(velocity_column="gm_fascicle_velocity_mm_per_s", series_column="participant")),
    ("joyce_rack_westbury_1969_cat_soleus_fig5.csv",
     ["--series-column", "stim_rate_pps", "--shortening-negative", "--eccentric"],
     dict(series_column="stim_rate_pps", shortening_negative=True, eccentric=True)),
    ("mashima_akazawa_kushima_fujii_1972_frog_fig4.csv",
     ["--series-column", "curve", "--where", "method=isotonic_shortening", "--residuals", "velocity"],
     dict(series_column="curve", filters=[("method", "isotonic_shortening")], residuals="velocity")),
    ("scott_brown_loeb_1996_cat_soleus_fig4a.csv", ["--shortening-negative", "--eccentric"],
     dict(shortening_negative=True, eccentric=True)),
    ("vanderzee_2024_human_quadriceps_torque_angular_velocity.csv",
     ["--force-column", "torque_N_m", "--f0", "259.426", "--eccentric"],
     dict(force_column="torque_N_m", f0=259.426, eccentric=True)),
    ("synthetic_hill_F0-1_n15_noise3pct_seed2.csv", [], {}),
    ("synthetic_hill_F0-1_n20_noise1pct_seed1.csv", [], {}),
    ("synthetic_hill_F0-300_n25_noise1pct_seed4.csv", [], {}),
    ("synthetic_hill_F0-300_n30_noise2pct_seed3.csv", [], {}),
    ("synthetic_hill_noise_free.csv", [], {}),
]

SYNTHETIC = "datasets/synthetic_hill_F0-1_n20_noise1pct_seed1.csv"


def test_every_bundled_data_set_is_listed():
    listed = {name for name, _, _ in DATASET_RUNS}
    assert listed == {p.name for p in DATASETS.glob("*.csv")}


@pytest.mark.parametrize("name,args,kwargs", DATASET_RUNS, ids=[r[0] for r in DATASET_RUNS])
def test_fit_file_equals_cli_json(cli, monkeypatch, name, args, kwargs):
    # Both name the file as given: run from the repository root with the same relative path.
    monkeypatch.chdir(ROOT)
    path = f"datasets/{name}"
    expected = cli.lines("fit", path, *args, check=None)
    assert [r.to_dict() for r in musco.fit_file(path, **kwargs)] == expected


@pytest.mark.parametrize(
    "args,kwargs",
    [
        ([], {}),
        (["--residuals", "velocity"], dict(residuals="velocity")),
        (["--residuals", "orthogonal"], dict(residuals="orthogonal")),
        (["--residuals", "orthogonal", "--velocity-scale", "2", "--force-scale", "0.5"],
         dict(residuals="orthogonal", velocity_scale=2.0, force_scale=0.5)),
        (["--f0", "1.02"], dict(f0=1.02)),
        (["--bootstrap", "50", "--seed", "7"], dict(bootstrap=50, seed=7)),
        (["--max-iterations", "2"], dict(max_iterations=2)),
    ],
)
def test_fit_arrays_equal_cli_json(cli, args, kwargs):
    expected = cli.lines("fit", SYNTHETIC, *args, check=None)[0]
    df = read_csv(ROOT / SYNTHETIC)
    for velocity, force in [
        (df["velocity"].to_numpy(), df["force"].to_numpy()),  # float64 arrays
        (df["velocity"], df["force"]),  # pandas Series
        (df["velocity"].tolist(), df["force"].tolist()),  # lists
    ]:
        got = musco.fit(velocity, force, name=SYNTHETIC, **kwargs).to_dict()
        assert got == expected


def test_fit_result_fields_are_the_json_fields(cli):
    expected = cli.lines("fit", SYNTHETIC)[0]
    df = read_csv(ROOT / SYNTHETIC)
    r = musco.fit(df["velocity"], df["force"])
    for key in ["a", "b", "f0", "c", "v0", "a_over_f0", "rmse", "r2", "ssr", "n",
                "iterations", "termination", "identifiable", "residuals", "fixed_f0"]:
        assert getattr(r, key) == expected[key], key
    assert r.stderr == expected["stderr"]
    assert {k: list(v) for k, v in r.ci95.items()} == expected["ci95"]
    assert r.correlation.tolist() == expected["correlation"]
    assert r.reasons == []
    assert r.error is None
    np.testing.assert_array_equal(r.predict([0.0]), [r.f0])


def test_unidentifiable_fit_gives_reasons(cli):
    # Eight noisy points near v = 0: the curvature is not determined.
    rng = np.random.default_rng(1)
    v = np.linspace(0, 0.05, 8)
    f = 0.25 * 1.25 / (v + 0.25) - 0.25 + 0.01 * rng.standard_normal(8)
    r = musco.fit(v, f)
    assert not r.identifiable
    assert r.reasons
    assert any("not identifiable" in w for w in r.warnings)


def test_bad_input_raises_the_cli_message(cli, tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("velocity,force\n0.1,0.9\n0.2,oops\n")
    message = cli.error("fit", bad)
    with pytest.raises(ValueError) as caught:
        musco.fit_file(bad)
    assert str(caught.value) == message
    with pytest.raises(ValueError) as caught:
        musco.fit_file(tmp_path / "missing.csv")
    assert str(caught.value) == cli.error("fit", tmp_path / "missing.csv")


def test_bad_points_raise_the_cli_message(cli, tmp_path):
    data = tmp_path / "negative.csv"
    data.write_text("velocity,force\n0.0,1.0\n0.1,0.8\n0.2,-0.9\n0.3,0.5\n")
    message = cli.error("fit", data)
    v, f = np.array([0.0, 0.1, 0.2, 0.3]), np.array([1.0, 0.8, -0.9, 0.5])
    with pytest.raises(ValueError) as caught:
        musco.fit(v, f, name=str(data))
    # The CLI counts file lines (the header is line 1); fit counts array positions.
    assert str(caught.value) == message.replace("line 4", "line 3")


def test_bad_options_raise_value_error():
    v, f = np.linspace(0, 1, 5), np.linspace(1, 0.1, 5)
    with pytest.raises(ValueError, match="invalid value for `f0`: must be a finite number > 0"):
        musco.fit(v, f, f0=-1.0)
    with pytest.raises(ValueError, match="`residuals`"):
        musco.fit(v, f, residuals="distance")
    with pytest.raises(ValueError, match="give both scales or neither"):
        musco.fit(v, f, velocity_scale=1.0)
    with pytest.raises(ValueError, match="one per point"):
        musco.fit(v, f[:4])
    with pytest.raises(ValueError, match="one-dimensional sequence of numbers"):
        musco.fit(np.ones((2, 3)), f)


def series_frame():
    """The Fontana curves and the Holzer participants as one long table with a group column."""
    path = DATASETS / "fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv"
    return read_csv(path)


def test_fit_groups_equals_cli_series(cli):
    name = "fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv"
    expected = cli.lines("fit", f"datasets/{name}", "--series-column", "series")
    df = series_frame()
    table = musco.fit_groups(
        df, by="series", velocity="shortening_velocity_L0_per_s", force="force_F_over_F0"
    )
    assert [str(k) for k in table.index] == [e["series"] for e in expected]
    for (_, row), e in zip(table.iterrows(), expected):
        for key in ["a", "b", "f0", "c", "v0", "a_over_f0", "rmse", "r2", "ssr"]:
            assert row[key] == e[key], key
        assert row["se_a"] == e["stderr"]["a"]
        assert [row["ci95_v0_low"], row["ci95_v0_high"]] == e["ci95"]["v0"]
        assert row["n"] == e["n"] and row["iterations"] == e["iterations"]
        assert row["identifiable"] == e["identifiable"]
        assert pd.isna(row["error"])


def test_fit_groups_is_deterministic_and_in_first_appearance_order():
    rng = np.random.default_rng(3)
    rows = []
    for g in rng.permutation(200):
        v = np.linspace(0, 1, 12)
        f = 0.3 * 1.3 / (v + 0.3) - 0.3 + 0.01 * rng.standard_normal(12)
        rows += [(f"g{g}", g % 2, vi, fi) for vi, fi in zip(v, f)]
    df = pd.DataFrame(rows, columns=["trial", "side", "velocity", "force"])
    df = df.sample(frac=1.0, random_state=1)  # interleaved groups
    table = musco.fit_groups(df, by=["trial", "side"])
    first = list(dict.fromkeys(zip(df["trial"], df["side"])))
    assert list(table.index) == first
    again = musco.fit_groups(df, by=["trial", "side"])
    pd.testing.assert_frame_equal(table, again)
    # Each group's row is the single fit of its rows.
    key = first[17]
    rows = df[(df["trial"] == key[0]) & (df["side"] == key[1])]
    single = musco.fit(rows["velocity"], rows["force"])
    assert table.loc[key, "a"] == single.a and table.loc[key, "v0"] == single.v0


def test_fit_groups_reports_a_group_that_cannot_be_fitted():
    df = pd.DataFrame(
        {"g": ["ok"] * 6 + ["bad"] * 2,
         "velocity": [0, 0.2, 0.4, 0.6, 0.8, 1.0, 0.1, 0.2],
         "force": [1.0, 0.6, 0.4, 0.25, 0.12, 0.02, 0.5, 0.4]}
    )
    table = musco.fit_groups(df, by="g")
    assert pd.isna(table.loc["ok", "error"])
    assert "bad" in table.index and table.loc["bad", "error"]
    assert np.isnan(table.loc["bad", "a"])
    with pytest.raises(ValueError, match="no column `speed`"):
        musco.fit_groups(df, by="g", velocity="speed")


def test_weights_equal_cli_weights_column(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    df = read_csv(ROOT / SYNTHETIC)
    df["w"] = 1.0 / (0.01 + 0.02 * np.arange(len(df)) / len(df)) ** 2
    df.to_csv("weighted.csv", index=False, float_format="%.17e")
    expected = cli.lines("fit", tmp_path / "weighted.csv", "--weights-column", "w")[0]
    got = musco.fit(df["velocity"], df["force"], weights=df["w"],
                    name=str(tmp_path / "weighted.csv")).to_dict()
    assert got == expected
    with pytest.raises(ValueError, match="weight 0 must be > 0"):
        musco.fit(df["velocity"], df["force"], weights=np.zeros(len(df)))


def test_fit_groups_does_not_depend_on_the_thread_count(tmp_path):
    """The same table with one worker thread (RAYON_NUM_THREADS=1, a fresh process) as with
    all cores."""
    import os
    import subprocess
    import sys

    script = (
        "import sys, musco, pandas as pd\n"
        "df = pd.read_csv(sys.argv[1], comment='#')\n"
        "t = musco.fit_groups(df, by='series', velocity='shortening_velocity_L0_per_s', "
        "force='force_F_over_F0', bootstrap=20)\n"
        "print(t.select_dtypes('number').to_numpy().tobytes().hex(), list(t.index))\n"
    )
    path = DATASETS / "fontana_roesler_herzog_2015_human_vastus_lateralis_fig5_curves.csv"
    outputs = []
    for threads in ["1", "2"]:
        env = dict(os.environ, RAYON_NUM_THREADS=threads)
        done = subprocess.run([sys.executable, "-c", script, str(path)], env=env,
                              capture_output=True, text=True, check=True)
        outputs.append(done.stdout)
    assert outputs[0] == outputs[1]
