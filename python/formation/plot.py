"""The paper's figures for any plan: paths over the map, x(t), y(t), v(t), snapshots over time,
and an animation saved as GIF. Needs matplotlib (``pip install '.[plot]'``); uses whatever backend
is active (``Agg`` when headless). The file type follows the extension (``.png``, ``.svg``, ...).

Every figure gives robot ``i`` the same colour (:func:`robot_colors`), puts its legend outside
the axes so it never hides data, and draws the map as one raster image under the paths, reduced
to at most :data:`MAX_MAP_PIXELS` per side (a cell block is occupied if any of its cells is), so
an SVG of a large map stays small.
"""

from __future__ import annotations

import os
from typing import Optional, Sequence, Tuple, Union

import numpy as np

from ._formation import FormationPlan, Map

PathLike = Union[str, "os.PathLike[str]"]

#: The map raster's largest side, pixels; larger maps are reduced by whole cell blocks.
MAX_MAP_PIXELS = 1024

#: The colours of robots 0, 1, 2, ... (matplotlib's tab10), the same in every figure.
ROBOT_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


def robot_colors(names: Sequence[str]) -> dict:
    """The colour of each robot by its position in the formation."""
    return {name: ROBOT_COLORS[i % len(ROBOT_COLORS)] for i, name in enumerate(names)}


def _legend_outside(ax) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, frameon=False)


def _save(fig, path: PathLike, plt) -> None:
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)


def _plt():
    try:
        import matplotlib

        if os.environ.get("DISPLAY") is None and os.environ.get("MPLBACKEND") is None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("formation.plot needs matplotlib: pip install 'formation[plot]'") from e
    return plt


def map_raster(m: Map, max_pixels: int = MAX_MAP_PIXELS) -> Tuple[np.ndarray, int]:
    """The occupancy as a bool image, row 0 at the bottom, reduced by whole ``b x b`` cell blocks
    until no side exceeds ``max_pixels`` (a block is occupied if any of its cells is); and ``b``."""
    occ = m.occupied()
    b = max(1, -(-max(occ.shape) // max_pixels))
    if b == 1:
        return occ, 1
    h, w = -(-occ.shape[0] // b) * b, -(-occ.shape[1] // b) * b
    padded = np.zeros((h, w), dtype=bool)
    padded[: occ.shape[0], : occ.shape[1]] = occ
    return padded.reshape(h // b, b, w // b, b).any(axis=(1, 3)), b


def _draw_map(ax, m: Map) -> None:
    img, b = map_raster(m)
    x0, y0 = m.origin
    scale = m.resolution_m * b
    extent = (x0, x0 + img.shape[1] * scale, y0, y0 + img.shape[0] * scale)
    ax.imshow(img, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.5,
              interpolation="nearest", rasterized=True)
    ax.set_xlim(x0, x0 + m.width * m.resolution_m)  # the padding of the last block is not map
    ax.set_ylim(y0, y0 + m.height * m.resolution_m)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


def plot_paths(plan: FormationPlan, m: Map, path: PathLike, title: Optional[str] = None) -> None:
    """Every robot's path over the map (the paper's Figs. 6 and 10)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5))
    _draw_map(ax, m)
    colors = robot_colors(plan.names)
    for name, s in plan.samples.items():
        ax.plot(s[:, 1], s[:, 2], label=name, color=colors[name])
    _legend_outside(ax)
    ax.set_title(title or " > ".join(plan.shapes))
    _save(fig, path, plt)


_COORDINATES = {"x": (1, "x (m)"), "y": (2, "y (m)"), "theta": (3, "theta (rad)"), "v": (4, "v (m/s)"), "omega": (5, "omega (rad/s)")}


def plot_coordinate(plan: FormationPlan, path: PathLike, coordinate: str = "x") -> None:
    """x(t), y(t) (Figs. 7, 8, 11, 12), v(t), theta(t) or omega(t) of every robot."""
    plt = _plt()
    if coordinate not in _COORDINATES:
        raise ValueError(f"coordinate must be one of {sorted(_COORDINATES)}, got {coordinate!r}")
    column, label = _COORDINATES[coordinate]
    fig, ax = plt.subplots(figsize=(8, 4))
    colors = robot_colors(plan.names)
    for name, s in plan.samples.items():
        ax.plot(s[:, 0], s[:, column], label=name, color=colors[name])
    ax.set_xlabel("t (s)")
    ax.set_ylabel(label)
    _legend_outside(ax)
    _save(fig, path, plt)


def plot_speed(plan: FormationPlan, path: PathLike) -> None:
    """v(t) of every robot: continuous where the curvature is."""
    plot_coordinate(plan, path, "v")


def plot_snapshots(plan: FormationPlan, m: Map, path: PathLike, count: int = 8, radii: Optional[Sequence[float]] = None) -> None:
    """The robots' discs at ``count`` instants over the map (Figs. 9 and 13)."""
    plt = _plt()
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(9, 5))
    _draw_map(ax, m)
    colors = robot_colors(plan.names)
    for k, (name, s) in enumerate(plan.samples.items()):
        r = radii[k] if radii is not None else 0.15
        color = colors[name]
        ax.plot(s[:, 1], s[:, 2], color=color, lw=0.8, label=name)
        for i in np.linspace(0, len(s) - 1, count).astype(int):
            ax.add_patch(Circle((s[i, 1], s[i, 2]), r, fill=False, color=color))
    _legend_outside(ax)
    _save(fig, path, plt)


def animate(plan: FormationPlan, m: Map, path: PathLike, fps: int = 10, radii: Optional[Sequence[float]] = None) -> None:
    """An animation of the plan saved as GIF (Pillow writer)."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(6, 3.5))
    _draw_map(ax, m)
    samples = list(plan.samples.values())
    colors = list(robot_colors(plan.names).values())
    discs = []
    for k, s in enumerate(samples):
        r = radii[k] if radii is not None else 0.15
        ax.plot(s[:, 1], s[:, 2], color=colors[k], lw=0.6)
        discs.append(ax.add_patch(Circle((s[0, 1], s[0, 2]), r, color=colors[k])))
    n = min(len(s) for s in samples)
    dt = samples[0][1, 0] - samples[0][0, 0] if n > 1 else 0.1
    step = max(1, int(round(1.0 / (fps * dt))))
    frames = list(range(0, n, step))

    def update(i):
        for disc, s in zip(discs, samples):
            disc.center = (s[i, 1], s[i, 2])
        return discs

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    anim.save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)


def save_figures(plan: FormationPlan, m: Map, directory: PathLike, prefix: str = "",
                 radii: Optional[Sequence[float]] = None, ext: str = "png") -> list:
    """Writes paths, x(t), y(t), v(t) and snapshots as ``ext`` files; returns their paths."""
    _plt()  # ImportError (with the pip hint) before anything is written
    os.makedirs(directory, exist_ok=True)
    files = [os.path.join(directory, f"{prefix}{n}.{ext}") for n in ("paths", "x_t", "y_t", "v_t", "snapshots")]
    plot_paths(plan, m, files[0])
    plot_coordinate(plan, files[1], "x")
    plot_coordinate(plan, files[2], "y")
    plot_speed(plan, files[3])
    plot_snapshots(plan, m, files[4], radii=radii)
    return files


__all__ = ["MAX_MAP_PIXELS", "ROBOT_COLORS", "animate", "map_raster", "plot_coordinate", "plot_paths",
           "plot_snapshots", "plot_speed", "robot_colors", "save_figures"]
