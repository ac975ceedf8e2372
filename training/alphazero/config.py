"""`AlphaZeroConfig`: every hyper-parameter of a run in one documented dataclass, read from TOML.

The TOML file has one table per section (`[net]`, `[mcts]`, `[selfplay]`, `[train]`, `[eval]`)
plus the top-level keys; `--set section.field=value` overrides one field (the value is read as
TOML, falling back to a bare string). Unknown keys are an error naming the known ones.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from training import config as shared

VALUE_HEADS = ("scalar", "levels")


@dataclass
class NetConfig:
    """The residual policy-value tower (fixed for a run: resuming with other values is an error)."""

    channels: int = 64
    """tower width: conv channels for planes, hidden units for flat vectors"""
    blocks: int = 4
    """residual blocks"""
    value_hidden: int = 64
    """hidden units of the value head"""
    global_pool: int = 0
    """planes: every this many-th residual block adds a global pooling bias (KataGo: the mean and max of each
    channel over the board, through a linear layer, added to every point; 0: none)"""
    value_head: str = "scalar"
    """scalar (tanh of the expected payoff / max_payoff) or levels (TD-Gammon's outputs: for m = max_payoff,
    P(payoff >= k) and P(payoff <= -k), k = 1..m, learned from the game's outcome by cross-entropy; the value is
    their equity / max_payoff, which also learns the selfplay value target)"""


@dataclass
class SearchConfig:
    """PUCT search during self-play (the `az:` agent uses sims from its spec and c_puct from here)."""

    sims: int = 100
    """simulations per decision"""
    c_puct: float = 1.25
    """PUCT exploration constant"""
    dirichlet_alpha: float = 0.3
    """root noise concentration (about 10 / typical number of legal moves)"""
    dirichlet_epsilon: float = 0.25
    """root noise weight in self-play (0 turns it off)"""
    leaves_per_round: int = 1
    """leaves per tree per network call (> 1 uses virtual loss)"""
    reuse_tree: bool = True
    """keep the subtree of the move played as the next search's tree"""
    fast_sims: int = 0
    """playout-cap randomisation: simulations of a fast move (0: off, every move is a full search)"""
    full_search_prob: float = 1.0
    """playout-cap randomisation: probability that a move is a full search; only full searches become samples"""
    root_selection: str = "puct"
    """puct (AlphaZero: Dirichlet noise, visit-count targets) or gumbel (Gumbel-top-k + sequential halving at the
    root: the search's own action, improved-policy targets; Danihelka et al. 2022; mcts/gumbel.py)"""
    gumbel_k: int = 16
    """gumbel: root actions considered (m)"""
    forced_playouts: float = 0.0
    """KataGo's forced playouts at the self-play root (k, e.g. 2; 0: off), with policy target pruning"""
    fpu: str = "absolute"
    """first-play urgency, the Q of an unvisited child: absolute (AlphaZero: 0, a draw) or parent (KataGo's FPU
    reduction: the parent's value minus fpu_reduction); self-play and the az: agent alike"""
    fpu_reduction: float = 0.2
    """fpu = parent: subtracted from the parent's value"""


INFERENCE = ("auto", "local", "server")


@dataclass
class SelfPlayConfig:
    """How the games are generated."""

    games: int = 100
    """self-play games per iteration"""
    workers: int = 0
    """worker processes, or Ray tasks with backend=ray (0: every core / every CPU of the cluster; 1: in this process)"""
    parallel_games: int = 32
    """games each worker plays at once (one batched network call per search round)"""
    temperature_moves: int = 10
    """decisions per game played with temperature 1 (proportional to visits); then the most visited"""
    max_decisions: int = 0
    """adjudicate a draw after this many decisions (0: play to the end)"""
    resign_threshold: float = -1.0
    """resign when the root value (mover's view, in [-1, 1]) is below this; -1 turns resignation off"""
    resign_disabled_fraction: float = 0.1
    """fraction of games that never resign (they measure the false-resignation rate)"""
    value_target_mix: float = 0.0
    """value target = (1 - mix) * return + mix * root search value (the return: `value_lambda`'s)"""
    value_lambda: float = 1.0
    """the return the value learns: 1 the game's outcome (AlphaZero); below 1 the λ-return over the root values
    of every searched decision after it, fast ones too (TD(λ)'s bootstrapping; MuZero's n-step targets)"""
    augment: bool = True
    """add every sample under the game's symmetries (when it has any)"""
    opening_starts: float = 0.0
    """fraction of self-play games that start from a random opening of the game's book (checkers: the 3-move
    ballots), the book's moves played without search or samples; 0: every game from the initial position"""
    precision: str = "fp32"
    """network arithmetic in self-play on the CPU: fp32, bf16 (batches of 8+ positions in bfloat16: ~2-4x faster
    on CPUs with AMX or AVX-512 BF16, slower elsewhere), or auto (bf16 where the CPU has it)"""
    cache_size: int = 200_000
    """network evaluations cached by position key within one iteration (0: no cache)"""
    inference: str = "auto"
    """where the leaves are evaluated: local (each worker runs its own copy of the network), server (one inference server on `device` batches every worker's leaves), auto (server when `device` is not cpu, else local)"""
    max_batch: int = 256
    """inference server: the most positions in one forward pass (a request larger than this is split)"""
    max_wait_ms: float = 2.0
    """inference server: how long the first request of a batch waits for more before the batch runs"""
    fixed_batch: bool = True
    """inference server: pad every forward pass to max_batch positions, so a position's result never depends on what it was batched with (reproducible samples; costs compute on a CPU)"""


