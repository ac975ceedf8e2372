"""Checkers benchmarks: `selfplay bench perft` (leaves/s) and `selfplay bench alphabeta` (nodes/s).

- perft: counts from the initial position (or `--fen`) with the engine's fast counter
  (`games.perft`, which counts the last ply without building states) and, with `--generic`,
  the interface's generic path (`games.base.generic_perft`, building every State).
- alphabeta: one iterative-deepening search to `--depth` from the initial position (or `--fen`),
  nodes/s including leaves; the TT is cleared before each repeat.
Each figure is the median of `--repeats` timed runs on one core.
"""

from __future__ import annotations

import argparse
import statistics
import time

import games
from games.base import generic_perft
from selfplay.baselines.alphabeta import AlphaBetaAgent, AlphaBetaConfig


def _start(fen: str | None) -> games.State:
    game = games.make("checkers")
    return game.from_fen(fen) if fen else game.initial_state()  # type: ignore[attr-defined]


def perft_times(depth: int, repeats: int, generic: bool, fen: str | None = None) -> tuple[int, list[float]]:
    """(leaf count, seconds per run) of perft(depth)."""
    state = _start(fen)
    count_fn = generic_perft if generic else games.perft
    times, count = [], 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        count = count_fn(state, depth)
        times.append(time.perf_counter() - t0)
    return count, times


def alphabeta_runs(depth: int, repeats: int, fen: str | None = None, seed: int = 0) -> list[dict]:
    """One search per repeat: {"nodes", "seconds", "move", "value"}."""
    state = _start(fen)
    runs = []
    for r in range(repeats):
        agent = AlphaBetaAgent(state.game, AlphaBetaConfig(depth=depth), seed=seed + r)
        result = agent.search(state)
        runs.append(
            {
                "nodes": result["nodes"],
                "seconds": result["seconds"],
                "move": state.action_to_string(result["action"]),
                "value": result["value"],
            }
        )
    return runs


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench perft` and `bench alphabeta`."""
    p = sub.add_parser("perft", help="checkers perft: leaves/s of the fast counter (and the generic path)")
    add_perft_arguments(p)
    p.set_defaults(func=run_perft)
    q = sub.add_parser("alphabeta", help="checkers alpha-beta: nodes/s of one search to a depth")
    add_alphabeta_arguments(q)
    q.set_defaults(func=run_alphabeta)


def add_perft_arguments(p: argparse.ArgumentParser) -> None:
    """Flags of `bench perft`."""
    p.add_argument("--depth", type=int, action="append", help="perft depth (repeatable; default 8)")
    p.add_argument("--generic", action="store_true", help="also time the generic turns() path")
    p.add_argument("--repeats", type=int, default=3, help="timed runs; the median is reported (default 3)")
    p.add_argument("--fen", help="start from this PDN FEN instead of the initial position")


def add_alphabeta_arguments(p: argparse.ArgumentParser) -> None:
    """Flags of `bench alphabeta`."""
    p.add_argument("--depth", type=int, default=6, help="search depth in turns (default 6)")
    p.add_argument("--repeats", type=int, default=3, help="timed runs; the median is reported (default 3)")
    p.add_argument("--fen", help="search this PDN FEN instead of the initial position")
    p.add_argument("--seed", type=int, default=0, help="agent seed of the first run (default 0)")


def run_perft(args: argparse.Namespace) -> int:
    """Print leaves, median seconds and leaves/s per depth (and path)."""
    if args.repeats < 1:
        raise ValueError("--repeats must be >= 1")
    print(
        f"{'path':<8} {'depth':>5} {'leaves':>12} {'seconds':>9} {'leaves/s':>12}   (median of {args.repeats}, one core)"
    )
    for depth in args.depth or [8]:
        for generic in (False, True) if args.generic else (False,):
            count, times = perft_times(depth, args.repeats, generic, args.fen)
            t = statistics.median(times)
            name = "generic" if generic else "fast"
            print(f"{name:<8} {depth:>5} {count:>12,} {t:>9.3f} {count / t:>12,.0f}")
    return 0


def run_alphabeta(args: argparse.Namespace) -> int:
    """Print nodes, median seconds and nodes/s."""
    if args.repeats < 1 or args.depth < 1:
        raise ValueError("--repeats and --depth must be >= 1")
    runs = alphabeta_runs(args.depth, args.repeats, args.fen, args.seed)
    t = statistics.median(r["seconds"] for r in runs)
    rate = statistics.median(r["nodes"] / r["seconds"] for r in runs)
    nodes = statistics.median(r["nodes"] for r in runs)
    print(
        f"alphabeta depth {args.depth}: median {nodes:,.0f} nodes, {t:.3f} s, {rate:,.0f} nodes/s (median of {args.repeats}, one core)"
    )
    print("moves: " + ", ".join(f"{r['move']} ({r['value']:+.3f})" for r in runs))
    return 0
