"""The `ppo:PATH` and `reinforce:PATH` agents: the greedy player of a policy checkpoint (its most probable legal move)."""

from __future__ import annotations

import random
from pathlib import Path

import torch

from games import Game, State
from games.agent import Agent, Evaluation, check_options, cubeless_only
from training import checkpoints
from training.deeprl import encode, masked_argmax
from training.pg.net import ActorCritic, make_net
from training.threads import torch_threads


def load_net(path: str | Path, game: Game, kind: str) -> ActorCritic:
    """The policy and baseline (eval mode) of a `kind` checkpoint ("ppo" or "reinforce") for `game`."""
    ckpt = checkpoints.load(path, kind=kind, game=game.name)
    net = make_net(game, [int(h) for h in ckpt["config"]["hidden"]])
    checkpoints.load_weights(net, ckpt["model"], path)
    return net.eval()


class PolicyAgent(Agent):
    """Plays the legal action of highest probability (lowest id on ties); deterministic."""

    kind = "ppo"

    def __init__(self, game: Game, net: ActorCritic, seed: int | None = None):
        torch_threads(1)  # one position at a time: more threads only add contention
        self.game, self.net = game, net
        self.rng = random.Random(seed)

    @classmethod
    def unsupported(cls, game: Game) -> str | None:
        """Refuses games with the doubling cube: the network has no cube model (see games.agent.cubeless_only)."""
        return super().unsupported(game) or cubeless_only(game)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> PolicyAgent:
        """`KIND:PATH` (no options)."""
        check_options(cls.kind, arg, options, {}, needs_arg=True)
        agent = cls(game, load_net(arg, game, cls.kind), seed)  # type: ignore[arg-type]
        agent.checkpoint_path = Path(arg)  # type: ignore[arg-type]
        return agent

    def _logits(self, state: State) -> tuple[torch.Tensor, torch.Tensor, float]:
        obs, mask = encode([state])
        with torch.inference_mode():
            t_obs, t_mask = torch.from_numpy(obs), torch.from_numpy(mask)
            return self.net.logits(t_obs, t_mask), t_mask, float(self.net.value(t_obs)[0])

    def act(self, state: State) -> int:
        """The most probable legal action."""
        logits, mask, _ = self._logits(state)
        return int(masked_argmax(logits, mask)[0])

    def policy(self, state: State) -> dict[int, float]:
        """The network's distribution over the legal actions (it plays the most probable one)."""
        logits, _, _ = self._logits(state)
        p = torch.softmax(logits[0], dim=-1)
        return {a: float(p[a]) for a in state.legal_actions()}

    def evaluate(self, state: State) -> Evaluation:
        """The baseline's value (payoff units, mover's view) and the legal actions ranked by probability."""
        logits, _, value = self._logits(state)
        p = torch.softmax(logits[0], dim=-1)
        top = tuple(sorted(((a, float(p[a])) for a in state.legal_actions()), key=lambda kv: (-kv[1], kv[0])))
        return Evaluation(value * self.game.max_payoff, top, unit="prior")


class PPOAgent(PolicyAgent):
    """`ppo:PATH`."""

    kind = "ppo"


class ReinforceAgent(PolicyAgent):
    """`reinforce:PATH`."""

    kind = "reinforce"
