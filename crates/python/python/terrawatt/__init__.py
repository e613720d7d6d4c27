"""terrawatt: energy-efficient path planning for ground robots, on numpy arrays.

The Rust library (the planners, the per-class Gaussian process, the readers and the
experiments) behind a numpy API. Conventions (docs/python.md):

- A grid is a 2-D array indexed ``[row, column] = [y, x]``, row 0 at the top of the map, as in
  the CSV grid format; a cell is given and returned as ``(x, y)``.
- Costs are energies per metre (J/m); ``inf`` is impassable. Lengths are metres, energies J.
- Long calls release the GIL and run on all cores (rayon); results are bit-identical to the
  ``terrawatt`` command line's for the same inputs.
- Bad values raise ``ValueError`` (or ``TypeError`` for a wrong kind of array) with the Rust
  message naming the argument; unreadable files raise ``FileNotFoundError``,
  ``PermissionError`` or ``OSError``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _terrawatt
from ._terrawatt import Episode, Plan

__all__ = [
    "EnergyGP",
    "Episode",
    "Plan",
    "Scenario",
    "StudyResult",
    "cost_to_go",
    "max_cells",
    "measure",
    "plan",
    "read_class_map",
    "read_elevation",
    "read_energy",
    "set_max_cells",
    "study",
    "study_presets",
]

__version__: str = _terrawatt.__version__

PathLike = Union[str, "os.PathLike[str]"]


def _float_grid(name: str, a: Any) -> np.ndarray:
    """A 2-D float64 view of ``a``: float64 arrays (any layout) as they are, other real dtypes
    converted once; anything else refused naming the argument."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "fiub":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (rows, columns), got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} is empty (shape {arr.shape})")
    if arr.dtype != np.float64:
        arr = arr.astype(np.float64)
    return arr


def _class_grid(name: str, a: Any) -> np.ndarray:
    """A 2-D int64 array of class ids from any integer (or bool) dtype; floats are refused
    rather than rounded."""
    arr = np.asarray(a)
    if arr.dtype.kind not in "iub":
        raise TypeError(f"{name} must be an integer array of class ids, got dtype {arr.dtype}")
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D array (rows, columns), got shape {arr.shape}")
    if arr.dtype.kind == "u" and arr.dtype.itemsize == 8 and arr.size and arr.max() > np.iinfo(np.int64).max:
        raise ValueError(f"{name} holds {arr.max()}, not a class id (0..=65535)")
    return arr.astype(np.int64, copy=False)


def _cell(name: str, c: Any) -> Tuple[int, int]:
    """A cell ``(x, y)`` of two whole numbers (Python or numpy integers, or whole floats)."""
    try:
        x, y = c
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a cell (x, y) of two whole numbers, got {c!r}") from None
    out = []
    for v in (x, y):
        whole = isinstance(v, (int, np.integer)) or (isinstance(v, (float, np.floating)) and float(v).is_integer())
        if isinstance(v, (bool, np.bool_)) or not whole:
            raise TypeError(f"{name} must be a cell (x, y) of two whole numbers, got {c!r}")
        if abs(int(v)) >= 2**62:
            raise ValueError(f"{name} = {c!r} is outside the map")
        out.append(int(v))
    return (out[0], out[1])


def _vector(name: str, a: Any, integer: bool) -> np.ndarray:
    """A 1-D int64 (cell indices; whole floats accepted) or float64 array; may be empty."""
    arr = np.asarray(a)
    dtype = np.int64 if integer else np.float64
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array, got shape {arr.shape}")
    if arr.size == 0:
        return np.zeros(0, dtype=dtype)
    if integer and arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise ValueError(f"{name} must hold whole cell indices")
    elif arr.dtype.kind not in ("iub" if integer else "fiub"):
        what = "an integer array of cell indices" if integer else "an array of real numbers"
        raise TypeError(f"{name} must be {what}, got dtype {arr.dtype}")
    return arr.astype(dtype, copy=False)


