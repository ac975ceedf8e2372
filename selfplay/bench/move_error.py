"""`selfplay bench move-error`: move quality of backgammon agents judged by gnubg, equity lost per decision on one
fixed position set (needs gnubg installed).

    selfplay bench move-error --db runs/accept-gnubg.sqlite --positions 400 --cache runs/judged.json \\
        --agents td:builtin,ply=0 td:builtin

A match of 2,000 games measures a win rate to ±1.1 points; ranking the plays of a few hundred positions
by a stronger judge tells two settings of one network apart with far fewer CPU seconds, because both
are scored on the same positions (a paired difference). Positions: turn starts with at least two
distinct plays, replayed from the games of an arena database (the match the agent is to win) and
drawn with --seed. Judge: gnubg at --judge-ply, cubeless money play with gammons, gnubg's way of
filtering: every play at 0-ply (its hint), the best --judge-top within 0.16 of the best re-valued at
the judge's ply, and every play an agent chooses valued too (cached in --cache, so each later run
reuses the judged plays). An agent's loss on a position is the judge's best minus its play's value
(points per game, ≥ 0; the best over the plays judged at the judge's ply).

Prints per agent the mean loss in millipoints per move with its standard error, the share of moves
with a loss ≥ 0.04 / 0.08 / 0.16 (gnubg's doubtful / bad / very bad), CPU seconds per move, the mean
loss on contact positions, on the backgames among them and on races (`games.backgammon.features.position_kind`),
and each agent's paired difference from the first. Standard errors are cluster-robust: the positions of one
game (and of the two games of a colour-swapped pair, which share their dice) are not independent samples, so the
error is taken over the pairs' sums (`selfplay.arena.stats.clustered_mean`).
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sqlite3
import statistics
import time
from pathlib import Path

import games
from games.backgammon import BackgammonState
from games.backgammon.features import position_kind
from games.base import CHANCE
from selfplay.agents import make_agent
from selfplay.analysis.records import stored_games
from selfplay.arena.stats import clustered_mean
from selfplay.baselines.gnubg import (
    Gnubg,
    GnubgAgent,
    GnubgError,
    eval_context,
    game_over,
    game_points,
    gnubg_board,
)
from training.run import atomic_write


def sample_states(db: Path, n: int, seed: int) -> tuple[list[BackgammonState], list[object]]:
    """`n` turn starts (≥ 2 distinct plays) drawn with `seed` from the database's games, replayed once, and each
    one's cluster: its colour-swapped pair of games (they share the dice), else its game."""
    found, clusters = [], []
    for g, states in stored_games(db, games.make("backgammon")):  # by game id, then step
        cluster = (g.run, g.pairing, g.pair) if g.pair is not None else g.id
        for s in states:
            if s.current_player != CHANCE and not s.is_terminal() and whole_roll_to_play(s) and len(s.plays()) >= 2:
                found.append(s)
                clusters.append(cluster)
    drawn = sorted(random.Random(seed).sample(range(len(found)), min(n, len(found))))
    return [found[i] for i in drawn], [clusters[i] for i in drawn]  # type: ignore[misc]


def whole_roll_to_play(state: BackgammonState) -> bool:
    """Whether the mover has the whole roll still to play (gnubg's hint needs a roll, not a half-played one)."""
    dice = state.dice
    return len(dice) == 4 or (len(dice) == 2 and dice[0] != dice[1])


