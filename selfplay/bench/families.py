"""`selfplay bench families`: every learner family on one game, rated in one arena database.

For one game, each learner's run folder (`--run LEARNER=DIR`, or trained here from its committed
config with `--train`) gives its checkpoints with the games and CPU seconds (`cpu_s`) spent on
the run when each was written; up to `--points` of them, spread over the run's CPU time, play a
gauntlet against the game's fixed anchors (random and the baselines), the anchors play each
other, and the learners' final checkpoints (and any `--agent`) play each other. Every game goes
into one SQLite database (`--db`) under one schedule key; `--resume`-style, a rerun plays only
the games the database lacks. One Bradley–Terry fit over exactly this schedule's games (random =
0 Elo; others kept in the file, e.g. of a larger `--games`, are left out) rates every agent, and the
benchmark writes the Markdown table (agent, Elo ± 95 %, games of training, CPU-hours) and the PNG
of Elo against training CPU-hours, one line per learner, the anchors as horizontal lines.
The same seed gives the same games.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import games
from games.spec import GameSpec
from selfplay.agents import make_agent
from selfplay.arena import ratings
from selfplay.arena.evaluate import play_scheduled
from selfplay.arena.runner import Task, make_task, parse_openings, run_key
from selfplay.arena.store import Store
from training.run import RunFolder, atomic_target, atomic_write


@dataclass(frozen=True)
class Learner:
    """How a learner's run folder is read: its agent kind, the metrics key of a step, its checkpoint names."""

    kind: str  # the agent spec kind that plays its checkpoints
    step: str  # metrics.jsonl key naming the checkpoint of a row
    width: int  # digits of the step in iter-N.pt
    suffix: str = ".pt"


LEARNERS = {
    "tabular": Learner("tabular", "games", 8, ".npz"),
    "td": Learner("td", "games", 8),
    "alphazero": Learner("az", "iteration", 4),
    "dqn": Learner("dqn", "games", 8),
    "reinforce": Learner("reinforce", "games", 8),
    "ppo": Learner("ppo", "games", 8),
    "muzero": Learner("muzero", "iteration", 4),
}

# The fixed anchors of each game's table (random first: the 0 of the Elo scale); --anchors replaces them.
ANCHORS = {
    "tictactoe": ("random", "minimax"),
    "checkers": ("random", "alphabeta:depth=2", "alphabeta:depth=4", "mcts:sims=200"),
    "backgammon": ("random", "pubeval", "gnubg:ply=0"),
}


@dataclass
class Point:
    """One rated checkpoint of a learner: what it cost to make and how it played."""

    learner: str
    step: int
    games: int  # games of training (AlphaZero: self-play games of the iterations so far)
    cpu_s: float | None  # the run's CPU seconds when it was written (None: the run did not record them)
    wall_s: float | None
    spec: str
    identity: str = ""
    elo: float = math.nan
    ci95: float = math.nan
    arena_games: int = 0


@dataclass
class Fixed:
    """An agent rated without a run folder (an anchor, a committed model); its budget if given."""

    label: str
    spec: str
    anchor: bool
    games: int | None = None
    cpu_s: float | None = None
    identity: str = ""
    elo: float = math.nan
    ci95: float = math.nan
    arena_games: int = 0


@dataclass
class Family:
    """A game's learners and fixed agents, rated."""

    game: str
    points: dict[str, list[Point]] = field(default_factory=dict)
    fixed: list[Fixed] = field(default_factory=list)


# --- Reading run folders -----------------------------------------------------------------------


def run_folder(learner: str, path: Path) -> Path:
    """The folder holding metrics.jsonl: `path`, or its one method folder (tabular: OUT/<method>)."""
    if (path / "metrics.jsonl").is_file():
        return path
    inner = sorted(p for p in path.glob("*/metrics.jsonl")) if path.is_dir() else []
    if len(inner) == 1:
        return inner[0].parent
    if len(inner) > 1:
        names = ", ".join(p.parent.name for p in inner)
        raise ValueError(f"--run {learner}={path}: several runs inside ({names}); name one of them")
    raise ValueError(f"--run {learner}={path}: no metrics.jsonl there (a run folder of `selfplay train {learner}`)")


def checkpoint_of(learner: str, folder: Path, step: int) -> Path:
    """The checkpoint written at `step` (tabular: checkpoints/table-N.npz; others: checkpoints/iter-N.pt)."""
    info = LEARNERS[learner]
    if info.suffix == ".npz":
        return folder / "checkpoints" / f"table-{step:0{info.width}d}.npz"
    return RunFolder(folder, width=info.width).checkpoint(step)


