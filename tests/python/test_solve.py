"""musco.solve against `musco solve --json` and `--out`: summaries, trajectories and files
bit for bit, on every bundled optimal-control problem (the two De Groote walking problems
included: about 8 s each since the interior-point method)."""

import json
import tomllib

import numpy as np
import pandas as pd
import pytest

import musco
from conftest import PROBLEMS, ROOT, read_csv, without_timings

# Problems left out for their cost (none since the walking problems take seconds).
SLOW: set = set()


def kind(path):
    """Which command a bundled problem file is for."""
    text = path.read_text()
    if path.name.startswith("huxley"):
        return "huxley"
    if "\n[excitation]" in text or text.startswith("[excitation]"):
        return "simulate"
    return "solve"


SOLVE = sorted(p.name for p in PROBLEMS.glob("*.toml") if kind(p) == "solve" and p.name not in SLOW)


@pytest.fixture(scope="module")
def cli_runs(cli, tmp_path_factory):
    """Each problem solved once by the CLI: (exit status, summary, output directory)."""
    out = tmp_path_factory.mktemp("cli")
    runs = {}
    for name in SOLVE:
        directory = out / name
        done = cli.run("solve", f"problems/{name}", "--out", directory, "--json")
        assert done.returncode in (0, 2), done.stderr
        runs[name] = (done.returncode, json.loads(done.stdout), directory)
    return runs


@pytest.mark.parametrize("name", SOLVE)
def test_solve_equals_cli(cli_runs, monkeypatch, tmp_path, name):
    monkeypatch.chdir(ROOT)
    code, expected, cli_dir = cli_runs[name]
    solution = musco.solve(f"problems/{name}")
    assert without_timings(solution.summary) == without_timings(expected)
    assert solution.status == expected["status"]
    assert solution.solved == (code == 0)
    # The files of --out, bit for bit (the summary up to its wall-clock times).
    written = solution.write(tmp_path)
    assert sorted(p.name for p in cli_dir.iterdir()) == sorted(p.name for p in tmp_path.iterdir())
    # The manifest and its lock file (`.musco-outputs`, `.musco-outputs.lock`) are not outputs.
    outputs = [p.name for p in cli_dir.iterdir() if not p.name.startswith(".musco-outputs")]
    assert {str(tmp_path / f) for f in outputs} == set(written)
    for path in cli_dir.iterdir():
        if path.name.endswith("_summary.json"):
            ours = json.loads((tmp_path / path.name).read_text())
            assert without_timings(ours) == without_timings(json.loads(path.read_text()))
        elif not path.name.startswith(".musco-outputs"):
            assert (tmp_path / path.name).read_bytes() == path.read_bytes(), path.name
    if name.startswith("walking"):
        # An OpenSim model's coordinates by their paths.
        assert all(label.startswith("/jointset/") for label in solution.coordinates)
    if solution.solved:
        csv = read_csv(cli_dir / f"{solution.name}_solution.csv", dtype="float64")
        assert list(solution.columns) == list(csv.columns)
        for column in csv.columns:
            np.testing.assert_array_equal(solution.columns[column], csv[column].to_numpy())
        pd.testing.assert_frame_equal(solution.to_dataframe(), csv, check_exact=True)
        np.testing.assert_array_equal(solution.times, csv["time_s"].to_numpy())


def test_trajectories_by_muscle_and_coordinate(monkeypatch):
    monkeypatch.chdir(ROOT)
    solution = musco.solve("problems/hanging-mass-compliant.toml")
    assert solution.solved
    columns = solution.columns
    (muscle, trajectories), = solution.muscles.items()
    # The same arrays as the columns, no copy between them.
    for quantity, column in [
        ("excitation", "excitation"),
        ("activation", "activation"),
        ("normalized_tendon_force", "normalized_tendon_force"),
        ("normalized_tendon_force_rate", "normalized_tendon_force_rate_1_s"),
        ("fiber_length", "fiber_length_m"),
        ("fiber_velocity", "fiber_velocity_m_s"),
        ("force", "force_N"),
    ]:
        assert trajectories[quantity] is columns[f"{muscle}_{column}"]
    (coordinate,) = solution.coordinates.values()
    assert coordinate["value"] is columns["position_m"]
    assert coordinate["speed"] is columns["velocity_m_s"]
    balanced = musco.solve("problems/elbow_effort.toml")
    (coordinate,) = balanced.coordinates.values()
    for quantity, column in [
        ("value", "angle_rad"),
        ("required", "required_moment_Nm"),
        ("produced", "produced_moment_Nm"),
        ("passive", "passive_joint_torque_Nm"),
        ("actuated", "reserve_moment_Nm"),
    ]:
        assert coordinate[quantity] is balanced.columns[column]


