"""The replay window: the last N samples, persisted per iteration as compressed numpy.

Each iteration's new samples go to `RUN/buffer/iter-NNNN.npz` (written atomically); the window
is rebuilt on resume from the newest files that fill it. Files of iterations a resumed run has
not finished (a crash mid-iteration) are removed by `truncate`, files that fell out of the
window by `prune`.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from training.alphazero.selfplay import Samples
from training.run import atomic_target

_NAME = re.compile(r"iter-(\d{4,})\.npz$")


class ReplayBuffer:
    """A window of at most `capacity` samples, oldest dropped first; uniform sampling."""

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], num_actions: int):
        self.capacity = capacity
        self.obs_shape = tuple(obs_shape)
        self.num_actions = num_actions
        self.parts: list[tuple[int, Samples]] = []  # (iteration, samples), oldest first
        self._cache: Samples | None = None

    def __len__(self) -> int:
        return sum(len(s) for _, s in self.parts)

    def add(self, iteration: int, samples: Samples) -> None:
        """Append one iteration's samples and drop what falls out of the window."""
        self.parts.append((iteration, samples))
        excess = len(self) - self.capacity
        while excess > 0 and self.parts:
            it, oldest = self.parts[0]
            if len(oldest) <= excess:
                self.parts.pop(0)
                excess -= len(oldest)
            else:
                self.parts[0] = (it, oldest.take(slice(excess, None)))
                excess = 0
        self._cache = None

    def data(self) -> Samples:
        """Every sample in the window, oldest first."""
        if self._cache is None:
            self._cache = Samples.concat([s for _, s in self.parts], self.obs_shape, self.num_actions)
        return self._cache

    def sample(self, batch_size: int, rng: np.random.Generator) -> Samples:
        """A uniform batch (with replacement)."""
        d = self.data()
        return d.take(rng.integers(0, len(d), size=batch_size))

    @property
    def iterations(self) -> list[int]:
        """Iterations with samples in the window."""
        return [it for it, _ in self.parts]


def save_iteration(folder: Path, iteration: int, samples: Samples) -> Path:
    """Write one iteration's samples to folder/iter-NNNN.npz atomically."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"iter-{iteration:04d}.npz"
    with atomic_target(path) as tmp, open(tmp, "wb") as f:
        np.savez_compressed(
            f, obs=samples.obs, policy=samples.policy, value=samples.value, legal=samples.legal, outcome=samples.outcome
        )
    return path


def files(folder: Path) -> dict[int, Path]:
    """{iteration: file} of the saved iterations."""
    out = {}
    if folder.is_dir():
        for p in folder.iterdir():
            m = _NAME.match(p.name)
            if m:
                out[int(m.group(1))] = p
    return dict(sorted(out.items()))


def load_window(folder: Path, capacity: int, obs_shape: tuple[int, ...], num_actions: int, upto: int) -> ReplayBuffer:
    """The window as it was after iteration `upto`, from the saved files."""
    buffer = ReplayBuffer(capacity, obs_shape, num_actions)
    chosen: list[tuple[int, Path]] = []
    total = 0
    for it, path in reversed(list(files(folder).items())):
        if it > upto:
            continue
        with np.load(path) as z:
            n = len(z["value"])
        chosen.append((it, path))
        total += n
        if total >= capacity:
            break
    for it, path in reversed(chosen):
        with np.load(path) as z:
            # files written before the outcome was kept: the outcome is unknown (0), which only "levels" heads read
            outcome = z["outcome"] if "outcome" in z.files else np.zeros(len(z["value"]), np.float32)
            samples = Samples(z["obs"], z["policy"], z["value"], z["legal"], outcome)
        if samples.obs.shape[1:] != tuple(obs_shape) or samples.policy.shape[1] != num_actions:
            raise ValueError(f"{path}: samples of shape {samples.obs.shape[1:]} do not fit this game")
        buffer.add(it, samples)
    return buffer


def truncate(folder: Path, upto: int) -> None:
    """Remove the files of iterations after `upto` (left by an iteration that did not finish)."""
    for it, path in files(folder).items():
        if it > upto:
            path.unlink()


def prune(folder: Path, keep: list[int]) -> None:
    """Remove the files of iterations no longer in the window."""
    for it, path in files(folder).items():
        if it not in keep:
            path.unlink()
