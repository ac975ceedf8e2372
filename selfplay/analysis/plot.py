"""The game's value curve from player 0's view, errors marked, as PNG."""

from __future__ import annotations

from pathlib import Path

from selfplay.analysis.core import MARKS, Analysis
from training.run import atomic_target

MARK_STYLE = {"doubtful": ("#e0a000", 40), "bad": ("#e06000", 60), "very bad": ("#c00000", 90)}


def plot_analysis(analysis: Analysis, path: str | Path) -> Path:
    """Draw the curve (x: ply, y: player 0's win probability or equity after each move) into a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    a = analysis
    xs = [0] + [m.ply for m in a.moves]
    ys = [a.start_value0] + [m.value0 for m in a.moves]
    fig, ax = plt.subplots(figsize=(9, 4.2))
    ax.plot(xs, ys, color="#3060a0", marker="o", markersize=2.5, linewidth=1.2, label=f"{_who(a, 0)}'s view")
    for name in MARKS:
        colour, size = MARK_STYLE[name]
        pts = [(m.ply, m.value0) for m in a.moves if m.mark == name]
        if pts:
            who = ", ".join(sorted({a.game.player_names[m.player] for m in a.moves if m.mark == name}))
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=size, color=colour, zorder=3,
                       label=f"{name} ({len(pts)}; {who})")  # fmt: skip
    if a.unit == "equity":
        ax.axhline(0.0, color="grey", linewidth=0.6)
        ax.set_ylabel(f"equity for {a.game.player_names[0]} (points per game)")
    else:
        ax.axhline(0.5, color="grey", linewidth=0.6)
        ax.set_ylim(-0.02, 1.02)
        what = "match-winning chance" if a.unit == "match-winning chance" else "win probability"
        ax.set_ylabel(f"{what} for {a.game.player_names[0]}")
    ax.set_xlabel("ply (turns played)")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title(f"{a.source or a.game.name}: {a.agent}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    out = Path(path)
    with atomic_target(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return out


def _who(a: Analysis, player: int) -> str:
    letter, name = a.game.player_names[player], a.names[player]
    return name if name.startswith(letter) else f"{letter} ({name})"