class Judge:
    """gnubg's values of plays, cached by (position key, play index): 0-ply for all, `ply` for the contenders."""

    def __init__(self, gnubg: Gnubg, ply: int, top: int, cache: Path | None):
        self.gnubg, self.ply, self.top, self.cache = gnubg, ply, top, cache
        self.values: dict[str, dict[str, float]] = {}
        if cache and cache.exists():
            self.values = json.loads(cache.read_text())

    def key(self, state: BackgammonState) -> str:
        return f"{state.position_id()}:{state.dice[0]}{state.dice[-1]}:{self.ply}"

    def value(self, state: BackgammonState, indices: list[int]) -> dict[int, float]:
        """The judge's value (mover's view) of the plays `indices` at `state`, asking gnubg for the missing ones."""
        got = self.values.setdefault(self.key(state), {})
        plays = state.plays()
        missing = [i for i in indices if str(i) not in got]
        boards, where = [], []
        for i in missing:
            after = plays[i].afterstate
            if game_over(after):
                got[str(i)] = game_points(after, state.current_player)
            else:
                boards.append(gnubg_board(after))
                where.append(i)
        if boards:
            for i, e in zip(where, self.gnubg.equities(boards, eval_context(ply=self.ply)), strict=True):
                got[str(i)] = -float(e)
        return {i: got[str(i)] for i in indices}

    def prepare(self, state: BackgammonState) -> None:
        """Value the 0-ply best `top` plays within 0.16 at the judge's ply (once per position)."""
        got = self.values.setdefault(self.key(state), {})
        if "_prepared" in got:
            return
        eq0 = [value for _, value in GnubgAgent(ply=0, gnubg=self.gnubg).play_equities([state])[0]]
        best = max(eq0)
        order = sorted(range(len(eq0)), key=lambda i: -eq0[i])
        self.value(state, [i for i in order if eq0[i] >= best - 0.16][: self.top])
        got["_prepared"] = 1.0

    def best(self, state: BackgammonState) -> float:
        """The best judged value at `state`."""
        return max(v for k, v in self.values[self.key(state)].items() if not k.startswith("_"))

    def save(self) -> None:
        if self.cache:
            atomic_write(self.cache, json.dumps(self.values))


def play_index(state: BackgammonState, actions: tuple[int, ...]) -> int:
    """The index in `state.plays()` of the play made by `actions`."""
    for i, t in enumerate(state.plays()):
        if tuple(t.actions) == tuple(actions):
            return i
    raise ValueError(f"play {actions} is not one of the {len(state.plays())} distinct plays")


def load_plays(path: Path | None) -> dict[str, dict[str, float]]:
    """The plays cache: {agent identity: {position key: play index, "_cpu": CPU s, "_moves": moves timed}}."""
    if path is None or not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(
            f"--plays-cache {path}: not a plays cache written by selfplay bench move-error ({e})"
        ) from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValueError(
            f"--plays-cache {path}: not a plays cache written by selfplay bench move-error (expected agent -> plays)"
        )
    return data


def agent_plays(agent: object, states: list[BackgammonState], known: dict[str, float]) -> tuple[list[int], float]:
    """(the agent's play index at each state, its CPU s per move), choosing only where `known` lacks the position."""
    picks = []
    t = time.process_time()
    fresh = 0
    for s in states:
        key = f"{s.position_id()}:{s.dice[0]}{s.dice[-1]}"
        if key not in known:
            known[key] = play_index(s, tuple(agent.choose_turn(s)))  # type: ignore[attr-defined]
            fresh += 1
        picks.append(int(known[key]))
    known["_cpu"] = known.get("_cpu", 0.0) + time.process_time() - t
    known["_moves"] = known.get("_moves", 0) + fresh
    return picks, known["_cpu"] / max(known["_moves"], 1)


