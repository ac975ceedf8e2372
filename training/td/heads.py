"""Value heads: what the network's outputs mean, their targets, equity, and the player-0 view.

- "win":    one sigmoid, P(the mover wins) (a draw counts 1/2); equity = 2v − 1.
- "value":  one sigmoid, (E[payoff] / max_payoff + 1) / 2; equity = (2v − 1) · max_payoff.
- "levels": 2m sigmoids for m = max_payoff: P(payoff ≥ k), k = 1..m, then P(payoff ≤ −k);
            equity = Σ P(≥ k) − Σ P(≤ −k) = E[payoff] (backgammon: win, gammon, backgammon,
            and the same three losses, as in TD-Gammon 2.x).
"""

from __future__ import annotations

import numpy as np


class Head:
    """What the outputs mean: their number, the target for a payoff, equity, and the player-0 view."""

    def __init__(self, kind: str, max_payoff: float):
        self.kind = kind
        self.max_payoff = float(max_payoff)
        self.m = max(1, round(max_payoff))
        self.n = 2 * self.m if kind == "levels" else 1
        ident = np.arange(self.n)
        swap = np.concatenate([ident[self.m :], ident[: self.m]]) if kind == "levels" else ident
        # u = offset + sign * v[perm]: the player-0 view of a mover's outputs v (per mover)
        self.perm = (ident, swap)
        self.sign = (1.0, 1.0 if kind == "levels" else -1.0)
        self.offset = (0.0, 0.0 if kind == "levels" else 1.0)

    def target(self, payoff: float) -> np.ndarray:
        """The outputs that a final `payoff` (from the outputs' player's view) should give; float32 [n]."""
        if self.kind == "win":
            return np.array([1.0 if payoff > 0 else 0.0 if payoff < 0 else 0.5], dtype=np.float32)
        if self.kind == "value":
            return np.array([(payoff / self.max_payoff + 1.0) / 2.0], dtype=np.float32)
        ks = np.arange(1, self.m + 1)
        return np.concatenate([payoff >= ks - 1e-9, payoff <= -ks + 1e-9]).astype(np.float32)

    def gammonless_target(self, equity: float) -> np.ndarray:
        """The outputs of a position worth `equity` (= 2 P(win) − 1) that can end only in a single game; float32 [n]."""
        p = (equity + 1.0) / 2.0
        if self.kind == "win":
            return np.array([p], dtype=np.float32)
        if self.kind == "value":
            return np.array([(equity / self.max_payoff + 1.0) / 2.0], dtype=np.float32)
        out = np.zeros(self.n, dtype=np.float32)
        out[0], out[self.m] = p, 1.0 - p
        return out

    def equity(self, v: np.ndarray) -> np.ndarray:
        """Equity from the outputs' player's view: [N, n] -> [N]."""
        if self.kind == "win":
            return 2.0 * v[:, 0] - 1.0
        if self.kind == "value":
            return (2.0 * v[:, 0] - 1.0) * self.max_payoff
        return v[:, : self.m].sum(axis=1) - v[:, self.m :].sum(axis=1)

    def terminal_equity(self, payoff: float) -> float:
        """Equity of a finished game in the head's units (exact, no network)."""
        return float(self.equity(self.target(payoff)[None])[0])

    def to_p0(self, v: np.ndarray, mover: int) -> np.ndarray:
        """The player-0 view u of the outputs v [n] of an afterstate made by `mover`."""
        return self.offset[mover] + self.sign[mover] * v[self.perm[mover]]

    def from_p0(self, u: np.ndarray, mover: int) -> np.ndarray:
        """The outputs v [n] from `mover`'s view of a player-0 view u: `to_p0`'s inverse (its perm is an involution)."""
        return ((u - self.offset[mover]) / self.sign[mover])[self.perm[mover]]
