"""Exact evaluation of a network: how often its argmax is minimax-optimal over every reachable position.

`minimax_agreement` is reusable for any game small enough for `minimax` (tic-tac-toe: 4,520
non-terminal reachable positions). Arena matches are not played here: the loop hands its
candidates to the `evaluate` callback (training/evaluation.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

import games
from games import Game, State
from mcts.minimax import MinimaxAgent
from training import checkpoints
from training.alphazero.config import NetConfig
from training.alphazero.net import NetEvaluator, PolicyValueNet, encode, make_net


def reachable_positions(game: Game) -> list[State]:
    """Every non-terminal decision state reachable from the start (chance nodes expanded), by key."""
    seen: dict[object, State] = {}
    stack = [game.initial_state()]
    out: list[State] = []
    while stack:
        s = stack.pop()
        k = s.key()
        if k in seen:
            continue
        seen[k] = s
        if s.is_terminal():
            continue
        if s.is_chance():
            stack.extend(s.apply(o) for o, _ in s.chance_outcomes())
            continue
        out.append(s)
        stack.extend(s.apply(a) for a in s.legal_actions())
    return out


@dataclass
class Agreement:
    """How often the network's argmax is a minimax-optimal move."""

    positions: int
    optimal: int
    wrong: list[State] = field(default_factory=list, repr=False)

    @property
    def fraction(self) -> float:
        """optimal / positions."""
        return self.optimal / self.positions if self.positions else 0.0


def minimax_agreement(game: Game, net: PolicyValueNet, device: str = "cpu", batch: int = 1024) -> Agreement:
    """Over every reachable non-terminal position: is the network's argmax (masked) a minimax-optimal move?"""
    oracle = MinimaxAgent(seed=0)
    states = reachable_positions(game)
    evaluator = NetEvaluator(net, device)
    optimal = 0
    wrong = []
    for start in range(0, len(states), batch):
        chunk = states[start : start + batch]
        obs, mask = encode(chunk)
        priors, _ = evaluator.infer(obs, mask)  # [N, A]
        for s, p in zip(chunk, priors, strict=True):
            if int(np.argmax(p)) in oracle.best_actions(s):
                optimal += 1
            else:
                wrong.append(s)
    return Agreement(len(states), optimal, wrong)


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m training.alphazero.evaluation CHECKPOINT`: the minimax agreement of a network's argmax."""
    import argparse

    p = argparse.ArgumentParser(description="How often a network's argmax is a minimax-optimal move.")
    p.add_argument("checkpoint", help="an alphazero checkpoint (best.pt, models/...)")
    args = p.parse_args(argv)
    ckpt = checkpoints.load(args.checkpoint, kind="alphazero")
    game = games.make(ckpt["game"], **(ckpt.get("game_options") or {}))
    net = make_net(game, NetConfig(**ckpt["config"]["net"]))
    net.load_state_dict(ckpt["model"])
    a = minimax_agreement(game, net)
    print(
        f"{args.checkpoint}: argmax minimax-optimal in {a.optimal}/{a.positions} positions ({100 * a.fraction:.2f} %)"
    )
    for s in a.wrong[:3]:
        print(
            f"for example, here it plays {s.action_to_string(int(np.argmax(NetEvaluator(net).evaluate([s])[0])))}:\n{s}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
