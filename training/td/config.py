"""TD(λ) hyper-parameters: `TDConfig` (configs/td-GAME.toml; `selfplay train td` flags override)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from training import config

HEADS = ("win", "value", "levels")
ACTIVATIONS = ("sigmoid", "tanh")


@dataclass
class TDConfig:
    """Hyper-parameters of one TD(λ) self-play run (configs/td-GAME.toml; CLI flags override)."""

    games: int = 10_000
    """self-play games to reach (with --resume: the total, counting the games already played)"""
    hidden: list[int] = field(default_factory=lambda: [80])
    """hidden layer widths (TD-Gammon: one layer of 40-80 units)"""
    activation: str = "sigmoid"
    """hidden activation: sigmoid or tanh (outputs are always sigmoids)"""
    outputs: str = "win"
    """value head: win (P(win)), value (scaled expected payoff) or levels (P(payoff >= k), P(payoff <= -k))"""
    lam: float = 0.7
    """trace decay λ: 0 is TD(0), 1 is Monte Carlo"""
    alpha: float = 0.1
    """step size α at game 0"""
    alpha_halflife: int = 0
    """α(g) = alpha / (1 + g / alpha_halflife); 0 keeps α constant"""
    alpha_anneal: float = 0.0
    """over the last alpha_anneal fraction of `games`, α falls linearly to 0 (0: no annealing)"""
    gamma: float = 1.0
    """discount γ per play"""
    epsilon: float = 0.0
    """ε-greedy exploration in self-play (0 for backgammon, where the dice explore)"""
    random_start: int = 0
    """exploring starts: open each self-play game with 0..random_start uniformly random plays, not learned from"""
    start_positions: str = ""
    """exploring starts from listed positions: a text file, one position per line in the game's notation
    (backgammon: 'POSITION-ID O', the side to roll; '#' comments), e.g. afterstates of gnubg's games; '' for none"""
    start_share: float = 0.5
    """with start_positions: the share of self-play games that open at a listed position drawn uniformly
    (the others open as random_start says)"""
    cut_traces: bool = True
    """on an exploratory play, back up the greedy play's value instead and restart the trace (Watkins-style)"""
    exact: bool = False
    """end each self-play game where the game knows its exact value (backgammon: the bear-off database) and learn it"""
    race_net: bool = False
    """a second network of the same shape for race positions (the game's position_class 1: backgammon without
    contact), trained on the games' races; the contact network's last afterstate learns the race network's value
    (added to a run on --resume, it starts as a copy of the contact network)"""
    symmetry: bool = False
    """sum each trace gradient over the game's symmetric images of the afterstate (`game.symmetries`); lower α"""
    init_scale: float = 1.0
    """initial weights uniform in ±init_scale/sqrt(fan_in)"""
    eval_every: int = 1000
    """games between evaluations (and checkpoints)"""
    eval_games: int = 200
    """games per evaluation opponent (colours alternated)"""
    eval_opponents: list[str] = field(default_factory=lambda: ["random"])
    """agent specs played at every evaluation"""
    eval_ply: int = 0
    """lookahead of the evaluated agent (0 or 1)"""
    eval_luck: str = ""
    """backgammon: the reference evaluator of each evaluation game's luck (e.g. td:builtin,ply=0), for the
    luck-adjusted ppg ± s.e. beside the raw one in metrics.jsonl (`_ppg_luck`, `_ppg_luck_se`); '' for none"""
    workers: int = 1
    """self-play processes (Ray tasks with backend=ray); > 1: each plays sync_games games on its own copy of the network, then the copies are merged (sync_merge)"""
    sync_games: int = 100
    """games each worker plays between two weight averages (workers > 1)"""
    sync_merge: str = "mean"
    """how the workers' copies combine: mean (their average: each game's update counts 1/workers) or sum
    (the start plus every copy's change: each game's update counts in full, as in one learner)"""
    backend: str = "local"
    """where the workers' games run: local processes or ray (Ray tasks; the same weights either way)"""
    ray_address: str = ""
    """the Ray cluster with backend=ray: auto, HOST:PORT, or '' (a running local one, else a new local one)"""
    seed: int = 0
    """seed of the initial weights, the dice and the exploration"""

    def check(self) -> None:
        """ValueError naming the first bad field."""
        if self.games < 0 or self.eval_every < 1 or self.eval_games < 1 or self.random_start < 0:
            raise ValueError("games and random_start must be >= 0, eval_every and eval_games >= 1")
        if not 0.0 <= self.alpha_anneal <= 1.0:
            raise ValueError(f"alpha_anneal must be a fraction in [0, 1], got {self.alpha_anneal!r}")
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"hidden must be a list of widths >= 1, got {self.hidden!r}")
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation must be one of {', '.join(ACTIVATIONS)}, got {self.activation!r}")
        if self.outputs not in HEADS:
            raise ValueError(f"outputs must be one of {', '.join(HEADS)}, got {self.outputs!r}")
        for name in ("lam", "gamma", "epsilon", "start_share"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.alpha <= 0 or self.alpha_halflife < 0 or self.init_scale < 0:
            raise ValueError("alpha must be > 0, alpha_halflife and init_scale >= 0")
        if self.eval_ply not in (0, 1):
            raise ValueError(f"eval_ply must be 0 or 1, got {self.eval_ply}")
        if self.backend not in ("local", "ray"):
            raise ValueError(f"backend must be local or ray, got {self.backend!r}")
        if self.race_net and (self.epsilon > 0 or self.symmetry):
            raise ValueError("race_net plays greedily without symmetry images: set epsilon = 0 and symmetry = false")
        if self.sync_merge not in ("mean", "sum"):
            raise ValueError(f"sync_merge must be mean or sum, got {self.sync_merge!r}")
        if self.workers < 1 or self.sync_games < 1:
            raise ValueError(f"workers and sync_games must be >= 1, got {self.workers} and {self.sync_games}")

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> TDConfig:
        """A config from a dict (a TOML table); ValueError for unknown keys."""
        config.check_keys(cls, values, "td config")
        cfg = cls(**values)
        cfg.hidden = [int(h) for h in ([cfg.hidden] if isinstance(cfg.hidden, int) else cfg.hidden)]
        cfg.eval_opponents = [str(s) for s in cfg.eval_opponents]
        return cfg

    def alpha_at(self, games_done: int) -> float:
        """The step size after `games_done` games."""
        alpha = self.alpha if self.alpha_halflife <= 0 else self.alpha / (1.0 + games_done / self.alpha_halflife)
        if self.alpha_anneal > 0:
            start = self.games * (1.0 - self.alpha_anneal)
            alpha *= min(1.0, max(0.0, (self.games - games_done) / (self.games - start)))
        return alpha


def field_docs() -> dict[str, str]:
    """{field: its docstring} for TDConfig (the CLI's help texts)."""
    return config.field_docs(TDConfig)