@dataclass
class TrainConfig:
    """The optimiser and the replay window."""

    buffer_size: int = 100_000
    """replay window: the most recent samples kept (augmented samples count one each)"""
    batch_size: int = 256
    """samples per gradient step"""
    steps: int = 200
    """gradient steps per iteration"""
    optimizer: str = "adam"
    """adam or sgd (momentum 0.9)"""
    lr: float = 1e-3
    """learning rate at the first iteration"""
    lr_schedule: str = "constant"
    """constant, or cosine (falls to lr_min at the last iteration)"""
    lr_min: float = 1e-4
    """learning rate at the end of a cosine schedule"""
    l2: float = 1e-4
    """L2 penalty on the weights, added to the loss (and logged)"""
    min_buffer: int = 0
    """samples needed before training starts"""


@dataclass
class EvalConfig:
    """Evaluation in the arena after every `every` iterations."""

    every: int = 1
    """evaluate every this many iterations (and always at the last)"""
    sims: int = 50
    """simulations of the evaluated agents (`az:PATH,sims=N`)"""
    games: int = 20
    """games against each baseline, in colour-swapped pairs"""
    baselines: list[str] = field(default_factory=lambda: ["random"])
    """agent specs played each evaluation"""
    best_games: int = 20
    """games of the candidate against the current best (0: none)"""
    gating: bool = False
    """replace the best only when the candidate scores >= gate_threshold against it (off: always replace)"""
    gate_threshold: float = 0.55
    """score needed to replace the best"""
    openings: str = "auto"
    """arena openings: auto (the game's book: checkers 3-move ballots), none, random:K"""
    minimax_check: bool = False
    """also measure how often the bare network's argmax is minimax-optimal over every reachable position (small games)"""
    db: str = ""
    """arena database ('': RUN/arena.sqlite)"""
    luck: str = ""
    """backgammon: the reference evaluator of each evaluation game's luck (e.g. td:builtin,ply=0), for the
    luck-adjusted ppg ± s.e. beside the raw one in metrics.jsonl (`ppg_luck`, `ppg_luck_se`); '' for none"""
    workers: int = 1
    """arena worker processes, or Ray tasks with backend=ray (0: every CPU)"""


