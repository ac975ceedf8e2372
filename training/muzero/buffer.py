"""The replay window of whole games, its n-step value targets, the K-step unroll batches, and its files.

Value targets (MuZero's n-step TD, discount 1, in the view of each decision's mover):
    z_t = sum_{i<n} S(t, i) r_{t+i} + S(t, n) v_{t+n},   S(t, i) = prod_{t<=j<t+i} (1 - 2 switch_j)
with r the rewards (acting player's view), v the stored root values, and every r, v past the end 0
(the terminal state is absorbing). The sign product turns a later mover's view into decision t's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from training.muzero.selfplay import Trajectory
from training.run import atomic_target


def nstep_targets(rewards: np.ndarray, values: np.ndarray, switch: np.ndarray, n: int) -> np.ndarray:
    """z [T] of one game from its rewards [T], root values [T] and switches [T] (see the module docstring)."""
    t_len = len(rewards)
    signs = 1.0 - 2.0 * switch.astype(np.float64)  # [T]
    z = np.zeros(t_len, dtype=np.float64)
    for t in range(t_len):
        total, sign = 0.0, 1.0
        for i in range(n):
            if t + i >= t_len:
                break
            total += sign * rewards[t + i]
            sign *= signs[t + i]
        if t + n < t_len:
            total += sign * values[t + n]
        z[t] = total
    return z.astype(np.float32)


@dataclass
class Batch:
    """K-step unroll targets of B sampled positions."""

    obs: np.ndarray  # [B, O] the observation at t
    actions: np.ndarray  # [B, K] actions t..t+K-1 (uniformly random past the end)
    next_obs: np.ndarray  # [B, K, O] observations t+1..t+K, the chance encoder's input (zeros past the end)
    policy: np.ndarray  # [B, K+1, A] search policies t..t+K (zeros past the end)
    policy_mask: np.ndarray  # [B, K+1] 1 where t+k is a decision of the game
    value: np.ndarray  # [B, K+1] n-step targets z_{t+k} (0 past the end)
    reward: np.ndarray  # [B, K] rewards r_{t+k} (0 past the end)
    switch: np.ndarray  # [B, K] switch_{t+k}
    step_mask: np.ndarray  # [B, K] 1 where transition t+k happened in the game


class Window:
    """The most recent games, up to `size` positions (the oldest whole games are dropped)."""

    def __init__(self, size: int, td_steps: int):
        self.size, self.td_steps = size, td_steps
        self.games: list[tuple[int, Trajectory, np.ndarray]] = []  # (iteration, game, z)
        self.index = np.zeros((0, 2), dtype=np.int64)  # [N, 2] (game, t) of every position

    def __len__(self) -> int:
        return len(self.index)

    @property
    def iterations(self) -> set[int]:
        """The iterations whose games are (partly) in the window."""
        return {it for it, _, _ in self.games}

    def add(self, iteration: int, games: list[Trajectory]) -> None:
        """Append an iteration's games, then drop the oldest games beyond `size` positions."""
        for g in games:
            self.games.append((iteration, g, nstep_targets(g.rewards, g.values, g.switch, self.td_steps)))
        total = sum(len(g) for _, g, _ in self.games)
        while len(self.games) > 1 and total - len(self.games[0][1]) >= self.size:
            total -= len(self.games.pop(0)[1])
        self.index = np.array([(i, t) for i, (_, g, _) in enumerate(self.games) for t in range(len(g))], dtype=np.int64)
        self.index = self.index.reshape(-1, 2)

    def sample(self, batch_size: int, unroll: int, num_actions: int, rng: np.random.Generator) -> Batch:
        """`batch_size` positions drawn uniformly, each with its `unroll`-step targets."""
        picks = self.index[rng.integers(0, len(self.index), size=batch_size)]  # [B, 2]
        obs_size = self.games[0][1].obs.shape[1]
        k1 = unroll + 1
        b = Batch(
            np.zeros((batch_size, obs_size), np.float32), rng.integers(0, num_actions, (batch_size, unroll)),
            np.zeros((batch_size, unroll, obs_size), np.float32), np.zeros((batch_size, k1, num_actions), np.float32),
            np.zeros((batch_size, k1), np.float32), np.zeros((batch_size, k1), np.float32),
            np.zeros((batch_size, unroll), np.float32), np.ones((batch_size, unroll), np.float32),
            np.zeros((batch_size, unroll), np.float32),
        )  # fmt: skip
        for row, (gi, t) in enumerate(picks):
            _, g, z = self.games[gi]
            n = len(g)
            b.obs[row] = g.obs[t]
            live = min(n - t, k1)  # decisions t..t+live-1 exist
            b.policy[row, :live] = g.policies[t : t + live]
            b.policy_mask[row, :live] = 1.0
            b.value[row, :live] = z[t : t + live]
            steps = min(n - t, unroll)  # transitions t..t+steps-1 happened
            b.actions[row, :steps] = g.actions[t : t + steps]
            b.next_obs[row, :steps] = g.obs[t + 1 : t + 1 + steps]
            b.reward[row, :steps] = g.rewards[t : t + steps]
            b.switch[row, :steps] = g.switch[t : t + steps]
            b.step_mask[row, :steps] = 1.0
        return b


