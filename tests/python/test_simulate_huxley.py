"""musco.simulate and musco.huxley against `musco simulate|huxley --json` and `--out`, bit for
bit, on every bundled simulation and Huxley problem."""

import json

import numpy as np
import pytest

import musco
from conftest import PROBLEMS, ROOT, read_csv

SIMULATE = ["force_length_sweep.toml", "isotonic_release.toml", "pulse_trains.toml", "twitch.toml"]
HUXLEY = sorted(p.name for p in PROBLEMS.glob("huxley*.toml"))


def test_every_bundled_problem_is_covered():
    from test_solve import SOLVE, SLOW, kind

    every = {p.name for p in PROBLEMS.glob("*.toml")}
    assert set(SIMULATE) == {n for n in every if kind(PROBLEMS / n) == "simulate"}
    assert set(SIMULATE) | set(HUXLEY) | set(SOLVE) | SLOW == every


def same_files(ours, theirs):
    """Both directories hold the same files with the same bytes (the manifest too)."""
    names = sorted(p.name for p in theirs.iterdir())
    assert sorted(p.name for p in ours.iterdir()) == names
    for name in names:
        assert (ours / name).read_bytes() == (theirs / name).read_bytes(), name


@pytest.mark.parametrize("name", SIMULATE)
def test_simulate_equals_cli(cli, monkeypatch, tmp_path, name):
    monkeypatch.chdir(ROOT)
    expected = cli.lines("simulate", f"problems/{name}", "--out", tmp_path / "cli")
    simulation = musco.simulate(f"problems/{name}")
    assert simulation.summary == expected
    assert simulation.runs == [line["run"] for line in expected]
    simulation.write(tmp_path / "py")
    same_files(tmp_path / "py", tmp_path / "cli")
    for run in simulation.runs:
        csv = read_csv(tmp_path / "cli" / f"{run}.csv", dtype="float64")
        trajectory = simulation.trajectories[run]
        assert list(trajectory) == list(csv.columns)
        for column in csv.columns:
            np.testing.assert_array_equal(trajectory[column], csv[column].to_numpy())
    frame = simulation.to_dataframe(simulation.runs[-1])
    assert list(frame.columns) == list(simulation.trajectories[simulation.runs[-1]])


@pytest.mark.parametrize("name", HUXLEY)
def test_huxley_equals_cli(cli, monkeypatch, tmp_path, name):
    monkeypatch.chdir(ROOT)
    expected = cli.json("huxley", f"problems/{name}", "--out", tmp_path / "cli")
    result = musco.huxley(f"problems/{name}")
    assert result.summary == expected
    result.write(tmp_path / "py")
    same_files(tmp_path / "py", tmp_path / "cli")
    tables = result.tables
    assert sorted(tables) == sorted(expected["files"])
    for file, table in tables.items():
        csv = read_csv(tmp_path / "cli" / file)
        assert table.equals(csv), file


def test_text_and_dict_problems(monkeypatch):
    import tomllib

    monkeypatch.chdir(ROOT)
    path = PROBLEMS / "twitch.toml"
    reference = musco.simulate(path).summary
    assert musco.simulate(path.read_text()).summary == reference
    with open(path, "rb") as f:
        assert musco.simulate(tomllib.load(f)).summary == reference
    path = PROBLEMS / "huxley_1957.toml"
    assert musco.huxley(path.read_text()).summary == musco.huxley(path).summary


@pytest.mark.parametrize(
    "command,name,edit",
    [
        ("simulate", "twitch.toml", lambda t: t.replace("[simulation]", "[simulation]\nstepp = 1")),
        ("simulate", "twitch.toml", lambda t: t.replace("duration = ", "duration = -")),
        ("huxley", "huxley_1957.toml", lambda t: t + "\nunknown_key = 1\n"),
        ("huxley", "huxley_1957.toml", lambda t: t.replace("stiffness = ", "stiffness = -")),
    ],
)
def test_bad_input_raises_the_cli_message(cli, tmp_path, command, name, edit):
    text = edit((PROBLEMS / name).read_text())
    assert text != (PROBLEMS / name).read_text()
    problem = tmp_path / name
    problem.write_text(text)
    message = cli.error(command, problem, "--out", tmp_path / "out")
    run = getattr(musco, command)
    with pytest.raises(ValueError) as caught:
        run(problem)
    assert str(caught.value) == message
    with pytest.raises(ValueError) as caught:
        run(text)
    assert str(caught.value) == message.replace(str(problem), "<string>")