def _int_vector(name: str, a: Any) -> np.ndarray:
    return _vector(name, a, integer=True)


def _float_vector(name: str, a: Any) -> np.ndarray:
    return _vector(name, a, integer=False)


def _number(name: str, v: Any) -> float:
    if isinstance(v, (bool, np.bool_)):
        raise TypeError(f"{name} must be a number, got {v!r}")
    try:
        return float(v)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {v!r}") from None


def plan(
    costs: Any,
    start: Sequence[int],
    goal: Sequence[int],
    *,
    cell_size_m: float = 1.0,
    elevation_m: Any = None,
    mass_kg: Optional[float] = None,
    algorithm: str = "dijkstra",
) -> Plan:
    """The least-energy path from ``start`` to ``goal`` on a grid of costs.

    Parameters
    ----------
    costs : array_like, shape (rows, columns)
        Energy per metre of each cell, J/m; ``inf`` is impassable. Any real dtype (float64 of
        any memory layout is read in place; other dtypes are converted once).
    start, goal : (x, y)
        Cells, ``x`` the column and ``y`` the row (row 0 at the top).
    cell_size_m : float
        Side of a cell, metres.
    elevation_m : array_like, optional
        Height of each cell, metres, the same shape as ``costs``: adds the directed gravity term
        ``m·g·Δh`` of method.md §2 (with ``mass_kg``). NaN heights are nodata: impassable.
    mass_kg : float, optional
        The robot's mass, with ``elevation_m``.
    algorithm : {"dijkstra", "astar"}
        Both are exact; they give paths of the same energy.

    Returns
    -------
    Plan
        ``cost_j`` (J), ``length_m`` (m) and ``cells``, an ``(k, 2)`` int64 array of ``(x, y)``
        from start to goal; what ``terrawatt plan`` prints.

    Raises
    ------
    ValueError
        A NaN, negative or too large cost, a cell outside the map or impassable, a goal that
        cannot be reached.
    """
    c = _float_grid("costs", costs)
    h = None if elevation_m is None else _float_grid("elevation_m", elevation_m)
    m = None if mass_kg is None else _number("mass_kg", mass_kg)
    return _terrawatt.plan(c, _cell("start", start), _cell("goal", goal), _number("cell_size_m", cell_size_m), h, m, str(algorithm))


def cost_to_go(
    costs: Any,
    goal: Sequence[int],
    *,
    cell_size_m: float = 1.0,
    elevation_m: Any = None,
    mass_kg: Optional[float] = None,
) -> np.ndarray:
    """The energy (J) of the least-energy path from every cell to ``goal``, shaped like
    ``costs``; ``inf`` where the goal cannot be reached. Arguments as for :func:`plan`."""
    c = _float_grid("costs", costs)
    h = None if elevation_m is None else _float_grid("elevation_m", elevation_m)
    m = None if mass_kg is None else _number("mass_kg", mass_kg)
    return _terrawatt.cost_to_go(c, _cell("goal", goal), _number("cell_size_m", cell_size_m), h, m)


def _config_text(config: Union[Mapping[str, Any], PathLike]) -> Tuple[str, bool]:
    if isinstance(config, Mapping):
        def plain(v: Any) -> Any:
            if isinstance(v, Mapping):
                return {str(k): plain(x) for k, x in v.items()}
            if isinstance(v, np.generic):
                return v.item()
            return v

        try:
            return json.dumps(plain(config), allow_nan=True), False
        except (TypeError, ValueError) as e:
            raise TypeError(f"config: {e}") from None
    if isinstance(config, (str, os.PathLike)):
        return os.fspath(config), True
    raise TypeError(f"config must be a dict of the GP RON's fields or the path of a RON file, got {type(config).__name__}")