def plot_curve(losses: dict[str, list[float]], clusters: list[object], out: Path) -> None:
    """Mean loss (± 1 se) against the checkpoint's games, one line per run folder (td:RUN/checkpoints/iter-N.pt)."""
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    runs: dict[str, list[tuple[int, float, float]]] = {}
    for spec, ls in losses.items():
        path = Path(spec.split(":", 1)[1].split(",")[0])
        if path.parent.name != "checkpoints" or not path.stem.startswith("iter-"):
            continue
        name = path.parent.parent.name + (" " + spec.split(",", 1)[1] if "," in spec else "")
        mean, se = clustered_mean(ls, clusters)
        runs.setdefault(name, []).append((int(path.stem[5:]), 1000 * mean, 1000 * se))
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, pts in sorted(runs.items()):
        pts.sort()
        ax.errorbar([g for g, _, _ in pts], [m for _, m, _ in pts], yerr=[e for _, _, e in pts], marker="o", capsize=3,
                    label=name)  # fmt: skip
    ax.set_xlabel("self-play games")
    ax.set_ylabel("equity lost per move (millipoints, gnubg judge)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"plot: {out}")


def _mean(xs: list[float]) -> float:
    return statistics.mean(xs) if xs else math.nan


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench move-error`."""
    p = sub.add_parser("move-error", help="backgammon agents' equity lost per move, judged by gnubg (needs gnubg)")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The benchmark's flags."""
    p.add_argument("--db", type=Path, required=True, help="an arena database of backgammon games")
    p.add_argument("--positions", type=int, default=400, help="positions drawn from its games (default 400)")
    p.add_argument("--seed", type=int, default=0, help="seed of the draw and of the agents (default 0)")
    p.add_argument("--judge-ply", type=int, default=2, help="gnubg's ply as the judge (default 2)")
    p.add_argument("--judge-top", type=int, default=5, help="plays re-valued at the judge's ply (of those within 0.16)")
    p.add_argument("--cache", type=Path, default=None, help="JSON file of judged plays, reused across runs")
    p.add_argument("--agents", nargs="+", required=True, metavar="SPEC", help="agent specs; the first is the reference")
    p.add_argument(
        "--plays-cache",
        type=Path,
        default=None,
        help="JSON file of each agent's plays by its identity (spec + network hash), reused across runs;"
        " delete it when the search code changes",
    )
    p.add_argument(
        "--plot", type=Path, default=None, help="PNG: mean loss against games played, one line per run folder"
    )


def run(args: argparse.Namespace) -> int:
    """Judge the positions, score each agent, print the table."""
    if not args.db.is_file():
        raise ValueError(f"--db {args.db}: no such file (give an arena database of backgammon games)")
    from training.threads import torch_threads  # here, not at the top: `selfplay bench` starts without torch

    torch_threads(1)
    game = games.make("backgammon")
    try:
        states, clusters = sample_states(args.db, args.positions, args.seed)
        gnubg = Gnubg(timeout=600.0)
    except (sqlite3.Error, ValueError, GnubgError) as e:
        raise ValueError(f"{args.db}: {e}") from None
    judge = Judge(gnubg, args.judge_ply, args.judge_top, args.cache)
    known_plays = load_plays(args.plays_cache)
    t0 = time.perf_counter()
    for s in states:
        judge.prepare(s)
    judge.save()
    print(
        f"{len(states)} positions from {len(set(clusters))} games or colour-swapped pairs, judged by gnubg"
        f" {args.judge_ply}-ply ({time.perf_counter() - t0:.0f} s new)"
    )
    losses: dict[str, list[float]] = {}
    cpu: dict[str, float] = {}
    for spec in args.agents:
        agent = make_agent(spec, game, seed=args.seed)
        picks, cpu[spec] = agent_plays(agent, states, known_plays.setdefault(agent.identity, {}))
        if args.plays_cache:
            atomic_write(args.plays_cache, json.dumps(known_plays))
        losses[spec] = [judge.best(s) - judge.value(s, [i])[i] for s, i in zip(states, picks, strict=True)]
        judge.save()
    gnubg.close()
    kinds = [position_kind(s.boards) for s in states]
    print(
        f"{kinds.count('race')} of the {len(states)} positions are races (no contact), {kinds.count('backgame')} backgames"
    )
    first = args.agents[0]
    print(
        f"{'agent':50s} {'mEq/move':>9s} {'±se':>6s} {'≥.04':>6s} {'≥.08':>6s} {'≥.16':>6s} {'CPU s/move':>10s} {'contact':>7s} {'backgame':>8s} {'race':>5s}  vs first"
    )
    for spec, ls in losses.items():
        n = len(ls)
        mean, se = clustered_mean(ls, clusters)
        share = [sum(x >= th - 1e-9 for x in ls) / n for th in (0.04, 0.08, 0.16)]
        dmean, dse = clustered_mean([a - b for a, b in zip(ls, losses[first], strict=True)], clusters)
        diff = "" if spec == first else f"{1000 * dmean:+.1f} ± {1000 * dse:.1f}"
        print(
            f"{spec:50s} {1000 * mean:9.1f} {1000 * se:6.1f} "
            + " ".join(f"{100 * x:5.1f}%" for x in share)
            + f" {cpu[spec]:10.3f} {1000 * _mean([x for x, k in zip(ls, kinds, strict=True) if k != 'race']):7.1f}"
            + f" {1000 * _mean([x for x, k in zip(ls, kinds, strict=True) if k == 'backgame']):8.1f}"
            + f" {1000 * _mean([x for x, k in zip(ls, kinds, strict=True) if k == 'race']):5.1f}  {diff}"
        )
    if args.plot:
        plot_curve(losses, clusters, args.plot)
    return 0
