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

import hashlib
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np

from . import _errors
from ._errors import *  # noqa: F401,F403  (the exception tree)
from ._errors import FormationError, InvalidArrayError, InvalidParameterError
from ._formation import (
    MAX_SAMPLES,
    MIN_DT_S,
    Formation,
    FormationPlan,
    Map,
    Planner,
    __version__,
    _plan_batch,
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
    """Loads a Moving AI ``.map`` (1 m per cell, cell ``(0, 0)``'s corner at the origin, the
    file's first row at the top) or a ROS map_server ``.yaml`` (with its ``.pgm``/``.png``)."""
    return Map.from_file(path)


def _route_ends(name: str, value: Any) -> np.ndarray:
    try:
        a = np.ascontiguousarray(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError) as e:
        raise InvalidArrayError(f"{name} must be an (N, 3) array or a sequence of (x_m, y_m, theta_rad): {e}") from None
    if a.ndim == 1 and a.size == 0:
        a = a.reshape(0, 3)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidArrayError(f"{name} must have shape (N, 3): x_m, y_m, theta_rad; got {a.shape}")
    return a


def plan_batch(
    map: Map,
    formation: Formation,
    starts: Union[np.ndarray, Sequence[Tuple[float, float, float]]],
    goals: Union[np.ndarray, Sequence[Tuple[float, float, float]]],
    *,
    threads: Optional[int] = None,
    **options: Any,
) -> List[Union[FormationPlan, FormationError]]:
    """Plans ``formation`` along every route ``starts[i] -> goals[i]`` on ``threads`` threads
    (default: one per core), releasing the GIL once for the whole batch.

    ``starts`` and ``goals`` are ``(N, 3)`` arrays of ``x_m, y_m, theta_rad`` or sequences of
    such tuples; ``options`` are those of :func:`plan_formation`. Returns one entry per route, in
    order: its :class:`FormationPlan`, or the :class:`FormationError` instance that route raised
    (a bad option raises for the whole batch instead). Every plan is bit for bit the one
    :func:`plan_formation` returns for its route.
    """
    return _plan_batch(map, formation, _route_ends("starts", starts), _route_ends("goals", goals), threads=threads, **options)


def batch_digest(results: Sequence[Union[FormationPlan, BaseException]]) -> str:
    """A hex digest over every plan's samples in route order (SHA-256, first 16 hex digits):
    each plan adds its robots' ``(M, 8)`` float64 samples in robot order, each failed route
    its error's class name. Equal digests mean bit-identical batches."""
    h = hashlib.sha256()
    for i, r in enumerate(results):
        h.update(f"route {i}:".encode())
        if isinstance(r, FormationPlan):
            samples = r.samples
            for name in r.names:
                h.update(name.encode())
                h.update(np.ascontiguousarray(samples[name], dtype="<f8").tobytes())
        else:
            h.update(f"error {type(r).__name__}".encode())
    return h.hexdigest()[:16]


def _check_finite(name: str, *values: float) -> None:
    for v in values:
        if not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
            raise InvalidParameterError(f"{name} must be finite numbers, got {values!r}")


__all__ = [
    "MAX_SAMPLES",
    "MIN_DT_S",
    "Formation",
    "FormationPlan",
    "Map",
    "Planner",
    "__version__",
    "batch_digest",
    "load_map",
    "map_from_array",
    "paper_scenario",
    "plan_batch",
    "plan_formation",
    "replay",
] + list(_errors.__all__)