class EnergyGP:
    """The Gaussian process of the energy per metre over a class map.

    With ``kernel: "PerClass"`` (the paper's "ours") one independent GP per terrain class: the
    kernel is squared-exponential within a class and zero across classes; with
    ``"DistanceOnly"`` one GP over distance for every cell (the local planner's model).

    Parameters
    ----------
    classes : array_like of int, shape (rows, columns)
        The class id (0..=65535) of every cell; any integer dtype.
    config : dict or path
        The GP configuration (docs/interfaces.md), as a dict of the RON file's fields, e.g.
        ``{"kernel": "PerClass", "noise_std": 1.0, "default": {"mean": 40.0, "signal_std": 5.0,
        "length_scale_m": 10.0}, "classes": {2: {...}}}``, or the path of a RON file.
    cell_size_m : float
        Side of a cell, metres (measurements sit at cell centres).
    max_measurements_per_class : int
        The most measurements one GP (one class, or all for DistanceOnly) takes: the exact GP's
        memory grows with the square and its updates with the cube (the command line's
        ``--max-gp-measurements``); an ``add`` past it raises ``ValueError``. Only the exact GP
        has it: a reduced-rank GP's memory and updates do not grow with the measurements.
    """

    def __init__(
        self,
        classes: Any,
        config: Union[Mapping[str, Any], PathLike],
        *,
        cell_size_m: float = 1.0,
        max_measurements_per_class: int = 10_000,
    ) -> None:
        text, is_path = _config_text(config)
        limit = int(max_measurements_per_class)
        if limit < 1:
            raise ValueError(f"max_measurements_per_class must be at least 1, got {max_measurements_per_class}")
        self._gp = _terrawatt.EnergyGP(_class_grid("classes", classes), text, is_path, _number("cell_size_m", cell_size_m), limit)

    def add(self, x: Any, y: Any, energy: Any) -> "EnergyGP":
        """Adds measurements: ``energy[i]`` J/m measured in cell ``(x[i], y[i])`` (cell indices,
        not metres; what ``terrawatt measure`` and :func:`measure` return). An empty batch
        adds nothing; a batch with a bad value raises and changes nothing. Returns ``self``."""
        self._gp.add(_int_vector("x", x), _int_vector("y", y), _float_vector("energy", energy))
        return self

    def predict(self, return_std: bool = False) -> Union[np.ndarray, Tuple[np.ndarray, np.ndarray]]:
        """The posterior mean of the energy per metre at every cell, shaped like the map; with
        ``return_std=True`` also the posterior standard deviation of the latent energy
        (scikit-learn's flag). The mean alone comes from the exact lattice formula (one matrix
        product per class); with the std both come from the dense posterior, exactly what
        ``terrawatt estimate`` writes (the two means agree to rounding, ~1e-12)."""
        return self._gp.predict(bool(return_std))

    def log_marginal_likelihood(self) -> float:
        """The log marginal likelihood of the measurements under the prior (summed over the
        classes' independent GPs)."""
        return self._gp.log_marginal_likelihood()

    def path_energy(self, cells: Any) -> Tuple[float, float]:
        """Mean and standard deviation (J) of the energy of driving ``cells`` (an ``(k, 2)``
        array of ``(x, y)``, e.g. ``Plan.cells``), through the posterior covariance: what
        ``terrawatt estimate --path-energy`` reports."""
        arr = np.asarray(cells)
        if arr.ndim != 2 or arr.shape[1:] != (2,):
            raise ValueError(f"cells must be an (k, 2) array of (x, y), got shape {arr.shape}")
        return self._gp.path_energy(_int_vector("cells", arr.reshape(-1)).reshape(-1, 2))

    @property
    def n_measurements(self) -> int:
        """How many measurements were added."""
        return self._gp.n_measurements

    @property
    def kernel(self) -> str:
        """``"PerClass"`` or ``"DistanceOnly"``."""
        return self._gp.kernel

    @property
    def shape(self) -> Tuple[int, int]:
        """The map's shape ``(rows, columns)``."""
        return self._gp.shape

    def __repr__(self) -> str:
        return repr(self._gp)


