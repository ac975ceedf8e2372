"""The one curve plot: ratings (±95 %) against iterations, games or stored games, baselines as lines.

`plot_panels` stacks several such plots, one per scale (ratings of groups of agents never connected by games).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from training.run import atomic_target

Curve = tuple[Sequence[float], Sequence[float], Sequence[float]]  # xs, ys, ±95 %


def save_png(fig: Any, path: str | Path | BinaryIO) -> None:
    """Write `fig` as PNG: atomically to a file path, or into an open binary stream (the web app's reply, no file)."""
    if hasattr(path, "write"):
        fig.savefig(path, dpi=110, format="png")
        return
    with atomic_target(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def plot_curves(
    path: str | Path | BinaryIO,
    curves: dict[str, Curve],
    hlines: dict[str, float],
    xlabel: str,
    ylabel: str,
    title: str,
) -> str | Path | BinaryIO:
    """A PNG of each curve with its band and each horizontal line, readable with a dozen of them."""
    import matplotlib.pyplot as plt

    fig = draw_curves(curves, hlines, xlabel, ylabel, title)
    save_png(fig, path)
    plt.close(fig)
    return path


def plot_panels(
    path: str | Path | BinaryIO, panels: Sequence[tuple[str, dict[str, Curve]]], xlabel: str, title: str
) -> str | Path | BinaryIO:
    """A PNG of several `plot_curves` panels stacked, one per (ylabel, curves): curves on different scales."""
    import matplotlib.pyplot as plt

    fig = draw_panels(panels, xlabel, title)
    save_png(fig, path)
    plt.close(fig)
    return path


def draw_curves(curves: dict[str, Curve], hlines: dict[str, float], xlabel: str, ylabel: str, title: str) -> Any:
    """The matplotlib figure of `plot_curves` (legend outside the axes once there are more than six entries)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    many = len(curves) + len(hlines) > 6
    fig, ax = plt.subplots(figsize=(10 if many else 7, 5))
    _draw_axes(ax, curves, hlines, xlabel, ylabel, title, many)
    fig.tight_layout()
    return fig


def draw_panels(panels: Sequence[tuple[str, dict[str, Curve]]], xlabel: str, title: str) -> Any:
    """The matplotlib figure of `plot_panels`: one axes per panel, each with its own y scale and legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = list(panels) or [("", {})]
    many = max(len(curves) for _, curves in panels) > 6
    fig, axes = plt.subplots(len(panels), 1, figsize=(10 if many else 7, 3.5 * len(panels)), squeeze=False)
    for k, (ax, (ylabel, curves)) in enumerate(zip(axes[:, 0], panels, strict=True)):
        _draw_axes(ax, curves, {}, xlabel, ylabel, f"group {k + 1} of {len(panels)}", many)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def _draw_axes(ax: Any, curves: dict[str, Curve], hlines: dict[str, float], xlabel: str, ylabel: str, title: str,
               many: bool) -> None:  # fmt: skip
    import matplotlib.pyplot as plt

    markers = "os^vD<>phx*+"
    colours = plt.get_cmap("tab20" if many else "tab10")
    for i, (name, (xs, ys, cis)) in enumerate(curves.items()):
        if not len(xs):
            continue
        x, y, c = (np.asarray(v, dtype=float) for v in (xs, ys, cis))
        colour = colours(i % colours.N)
        ax.plot(x, y, marker=markers[i % len(markers)], markersize=3, color=colour, label=name)
        ax.fill_between(x, y - c, y + c, alpha=0.15, color=colour)
    for j, (name, value) in enumerate(sorted(hlines.items())):
        ax.axhline(value, linestyle="--", color=colours((len(curves) + j) % colours.N), label=name)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        if many:  # outside the axes, so it never covers the curves
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        else:
            ax.legend(fontsize=8)
