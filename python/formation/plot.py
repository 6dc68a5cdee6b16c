"""The paper's figures for any plan: paths over the map, x(t), y(t), snapshots over time, and an
animation saved as GIF. Needs matplotlib (``pip install formation[plot]``); uses whatever backend
is active (``Agg`` when headless).
"""

from __future__ import annotations

import os
from typing import Optional, Sequence, Union

import numpy as np

from ._formation import FormationPlan, Map

PathLike = Union[str, "os.PathLike[str]"]


def _plt():
    try:
        import matplotlib

        if os.environ.get("DISPLAY") is None and os.environ.get("MPLBACKEND") is None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("formation.plot needs matplotlib: pip install 'formation[plot]'") from e
    return plt


def _draw_map(ax, m: Map) -> None:
    occ = m.occupied()
    x0, y0 = m.origin
    extent = (x0, x0 + m.width * m.resolution_m, y0, y0 + m.height * m.resolution_m)
    ax.imshow(occ, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1.5, interpolation="nearest")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")


def plot_paths(plan: FormationPlan, m: Map, path: PathLike, title: Optional[str] = None) -> None:
    """Every robot's path over the map (the paper's Figs. 6 and 10)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 5))
    _draw_map(ax, m)
    for name, s in plan.samples.items():
        ax.plot(s[:, 1], s[:, 2], label=name)
    ax.legend()
    ax.set_title(title or " > ".join(plan.shapes))
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_coordinate(plan: FormationPlan, path: PathLike, coordinate: str = "x") -> None:
    """x(t) or y(t) of every robot (Figs. 7, 8, 11, 12)."""
    plt = _plt()
    column = {"x": 1, "y": 2}[coordinate]
    fig, ax = plt.subplots(figsize=(8, 4))
    for name, s in plan.samples.items():
        ax.plot(s[:, 0], s[:, column], label=name)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{coordinate} (m)")
    ax.legend()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot_snapshots(plan: FormationPlan, m: Map, path: PathLike, count: int = 8, radii: Optional[Sequence[float]] = None) -> None:
    """The robots' discs at ``count`` instants over the map (Figs. 9 and 13)."""
    plt = _plt()
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(9, 5))
    _draw_map(ax, m)
    for k, (name, s) in enumerate(plan.samples.items()):
        r = radii[k] if radii is not None else 0.15
        color = f"C{k}"
        ax.plot(s[:, 1], s[:, 2], color=color, lw=0.8, label=name)
        for i in np.linspace(0, len(s) - 1, count).astype(int):
            ax.add_patch(Circle((s[i, 1], s[i, 2]), r, fill=False, color=color))
    ax.legend()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def animate(plan: FormationPlan, m: Map, path: PathLike, fps: int = 10, radii: Optional[Sequence[float]] = None) -> None:
    """An animation of the plan saved as GIF (Pillow writer)."""
    plt = _plt()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(6, 3.5))
    _draw_map(ax, m)
    samples = list(plan.samples.values())
    discs = []
    for k, s in enumerate(samples):
        r = radii[k] if radii is not None else 0.15
        ax.plot(s[:, 1], s[:, 2], color=f"C{k}", lw=0.6)
        discs.append(ax.add_patch(Circle((s[0, 1], s[0, 2]), r, color=f"C{k}")))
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


def save_figures(plan: FormationPlan, m: Map, directory: PathLike, prefix: str = "", radii: Optional[Sequence[float]] = None) -> list:
    """Writes paths, x(t), y(t) and snapshots as PNG files; returns their paths."""
    os.makedirs(directory, exist_ok=True)
    files = [os.path.join(directory, f"{prefix}{n}.png") for n in ("paths", "x_t", "y_t", "snapshots")]
    plot_paths(plan, m, files[0])
    plot_coordinate(plan, files[1], "x")
    plot_coordinate(plan, files[2], "y")
    plot_snapshots(plan, m, files[3], radii=radii)
    return files


__all__ = ["animate", "plot_coordinate", "plot_paths", "plot_snapshots", "save_figures"]