def read_class_map(path: PathLike, palette: Optional[PathLike] = None, *, cell_size_m: float = 1.0) -> np.ndarray:
    """A class map file as a uint16 array ``(rows, columns)``: a CSV grid, ``.npy``/``.npz``
    (member ``classes``), a grayscale PNG or an RGB segmentation PNG with a ``palette`` CSV, or
    a ROS ``map_server`` map (YAML + PGM; its resolution must be ``cell_size_m``)."""
    return _terrawatt.read_class_map(os.fspath(path), None if palette is None else os.fspath(palette), _number("cell_size_m", cell_size_m))


def read_elevation(path: PathLike) -> np.ndarray:
    """An elevation file (CSV grid, ``.npy``/``.npz`` member ``elevation_m``, or a GeoTIFF) as
    float64 metres, NaN at nodata cells."""
    return _terrawatt.read_elevation(os.fspath(path))


def read_energy(path: PathLike) -> np.ndarray:
    """An energy grid file (CSV grid, ``.npy``/``.npz`` member ``energy_j_per_m``) as float64
    J/m, ``inf`` where impassable."""
    return _terrawatt.read_energy(os.fspath(path))


_TELEMETRY_COLUMNS = ("t_s", "x_m", "y_m", "voltage_v", "current_a")


def measure(
    telemetry: Any,
    classes: Any,
    *,
    cell_size_m: float = 1.0,
    elevation_m: Any = None,
    mass_kg: Optional[float] = None,
    drivetrain_efficiency: float = 1.0,
    max_gap_s: float = 2.0,
    min_distance_m: Optional[float] = None,
) -> Dict[str, Any]:
    """A robot log to one energy-per-metre measurement per cell visit (``terrawatt measure``).

    Parameters
    ----------
    telemetry : path, array of shape (n, 5), or mapping of columns
        The log: a robot log CSV path, an ``(n, 5)`` array of ``t_s, x_m, y_m, voltage_v,
        current_a``, or a dict / pandas DataFrame with those columns (map frame, metres,
        seconds; time strictly increasing).
    classes : array_like of int
        The class map (only its shape is used: the cells the log crosses).
    elevation_m, mass_kg, drivetrain_efficiency :
        Remove the gravity term ``m·g·Δh/η`` (every cell needs a height).
    max_gap_s : float
        Samples further apart in time are a gap (not integrated).
    min_distance_m : float, optional
        A visit shorter than this gives no measurement (default: 10% of a cell).

    Returns
    -------
    dict
        ``x``, ``y`` (int64 cells), ``energy_j_per_m`` and ``distance_m`` (float64), one entry
        per visit in time order, and ``idle_energy_j`` and ``outside_energy_j``.
    """
    grid = _class_grid("classes", classes)
    h = None if elevation_m is None else _float_grid("elevation_m", elevation_m)
    m = None if mass_kg is None else _number("mass_kg", mass_kg)
    opts = (
        _number("cell_size_m", cell_size_m),
        h,
        m,
        _number("drivetrain_efficiency", drivetrain_efficiency),
        _number("max_gap_s", max_gap_s),
        None if min_distance_m is None else _number("min_distance_m", min_distance_m),
    )
    if isinstance(telemetry, (str, os.PathLike)):
        return _terrawatt.measure(None, os.fspath(telemetry), grid, *opts)
    if hasattr(telemetry, "keys") and not isinstance(telemetry, np.ndarray):
        missing = [c for c in _TELEMETRY_COLUMNS if c not in telemetry]
        if missing:
            raise ValueError(f"telemetry is missing the columns {', '.join(missing)}")
        cols = [_float_vector(f"telemetry[{c!r}]", np.asarray(telemetry[c])) for c in _TELEMETRY_COLUMNS]
        if len({len(c) for c in cols}) != 1:
            raise ValueError("telemetry's columns must have one length")
        rows = np.column_stack(cols) if len(cols[0]) else np.zeros((0, 5))
    else:
        rows = np.asarray(telemetry)
        if rows.dtype.kind not in "fiu":
            raise TypeError(f"telemetry must be an array of real numbers, got dtype {rows.dtype}")
        if rows.ndim != 2 or rows.shape[1] != 5:
            raise ValueError(f"telemetry must be an (n, 5) array of t_s, x_m, y_m, voltage_v, current_a, got shape {rows.shape}")
        rows = rows.astype(np.float64, copy=False)
    return _terrawatt.measure(rows, None, grid, *opts)


