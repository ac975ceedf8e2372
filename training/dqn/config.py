"""`DQNConfig`: every option of a DQN self-play run, documented (configs/dqn-GAME.toml; CLI flags override)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from training import config


@dataclass
class DQNConfig:
    """One DQN self-play run: a Q network over the mover's observation, trained from a replay buffer."""

    game: str = "tictactoe"
    """the game (fixed for a run)"""
    games: int = 20_000
    """self-play games to reach (with --resume: the total, counting the games already played)"""
    hidden: list[int] = field(default_factory=lambda: [128, 128])
    """hidden layer widths of the Q network (ReLU; fixed for a run)"""
    dueling: bool = True
    """dueling head: Q(s, a) = V(s) + A(s, a) - mean of A over the legal actions (fixed for a run)"""
    double: bool = True
    """double Q-learning: the online network picks a* = argmax Q(s', ·), the target network values it"""
    n_step: int = 1
    """n-step returns: bootstrap from the decision n steps later (either player's), or the final payoff"""
    gamma: float = 1.0
    """discount per decision (1: an episodic game's payoff undiscounted)"""
    lr: float = 1e-3
    """Adam learning rate at game 0"""
    lr_end: float = 1e-3
    """the learning rate after lr_games games (linear from lr in between, constant after)"""
    lr_games: int = 0
    """games over which the learning rate falls from lr to lr_end (0: lr throughout)"""
    batch_size: int = 128
    """transitions per gradient step"""
    replay_size: int = 50_000
    """replay capacity (the oldest transitions are overwritten)"""
    min_replay: int = 1_000
    """transitions needed before the first gradient step"""
    train_every: int = 1
    """new transitions per gradient step (1: one step per decision played)"""
    target_update: int = 500
    """gradient steps between hard copies of the online network into the target network (tau = 0)"""
    tau: float = 0.0
    """> 0: soft (Polyak) target update after every step, target <- tau * online + (1 - tau) * target"""
    huber: bool = True
    """Huber (smooth L1) loss on the TD error; false: squared error"""
    grad_clip: float = 10.0
    """clip the gradient's global norm (0: no clipping)"""
    epsilon_start: float = 1.0
    """ε of the ε-greedy self-play policy at game 0"""
    epsilon_end: float = 0.05
    """ε after epsilon_games games (linear in between, constant after)"""
    epsilon_games: int = 10_000
    """games over which ε falls from epsilon_start to epsilon_end"""
    prioritized: bool = True
    """proportional prioritised replay (Schaul et al.): P(i) ∝ (|δ_i| + priority_eps)^priority_alpha"""
    priority_alpha: float = 0.6
    """how strongly priorities skew sampling (0: uniform)"""
    priority_beta: float = 0.4
    """importance-weight exponent β at game 0; it rises linearly to 1 at beta_games"""
    beta_games: int = 20_000
    """games over which β rises to 1"""
    priority_eps: float = 1e-3
    """added to |δ| so that no transition's priority is 0"""
    parallel_games: int = 16
    """self-play games played in lockstep (one network call per step for all of them)"""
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
    """at each evaluation, also measure how often the greedy move is minimax-optimal (solvable games only)"""
    threads: int = 1
    """torch threads (0: torch's default)"""
    seed: int = 0
    """seed of the initial weights, the exploration, the dice and the replay sampling"""

    def check(self) -> None:
        """ValueError naming the first bad field."""
        checks = [
            (self.games >= 0 and self.eval_every >= 1, "games must be >= 0 and eval_every >= 1"),
            (bool(self.hidden) and all(int(h) >= 1 for h in self.hidden), "hidden must be a list of widths >= 1"),
            (self.n_step >= 1, "n_step must be >= 1"),
            (0.0 < self.gamma <= 1.0, "gamma must be in (0, 1]"),
            (self.lr > 0 and self.batch_size >= 1, "lr must be > 0 and batch_size >= 1"),
            (self.lr_end > 0 and self.lr_games >= 0, "lr_end must be > 0 and lr_games >= 0"),
            (self.replay_size >= self.batch_size, "replay_size must be >= batch_size"),
            (self.min_replay >= 1 and self.train_every >= 1, "min_replay and train_every must be >= 1"),
            (self.target_update >= 1 and 0.0 <= self.tau <= 1.0, "target_update must be >= 1, tau in [0, 1]"),
            (0.0 <= self.epsilon_end <= 1.0 and 0.0 <= self.epsilon_start <= 1.0, "epsilons must be in [0, 1]"),
            (self.epsilon_games >= 0 and self.beta_games >= 0, "epsilon_games and beta_games must be >= 0"),
            (self.priority_alpha >= 0 and 0.0 <= self.priority_beta <= 1.0, "priority_alpha >= 0, beta in [0, 1]"),
            (self.priority_eps > 0, "priority_eps must be > 0"),
            (self.parallel_games >= 1 and self.random_start >= 0, "parallel_games >= 1, random_start >= 0"),
            (self.eval_games >= 0 and self.eval_games % 2 == 0, "eval_games must be even (colour-swapped pairs)"),
            (self.threads >= 0 and self.grad_clip >= 0, "threads and grad_clip must be >= 0"),
        ]
        for ok, message in checks:
            if not ok:
                raise ValueError(message)

    def epsilon_at(self, games_done: int) -> float:
        """ε after `games_done` games (linear from epsilon_start to epsilon_end over epsilon_games)."""
        frac = 1.0 if self.epsilon_games == 0 else min(1.0, games_done / self.epsilon_games)
        return self.epsilon_start + frac * (self.epsilon_end - self.epsilon_start)

    def lr_at(self, games_done: int) -> float:
        """The learning rate after `games_done` games (linear from lr to lr_end over lr_games)."""
        if self.lr_games <= 0:
            return self.lr
        return self.lr + min(1.0, games_done / self.lr_games) * (self.lr_end - self.lr)

    def beta_at(self, games_done: int) -> float:
        """β after `games_done` games (linear from priority_beta to 1 over beta_games)."""
        frac = 1.0 if self.beta_games == 0 else min(1.0, games_done / self.beta_games)
        return self.priority_beta + frac * (1.0 - self.priority_beta)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (config.toml, checkpoints)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DQNConfig:
        """A config from a dict (a TOML table); ValueError for unknown keys."""
        config.check_keys(cls, values, "dqn config")
        cfg = cls(**values)
        cfg.hidden = [int(h) for h in ([cfg.hidden] if isinstance(cfg.hidden, int) else cfg.hidden)]
        cfg.eval_opponents = [str(s) for s in cfg.eval_opponents]
        return cfg


FIXED = ("game", "hidden", "dueling", "replay_size")  # what a resumed run cannot change (network, buffer)


def check_resumable(saved: dict[str, Any], new: DQNConfig) -> None:
    """ValueError (one line) when `new` changes a field the run cannot change."""
    for name in FIXED:
        if saved.get(name) != getattr(new, name):
            raise ValueError(f"cannot resume: the run has {name} = {saved.get(name)!r}, the new config says "
                             f"{getattr(new, name)!r} (start a new --out)")  # fmt: skip


def field_docs() -> dict[str, str]:
    """{field: its docstring} (the CLI's help texts)."""
    return config.field_docs(DQNConfig)
