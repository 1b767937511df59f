"""Type hints of the musco package (see ``musco/__init__.py`` and docs/python.md)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt
import pandas as pd

__version__: str

ArrayLike = Union[npt.ArrayLike, "pd.Series[float]", Sequence[float]]
PathLike = Union[str, "os.PathLike[str]"]
Problem = Union[PathLike, str, Mapping[str, Any]]

class ComputationError(RuntimeError):
    """A computation that ran but did not succeed (the CLI's exit status 2)."""

class FitResult:
    """One fitted series; ``to_dict()`` is ``musco fit --json``'s object."""

    def to_dict(self) -> Dict[str, Any]: ...
    @property
    def file(self) -> str: ...
    @property
    def series(self) -> Optional[str]: ...
    @property
    def error(self) -> Optional[str]: ...
    @property
    def a(self) -> float: ...
    @property
    def b(self) -> float: ...
    @property
    def f0(self) -> float: ...
    @property
    def c(self) -> float: ...
    @property
    def v0(self) -> float: ...
    @property
    def a_over_f0(self) -> float: ...
    @property
    def stderr(self) -> Optional[Dict[str, float]]: ...
    @property
    def ci95(self) -> Optional[Dict[str, Tuple[float, float]]]: ...
    @property
    def correlation(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def covariance(self) -> Optional[npt.NDArray[np.float64]]: ...
    @property
    def identifiable(self) -> bool: ...
    @property
    def reasons(self) -> List[str]: ...
    @property
    def residuals(self) -> Optional[str]: ...
    @property
    def fixed_f0(self) -> bool: ...
    @property
    def n(self) -> int: ...
    @property
    def rmse(self) -> float: ...
    @property
    def r2(self) -> float: ...
    @property
    def ssr(self) -> float: ...
    @property
    def iterations(self) -> int: ...
    @property
    def termination(self) -> Optional[str]: ...
    @property
    def converged(self) -> bool: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def velocity(self) -> npt.NDArray[np.float64]: ...
    @property
    def force(self) -> npt.NDArray[np.float64]: ...
    @property
    def bootstrap(self) -> Optional[Dict[str, Any]]: ...
    @property
    def eccentric(self) -> Optional[Dict[str, Any]]: ...
    def predict(self, v: ArrayLike) -> npt.NDArray[np.float64]: ...

def fit(
    velocity: ArrayLike,
    force: ArrayLike,
    *,
    f0: Optional[float] = None,
    weights: Optional[ArrayLike] = None,
    residuals: str = "force",
    eccentric: bool = False,
    bootstrap: int = 0,
    seed: int = 1,
    shortening_negative: bool = False,
    velocity_scale: Optional[float] = None,
    force_scale: Optional[float] = None,
    max_iterations: int = 500,
    name: str = "<arrays>",
) -> FitResult:
    """Fits Hill's eq. 3.1 to force-velocity points (shortening positive)."""

def fit_file(
    path: PathLike,
    *,
    velocity_column: Optional[str] = None,
    force_column: Optional[str] = None,
    series_column: Optional[str] = None,
    weights_column: Optional[str] = None,
    filters: Optional[Sequence[Tuple[str, str]]] = None,
    shortening_negative: bool = False,
    f0: Optional[float] = None,
    residuals: str = "force",
    velocity_scale: Optional[float] = None,
    force_scale: Optional[float] = None,
    eccentric: bool = False,
    bootstrap: int = 0,
    seed: int = 1,
    max_iterations: int = 500,
) -> List[FitResult]:
    """``musco fit FILE``: every series of a CSV file, in file order."""

def fit_groups(
    df: pd.DataFrame,
    by: Union[str, Sequence[str]],
    *,
    velocity: str = "velocity",
    force: str = "force",
    weights: Optional[str] = None,
    f0: Optional[float] = None,
    residuals: str = "force",
    eccentric: bool = False,
    bootstrap: int = 0,
    seed: int = 1,
    shortening_negative: bool = False,
    velocity_scale: Optional[float] = None,
    force_scale: Optional[float] = None,
    max_iterations: int = 500,
) -> pd.DataFrame:
    """Fits each group of rows in parallel; one row per group, in order of first appearance."""

class Solution:
    """An optimal-control solution (solved or not: see ``status``)."""

    @property
    def name(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def solved(self) -> bool: ...
    @property
    def objective(self) -> float: ...
    @property
    def diagnosis(self) -> Optional[str]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def summary(self) -> Dict[str, Any]: ...
    @property
    def times(self) -> npt.NDArray[np.float64]: ...
    @property
    def columns(self) -> Dict[str, npt.NDArray[np.float64]]: ...
    @property
    def muscles(self) -> Dict[str, Dict[str, npt.NDArray[np.float64]]]: ...
    @property
    def coordinates(self) -> Dict[str, Dict[str, npt.NDArray[np.float64]]]: ...
    def to_dataframe(self) -> pd.DataFrame: ...
    def write(self, directory: PathLike, *, force: bool = False) -> List[str]: ...

def solve(
    problem: Problem, *, set: Optional[Mapping[str, Any]] = None, max_work: float = 1.0
) -> Solution:
    """``musco solve``: minimal-effort excitations by direct collocation."""

class Simulation:
    """The runs of a forward simulation."""

    @property
    def name(self) -> str: ...
    @property
    def runs(self) -> List[str]: ...
    @property
    def summary(self) -> List[Dict[str, Any]]: ...
    @property
    def trajectories(self) -> Dict[str, Dict[str, npt.NDArray[np.float64]]]: ...
    def to_dataframe(self, run: Optional[str] = None) -> pd.DataFrame: ...
    def write(self, directory: PathLike, *, force: bool = False) -> List[str]: ...

def simulate(problem: Problem, *, max_work: float = 1.0) -> Simulation:
    """``musco simulate``: twitches, pulse trains, tetanus, isotonic releases, length sweeps."""

class HuxleyResult:
    """A Huxley (1957) cross-bridge study."""

    @property
    def summary(self) -> Dict[str, Any]: ...
    @property
    def tables(self) -> Dict[str, pd.DataFrame]: ...
    def write(self, directory: PathLike, *, force: bool = False) -> List[str]: ...

def huxley(problem: Problem, *, max_work: float = 1.0) -> HuxleyResult:
    """``musco huxley``: Huxley's cross-bridge model."""

def read_sto(path: PathLike) -> pd.DataFrame:
    """An OpenSim storage file (or a CSV table with a ``time`` column) as a DataFrame."""

def write_sto(
    path: PathLike,
    table: Union[pd.DataFrame, Mapping[str, ArrayLike]],
    *,
    name: Optional[str] = None,
    header: Optional[Mapping[str, Any]] = None,
) -> None:
    """Writes a table as an OpenSim storage file, as Moco writes its trajectories."""