def read_rows(path: Path) -> list[dict]:
    """The rows of a metrics.jsonl, leaving out a last line still being written by a live run."""
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot read it ({e})") from None
    lines = text.splitlines()
    if lines and not text.endswith("\n"):
        lines.pop()  # a live run has not finished writing it
    rows = []
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{n}: not a JSON row ({e.msg})") from None
    return rows


def read_points(learner: str, path: Path, az_sims: int) -> list[Point]:
    """Every checkpoint of the run in `path` that has a metrics row, with its games and CPU seconds."""
    if learner not in LEARNERS:
        raise ValueError(f"unknown learner {learner!r}; known: {', '.join(LEARNERS)}")
    folder = run_folder(learner, path)
    info = LEARNERS[learner]
    rows = read_rows(folder / "metrics.jsonl")
    points, games_so_far, wall_so_far = [], 0, 0.0
    for row in rows:
        if info.step not in row:
            raise ValueError(f"{folder / 'metrics.jsonl'}: a row without {info.step!r} (is this a {learner} run?)")
        step = int(row[info.step])
        wall = row.get("wall_s")  # the chunk's wall seconds so far (AlphaZero: the iteration's)
        if learner == "alphazero":  # its rows count iterations; the self-play games and wall time are in each row
            games_so_far += int(row.get("selfplay", {}).get("games", 0))
            wall_so_far += float(wall or 0.0)
            n_games, wall = games_so_far, wall_so_far
        else:
            n_games = step
        ckpt = checkpoint_of(learner, folder, step)
        if not ckpt.is_file():
            continue
        spec = f"{info.kind}:{ckpt}" + (f",sims={az_sims}" if learner == "alphazero" else "")
        points.append(Point(learner, step, n_games, row.get("cpu_s"), wall, spec))
    if not points:
        raise ValueError(f"--run {learner}={path}: no checkpoint of a metrics row is there")
    return points


def spread(points: list[Point], k: int) -> list[Point]:
    """Up to k points, the first and the last among them, the rest nearest to even steps of log CPU time."""
    if len(points) <= k:
        return list(points)
    cost = [p.cpu_s if p.cpu_s is not None else (p.wall_s or 0.0) for p in points]
    lo, hi = math.log1p(cost[0]), math.log1p(cost[-1])
    chosen = {0, len(points) - 1}
    for j in range(1, k - 1):
        target = lo + (hi - lo) * j / (k - 1)
        best = min(range(len(points)), key=lambda i: (abs(math.log1p(cost[i]) - target), i))
        chosen.add(best)
    return [points[i] for i in sorted(chosen)]


# --- Training from the committed configs -------------------------------------------------------


def train_command(learner: str, game: str, out: Path, config: Path, resume: bool) -> list[str]:
    """The `selfplay train` command line that trains `learner` on `game` from `config` into `out`."""
    cmd = [sys.executable, "-m", "selfplay", "train", learner, "--game", game, "--config", str(config)]
    return [*cmd, "--out", str(out), *(["--resume"] if resume else []), "--no-progress"]


def train_missing(learners: list[str], game: str, runs: Path, nice: int) -> dict[str, Path]:
    """Train each learner from configs/<learner>-<game>.toml into runs/<learner> (a finished run is kept)."""
    missing = [n for n in learners if not Path(f"configs/{n}-{game}.toml").is_file()]
    if missing:
        have = sorted(p.name for p in Path("configs").glob(f"*-{game}.toml"))
        raise ValueError(f"no committed config for {', '.join(missing)} on {game} (configs/: {', '.join(have)})")
    runs.mkdir(parents=True, exist_ok=True)
    folders = {}
    for name in learners:
        out = runs / name
        if name == "tabular":
            done = any(out.glob("*/table.npz"))
            resume = False
        else:
            done = False  # resuming a finished run is quick: it re-reads latest.pt and stops
            resume = (out / "latest.pt").is_file()
        if not done:
            cmd = train_command(name, game, out, Path(f"configs/{name}-{game}.toml"), resume)
            print("training:", " ".join(cmd[1:]), flush=True)
            result = subprocess.run(cmd, preexec_fn=(lambda: os.nice(nice)) if nice else None, check=False)
            if result.returncode != 0:
                raise RuntimeError(f"training {name} failed (exit {result.returncode}): {' '.join(cmd[1:])}")
        folders[name] = out
    return folders


# --- The arena ---------------------------------------------------------------------------------


