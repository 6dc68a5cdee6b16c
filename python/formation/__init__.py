"""formation: planning and control of mobile-robot formations on grid maps.

An implementation of Ngo, Nguyen and Ha, "Integration of Planning and Control in Robotic
Formations" (ACRA 2005), with a Rust core. Units are in the names: metres (``_m``), radians
(``_rad``), seconds (``_s``), m/s (``_mps``), rad/s (``_radps``).

Example::

    import numpy as np, formation
    occupied = np.zeros((60, 120), dtype=bool)       # [iy, ix], row 0 at the bottom
    occupied[:, 50:70] = True; occupied[25:35, 50:70] = False
    m = formation.map_from_array(occupied, resolution_m=0.1)
    f = formation.Formation.preset("wedge", n=3, spacing_m=0.6, robot_radius_m=0.15)
    plan = formation.plan_formation(m, f, (1.5, 3.0, 0.0), (10.5, 3.0, 0.0))
    report = formation.replay(m, plan)
"""

from __future__ import annotations

from typing import Tuple, Union

import numpy as np

from . import _errors
from ._errors import *  # noqa: F401,F403  (the exception tree)
from ._errors import FormationError, InvalidArrayError, InvalidParameterError
from ._formation import (
    Formation,
    FormationPlan,
    Map,
    Planner,
    __version__,
    paper_scenario,
    plan_formation,
    replay,
)


def map_from_array(
    occupied: np.ndarray,
    resolution_m: float = 1.0,
    origin: Tuple[float, float] = (0.0, 0.0),
) -> Map:
    """A map from a 2-D bool or uint8 array ``occupied[iy, ix]`` (row 0 at the bottom, y up;
    non-zero is occupied), with the cell side in metres and the world position of cell (0, 0)'s
    lower-left corner.

    Raises :class:`InvalidArrayError` for a wrong dtype, number of dimensions or a non-contiguous
    array, before anything reaches the core.
    """
    if not isinstance(occupied, np.ndarray):
        raise InvalidArrayError(f"occupied must be a numpy array, got {type(occupied).__name__}")
    if occupied.ndim != 2:
        raise InvalidArrayError(f"occupied must be 2-D (height, width), got {occupied.ndim}-D")
    if occupied.dtype not in (np.bool_, np.uint8):
        raise InvalidArrayError(f"occupied must be bool or uint8, got {occupied.dtype}")
    if not occupied.flags.c_contiguous:
        raise InvalidArrayError("occupied must be C-contiguous (use np.ascontiguousarray)")
    _check_finite("resolution_m", resolution_m)
    _check_finite("origin", *origin)
    return Map(occupied.view(np.uint8), float(resolution_m), (float(origin[0]), float(origin[1])))


def load_map(path: Union[str, "os.PathLike[str]"]) -> Map:  # noqa: F821
    """Loads a Moving AI ``.map`` or a ROS map_server ``.yaml`` (with its ``.pgm``/``.png``)."""
    return Map.from_file(path)


def _check_finite(name: str, *values: float) -> None:
    for v in values:
        if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
            raise InvalidParameterError(f"{name} must be finite numbers, got {values!r}")


__all__ = [
    "Formation",
    "FormationPlan",
    "Map",
    "Planner",
    "__version__",
    "load_map",
    "map_from_array",
    "paper_scenario",
    "plan_formation",
    "replay",
] + list(_errors.__all__)
