"""musco — MUScle COllocation, from Python.

Hill-type muscle models: Hill's constants fitted to force-velocity data with uncertainties
and an identifiability verdict (:func:`fit`, :func:`fit_file`, :func:`fit_groups`),
minimal-effort excitations by direct collocation (:func:`solve`), forward simulations
(:func:`simulate`), Huxley's cross-bridge model (:func:`huxley`) and OpenSim storage tables
(:func:`read_sto`, :func:`write_sto`). Each function calls the musco Rust library (the code
behind the ``musco`` command line) with the GIL released; results agree with the command
line's ``--json`` output bit for bit.

Bad input raises :class:`ValueError` with the command line's message (file, line, key); a
computation that ran without an answer raises :class:`ComputationError`; an optimal-control
problem that ran but was not solved returns its :class:`Solution` with ``status`` saying so.
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence, Union

import numpy as np

from ._musco import (
    ComputationError,
    FitResult,
    HuxleyResult,
    Simulation,
    Solution,
    __version__,
    fit,
    fit_file,
    huxley,
    simulate,
    solve,
)
from . import _musco

__all__ = [
    "ComputationError",
    "FitResult",
    "HuxleyResult",
    "Simulation",
    "Solution",
    "__version__",
    "fit",
    "fit_file",
    "fit_groups",
    "huxley",
    "read_sto",
    "simulate",
    "solve",
    "write_sto",
]


def fit_groups(
    df: Any,
    by: Union[str, Sequence[str]],
    *,
    velocity: str = "velocity",
    force: str = "force",
    weights: Union[str, None] = None,
    **options: Any,
) -> Any:
    """Fits Hill's constants to each group of rows of a pandas DataFrame, in parallel.

    ``by`` names the column (or columns) whose values split the rows into series, as
    ``musco fit --series-column`` does; ``velocity``, ``force`` and ``weights`` name the data
    columns. ``options`` are :func:`fit`'s (``f0``, ``residuals``, ``eccentric``,
    ``bootstrap``, ``seed``, ``shortening_negative``, ``velocity_scale``, ``force_scale``,
    ``max_iterations``). Returns a DataFrame with one row per group, in order of first
    appearance (whatever the number of threads), indexed by the group keys: ``n``, the
    constants ``a``, ``b``, ``f0``, their standard errors ``se_*`` and 95 % intervals
    ``ci95_*_low``/``ci95_*_high``, ``c``, ``v0``, ``a_over_f0``, ``corr_ab``, ``rmse``,
    ``r2``, ``ssr``, ``iterations``, ``converged``, ``identifiable``, ``error`` (why a group
    has no fit, else None) and ``warnings``. A group that cannot be fitted has NaN constants
    and its ``error`` set; a point's "line" in messages is its 1-based row position.
    """
    import pandas as pd

    columns = [by] if isinstance(by, str) else list(by)
    if not columns:
        raise ValueError("`by` names no column")
    missing = [c for c in [*columns, velocity, force, *([weights] if weights else [])] if c not in df.columns]
    if missing:
        raise ValueError(
            f"no column {', '.join(f'`{c}`' for c in missing)}; the columns are "
            f"{', '.join(map(str, df.columns))}"
        )
    keys = df[columns[0]] if len(columns) == 1 else pd.MultiIndex.from_frame(df[columns])
    codes, uniques = pd.factorize(keys, use_na_sentinel=False)
    labels = [str(u) for u in uniques]
    result = _musco.fit_codes(
        np.ascontiguousarray(codes, dtype=np.int64),
        labels,
        df[velocity].to_numpy(dtype=np.float64),
        df[force].to_numpy(dtype=np.float64),
        None if weights is None else df[weights].to_numpy(dtype=np.float64),
        **options,
    )
    if len(columns) == 1:
        index = pd.Index(uniques, name=columns[0])
    else:
        index = pd.MultiIndex.from_tuples(list(uniques), names=columns)
    return pd.DataFrame(result, index=index)


def read_sto(path: Union[str, os.PathLike]) -> Any:
    """Reads an OpenSim storage file (``.sto``, ``.mot``, any version) or a CSV table with a
    ``time`` column, as musco reads motions and tables, into a pandas DataFrame: ``time``
    first, then the labels in file order; the ``key=value`` header lines are in
    ``df.attrs["header"]``. A malformed file raises ValueError naming the file and line."""
    import pandas as pd

    columns, header = _musco.read_sto(path)
    df = pd.DataFrame(columns, copy=False)
    df.attrs["header"] = header
    return df


def write_sto(
    path: Union[str, os.PathLike],
    table: Any,
    *,
    name: Union[str, None] = None,
    header: Union[Mapping[str, Any], None] = None,
) -> None:
    """Writes a table as an OpenSim storage file, as Moco writes its trajectories.

    ``table`` is a pandas DataFrame or a mapping of labels to equally long sequences, with the
    times under ``time``. ``name`` is the table's name line (default: the file's stem);
    ``header`` the ``key=value`` lines before ``endheader`` (default: ``table.attrs["header"]``
    of a DataFrame from :func:`read_sto`, less the keys the writer sets itself)."""
    if header is None:
        header = getattr(table, "attrs", {}).get("header")
    if hasattr(table, "to_dict") and hasattr(table, "columns"):
        columns = {str(c): table[c].to_numpy(dtype=np.float64) for c in table.columns}
    else:
        columns = {str(k): v for k, v in dict(table).items()}
    _musco.write_sto(path, columns, name=name, header=None if header is None else dict(header))