def pairing_index(a: str, b: str) -> int:
    """A pairing's index from its two specs alone, so adding an agent leaves every other pairing's games as they were."""
    return int.from_bytes(hashlib.sha256(json.dumps([a, b]).encode()).digest()[:4], "big") >> 1


def pairings(family: Family) -> list[tuple[str, str]]:
    """Anchors round robin; every chosen checkpoint and fixed agent against each anchor; the finals among themselves."""
    anchors = [f.spec for f in family.fixed if f.anchor]
    others = [f.spec for f in family.fixed if not f.anchor]
    finals = [pts[-1].spec for pts in family.points.values()] + others
    pairs = [(a, b) for i, a in enumerate(anchors) for b in anchors[i + 1 :]]
    pairs += [(p.spec, a) for pts in family.points.values() for p in pts for a in anchors]
    pairs += [(s, a) for s in others for a in anchors]
    pairs += [(a, b) for i, a in enumerate(finals) for b in finals[i + 1 :]]
    seen, unique = set(), []
    for a, b in pairs:
        if a != b and frozenset((a, b)) not in seen:
            seen.add(frozenset((a, b)))
            unique.append((a, b))
    return unique


def tasks_for(game_name: str, pairs: list[tuple[str, str]], n_games: int, seed: int, openings: str) -> list[Task]:
    """Every game of every pairing, in colour-swapped pairs (`n_games` per pairing)."""
    if n_games < 2:
        raise ValueError(f"--games must be >= 2 (colour-swapped pairs), got {n_games}")
    spec = GameSpec.parse(game_name)  # a registered name (--game's choices)
    game = spec.make()
    mode, k = parse_openings(openings)
    return [
        make_task(game, spec, pairing_index(a, b), i, a, b, seed, mode, k, None)
        for a, b in pairs
        for i in range(n_games)
    ]


def identities(game_name: str, specs: list[str]) -> dict[str, str]:
    """{spec: arena identity}; building each agent once stops a bad spec or checkpoint before any game."""
    game = games.make(game_name)
    out = {}
    for spec in specs:
        agent = make_agent(spec, game, seed=0)
        out[spec] = agent.identity
        agent.close()
    return out


