"""`selfplay train NAME`: the learners (alphazero, td, tabular, dqn, reinforce, ppo, muzero)."""

from __future__ import annotations

import argparse
import importlib

from selfplay.registry import TRAINERS  # one line per trainer module (selfplay/registry.py)
from training.config import PRECEDENCE

DESCRIPTION = f"""Train a learner into a run folder (--out).

Every learner resolves its config the same way, later layers winning:
    {PRECEDENCE}
--set takes dotted keys for config sections (alphazero: --set mcts.sims=64) and TOML values
(--set 'eval_opponents=["minimax", "random"]'; bare words are strings). Each config field
at the top level also has its own flag (--games 2000, --eval-every 1000, --iterations 5).
A new run refuses a folder that already holds one; --resume refuses a folder with none."""


def register(sub: argparse._SubParsersAction) -> None:
    """Add `train` and its trainers."""
    p = sub.add_parser(
        "train",
        help="train a learner (alphazero, td, tabular, dqn, reinforce, ppo, muzero)",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    train_sub = p.add_subparsers(dest="trainer", metavar="TRAINER")
    train_sub.required = True
    for module_name in TRAINERS:
        importlib.import_module(module_name).register(train_sub)
