"""Type stubs of the native module ``formation._formation`` (checked against it by the tests)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt
from typing_extensions import Literal, final

__all__ = ["MAX_SAMPLES", "MIN_DT_S", "Formation", "FormationPlan", "Map", "Planner", "__version__", "_panic_for_test", "_plan_batch", "paper_scenario", "plan_formation", "replay"]

__version__: str
MIN_DT_S: float
"""The smallest ``dt_s`` accepted, seconds (1 ms)."""
MAX_SAMPLES: int
"""The most samples per robot a plan may have (``duration_s / dt_s + 1``)."""

_Children = Literal["auto", "jps", "subgoal", "ring", "compass"]
_Heuristic = Literal["case1", "euclidean"]
_BlendName = Literal["cubic", "quintic"]
_ShapeName = Literal["wedge", "line", "column", "square", "diamond"]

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
    def point_is_free(self, p: Tuple[float, float], clearance_m: float = 0.0) -> bool:
        """Whether a disc of radius ``clearance_m`` (m) at ``p`` (m) touches no occupied cell."""
    def __reduce__(self) -> Tuple[Any, ...]: ...

@final
class Planner:
    """Owns workspace pools for one map: repeated queries allocate nothing in the core, and one
    planner may be used from many threads at once."""

    def __new__(cls, map: Map) -> "Planner": ...
    def search(
        self,
        start: Tuple[float, float],
        goal: Tuple[float, float],
        *,
        k: int = 4,
        children: _Children = "auto",
        heuristic: _Heuristic = "case1",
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
        children: _Children = "auto",
        heuristic: _Heuristic = "case1",
        max_expansions: int = 10_000_000,
    ) -> Dict[str, Any]:
        """Search, Algorithm 1, Algorithm 2 and the speed law between poses ``(x_m, y_m, theta_rad)``."""
    def search_batch(
        self,
        starts: List[Tuple[float, float]],
        goals: List[Tuple[float, float]],
        *,
        threads: Optional[int] = None,
        k: int = 4,
        children: _Children = "auto",
        heuristic: _Heuristic = "case1",
        turning_radius_m: float = 1.0,
        heuristic_weight: float = 1.0,
        clearance_m: float = 0.0,
        goal_visibility_stop: bool = True,
        reduce_k: bool = True,
        max_expansions: int = 10_000_000,
        reduce: bool = True,
    ) -> List[Union[Tuple[npt.NDArray[np.float64], Dict[str, Any]], Exception]]:
        """``search`` for every query on ``threads`` threads (default: one per core), one GIL release;
        per query ``(waypoints, stats)`` or the ``FormationError`` instance it raised."""
    def plan_formation(
        self,
        formation: "Formation",
        start: Tuple[float, float, float],
        goal: Tuple[float, float, float],
        *,
        margin_m: float = 0.05,
        dt_s: float = 0.05,
        blend: _BlendName = "cubic",
        turning_radius_m: float = 1.0,
        min_turning_radius_m: float = 0.1,
        k: int = 4,
        children: _Children = "jps",
        max_expansions: int = 10_000_000,
    ) -> "FormationPlan":
        """``plan_formation`` on this planner's map."""

@final
class Formation:
    """Robots with offsets ``(p_m, q_m)`` from the reference point, radii, limits and priorities."""

    def __new__(cls, robots: List[Dict[str, Any]], shape_name: str = "custom") -> "Formation": ...
    @staticmethod
    def preset(
        shape: _ShapeName,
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
    def __reduce__(self) -> Tuple[Any, ...]: ...

@final
class FormationPlan:
    """A planned formation (pickles exactly)."""

    @property
    def formation(self) -> Formation:
        """The formation this plan is for."""
    def __reduce__(self) -> Tuple[Any, ...]: ...
    @staticmethod
    def _restore(
        formation: Formation,
        samples: List[bytes],
        shapes: List[str],
        adjusted: List[str],
        duration_s: float,
        start_turn_s: float,
        reference_length_m: float,
    ) -> "FormationPlan": ...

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
    def start_turn_s(self) -> float:
        """How long the formation first turns on the spot at the start, seconds (0 unless needed)."""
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
    blend: _BlendName = "cubic",
    turning_radius_m: float = 1.0,
    min_turning_radius_m: float = 0.1,
    k: int = 4,
    children: _Children = "jps",
    max_expansions: int = 10_000_000,
) -> FormationPlan:
    """Plans ``formation`` between reference poses ``(x_m, y_m, theta_rad)``."""

def _plan_batch(
    map: Map,
    formation: Formation,
    starts: npt.NDArray[np.float64],
    goals: npt.NDArray[np.float64],
    *,
    threads: Optional[int] = None,
    margin_m: float = 0.05,
    dt_s: float = 0.05,
    blend: _BlendName = "cubic",
    turning_radius_m: float = 1.0,
    min_turning_radius_m: float = 0.1,
    k: int = 4,
    children: _Children = "jps",
    max_expansions: int = 10_000_000,
) -> List[Union[FormationPlan, Exception]]:
    """The native half of ``formation.plan_batch`` (``(N, 3)`` float64 arrays)."""

def replay(map: Map, plan: FormationPlan) -> Dict[str, Any]:
    """Replays ``plan`` in rapier2d, in continuous time: ``contacts`` (``(t_s, robot, with,
    between_samples)``), ``min_obstacle_clearance_m`` and ``min_separation_m`` at the samples,
    ``min_swept_obstacle_clearance_m`` and ``min_swept_separation_m`` between them (lower bounds,
    see the Rust ``replay`` module), ``between_sample_contacts``, ``limit_violations`` and
    per-robot extremes."""

def paper_scenario(name: str) -> Tuple[Map, Formation, Tuple[float, float, float], Tuple[float, float, float]]:
    """The paper's scenario ``"A"`` or ``"B"``: map, formation, start and goal poses."""

def _panic_for_test() -> None:
    """Panics inside the guard (raises ``InternalError``)."""