def test_unsolved_problem_is_a_status(cli_runs, monkeypatch):
    monkeypatch.chdir(ROOT)
    solution = musco.solve("problems/elbow_infeasible_heavy_load.toml")
    assert solution.status == "infeasible" and not solution.solved
    assert solution.diagnosis == cli_runs["elbow_infeasible_heavy_load.toml"][1]["diagnosis"]


def test_overrides_equal_cli_set(cli, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    expected = cli.json(
        "solve", "problems/elbow_effort.toml", "--out", tmp_path,
        "--set", "mesh.intervals=40", "--set", "muscles.biceps_long.model.max_isometric_force=700",
    )
    solution = musco.solve(
        "problems/elbow_effort.toml",
        set={"mesh.intervals": 40, "muscles.biceps_long.model.max_isometric_force": 700},
    )
    assert solution.summary["mesh_intervals"] == 40
    assert without_timings(solution.summary) == without_timings(expected)


def test_toml_string_and_dict_equal_the_file(monkeypatch):
    monkeypatch.chdir(ROOT)
    path = PROBLEMS / "elbow_effort.toml"
    reference = without_timings(musco.solve(path).summary)
    assert without_timings(musco.solve(path.read_text()).summary) == reference
    with open(path, "rb") as f:
        table = tomllib.load(f)
    assert without_timings(musco.solve(table).summary) == reference
    # A dict's relative data paths are resolved against the working directory.
    monkeypatch.chdir(PROBLEMS)
    with open(PROBLEMS / "walking-mocoinverse-convex.toml", "rb") as f:
        walking = tomllib.load(f)
    assert musco.solve(walking).solved


BAD_PROBLEMS = [
    # a misspelt key
    ("elbow_effort.toml", lambda t: t.replace("inertia = 0.065", "inertai = 0.065"), []),
    # an invalid value
    ("elbow_effort.toml", lambda t: t.replace("period = 1.0", "period = -1.0"), []),
    # a malformed file
    ("elbow_effort.toml", lambda t: t.replace("[moment]", "[moment"), []),
    # an override of a key that does not exist / an invalid override
    ("elbow_effort.toml", lambda t: t, ["mesh.intervalz=3"]),
    ("elbow_effort.toml", lambda t: t, ["mesh.intervals=-3"]),
]


@pytest.mark.parametrize("name,edit,sets", BAD_PROBLEMS)
def test_bad_input_raises_the_cli_message(cli, tmp_path, monkeypatch, name, edit, sets):
    problem = tmp_path / name
    problem.write_text(edit((PROBLEMS / name).read_text()))
    args = [a for s in sets for a in ("--set", s)]
    message = cli.error("solve", problem, "--out", tmp_path / "out", *args)
    overrides = {}
    for s in sets:
        key, value = s.split("=", 1)
        overrides[key] = tomllib.loads(f"v = {value}")["v"]
    with pytest.raises(ValueError) as caught:
        musco.solve(problem, set=overrides)
    assert str(caught.value) == message
    # The same text as a string is named <string>.
    if not sets:
        with pytest.raises(ValueError) as caught:
            musco.solve(problem.read_text())
        assert str(caught.value) == message.replace(str(problem), "<string>")


def test_missing_file_and_wrong_type(cli, tmp_path):
    missing = tmp_path / "missing.toml"
    with pytest.raises(ValueError) as caught:
        musco.solve(missing)
    assert str(caught.value) == cli.error("solve", missing, "--out", tmp_path / "out")
    with pytest.raises(ValueError, match="a path, a TOML string or a dict"):
        musco.solve(42)
    with pytest.raises(ValueError, match="max-work"):
        musco.solve(PROBLEMS / "elbow_effort.toml", max_work=0.5)


def test_write_refuses_to_overwrite_a_foreign_file(monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    solution = musco.solve("problems/elbow_effort.toml")
    (tmp_path / "elbow_effort_summary.json").write_text("mine")
    with pytest.raises(ValueError, match="pass --force to overwrite"):
        solution.write(tmp_path)
    assert (tmp_path / "elbow_effort_summary.json").read_text() == "mine"
    solution.write(tmp_path, force=True)
    solution.write(tmp_path)  # its own earlier output is replaced
