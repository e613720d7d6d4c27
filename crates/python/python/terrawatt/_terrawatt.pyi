# Type stubs of the extension module terrawatt._terrawatt (crates/python/src/lib.rs). Users call
# the functions of the `terrawatt` package (__init__.py), which check and convert the inputs
# and pass them on here.
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

__version__: str

class Plan:
    """A planned path: its energy (J), its length (m) and its cells."""

    @property
    def cost_j(self) -> float: ...
    @property
    def length_m(self) -> float: ...
    @property
    def cells(self) -> npt.NDArray[np.int64]:
        """An (k, 2) array of (x, y), start to goal."""

class Episode:
    """One episode of the online loop."""

    @property
    def method(self) -> str: ...
    @property
    def energy_j(self) -> float: ...
    @property
    def length_m(self) -> float: ...
    @property
    def replans(self) -> int: ...
    @property
    def measured_cells(self) -> int: ...
    @property
    def cells(self) -> npt.NDArray[np.int64]:
        """The driven cells, an (k, 2) array of (x, y)."""

class EnergyGP:
    def __init__(
        self, classes: npt.NDArray[np.int64], config: str, is_path: bool, cell_size_m: float, max_measurements_per_class: int
    ) -> None: ...
    def add(self, x: npt.NDArray[np.int64], y: npt.NDArray[np.int64], energy: npt.NDArray[np.float64]) -> None: ...
    def predict(self, return_std: bool) -> Any: ...
    def log_marginal_likelihood(self) -> float: ...
    def path_energy(self, cells: npt.NDArray[np.int64]) -> Tuple[float, float]: ...
    @property
    def n_measurements(self) -> int: ...
    @property
    def kernel(self) -> str: ...
    @property
    def shape(self) -> Tuple[int, int]: ...

class Scenario:
    @staticmethod
    def load(path: str) -> "Scenario": ...
    def run(self, method: str) -> List[Episode]: ...
    @property
    def name(self) -> str: ...

def plan(
    costs: npt.NDArray[np.float64],
    start: Tuple[int, int],
    goal: Tuple[int, int],
    cell_size_m: float,
    elevation_m: Optional[npt.NDArray[np.float64]],
    mass_kg: Optional[float],
    algorithm: str,
) -> Plan: ...
def cost_to_go(
    costs: npt.NDArray[np.float64],
    goal: Tuple[int, int],
    cell_size_m: float,
    elevation_m: Optional[npt.NDArray[np.float64]],
    mass_kg: Optional[float],
) -> npt.NDArray[np.float64]: ...
def read_class_map(path: str, palette: Optional[str], cell_size_m: float) -> npt.NDArray[np.uint16]: ...
def read_elevation(path: str) -> npt.NDArray[np.float64]: ...
def read_energy(path: str) -> npt.NDArray[np.float64]: ...
def measure(
    samples: Optional[npt.NDArray[np.float64]],
    path: Optional[str],
    classes: npt.NDArray[np.int64],
    cell_size_m: float,
    elevation_m: Optional[npt.NDArray[np.float64]],
    mass_kg: Optional[float],
    drivetrain_efficiency: float,
    max_gap_s: float,
    min_distance_m: Optional[float],
) -> Dict[str, Any]: ...
def study(
    preset: str, start: int, end: int, shard: Optional[Tuple[int, int]], size: Optional[int], data_dir: Optional[str]
) -> Dict[str, Any]: ...
def study_presets() -> List[str]: ...
def max_cells() -> int: ...
def set_max_cells(n: int) -> None: ...