FIELDS = ("obs", "actions", "policies", "values", "rewards", "switch", "players")


def iteration_file(folder: Path, iteration: int) -> Path:
    """buffer/iter-NNNN.npz."""
    return folder / f"iter-{iteration:04d}.npz"


def save_iteration(folder: Path, iteration: int, games: list[Trajectory]) -> None:
    """One iteration's games in one .npz (concatenated, with each game's length), written atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    arrays = {f: np.concatenate([getattr(g, f) for g in games]) for f in FIELDS}
    arrays["lengths"] = np.array([len(g) for g in games], dtype=np.int64)
    arrays["outcomes"] = np.array([g.outcome for g in games], dtype=np.float64)
    with atomic_target(iteration_file(folder, iteration)) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(f, **arrays)


def load_iteration(folder: Path, iteration: int) -> list[Trajectory]:
    """The games saved by `save_iteration`."""
    with np.load(iteration_file(folder, iteration)) as data:
        arrays = {k: data[k] for k in data.files}
    games, at, o = [], 0, 0  # at: the game's first decision; o: its first observation (n + 1 per game)
    for n, outcome in zip(arrays["lengths"].tolist(), arrays["outcomes"].tolist(), strict=True):
        games.append(
            Trajectory(
                arrays["obs"][o : o + n + 1], *(arrays[f][at : at + n] for f in FIELDS[1:]), outcome=float(outcome)
            )
        )
        at, o = at + n, o + n + 1
    return games


def load_window(
    folder: Path,
    size: int,
    td_steps: int,
    upto: int,
    expand: Callable[[Trajectory], list[Trajectory]] | None = None,
) -> Window:
    """The window as it stood after iteration `upto`, rebuilt from the saved iterations (each game `expand`ed, as
    the loop adds them: its symmetric copies)."""
    window = Window(size, td_steps)
    if folder.is_dir():
        for it in sorted(int(p.stem.split("-")[1]) for p in folder.glob("iter-*.npz")):
            if it <= upto:
                saved = load_iteration(folder, it)
                window.add(it, [x for g in saved for x in expand(g)] if expand else saved)
    return window


def truncate(folder: Path, done: int) -> None:
    """Remove the files of iterations after `done` (an iteration that did not finish)."""
    for p in folder.glob("iter-*.npz") if folder.is_dir() else ():
        if int(p.stem.split("-")[1]) > done:
            p.unlink()


def prune(folder: Path, keep: set[int]) -> None:
    """Remove the files of iterations no longer in the window."""
    for p in folder.glob("iter-*.npz") if folder.is_dir() else ():
        if int(p.stem.split("-")[1]) not in keep:
            p.unlink()
