"""Does bfloat16 inference change AlphaZero's searches? Same positions, same seeds, fp32 against bf16.

    .venv/bin/python benchmarks/alphazero_precision.py --checkpoint models/az-checkers.pt --positions 256 --sims 96

Positions: random playouts of 4-60 moves from the start (seeded). Each is searched with PUCT
(no root noise) through `InferenceNet` at fp32 and at bf16, all positions in one `search_batch`
so the network sees batches like self-play's. Printed: how often the searched move is the same,
the mean total-variation distance of the visit distributions, the mean root-value difference, and
as a yardstick the same figures for fp32 against fp32 with the batch order reversed (the rounding
noise every CPU batch already has).
"""

from __future__ import annotations

import argparse

import numpy as np
from alphazero_inference import random_positions  # this folder's sibling (benchmarks run as scripts)

import games
from mcts import MCTSConfig, search_batch
from training.alphazero.agent import load_network
from training.alphazero.config import AlphaZeroConfig
from training.alphazero.net import NetEvaluator
from training.threads import torch_threads


def compare(a: list, b: list) -> str:
    """Same most-visited move (ties to the first), mean visit total variation, mean |value difference|."""
    same = np.mean([np.argmax(x.visit_counts()) == np.argmax(y.visit_counts()) for x, y in zip(a, b, strict=True)])
    tv = np.mean(
        [
            0.5 * np.abs(x.visit_counts() / x.visit_counts().sum() - y.visit_counts() / y.visit_counts().sum()).sum()
            for x, y in zip(a, b, strict=True)
        ]
    )
    dv = np.mean([abs(x.value - y.value) for x, y in zip(a, b, strict=True)])
    return f"same move {100 * same:.1f} %, visit total variation {tv:.4f}, |root value difference| {dv:.4f}"


def main() -> None:
    """Print the two comparisons."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", required=True, help="an alphazero checkpoint")
    p.add_argument("--game", default="checkers", help="its game (default checkers)")
    p.add_argument("--positions", type=int, default=256)
    p.add_argument("--sims", type=int, default=96)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch_threads(1)
    game = games.make(args.game)
    net, ckpt = load_network(args.checkpoint, game)
    cfg = AlphaZeroConfig.from_dict(ckpt["config"])
    states = random_positions(game, args.positions, args.seed, moves=(4, 60), choices=2)
    config = MCTSConfig(num_simulations=args.sims, selection="puct", c_puct=cfg.mcts.c_puct, dirichlet_epsilon=0.0)
    seeds = list(range(len(states)))
    fp32 = search_batch(states, NetEvaluator(net, precision="fp32"), config, seeds=seeds)
    bf16 = search_batch(states, NetEvaluator(net, precision="bf16"), config, seeds=seeds)
    again = search_batch(states[::-1], NetEvaluator(net, precision="fp32"), config, seeds=seeds[::-1])[::-1]
    print(f"{len(states)} positions, {args.sims} simulations: fp32 vs bf16: {compare(fp32, bf16)}")
    print(f"yardstick, fp32 vs fp32 in reversed batches: {compare(fp32, again)}")


if __name__ == "__main__":
    main()
