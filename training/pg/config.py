"""`PGConfig`: every option of a policy-gradient self-play run (REINFORCE with a baseline, or PPO), documented."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from training import config

ALGORITHMS = ("ppo", "reinforce")


@dataclass
class PGConfig:
    """One policy-gradient self-play run: a masked categorical policy and a value baseline over the mover's view."""

    game: str = "tictactoe"
    """the game (fixed for a run)"""
    algorithm: str = "ppo"
    """ppo (clipped objective, GAE, several epochs per batch) or reinforce (Monte-Carlo returns, one step per batch)"""
    games: int = 40_000
    """self-play games to reach (with --resume: the total, counting the games already played)"""
    hidden: list[int] = field(default_factory=lambda: [128, 128])
    """hidden widths of the policy and of the value network (two separate MLPs; fixed for a run)"""
    games_per_batch: int = 64
    """games played (in lockstep) per policy update"""
    lr: float = 1e-3
    """Adam learning rate (both networks) at game 0"""
    lr_end: float = 1e-3
    """the learning rate after lr_games games (linear from lr in between, constant after)"""
    lr_games: int = 0
    """games over which the learning rate falls from lr to lr_end (0: lr throughout)"""
    gamma: float = 1.0
    """discount per own decision"""
    gae_lambda: float = 0.95
    """GAE λ (ppo): 0 is one-step TD advantages, 1 is Monte-Carlo returns minus the baseline"""
    clip: float = 0.2
    """PPO ratio clip ε: the objective is min(r A, clip(r, 1 - ε, 1 + ε) A)"""
    epochs: int = 4
    """passes over each batch (ppo; reinforce makes one)"""
    minibatch: int = 256
    """decisions per gradient step (ppo; reinforce steps on the whole batch)"""
    entropy_coef: float = 0.01
    """weight of the policy's entropy bonus (over the legal actions)"""
    value_coef: float = 0.5
    """weight of the value (baseline) loss, squared error to the returns"""
    normalize_advantages: bool = True
    """standardise each batch's advantages (mean 0, std 1)"""
    grad_clip: float = 0.5
    """clip the gradient's global norm (0: no clipping)"""
    self_play: float = 0.5
    """fraction of games against the current policy (both sides learn); the rest against a league snapshot"""
    league_size: int = 20
    """past policies kept as opponents (the oldest leaves when a new one comes)"""
    league_every: int = 1_000
    """games between two snapshots of the policy joining the league"""
    random_start: int = 0
    """exploring starts: open each self-play game with 0..random_start uniformly random decisions, not learned from"""
    eval_every: int = 2_000
    """games between evaluations (and checkpoints, and resume points)"""
    eval_games: int = 100
    """games per evaluation opponent (colour-swapped pairs)"""
    eval_opponents: list[str] = field(default_factory=lambda: ["random", "minimax"])
    """agent specs played at every evaluation"""
    eval_luck: str = ""
    """backgammon: the reference evaluator of each evaluation game's luck (e.g. td:builtin,ply=0), for the
    luck-adjusted ppg ± s.e. beside the raw one in metrics.jsonl (`_ppg_luck`, `_ppg_luck_se`); '' for none"""
    minimax_check: bool = True
    """at each evaluation, also measure how often the most probable move is minimax-optimal (solvable games only)"""
    threads: int = 1
    """torch threads (0: torch's default)"""
    seed: int = 0
    """seed of the initial weights, the sampled actions, the dice, the league draws"""

    def check(self) -> None:
        """ValueError naming the first bad field."""
        checks = [
            (self.algorithm in ALGORITHMS, f"algorithm must be one of {', '.join(ALGORITHMS)}"),
            (self.games >= 0 and self.eval_every >= 1, "games must be >= 0 and eval_every >= 1"),
            (bool(self.hidden) and all(int(h) >= 1 for h in self.hidden), "hidden must be a list of widths >= 1"),
            (self.games_per_batch >= 1 and self.lr > 0, "games_per_batch must be >= 1 and lr > 0"),
            (self.lr_end > 0 and self.lr_games >= 0, "lr_end must be > 0 and lr_games >= 0"),
            (0.0 < self.gamma <= 1.0 and 0.0 <= self.gae_lambda <= 1.0, "gamma in (0, 1], gae_lambda in [0, 1]"),
            (0.0 < self.clip < 1.0, "clip must be in (0, 1)"),
            (self.epochs >= 1 and self.minibatch >= 1, "epochs and minibatch must be >= 1"),
            (self.entropy_coef >= 0 and self.value_coef >= 0 and self.grad_clip >= 0, "coefficients must be >= 0"),
            (0.0 <= self.self_play <= 1.0, "self_play must be a fraction in [0, 1]"),
            (self.league_size >= 1 and self.league_every >= 1, "league_size and league_every must be >= 1"),
            (self.random_start >= 0 and self.threads >= 0, "random_start and threads must be >= 0"),
            (self.eval_games >= 0 and self.eval_games % 2 == 0, "eval_games must be even (colour-swapped pairs)"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def lr_at(self, games_done: int) -> float:
        """The learning rate after `games_done` games (linear from lr to lr_end over lr_games)."""
        if self.lr_games <= 0:
            return self.lr
        return self.lr + min(1.0, games_done / self.lr_games) * (self.lr_end - self.lr)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (config.toml, checkpoints)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> PGConfig:
        """A config from a dict (a TOML table); ValueError for unknown keys."""
        config.check_keys(cls, values, "policy-gradient config")
        cfg = cls(**values)
        cfg.hidden = [int(h) for h in ([cfg.hidden] if isinstance(cfg.hidden, int) else cfg.hidden)]
        cfg.eval_opponents = [str(s) for s in cfg.eval_opponents]
        return cfg


FIXED = ("game", "algorithm", "hidden")  # what a resumed run cannot change


def check_resumable(saved: dict[str, Any], new: PGConfig) -> None:
    """ValueError (one line) when `new` changes a field the run cannot change."""
    for name in FIXED:
        if saved.get(name) != getattr(new, name):
            raise ValueError(f"cannot resume: the run has {name} = {saved.get(name)!r}, the new config says "
                             f"{getattr(new, name)!r} (start a new --out)")  # fmt: skip


def field_docs() -> dict[str, str]:
    """{field: its docstring} (the CLI's help texts)."""
    return config.field_docs(PGConfig)