class Scenario:
    """A scenario file (RON, docs/interfaces.md): a world, a start and goal, and the loop's
    settings; :meth:`run` drives it through the online loop like ``terrawatt simulate``."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    @classmethod
    def load(cls, path: PathLike) -> "Scenario":
        """Loads and checks a scenario file."""
        return cls(_terrawatt.Scenario.load(os.fspath(path)))

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self._inner.name

    def run(self, method: str = "all") -> List[Episode]:
        """Episodes of ``method`` ("ours", "shortest", "local", "optimal"), or of all four in
        that order for ``"all"``: each with ``cells`` (``(k, 2)`` of ``(x, y)``), ``energy_j``,
        ``length_m``, ``replans`` and ``measured_cells``. Always a list."""
        return self._inner.run(str(method))

    def __repr__(self) -> str:
        return f"Scenario({self.name!r})"


class StudyResult(Dict[str, np.ndarray]):
    """A study's per-episode records as a dict of numpy columns (the columns of
    ``episodes.csv``); :meth:`to_pandas` makes a DataFrame if pandas is installed."""

    def to_pandas(self) -> Any:
        """The records as a pandas DataFrame (pandas is not a dependency of terrawatt)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("to_pandas needs pandas (pip install pandas)") from None
        return pd.DataFrame({k: v for k, v in self.items()})

    def __iter__(self) -> Iterator[str]:
        return super().__iter__()


def study(
    preset: str,
    seeds: range = range(0, 200),
    shard: Optional[Tuple[int, int]] = None,
    *,
    size: Optional[int] = None,
    data_dir: Optional[PathLike] = None,
) -> StudyResult:
    """Runs a study preset (``terrawatt study``): every method on the generated environment of
    every seed, in parallel, bit-identical at any thread count.

    Parameters
    ----------
    preset : str
        A name from :func:`study_presets` (``"informative"``, ``"uninformative"``, …).
    seeds : range
        Environment seeds, a ``range`` with step 1.
    shard : (k, n), optional
        Only shard ``k`` of ``n`` (every n-th seed from the k-th, 1-based).
    size : int, optional
        Map side in cells (default: the preset's).
    data_dir : path, optional
        The BorealTC data folder, for the ``real-*`` presets.
    """
    if not isinstance(seeds, range) or seeds.step != 1:
        raise TypeError(f"seeds must be a range with step 1, e.g. range(0, 200), got {seeds!r}")
    if seeds.start < 0:
        raise ValueError(f"seeds must not be negative, got {seeds!r}")
    if shard is not None:
        k, n = shard
        shard = (int(k), int(n))
        if shard[0] < 1 or shard[1] < 1:
            raise ValueError(f"shard {k}/{n}: need 1 <= K <= N")
    cols = _terrawatt.study(
        str(preset),
        seeds.start,
        max(seeds.stop, seeds.start),
        shard,
        None if size is None else int(size),
        None if data_dir is None else os.fspath(data_dir),
    )
    out = StudyResult()
    for k, v in cols.items():
        out[k] = np.asarray(v)
    return out


def study_presets() -> List[str]:
    """The study presets' names."""
    return _terrawatt.study_presets()


def max_cells() -> int:
    """The most cells a file reader accepts (default 4096², the command line's ``--max-cells``)."""
    return _terrawatt.max_cells()


def set_max_cells(n: int) -> None:
    """Sets the most cells a file reader accepts, for the whole process."""
    _terrawatt.set_max_cells(int(n))
