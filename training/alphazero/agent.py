"""The `az:PATH,sims=N[,c=C,reuse=0|1]` agent: a trained network with PUCT search, or alone (sims=0).

A checkpoint written by `export_network` carries `play_defaults` (the shipped network's search setting),
which apply unless the spec names them.
"""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

from games import Game, State
from games.agent import (
    Agent,
    AgentSpecError,
    Evaluation,
    Number,
    check_options,
    cubeless_only,
    play_default_options,
)
from mcts import MCTSConfig, search
from training import checkpoints
from training.alphazero.config import NetConfig
from training.alphazero.net import NetEvaluator, make_net
from training.alphazero.selfplay import fpu_options
from training.threads import torch_threads

KIND = "alphazero"
OPTIONS: dict[str, Any] = {
    "sims": int, "c": Number(float, low=0), "reuse": Number(int, 0, 1), "gumbel": Number(int, 0, 1),
    "k": int,  # sims and k: ranges checked by check_ranges
}  # fmt: skip


def agent_spec(path: Path, sims: int) -> str:
    """The arena spec of a checkpoint."""
    return f"az:{path.as_posix()},sims={sims}"


def load_network(path: str | Path, game: Game) -> tuple[Any, dict[str, Any]]:
    """(network in eval mode, checkpoint) from an alphazero checkpoint for `game`; `net.trained_game` is the game
    it was trained on (its `game_options`), which encodes its inputs (checkpoints.trained_game)."""
    ckpt = checkpoints.load(path, kind=KIND, game=game.name)
    trained = checkpoints.trained_game(path, game, ckpt.get("game_options") or game.options)
    net = make_net(trained, NetConfig(**ckpt["config"]["net"]))
    checkpoints.load_weights(net, ckpt["model"], path)
    net.trained_game = trained
    return net.eval(), ckpt


def parse_play_defaults(text: str) -> dict[str, Any]:
    """`"sims=800"` -> {"sims": 800}, checked as az agent options; AgentSpecError names a bad one."""
    return check_ranges(play_default_options("az", text, OPTIONS))


def check_ranges(opts: dict[str, Any]) -> dict[str, Any]:
    """`opts` itself when sims >= 0 and k >= 1 (where given); AgentSpecError otherwise."""
    if opts.get("sims", 0) < 0:
        raise AgentSpecError(f"agent 'az': sims must be >= 0, got {opts['sims']}")
    if opts.get("k", 1) < 1:
        raise AgentSpecError(f"agent 'az': k must be >= 1, got {opts['k']}")
    return opts


def portable_source(src: str | Path) -> str:
    """`src` as recorded in a shipped file: relative to the working folder, else its last three parts (never a
    machine's absolute path: shipped files are committed)."""
    path = Path(src)
    if not path.is_absolute():
        return path.as_posix()
    try:
        return path.relative_to(Path.cwd()).as_posix()
    except ValueError:
        return Path(*path.parts[-3:]).as_posix()


def export_network(src: str | Path, dest: str | Path, game: Game, play_defaults: str = "") -> Path:
    """Write `src`'s network and config alone (no optimiser, no best-network copy): the shipped form.

    `play_defaults` ("sims=800") are az agent options stored with it: `az:DEST` plays with them unless its
    spec says otherwise (AgentSpecError, and nothing written, for options the agent does not take).
    """
    defaults = parse_play_defaults(play_defaults)
    _, ckpt = load_network(src, game)  # checks kind, game and that the weights fit the config
    return checkpoints.save(
        dest, kind=KIND, game=game.name, game_options=ckpt.get("game_options") or {}, model=ckpt["model"],
        config=ckpt["config"], step=int(ckpt["step"]), encoding=int(ckpt.get("encoding", 1)), extra={"play_defaults": defaults, "source": portable_source(src)},
    )  # fmt: skip


