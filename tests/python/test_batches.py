"""Batches beyond one process: the Dask example (docs/dask_example.py) on a local cluster of
2 worker processes gives the CLI's summaries, and a `musco solve` batch split into 3 shards
and joined by `musco merge-summaries` equals the unsharded batch."""

import csv
import importlib.util
import json

import pytest

from conftest import PROBLEMS, ROOT, without_timings

# Fast problems of every kind the front end has: convex, nonlinear (interior point and trust
# region), predictive, infeasible.
BATCH = [
    "elbow_effort.toml",
    "elbow_minmax.toml",
    "elbow_reserve.toml",
    "elbow_winters_stark.toml",
    "elbow_infeasible_heavy_load.toml",
    "hanging-mass.toml",
    "hanging-mass-compliant.toml",
    "elbow-point-to-point.toml",
]


def test_dask_example_equals_the_cli(cli, tmp_path):
    pytest.importorskip("distributed")
    spec = importlib.util.spec_from_file_location("dask_example", ROOT / "docs" / "dask_example.py")
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    paths = [PROBLEMS / name for name in BATCH]
    results = example.solve_all(paths, workers=2)
    assert len(results) == len(BATCH)
    for name, result in zip(BATCH, results):
        done = cli.run("solve", f"problems/{name}", "--out", tmp_path / name, "--json")
        assert done.returncode in (0, 2), done.stderr
        assert without_timings(result) == without_timings(json.loads(done.stdout)), name


def rows(path):
    """A summary CSV's rows without its wall-clock columns."""
    with open(path, newline="") as f:
        table = list(csv.DictReader(f))
    for row in table:
        row.pop("solve_time_s")
        row.pop("assembly_time_s")
    return table


def test_three_shards_merge_into_the_unsharded_batch(cli, tmp_path):
    inputs = [f"problems/{name}" for name in BATCH]
    whole = tmp_path / "whole.csv"
    done = cli.run("solve", *inputs, "--out", tmp_path / "whole", "--summary", whole)
    assert done.returncode in (0, 2), done.stderr
    parts = []
    for k in (1, 2, 3):
        part = tmp_path / f"shard-{k}.csv"
        done = cli.run(
            "solve", *inputs, "--out", tmp_path / "sharded", "--shard", f"{k}/3", "--summary", part
        )
        assert done.returncode in (0, 2), done.stderr
        parts.append(part)
    merged = tmp_path / "merged.csv"
    given = [arg for path in inputs for arg in ("--inputs", path)]
    done = cli.run("merge-summaries", *parts, "--summary", merged, *given)
    assert done.returncode == 0, done.stderr
    assert rows(merged) == rows(whole)
    assert len(rows(merged)) == len(BATCH)
    # The sharded output directory holds the same files as the unsharded one.
    names = lambda d: sorted(p.name for p in d.iterdir() if not p.name.startswith(".musco"))
    assert names(tmp_path / "sharded") == names(tmp_path / "whole")
