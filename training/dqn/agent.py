"""The `dqn:PATH` agent: the greedy player of a DQN checkpoint (argmax of the masked Q values)."""

from __future__ import annotations

import random
from pathlib import Path

import torch

from games import Game, State
from games.agent import Agent, Evaluation, check_options, cubeless_only
from training import checkpoints
from training.deeprl import encode, masked_argmax
from training.dqn.net import QNet, make_qnet
from training.threads import torch_threads

KIND = "dqn"


def agent_spec(path: Path) -> str:
    """The arena spec of a checkpoint."""
    return f"dqn:{path.as_posix()}"


def load_qnet(path: str | Path, game: Game) -> QNet:
    """The Q network (eval mode) of a dqn checkpoint for `game`."""
    ckpt = checkpoints.load(path, kind=KIND, game=game.name)
    cfg = ckpt["config"]
    net = make_qnet(game, [int(h) for h in cfg["hidden"]], bool(cfg["dueling"]))
    checkpoints.load_weights(net, ckpt["model"], path)
    return net.eval()


class DQNAgent(Agent):
    """Plays the legal action of highest Q (lowest id on ties); deterministic."""

    kind = "dqn"

    def __init__(self, game: Game, net: QNet, seed: int | None = None):
        torch_threads(1)  # one position at a time: more threads only add contention
        self.game, self.net = game, net
        self.rng = random.Random(seed)

    @classmethod
    def unsupported(cls, game: Game) -> str | None:
        """Refuses games with the doubling cube: the network has no cube model (see games.agent.cubeless_only)."""
        return super().unsupported(game) or cubeless_only(game)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> DQNAgent:
        """`dqn:PATH` (no options)."""
        check_options("dqn", arg, options, {}, needs_arg=True)
        agent = cls(game, load_qnet(arg, game), seed)  # type: ignore[arg-type]
        agent.checkpoint_path = Path(arg)  # type: ignore[arg-type]
        return agent

    def q_values(self, state: State) -> dict[int, float]:
        """Each legal action's Q value (mover's view, in [-1, 1] units)."""
        obs, mask = encode([state])
        with torch.inference_mode():
            q = self.net(torch.from_numpy(obs), torch.from_numpy(mask))[0]
        return {a: float(q[a]) for a in state.legal_actions()}

    def act(self, state: State) -> int:
        """The masked argmax of Q."""
        obs, mask = encode([state])
        with torch.inference_mode():
            t_mask = torch.from_numpy(mask)
            return int(masked_argmax(self.net(torch.from_numpy(obs), t_mask), t_mask)[0])

    def policy(self, state: State) -> dict[int, float]:
        """All probability on the greedy action."""
        return {self.act(state): 1.0}

    def evaluate(self, state: State) -> Evaluation:
        """The greedy action's Q (in payoff units) and the legal actions ranked by Q."""
        q = self.q_values(state)
        top = tuple(sorted(((a, v * self.game.max_payoff) for a, v in q.items()), key=lambda kv: (-kv[1], kv[0])))
        return Evaluation(top[0][1], top, unit="value", q={a: v for a, v in top})
