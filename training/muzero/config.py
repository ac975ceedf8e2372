"""`MuZeroConfig`: every hyper-parameter of a Stochastic MuZero run in one documented dataclass, read from TOML.

The TOML file has one table per section (`[net]`, `[mcts]`, `[selfplay]`, `[train]`, `[eval]`) plus the
top-level keys; `--set section.field=value` overrides one field (the value is read as TOML, falling back to
a bare string). Unknown keys are an error naming the known ones.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from training import config as shared


@dataclass
class NetConfig:
    """The six networks (fixed for a run: resuming with other values is an error)."""

    hidden: int = 64
    """hidden units of every network's two-layer MLP"""
    latent: int = 64
    """size of a (after)state's latent vector, min-max scaled to [0, 1]"""
    codebook_size: int = 8
    """chance codes: the encoder's one-hot outputs and the afterstate prior sigma's support"""


@dataclass
class SearchConfig:
    """MCTS over the learned model (the `muzero:` agent takes sims from its spec, the rest from here)."""

    sims: int = 50
    """simulations per decision"""
    c1: float = 1.25
    """pUCT exploration constant (MuZero's c1)"""
    c2: float = 19652.0
    """pUCT visit-count scale (MuZero's c2)"""
    dirichlet_alpha: float = 0.3
    """root noise concentration (about 10 / typical number of legal moves)"""
    dirichlet_epsilon: float = 0.25
    """root noise weight in self-play (0 turns it off; the agent never adds noise)"""


@dataclass
class SelfPlayConfig:
    """How the games are generated (with the real engine; the model only plans)."""

    games: int = 100
    """self-play games per iteration"""
    temperature_moves: int = 4
    """decisions per game played in proportion to the root visits; then the most visited"""
    max_decisions: int = 0
    """adjudicate a draw after this many decisions (0: the game's max_game_length, else no limit)"""
    augment: bool = True
    """add every game to the window under each of the game's symmetries (when it has any; tic-tac-toe: 8)"""


@dataclass
class TrainConfig:
    """Unrolling, targets, losses and the optimiser."""

    unroll: int = 5
    """K: model steps unrolled from each sampled position"""
    td_steps: int = 10
    """n of the n-step value targets (bootstrapped from the stored root values; >= game length: the outcome)"""
    buffer_size: int = 50_000
    """replay window: the most recent positions kept (whole games are dropped, oldest first)"""
    batch_size: int = 128
    """positions per gradient step"""
    steps: int = 100
    """gradient steps per iteration"""
    lr: float = 1e-3
    """AdamW's learning rate"""
    weight_decay: float = 1e-4
    """decoupled weight decay (AdamW): each step shrinks the weights by lr * weight_decay"""
    value_weight: float = 1.0
    """weight of the value losses (state value and afterstate value)"""
    reward_weight: float = 1.0
    """weight of the reward loss (and of the switch loss beside it)"""
    commitment: float = 0.25
    """beta of the VQ commitment loss ||encoder output - its one-hot code||^2"""


@dataclass
class EvalConfig:
    """Evaluation after every `every` iterations (and always at the last)."""

    every: int = 1
    """evaluate every this many iterations"""
    sims: int = 25
    """simulations of the evaluated agent (`muzero:PATH,sims=N`; 0: the bare prior's argmax)"""
    games: int = 20
    """games against each baseline, in colour-swapped pairs (0: no arena games)"""
    baselines: list[str] = field(default_factory=lambda: ["random"])
    """agent specs played each evaluation"""
    minimax_check: bool = False
    """also measure how often the bare prior's argmax is minimax-optimal over every reachable position (small games)"""
    openings: str = "auto"
    """arena openings: auto (the game's book), none, random:K"""
    db: str = ""
    """arena database ('': RUN/arena.sqlite)"""
    workers: int = 1
    """arena worker processes (0: every CPU)"""