def play_and_rate(family: Family, db: Path, n_games: int, seed: int, openings: str, workers: int) -> None:
    """Play the games the database lacks, fit one rating table, and put each agent's Elo on it."""
    everyone = [p for pts in family.points.values() for p in pts] + family.fixed
    ident = identities(family.game, [x.spec for x in everyone])
    pairs = pairings(family)
    tasks = tasks_for(family.game, pairs, n_games, seed, openings)
    key = run_key("families", family.game, seed, openings)
    db.parent.mkdir(parents=True, exist_ok=True)
    with Store(db) as store:
        todo = len(tasks) - len(store.done(key) & {(t.pairing, t.game_index) for t in tasks})
        print(f"{family.game}: {len(pairs)} pairings x {n_games} games, {todo} to play -> {db}", flush=True)
        every = max(200, todo // 10)
        for n, _ in enumerate(play_scheduled(store, key, tasks, workers), 1):
            if n % every == 0:
                print(f"  {n}/{todo} games", flush=True)
        wanted = {(t.pairing, t.game_index) for t in tasks}  # this schedule's games, not others kept in the file
        scheduled = [g for g in store.games(run=key) if (g.pairing, g.game_index) in wanted]
        table = ratings.fit(store, family.game, anchor=ident[family.fixed[0].spec], games=scheduled)
    by_identity = {r.agent: r for r in table.ratings}
    for x in everyone:
        x.identity = ident[x.spec]
        r = by_identity.get(x.identity)
        if r is not None:
            x.elo, x.ci95, x.arena_games = r.elo, r.ci95, r.games


# --- Output ------------------------------------------------------------------------------------


def hours(cpu_s: float | None, wall_s: float | None = None) -> str:
    """CPU seconds as CPU-hours for the table; the wall-clock hours, marked, when the run recorded no CPU time."""
    if cpu_s is None:
        return "—" if wall_s is None else f"({hours(wall_s)} wall)"
    h = cpu_s / 3600
    return f"{h:.4f}" if h < 0.01 else f"{h:.3f}" if h < 1 else f"{h:.2f}"


def markdown(family: Family) -> str:
    """The comparison table (each learner's final and best-rated checkpoint, the fixed agents), then every point."""
    lines = [
        "| agent | Elo | ± 95 % | games of training | CPU-hours | arena games |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    rows: list[tuple[float, str]] = []
    for name, pts in family.points.items():
        best = max(pts, key=lambda p: (p.elo, -p.step))
        chosen = [pts[-1]] + ([best] if best is not pts[-1] else [])
        for p, what in zip(chosen, ("final", "best"), strict=False):
            label = f"{name} ({what}, {LEARNERS[name].step} {p.step:,})"
            cells = f"{p.elo:.0f} | {p.ci95:.0f} | {p.games:,} | {hours(p.cpu_s, p.wall_s)} | {p.arena_games}"
            rows.append((p.elo, f"| {label} | {cells} |"))
    for f in family.fixed:
        budget = f"{f.games:,}" if f.games is not None else "—"
        label = f"`{f.spec}`" + (" (anchor)" if f.anchor else f" ({f.label})" if f.label != f.spec else "")
        rows.append(
            (f.elo, f"| {label} | {f.elo:.0f} | {f.ci95:.0f} | {budget} | {hours(f.cpu_s)} | {f.arena_games} |")
        )
    lines += [text for _, text in sorted(rows, key=lambda r: -r[0] if not math.isnan(r[0]) else math.inf)]
    lines += ["", "Every rated checkpoint:", "", "| learner | step | games of training | CPU-hours | Elo | ± 95 % |"]
    lines.append("|---|---:|---:|---:|---:|---:|")
    for name, pts in family.points.items():
        for p in pts:
            lines.append(
                f"| {name} | {p.step:,} | {p.games:,} | {hours(p.cpu_s, p.wall_s)} | {p.elo:.0f} | {p.ci95:.0f} |"
            )
    return "\n".join(lines) + "\n"


def plot(family: Family, path: Path, title: str) -> Path:
    """Elo (± 95 %) against training CPU-hours (log scale): a line per learner, a point per fixed agent with a
    budget, a horizontal line per anchor (and per fixed agent without one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 5.5))
    colours = [plt.get_cmap("tab10")(i) for i in range(10)] + [plt.get_cmap("Dark2")(i) for i in range(8)]
    markers = "os^vD<>phx*+"
    k = 0
    for name, pts in family.points.items():
        recorded = all(p.cpu_s is not None for p in pts)
        xs = [max((p.cpu_s if recorded else (p.wall_s or 0.0)) / 3600, 1e-5) for p in pts]
        ys, cis = [p.elo for p in pts], [p.ci95 for p in pts]
        label = name if recorded else f"{name} (wall-clock hours: its run did not record cpu_s)"
        c = colours[k % len(colours)]
        ax.plot(xs, ys, marker=markers[k % len(markers)], markersize=4, color=c, label=label)
        ax.fill_between(xs, [y - e for y, e in zip(ys, cis, strict=True)], [y + e for y, e in zip(ys, cis, strict=True)],
                        alpha=0.12, color=c)  # fmt: skip
        k += 1
    for f in family.fixed:
        c = colours[k % len(colours)]
        k += 1
        if f.anchor or f.cpu_s is None:
            label = f.spec if f.anchor else f"{f.label} (training CPU not recorded)"
            ax.axhline(f.elo, linestyle="--", color=c, label=label)
        else:
            ax.errorbar([f.cpu_s / 3600], [f.elo], yerr=[f.ci95], fmt="*", markersize=10, color=c, label=f.label)
    ax.set_xscale("log")
    wall = any(p.cpu_s is None for pts in family.points.values() for p in pts)
    ax.set_xlabel("training CPU-hours (log scale)" + ("; wall-clock hours where the legend says so" if wall else ""))
    ax.set_ylabel("Elo (one arena database, random = 0)")
    ax.set_title(title)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_target(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


# --- CLI ---------------------------------------------------------------------------------------


def parse_pairs(values: list[str], what: str) -> list[tuple[str, str]]:
    """['NAME=VALUE', ...] -> [(NAME, VALUE)]; ValueError naming the bad one."""
    out = []
    for text in values:
        name, eq, value = text.partition("=")
        if not eq or not name or not value:
            raise ValueError(f"{what} takes NAME=VALUE, got {text!r}")
        out.append((name.strip(), value.strip()))
    return out


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench families`."""
    p = sub.add_parser("families", help="every learner family on one game: one arena, Elo vs training CPU time")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's flags."""
    p.add_argument("--game", required=True, choices=games.names())
    p.add_argument("--run", action="append", default=[], metavar="LEARNER=DIR",
                   help=f"a run folder to rate; LEARNER is one of {', '.join(LEARNERS)} (repeatable)")  # fmt: skip
    p.add_argument("--train", default=None, metavar="LEARNERS",
                   help="train these learners (comma-separated, or 'all' with a committed config) into --runs first")  # fmt: skip
    p.add_argument("--runs", default=None, help="where --train puts its run folders (default runs/families-GAME)")
    p.add_argument("--nice", type=int, default=10, help="niceness of --train's training processes (default 10)")
    p.add_argument("--agent", action="append", default=[], metavar="LABEL=SPEC",
                   help="a fixed agent to rate beside them, e.g. az-checkers=az:models/az-checkers.pt,sims=64")  # fmt: skip
    p.add_argument("--budget", action="append", default=[], metavar="LABEL=GAMES[:CPU_HOURS]",
                   help="a fixed agent's training budget for the table, when known")  # fmt: skip
    p.add_argument("--anchors", nargs="+", default=None, help="the fixed anchors, random first (default per game)")
    p.add_argument("--points", type=int, default=6, help="checkpoints rated per learner (default 6)")
    p.add_argument("--games", type=int, default=40, help="games per pairing, colour-swapped pairs (default 40)")
    p.add_argument("--az-sims", type=int, default=0, help="simulations of the az: checkpoints (default 0: the network)")
    p.add_argument("--openings", default="auto", help="auto (the game's book), none, or random:K (default auto)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=1, help="arena worker processes (default 1)")
    p.add_argument("--db", default=None, help="the game's arena database (default runs/families-GAME.sqlite)")
    p.add_argument("--table", default=None, help="write the Markdown table here too")
    p.add_argument("--plot", default=None, help="the PNG (default docs/img/families-GAME.png)")


def run(args: argparse.Namespace) -> int:
    """Collect (or train) the runs, play the one arena, print the table, draw the plot."""
    game = args.game
    if args.points < 2:
        raise ValueError(f"--points must be >= 2 (the first and the last checkpoint), got {args.points}")
    if args.az_sims < 0:
        raise ValueError(f"--az-sims must be >= 0, got {args.az_sims}")
    runs = dict(parse_pairs(args.run, "--run"))
    unknown = [n for n in runs if n not in LEARNERS]
    if unknown:
        raise ValueError(f"--run: unknown learner {unknown[0]!r}; known: {', '.join(LEARNERS)}")
    if args.train:
        names = args.train.split(",") if args.train != "all" else [
            n for n in LEARNERS if Path(f"configs/{n}-{game}.toml").is_file()
        ]  # fmt: skip
        bad = [n for n in names if n not in LEARNERS]
        if bad:
            raise ValueError(f"--train: unknown learner {bad[0]!r}; known: {', '.join(LEARNERS)} or all")
        runs.update(train_missing(names, game, Path(args.runs or f"runs/families-{game}"), args.nice))
    budgets = {}
    for label, text in parse_pairs(args.budget, "--budget"):
        n, _, cpu = text.partition(":")
        try:
            budgets[label] = (int(n.replace(",", "")), float(cpu) * 3600 if cpu else None)
        except ValueError:
            raise ValueError(f"--budget takes LABEL=GAMES[:CPU_HOURS], got {label}={text}") from None
    fixed_specs = parse_pairs(args.agent, "--agent")
    unknown_budgets = set(budgets) - {label for label, _ in fixed_specs}
    if unknown_budgets:
        raise ValueError(f"--budget {sorted(unknown_budgets)[0]}: no --agent has that label")
    anchors = args.anchors or ANCHORS.get(game)
    if not anchors:
        raise ValueError(f"no default anchors for {game}; give --anchors")
    family = Family(game)
    for name, path in runs.items():
        family.points[name] = spread(read_points(name, Path(path), args.az_sims), args.points)
    family.fixed = [Fixed(a, a, True) for a in anchors]
    for label, spec in fixed_specs:
        n, cpu = budgets.get(label, (None, None))
        family.fixed.append(Fixed(label, spec, False, n, cpu))
    if not family.points and len(family.fixed) < 2:
        raise ValueError("nothing to rate: give --run LEARNER=DIR, --train or --agent")
    db = Path(args.db or f"runs/families-{game}.sqlite")
    play_and_rate(family, db, args.games, args.seed, args.openings, args.workers)
    text = markdown(family)
    print(text)
    if args.table:
        atomic_write(args.table, text)
    title = f"{game}: Elo against training CPU time ({args.games} games per pairing, seed {args.seed})"
    png = plot(family, Path(args.plot or f"docs/img/families-{game}.png"), title)
    print(f"plot: {png}")
    return 0