@dataclass
class AlphaZeroConfig:
    """One AlphaZero run: configs/alphazero-<game>.toml maps onto it."""

    game: str = "tictactoe"
    """the game (fixed for a run)"""
    iterations: int = 20
    """self-play -> train -> evaluate iterations"""
    seed: int = 0
    """seed of everything: self-play, sampling, initial weights, evaluation"""
    device: str = "cpu"
    """cpu, cuda or mps: training, and self-play inference (selfplay.inference); a device this machine lacks falls back to cpu"""
    threads: int = 1
    """torch threads of the training process (0: torch's default; workers always use 1)"""
    tensorboard: bool = False
    """also log to RUN/tensorboard when tensorboard is installed"""
    backend: str = "local"
    """where self-play chunks (selfplay.workers) and evaluation games (eval.workers) run: local processes or ray"""
    ray_address: str = ""
    """the Ray cluster with backend=ray: auto, HOST:PORT, or '' (a running local one, else a new local one)"""
    net: NetConfig = field(default_factory=NetConfig)
    mcts: SearchConfig = field(default_factory=SearchConfig)
    selfplay: SelfPlayConfig = field(default_factory=SelfPlayConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def check(self) -> None:
        """ValueError naming the first field out of range."""
        shared.check_cubeless_game(self.game, "AlphaZero")
        checks = [
            (self.iterations >= 1, "iterations must be >= 1"),
            (self.device in ("cpu", "cuda", "mps"), "device must be cpu, cuda or mps"),
            (self.threads >= 0, "threads must be >= 0"),
            (self.backend in ("local", "ray"), "backend must be local or ray"),
            (self.net.channels >= 1 and self.net.blocks >= 0, "net.channels must be >= 1 and net.blocks >= 0"),
            (self.net.global_pool >= 0, "net.global_pool must be >= 0"),
            (self.net.value_head in VALUE_HEADS, f"net.value_head must be one of {', '.join(VALUE_HEADS)}"),
            (self.mcts.sims >= 1, "mcts.sims must be >= 1"),
            (0.0 <= self.mcts.full_search_prob <= 1.0, "mcts.full_search_prob must be in [0, 1]"),
            (self.mcts.fast_sims >= 0, "mcts.fast_sims must be >= 0"),
            (self.mcts.root_selection in ("puct", "gumbel"), "mcts.root_selection must be puct or gumbel"),
            (self.mcts.gumbel_k >= 1, "mcts.gumbel_k must be >= 1"),
            (self.mcts.forced_playouts >= 0, "mcts.forced_playouts must be >= 0"),
            (self.mcts.fpu in ("absolute", "parent"), f"mcts.fpu must be absolute or parent, got {self.mcts.fpu!r}"),
            (self.selfplay.games >= 1, "selfplay.games must be >= 1"),
            (self.selfplay.workers >= 0, "selfplay.workers must be >= 0"),
            (self.selfplay.parallel_games >= 1, "selfplay.parallel_games must be >= 1"),
            (
                self.selfplay.inference in INFERENCE,
                f"selfplay.inference must be one of {', '.join(INFERENCE)}, got {self.selfplay.inference!r}",
            ),
            (
                self.selfplay.precision in ("fp32", "bf16", "auto"),
                f"selfplay.precision must be fp32, bf16 or auto, got {self.selfplay.precision!r}",
            ),
            (self.selfplay.max_batch >= 1, "selfplay.max_batch must be >= 1"),
            (self.selfplay.max_wait_ms >= 0, "selfplay.max_wait_ms must be >= 0"),
            (0.0 <= self.selfplay.value_target_mix <= 1.0, "selfplay.value_target_mix must be in [0, 1]"),
            (0.0 <= self.selfplay.value_lambda <= 1.0, "selfplay.value_lambda must be in [0, 1]"),
            (0.0 <= self.selfplay.opening_starts <= 1.0, "selfplay.opening_starts must be in [0, 1]"),
            (
                0.0 <= self.selfplay.resign_disabled_fraction <= 1.0,
                "selfplay.resign_disabled_fraction must be in [0, 1]",
            ),
            (self.train.batch_size >= 1 and self.train.steps >= 0, "train.batch_size must be >= 1, train.steps >= 0"),
            (self.train.buffer_size >= self.train.batch_size, "train.buffer_size must be >= train.batch_size"),
            (self.train.optimizer in ("adam", "sgd"), "train.optimizer must be adam or sgd"),
            (self.train.lr_schedule in ("constant", "cosine"), "train.lr_schedule must be constant or cosine"),
            (self.eval.every >= 1 and self.eval.sims >= 0, "eval.every must be >= 1 and eval.sims >= 0"),
            (self.eval.games >= 0 and self.eval.games % 2 == 0, "eval.games must be even (colour-swapped pairs)"),
            (self.eval.best_games >= 0 and self.eval.best_games % 2 == 0, "eval.best_games must be even"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def uses_server(self, device: str) -> bool:
        """Whether self-play evaluates its leaves in an inference server on `device` (the resolved one; auto: not cpu)."""
        mode = self.selfplay.inference
        return mode == "server" or (mode == "auto" and device != "cpu")

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (TOML tables for the sections)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> AlphaZeroConfig:
        """A config from nested dicts; unknown keys are an error naming the known ones."""
        return shared.build_sections(cls, values)

    def with_overrides(self, overrides: list[str]) -> AlphaZeroConfig:
        """A copy with `section.field=value` overrides applied (values read as TOML)."""
        values = self.to_dict()
        for item in overrides:
            shared.apply_set(values, item)
        return AlphaZeroConfig.from_dict(values)


def load_config(path: str | Path | None, overrides: list[str] | None = None) -> AlphaZeroConfig:
    """Defaults, then the TOML file, then the overrides; checked."""
    cfg = AlphaZeroConfig() if path is None else AlphaZeroConfig.from_dict(shared.load_toml(path))
    cfg = cfg.with_overrides(overrides or [])
    cfg.check()
    return cfg


def to_toml(cfg: AlphaZeroConfig) -> str:
    """The config as TOML text (top-level keys, then one table per section)."""
    return shared.to_toml(cfg.to_dict())


# Fields a resumed run must keep: the network's shape and the game (anything else may change).
FIXED = ("game", "net.channels", "net.blocks", "net.value_hidden", "net.value_head")


def check_resumable(saved: AlphaZeroConfig, new: AlphaZeroConfig) -> None:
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


def field_docs(cls: type = AlphaZeroConfig) -> dict[str, str]:
    """{field: its docstring} for one config dataclass (documentation and --help)."""
    return shared.field_docs(cls)


__all__ = [
    "AlphaZeroConfig",
    "EvalConfig",
    "NetConfig",
    "SearchConfig",
    "SelfPlayConfig",
    "TrainConfig",
    "check_resumable",
    "load_config",
    "replace",
    "to_toml",
]