@dataclass
class MuZeroConfig:
    """One Stochastic MuZero run: configs/muzero-<game>.toml maps onto it."""

    game: str = "tictactoe"
    """the game (fixed for a run)"""
    iterations: int = 20
    """self-play -> train -> evaluate iterations"""
    seed: int = 0
    """seed of everything: self-play, sampling, initial weights, evaluation"""
    threads: int = 1
    """torch threads of the training process (0: torch's default)"""
    net: NetConfig = field(default_factory=NetConfig)
    mcts: SearchConfig = field(default_factory=SearchConfig)
    selfplay: SelfPlayConfig = field(default_factory=SelfPlayConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def check(self) -> None:
        """ValueError naming the first field out of range."""
        shared.check_cubeless_game(self.game, "Stochastic MuZero")
        n, m, s, t, e = self.net, self.mcts, self.selfplay, self.train, self.eval
        checks = [
            (self.iterations >= 1, "iterations must be >= 1"),
            (self.threads >= 0, "threads must be >= 0"),
            (n.hidden >= 1 and n.latent >= 1, "net.hidden and net.latent must be >= 1"),
            (n.codebook_size >= 1, "net.codebook_size must be >= 1"),
            (m.sims >= 1, "mcts.sims must be >= 1"),
            (m.c1 > 0 and m.c2 > 0, "mcts.c1 and mcts.c2 must be > 0"),
            (m.dirichlet_alpha > 0, "mcts.dirichlet_alpha must be > 0"),
            (0.0 <= m.dirichlet_epsilon <= 1.0, "mcts.dirichlet_epsilon must be in [0, 1]"),
            (s.games >= 1, "selfplay.games must be >= 1"),
            (s.temperature_moves >= 0 and s.max_decisions >= 0, "selfplay.temperature_moves and max_decisions >= 0"),
            (t.unroll >= 1 and t.td_steps >= 1, "train.unroll and train.td_steps must be >= 1"),
            (t.batch_size >= 1 and t.steps >= 0, "train.batch_size must be >= 1, train.steps >= 0"),
            (t.buffer_size >= t.batch_size, "train.buffer_size must be >= train.batch_size"),
            (t.lr > 0 and t.weight_decay >= 0, "train.lr must be > 0 and train.weight_decay >= 0"),
            (
                min(t.value_weight, t.reward_weight, t.commitment) >= 0,
                "train.*_weight and train.commitment must be >= 0",
            ),
            (e.every >= 1 and e.sims >= 0, "eval.every must be >= 1 and eval.sims >= 0"),
            (e.games >= 0 and e.games % 2 == 0, "eval.games must be even (colour-swapped pairs)"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (TOML tables for the sections)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> MuZeroConfig:
        """A config from nested dicts; unknown keys are an error naming the known ones."""
        return shared.build_sections(cls, values)

    def with_overrides(self, overrides: list[str]) -> MuZeroConfig:
        """A copy with `section.field=value` overrides applied (values read as TOML)."""
        values = self.to_dict()
        for item in overrides:
            shared.apply_set(values, item)
        return MuZeroConfig.from_dict(values)


def load_config(path: str | Path | None, overrides: list[str] | None = None) -> MuZeroConfig:
    """The config of a TOML file (None: the defaults) with `--set` overrides applied; checked."""
    cfg = MuZeroConfig() if path is None else MuZeroConfig.from_dict(shared.load_toml(path))
    cfg = cfg.with_overrides(overrides or [])
    cfg.check()
    return cfg


def to_toml(cfg: MuZeroConfig) -> str:
    """The config as TOML text (top-level keys, then one table per section)."""
    return shared.to_toml(cfg.to_dict())


# Fields a resumed run must keep: the networks' shape and the game (anything else may change).
FIXED = ("game", "net.hidden", "net.latent", "net.codebook_size")


def check_resumable(saved: MuZeroConfig, new: MuZeroConfig) -> None:
    """ValueError (one line) when `new` changes a field the run cannot change."""
    a, b = saved.to_dict(), new.to_dict()
    for name in FIXED:
        va, vb = a, b
        for k in name.split("."):
            va, vb = va[k], vb[k]
        if va != vb:
            raise ValueError(
                f"cannot resume: the run has {name} = {va!r}, the new config says {vb!r} (start a new --out)"
            )
