"""The `muzero:PATH[,sims=N,c=C]` agent: a trained Stochastic MuZero model planning with its learned model.

The root's legal actions come from the real game; everything below it is the model's. `sims=0` plays
the bare prior's most probable legal move. Defaults: sims = the run's eval.sims (else mcts.sims), c = its c1.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from games import Game, State
from games.agent import Agent, AgentSpecError, Evaluation, Number, check_options, cubeless_only
from training import checkpoints
from training.muzero.config import NetConfig
from training.muzero.net import MuZeroNet, NumpyModel, make_net
from training.muzero.search import SearchParams, SearchResult, run_search
from training.muzero.selfplay import legal_mask

KIND = "muzero"
OPTIONS: dict[str, Any] = {"sims": Number(int, low=0), "c": Number(float, above=0)}


def agent_spec(path: Path, sims: int) -> str:
    """The arena spec of a checkpoint."""
    return f"muzero:{path.as_posix()},sims={sims}"


def load_model(path: str | Path, game: Game) -> tuple[MuZeroNet, dict[str, Any]]:
    """(network in eval mode, checkpoint) from a muzero checkpoint for `game`; `net.trained_game` is the game it was
    trained on (its `game_options`), which encodes its observations (checkpoints.trained_game)."""
    ckpt = checkpoints.load(path, kind=KIND, game=game.name)
    trained = checkpoints.trained_game(path, game, ckpt.get("game_options") or game.options)
    net = make_net(trained, NetConfig(**ckpt["config"]["net"]))
    checkpoints.load_weights(net, ckpt["model"], path)
    net.trained_game = trained
    return net.eval(), ckpt


class MuZeroAgent(Agent):
    """A trained model with MCTS over its learned dynamics (`sims` > 0, most visited move) or its prior alone."""

    kind = "muzero"
    option_types = OPTIONS  # defaults come from the checkpoint's run config, so none are declared

    def __init__(self, game: Game, net: MuZeroNet, params: SearchParams, path: str | Path | None = None):
        self.game = game
        self.encoder = getattr(net, "trained_game", game)  # encodes the observations the network was trained on
        self.model = NumpyModel(net)
        self.params = params
        self.checkpoint_path = Path(path) if path is not None else None

    def observe(self, state: State) -> np.ndarray:
        """The mover's observation of `state` as the network was trained to see it, flattened: [O] float32."""
        return self.encoder.observations([state], state.current_player)[0].reshape(-1)

    @classmethod
    def unsupported(cls, game: Game) -> str | None:
        """Refuses games with the doubling cube: the model has no cube decisions."""
        return super().unsupported(game) or cubeless_only(game)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> MuZeroAgent:
        """`muzero:PATH,sims=N,c=C` (sims=0: the prior's argmax; defaults: the run's eval.sims and mcts.c1)."""
        given = check_options(KIND, arg, options, OPTIONS, needs_arg=True)
        try:
            net, ckpt = load_model(arg, game)  # type: ignore[arg-type]
        except checkpoints.CheckpointError as e:
            raise AgentSpecError(f"agent {KIND!r}: {e}") from None
        m, e = ckpt["config"]["mcts"], ckpt["config"]["eval"]
        sims = given.get("sims", e["sims"] or m["sims"])
        params = SearchParams(sims, given.get("c", m["c1"]), m["c2"], m["dirichlet_alpha"], 0.0)
        return cls(game, net, params, arg)

    def _search(self, state: State) -> SearchResult:
        obs = self.observe(state)
        return run_search(self.model, obs, legal_mask(state, self.game.num_actions), self.params)

    def _prior(self, state: State) -> np.ndarray:
        _, policy, _ = self.model.initial(self.observe(state))
        return np.where(legal_mask(state, self.game.num_actions), policy, -1.0)  # [A], -1 off the legal actions

    def act(self, state: State) -> int:
        """The most visited move after a search, or the prior's most probable legal move (sims=0)."""
        if self.params.sims == 0:
            return int(np.argmax(self._prior(state)))
        return self._search(state).best_action()

    def policy(self, state: State) -> dict[int, float]:
        """The root visit shares (the prior over the legal moves for sims=0)."""
        if self.params.sims == 0:
            p = self._prior(state)
            return {a: float(p[a]) for a in state.legal_actions()}
        pi = self._search(state).policy()
        return {a: float(pi[a]) for a in state.legal_actions()}

    def evaluate(self, state: State) -> Evaluation:
        """The mover's value in payoff units and the top moves by visits (by prior for sims=0)."""
        if self.params.sims == 0:
            _, _, value = self.model.initial(self.observe(state))
            p = self._prior(state)
            top = tuple(sorted(((a, float(p[a])) for a in state.legal_actions()), key=lambda t: (-t[1], t[0]))[:5])
            return Evaluation(value * self.game.max_payoff, top, unit="prior")
        r = self._search(state)
        top = sorted(state.legal_actions(), key=lambda a: (-r.visits[a], -r.prior[a], a))[:5]
        return Evaluation(
            r.value * self.game.max_payoff, tuple((a, int(r.visits[a])) for a in top), unit="visits",
            simulations=self.params.sims, q={a: float(r.q[a]) for a in top},
        )  # fmt: skip

    def act_with_info(self, state: State) -> tuple[int, Evaluation | None]:
        """The move and the evaluation of the same (deterministic) search."""
        info = self.evaluate(state)
        return self.act(state), info
