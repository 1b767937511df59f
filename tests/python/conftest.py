"""Shared fixtures of the Python package's tests: the repository, and the `musco` binary
(`cargo build --release` builds it) whose `--json` output every entry point must equal."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = ROOT / "problems"
DATASETS = ROOT / "datasets"

# Wall-clock fields of a solve summary: the only ones that differ between two runs.
TIMINGS = ("solve_time_s", "assembly_time_s")


def binary():
    """The built `musco` binary (CARGO_TARGET_DIR's, else the repository's target/)."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    path = target / "release" / ("musco.exe" if os.name == "nt" else "musco")
    if not path.exists():
        pytest.skip(f"{path} is missing: run `cargo build --release` to compare with the CLI")
    return path


class Cli:
    """Runs the musco binary from the repository root."""

    def __init__(self, path):
        self.path = path

    def run(self, *args, check=None):
        """Runs `musco ARGS`; `check` is the expected exit status (None: any)."""
        done = subprocess.run(
            [str(self.path), *map(str, args)],
            cwd=ROOT,
            capture_output=True,
            text=True,
        )
        if check is not None:
            assert done.returncode == check, done.stderr
        return done

    def json(self, *args, check=0):
        """Runs `musco ARGS --json` and parses stdout (one JSON document)."""
        return json.loads(self.run(*args, "--json", check=check).stdout)

    def lines(self, *args, check=0):
        """Runs `musco ARGS --json` and parses each line of stdout (`musco fit`'s output)."""
        out = self.run(*args, "--json", check=check).stdout
        return [json.loads(line) for line in out.splitlines()]

    def error(self, *args):
        """The message of `musco ARGS` failing with bad input (exit 1), without `error: `."""
        done = self.run(*args, check=1)
        lines = done.stderr.strip().splitlines()
        assert lines and lines[0].startswith("error: "), done.stderr
        return "\n".join(lines)[len("error: "):]


@pytest.fixture(scope="session")
def cli():
    return Cli(binary())


def read_csv(path, **kwargs):
    """A CSV file as a DataFrame with every number read back exactly (pandas ≥ 3 always does;
    older versions need `float_precision="round_trip"`)."""
    import pandas as pd

    if int(pd.__version__.split(".")[0]) < 3:
        kwargs.setdefault("float_precision", "round_trip")
    return pd.read_csv(path, comment="#", **kwargs)


def without_timings(summary):
    return {k: v for k, v in summary.items() if k not in TIMINGS}