class AZAgent(Agent):
    """A trained network with PUCT search (`sims` > 0, most visited move) or alone (`sims=0`, its argmax)."""

    kind = "az"
    option_types = OPTIONS  # defaults: the checkpoint's play_defaults and run config, so none are declared

    def __init__(
        self, game: Game, net: Any, sims: int, c_puct: float, reuse: bool = True, seed: int | None = None,
        gumbel: bool = False, gumbel_k: int = 16, fpu: dict | None = None,
    ):  # fmt: skip
        torch_threads(1)  # one position at a time: more threads only add contention
        self.game = game
        self.sims = sims
        self.reuse = reuse
        self.rng = random.Random(seed)
        self.evaluator = NetEvaluator(net, "cpu", cache_size=100_000, encoder=getattr(net, "trained_game", None))
        root = {"root_selection": "gumbel", "gumbel_k": gumbel_k, "gumbel_noise": False} if gumbel else {}
        self.config = (
            MCTSConfig(num_simulations=max(sims, 1), selection="puct", c_puct=c_puct, **root, **(fpu or {}))
            if sims
            else None
        )
        self.tree: Any = None

    @classmethod
    def unsupported(cls, game: Game) -> str | None:
        """Refuses games with the doubling cube: the network has no cube model (see games.agent.cubeless_only)."""
        return super().unsupported(game) or cubeless_only(game)

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> AZAgent:
        """`az:PATH,sims=N,c=C,reuse=0|1,gumbel=0|1,k=M` (sims=0: the bare network's argmax; c defaults to the run's
        c_puct; gumbel: sequential halving over the top k=M prior moves at the root, no noise; default: the run's).

        Options the checkpoint carries (`play_defaults`, see export_network) apply unless given; then sims=100."""
        given = check_options("az", arg, options, OPTIONS, needs_arg=True)
        net, ckpt = load_network(arg, game)  # type: ignore[arg-type]
        opts = check_ranges({**(ckpt.get("extra", {}).get("play_defaults") or {}), **given})
        sims = opts.get("sims", 100)
        c_puct = opts.get("c", ckpt["config"].get("mcts", {}).get("c_puct", 1.25))
        m = ckpt["config"].get("mcts", {})
        gumbel = bool(opts.get("gumbel", m.get("root_selection", "puct") == "gumbel"))
        k = opts.get("k", m.get("gumbel_k", 16))
        reuse = bool(opts.get("reuse", 1)) and not gumbel  # a Gumbel search lays out its visits from a fresh root
        fpu = fpu_options(m)  # the run's first-play urgency
        return cls(game, net, sims, c_puct, reuse=reuse, seed=seed, gumbel=gumbel, gumbel_k=k, fpu=fpu)

    def _search(self, state: State) -> Any:
        tree = self.tree.find(state, max_depth=8) if self.reuse and self.tree is not None else None
        result = search(state, self.evaluator, self.config, seed=self.rng.randrange(2**63), tree=tree)
        self.tree = result.tree if self.reuse else None
        return result

    def _priors(self, state: State) -> dict[int, float]:
        priors, _ = self.evaluator.evaluate([state])
        return {a: float(priors[0, a]) for a in state.legal_actions()}

    def act(self, state: State) -> int:
        """The most visited move after a search, or the network's most probable legal move (sims=0)."""
        if self.config is None:
            p = self._priors(state)
            return max(p, key=lambda a: (p[a], -a))
        return self._search(state).select_action(0.0, self.rng)

    def policy(self, state: State) -> dict[int, float]:
        """The root visit shares (or the network's priors for sims=0)."""
        if self.config is None:
            return self._priors(state)
        result = self._search(state)
        total = sum(result.visits) or 1
        return {a: v / total for a, v in zip(result.actions, result.visits, strict=True)}

    def evaluate(self, state: State) -> Evaluation:
        """The mover's value in payoff units; the top moves by visits with the principal variation (by prior for sims=0)."""
        if self.config is None:
            _, values = self.evaluator.evaluate([state])
            p = self._priors(state)
            top = tuple(sorted(p.items(), key=lambda kv: (-kv[1], kv[0]))[:5])
            return Evaluation(float(values[0]) * self.game.max_payoff, top, unit="prior")
        return self._evaluation(self._search(state))

    def act_with_info(self, state: State) -> tuple[int, Evaluation | None]:
        """One search: the action `act` would play and the evaluation of that same search."""
        if self.config is None:
            return self.act(state), self.evaluate(state)
        result = self._search(state)
        action = result.select_action(0.0, self.rng)
        return action, self._evaluation(result, action)

    def _evaluation(self, result: Any, chosen: int | None = None) -> Evaluation:
        """The search's evaluation; `chosen` (the action played, where given) leads the actions it ties with."""
        best = sorted(result.top(len(result.actions)), key=lambda t: (-t[1], t[0] != chosen))[:5]
        return Evaluation(
            result.value * self.game.max_payoff,
            tuple((a, n) for a, n, _ in best),
            unit="visits",
            pv=tuple(result.pv()),
            simulations=self.sims,
            q={a: float(q) for a, _, q in best},
        )

    def reseed(self, seed: int) -> None:
        """Restart the random stream and forget the tree (each arena game starts afresh)."""
        super().reseed(seed)
        self.tree = None
