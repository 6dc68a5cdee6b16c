"""Type stubs of the native module ``formation._formation`` (checked against it by the tests)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt
from typing_extensions import final

__all__ = ["Formation", "FormationPlan", "Map", "Planner", "__version__", "_panic_for_test", "paper_scenario", "plan_formation", "replay"]

__version__: str

@final
class Map:
    """An occupancy grid with its exact obstacle model; ``occupied[iy, ix]``, row 0 at the bottom."""

    def __new__(
        cls,
        occupied: npt.NDArray[np.uint8],
        resolution_m: float = 1.0,
        origin: Tuple[float, float] = ...,
    ) -> "Map": ...
    @staticmethod
    def from_file(path: Union[str, "PathLike[str]"]) -> "Map":
        """Loads a Moving AI ``.map`` or a ROS map_server ``.yaml``."""
    @property
    def width(self) -> int:
        """Width in cells."""
    @property
    def height(self) -> int:
        """Height in cells."""
    @property
    def resolution_m(self) -> float:
        """Cell side, metres."""
    @property
    def origin(self) -> Tuple[float, float]:
        """World position of cell (0, 0)'s lower-left corner, metres."""
    def occupied(self) -> npt.NDArray[np.bool_]:
        """The cells as a ``(height, width)`` bool array, row 0 at the bottom."""
    def segment_is_free(self, a: Tuple[float, float], b: Tuple[float, float], clearance_m: float = 0.0) -> bool:
        """Whether a disc of radius ``clearance_m`` (m) swept from ``a`` to ``b`` (m) touches no occupied cell."""

@final
class Planner:
    """Owns the workspaces for one map: repeated queries allocate nothing in the core."""

    def __new__(cls, map: Map) -> "Planner": ...
    def search(
        self,
        start: Tuple[float, float],
        goal: Tuple[float, float],
        *,
        k: int = 4,
        children: str = "ring",
        heuristic: str = "case1",
        turning_radius_m: float = 1.0,
        heuristic_weight: float = 1.0,
        clearance_m: float = 0.0,
        goal_visibility_stop: bool = True,
        reduce_k: bool = True,
        max_expansions: int = 10_000_000,
        start_heading_rad: Optional[float] = None,
        reduce: bool = True,
    ) -> Tuple[npt.NDArray[np.float64], Dict[str, Any]]:
        """The loose A* from ``start`` to ``goal`` (m); way-points ``(N, 2)`` in metres and statistics."""
    def plan(
        self,
        start: Tuple[float, float, float],
        goal: Tuple[float, float, float],
        *,
        turning_radius_m: float = 1.0,
        min_turning_radius_m: float = 0.1,
        radius_reduction: float = 0.8,
        clearance_m: float = 0.0,
        v_max_mps: float = 0.5,
        omega_max_radps: float = 1.0,
        a_max_mps2: float = 0.5,
        constant_speed_mps: Optional[float] = None,
        dt_s: float = 0.05,
        k: int = 4,
        children: str = "ring",
        heuristic: str = "case1",
        max_expansions: int = 10_000_000,
    ) -> Dict[str, Any]:
        """Search, Algorithm 1, Algorithm 2 and the speed law between poses ``(x_m, y_m, theta_rad)``."""

@final
class Formation:
    """Robots with offsets ``(p_m, q_m)`` from the reference point, radii, limits and priorities."""

    def __new__(cls, robots: List[Dict[str, Any]], shape_name: str = "custom") -> "Formation": ...
    @staticmethod
    def preset(
        shape: str,
        n: int = 3,
        spacing_m: float = 0.6,
        robot_radius_m: float = 0.15,
        v_max_mps: float = 0.5,
        omega_max_radps: float = 1.5,
        a_max_mps2: float = 0.5,
    ) -> "Formation":
        """``n`` identical robots in ``wedge``, ``line``, ``column``, ``square`` or ``diamond``."""
    @property
    def shape_name(self) -> str:
        """Label of the nominal shape."""
    @property
    def robots(self) -> List[Dict[str, Any]]:
        """The robots as dicts (``name``, ``p_m``, ``q_m``, ``radius_m``, limits, ``priority``)."""
    def __len__(self) -> int: ...

@final
class FormationPlan:
    """A planned formation."""

    @property
    def names(self) -> List[str]:
        """Robot names in order."""
    @property
    def samples(self) -> Dict[str, npt.NDArray[np.float64]]:
        """Per robot, ``(M, 8)``: ``t_s, x_m, y_m, theta_rad, v_mps, omega_radps, p_m, q_m``."""
    @property
    def shapes(self) -> List[str]:
        """Shapes taken in order, e.g. ``['wedge', 'column', 'wedge']``."""
    @property
    def adjusted(self) -> List[str]:
        """Names of the robots whose lateral offset changed."""
    @property
    def duration_s(self) -> float:
        """Duration, seconds."""
    @property
    def reference_length_m(self) -> float:
        """Length of the reference path, metres."""

def plan_formation(
    map: Map,
    formation: Formation,
    start: Tuple[float, float, float],
    goal: Tuple[float, float, float],
    *,
    margin_m: float = 0.05,
    dt_s: float = 0.05,
    blend: str = "cubic",
    turning_radius_m: float = 1.0,
    min_turning_radius_m: float = 0.1,
    k: int = 4,
    children: str = "ring",
    max_expansions: int = 10_000_000,
) -> FormationPlan:
    """Plans ``formation`` between reference poses ``(x_m, y_m, theta_rad)``."""

def replay(map: Map, plan: FormationPlan) -> Dict[str, Any]:
    """Replays ``plan`` in rapier2d: contacts, minimum clearances (m) and per-robot extremes."""

def paper_scenario(name: str) -> Tuple[Map, Formation, Tuple[float, float, float], Tuple[float, float, float]]:
    """The paper's scenario ``"A"`` or ``"B"``: map, formation, start and goal poses."""

def _panic_for_test() -> None:
    """Panics inside the guard (raises ``InternalError``)."""
