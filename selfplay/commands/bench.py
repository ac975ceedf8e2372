"""`selfplay bench NAME`: throughput and strength benchmarks, one module each in selfplay/bench/.

The one entry for every benchmark that has a command: engines, mcts, arena, perft, alphabeta,
backgammon, families, move-error. benchmarks/ keeps the one-off measurement scripts (each says
what it measures and its command); tools/ the scripts that write package data and test fixtures.
"""

from __future__ import annotations

import argparse
import importlib

from selfplay.registry import BENCHMARKS  # one line per benchmark module (selfplay/registry.py)


def register(sub: argparse._SubParsersAction) -> None:
    """Add `bench` and its benchmarks."""
    p = sub.add_parser("bench", help="run a benchmark (engines, ...)")
    bench_sub = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    bench_sub.required = True
    for module_name in BENCHMARKS:
        importlib.import_module(module_name).register(bench_sub)
