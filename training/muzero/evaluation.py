"""Exact evaluation of a muzero checkpoint on a small solvable game: how often it plays a minimax-optimal move.

`python -m training.muzero.evaluation CHECKPOINT [--sims N]`: over every reachable non-terminal position
(tic-tac-toe: 4,520), the fraction where the bare prior's argmax, and the agent searching N simulations,
play a minimax-optimal move (`training.deeprl.optimal_fraction`, the oracle AlphaZero's check uses).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np
import torch

import games
from games import State
from training import checkpoints
from training.deeprl import optimal_fraction
from training.muzero.agent import MuZeroAgent, load_model
from training.muzero.net import MuZeroNet
from training.muzero.search import SearchParams
from training.muzero.selfplay import legal_mask


def prior_actions(net: MuZeroNet, states: Sequence[State]) -> list[int]:
    """The masked argmax of the prior f(h(o)) for each state, in one batch (the bare network's move)."""
    obs = np.stack([s.observation(s.current_player).reshape(-1) for s in states]).astype(np.float32)
    mask = np.stack([legal_mask(s, net.num_actions) for s in states])
    with torch.inference_mode():
        logits, _ = net.predict(net.initial(torch.from_numpy(obs)))
    return logits.masked_fill(~torch.from_numpy(mask), -torch.inf).argmax(-1).tolist()


def main(argv: Sequence[str] | None = None) -> int:
    """Print the prior's and the searching agent's minimax-optimal fractions."""
    p = argparse.ArgumentParser(description="How often a muzero checkpoint plays a minimax-optimal move.")
    p.add_argument("checkpoint", help="a muzero checkpoint (best.pt, checkpoints/iter-NNNN.pt)")
    p.add_argument("--sims", type=int, default=None, help="simulations of the searching agent (default: the run's)")
    args = p.parse_args(argv)
    saved = checkpoints.load(args.checkpoint, kind="muzero")
    game = games.make(saved["game"], **(saved.get("game_options") or {}))
    net, ckpt = load_model(args.checkpoint, game)
    frac, n = optimal_fraction(game, lambda states: prior_actions(net, states))
    print(f"{args.checkpoint}: prior argmax minimax-optimal in {100 * frac:.2f} % of {n} positions")
    m = ckpt["config"]["mcts"]
    sims = args.sims if args.sims is not None else (ckpt["config"]["eval"]["sims"] or m["sims"])
    agent = MuZeroAgent(game, net, SearchParams(sims, m["c1"], m["c2"], m["dirichlet_alpha"], 0.0))
    frac, n = optimal_fraction(game, lambda states: [agent.act(s) for s in states])
    print(f"{args.checkpoint}: with {sims} simulations minimax-optimal in {100 * frac:.2f} % of {n} positions")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
