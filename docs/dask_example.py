"""Many musco problems on a Dask cluster: `musco.solve` mapped over problem files by worker
processes of a `distributed.LocalCluster` (on a real cluster, a `dask_jobqueue.SLURMCluster` or
any scheduler address takes its place). Each worker returns the problem's summary, the dict
`musco solve FILE --json` prints; the results are identical to the CLI's (up to the two
wall-clock fields), whatever worker solved which problem.

    python docs/dask_example.py problems/elbow_effort.toml problems/hanging-mass.toml

Needs `pip install dask distributed` besides musco.
"""

import json
import sys
from pathlib import Path

from dask.distributed import Client, LocalCluster

import musco


def summary(path):
    """The summary of one problem file (runs on a worker)."""
    return musco.solve(path).summary


def solve_all(paths, workers=2):
    """The summaries of `paths`, in their order, solved by `workers` worker processes."""
    paths = [str(Path(p).resolve()) for p in paths]
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True) as cluster:
        with Client(cluster) as client:
            return client.gather(client.map(summary, paths))


if __name__ == "__main__":
    for path, result in zip(sys.argv[1:], solve_all(sys.argv[1:])):
        print(path, result["status"], json.dumps(result["objective"]))
