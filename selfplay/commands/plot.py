"""`selfplay plot RUN`: a run's learning curves from RUN/metrics.jsonl as PNG, for any learner.

Every row of metrics.jsonl is a JSON object; nested objects are reached with dotted keys
(AlphaZero's `eval.minimax.score`, `train.loss_value`). The x axis is `--x` (default the first
of games/iteration/step/episodes found). Without `--y` the plot has one panel per kind of
curve the run has: scores (keys ending in `score`, in [0, 1]), points per game (keys ending in
`ppg`: backgammon's gammons count), Elo (keys ending in `elo`) and losses (keys containing `loss`); `--y` (shell-style patterns, repeatable) draws just those keys.
A row without a key (an iteration that was not evaluated) is a gap in that curve.
"""

from __future__ import annotations

import argparse
import fnmatch
from pathlib import Path
from typing import Any

from training.run import atomic_target, metric_lines

PANELS = (("score", ("*score",)), ("points per game", ("*ppg",)), ("Elo", ("*elo",)), ("loss", ("*loss*",)))
X_CANDIDATES = ("games", "iteration", "step", "episodes")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `plot` sub-command."""
    p = sub.add_parser("plot", help="draw a run's learning curves (metrics.jsonl) as PNG")
    p.add_argument("run", help="run folder holding metrics.jsonl (or the metrics file itself)")
    p.add_argument("--x", default=None, help="x-axis key (default games, iteration, step or episodes)")
    p.add_argument("--y", action="append", help="key or pattern to draw, dotted for nested keys (repeatable)")
    p.add_argument("--out", default=None, help="PNG file (default RUN/curve.png)")
    p.add_argument("--title", default=None, help="plot title (default the run folder's name)")
    p.set_defaults(func=run)


def flatten(row: dict[str, Any], prefix: str = "") -> dict[str, float]:
    """The numeric leaves of a metrics row under dotted keys."""
    out: dict[str, float] = {}
    for k, v in row.items():
        if isinstance(v, dict):
            out.update(flatten(v, f"{prefix}{k}."))
        elif isinstance(v, int | float) and not isinstance(v, bool):
            out[prefix + k] = float(v)
    return out


def read_metrics(path: Path) -> list[dict[str, float]]:
    """The flattened rows of a metrics.jsonl file; ValueError for a missing, empty or unreadable one."""
    if not path.is_file():
        raise ValueError(f"no metrics file at {path}")
    rows = []
    for line, row in metric_lines(path):  # a live run's half-written last row is left out
        if not isinstance(row, dict):
            raise ValueError(f"{path}: not a JSON object: {line[:40]!r}")
        rows.append(flatten(row))
    if not rows:
        raise ValueError(f"{path} has no rows")
    return rows


def choose_keys(
    rows: list[dict[str, float]], x: str | None, patterns: list[str] | None
) -> tuple[str, list[tuple[str, list[str]]]]:
    """(x key, [(panel label, y keys), ...]) for these rows."""
    keys = list(dict.fromkeys(k for r in rows for k in r))
    if x is None:
        x = next((k for k in X_CANDIDATES if all(k in r for r in rows)), None)
        if x is None:
            raise ValueError(f"no x-axis key among {', '.join(X_CANDIDATES)}; give --x (keys: {', '.join(keys)})")
    elif not all(x in r for r in rows):
        raise ValueError(f"--x {x!r} is not a numeric key of every row (keys: {', '.join(keys)})")
    ys = [k for k in keys if k != x]
    if patterns:
        chosen = [k for k in ys if any(fnmatch.fnmatchcase(k, p) for p in patterns)]
        if not chosen:
            raise ValueError(f"no numeric keys match {patterns} (keys: {', '.join(ys)})")
        return x, [("value", chosen)]
    panels = []
    for label, pats in PANELS:
        chosen = [k for k in ys if any(fnmatch.fnmatchcase(k, p) for p in pats)]
        if label == "score":
            chosen = [k for k in chosen if all(0.0 <= r[k] <= 1.0 for r in rows if k in r)]
        if label == "loss":  # training losses, not match results (an opponent's W/D/L `_loss`, `_losses_p0`)
            chosen = [k for k in chosen if not _match_count(k, ys)]
        if chosen:
            panels.append((label, chosen))
    if not panels:
        raise ValueError(f"no score, Elo or loss keys in the rows; give --y (keys: {', '.join(ys)})")
    return x, panels


def _match_count(key: str, keys: list[str]) -> bool:
    """Whether `key` is a match result (FOO_loss beside FOO_win, FOO_losses_p0/p1), not a training loss."""
    if key.endswith(("_losses_p0", "_losses_p1")):
        return True
    return key.endswith("_loss") and key.removesuffix("_loss") + "_win" in keys


def plot_run(
    metrics: Path, out: Path, x: str | None = None, y: list[str] | None = None, title: str | None = None
) -> Path:
    """Draw the chosen curves of one metrics file into a PNG (one panel per kind); returns its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_metrics(metrics)
    x, panels = choose_keys(rows, x, y)
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels) + 2, 4.5), squeeze=False)
    for ax, (label, keys) in zip(axes[0], panels, strict=True):
        for k in keys:
            points = [(r[x], r[k]) for r in rows if k in r]
            ax.plot([p[0] for p in points], [p[1] for p in points], marker="o", markersize=3, label=k)
        ax.set_xlabel(x)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=1 if len(keys) < 6 else 2)
    fig.suptitle(title or metrics.parent.name)
    fig.tight_layout()
    with atomic_target(out) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return out


def run(args: argparse.Namespace) -> int:
    """Draw and print the PNG path."""
    path = Path(args.run)
    metrics = path if path.is_file() else path / "metrics.jsonl"
    out = Path(args.out) if args.out else metrics.parent / "curve.png"
    if out.is_dir():
        raise ValueError(f"--out {out} is a directory; give a file name such as {out / 'curve.png'}")
    if not out.parent.is_dir():
        raise ValueError(f"--out {out}: the folder {out.parent} does not exist")
    print(f"plot: {plot_run(metrics, out, args.x, args.y, args.title)}")
    return 0
