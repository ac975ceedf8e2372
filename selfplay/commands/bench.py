"""`selfplay bench NAME`: throughput and strength benchmarks (the same code as benchmarks/)."""

from __future__ import annotations

import argparse
import importlib

# One line per benchmark module; each has `register(subparsers)` like the CLI commands.
BENCHMARKS = (
    "selfplay.bench.engines",
    "selfplay.bench.mcts",
    "selfplay.bench.arena",
    "selfplay.bench.checkers",
    "selfplay.bench.backgammon",
    "selfplay.bench.families",
)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench` and its benchmarks."""
    p = sub.add_parser("bench", help="run a benchmark (engines, ...)")
    bench_sub = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    bench_sub.required = True
    for module_name in BENCHMARKS:
        importlib.import_module(module_name).register(bench_sub)
