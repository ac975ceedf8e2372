"""TD(λ): accumulating eligibility traces over the network's flat parameters, one trace per output."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from training.td.heads import Head
from training.td.network import TDNetwork, split_flat


class TDLambda:
    """Accumulating eligibility traces over the network's parameters, one trace per output.

    For the player-0 view u_t of the afterstate chosen at play t (semi-gradient TD(λ)):
        δ_t = γ u_{t+1} − u_t   (u_{t+1} = the outcome's target when play t+1 ends the game)
        w  ← w + α Σ_k δ_t[k] e_t[k]       then     e ← γλ e + ∇u_{t+1}
    """

    def __init__(self, net: TDNetwork, head: Head, lam: float, gamma: float = 1.0):
        self.net, self.head, self.lam, self.gamma = net, head, lam, gamma
        shapes = [p.shape for p in net.params()]
        # One flat trace [n, P] laid out as net.flat, except that the first layer's weights are stored
        # transposed ([n, in, out]): its gradient touches only the rows of the non-zero inputs (Tesauro's
        # units are mostly 0), each a contiguous run. `_traces` are views [n, *shape] in params() order.
        self.flat_traces = np.zeros((head.n, net.flat.size), dtype=np.float32)
        out0, in0 = shapes[0]
        self._first = split_flat(self.flat_traces, [(in0, out0)])[0]  # [n, in, out]
        self._w0 = out0 * in0  # the first layer's weights are flat[:_w0]
        self._traces = [self._first.transpose(0, 2, 1), *split_flat(self.flat_traces, shapes)[1:]]
        # scratch [n, out, in] for the outer products of the layers after the first (the first's go by rows)
        self._outer = [None] + [np.zeros((head.n, *shape), dtype=np.float32) for shape in shapes[2::2]]
        self._scratch = np.zeros(net.flat.size, dtype=np.float32)  # [P]
        # The true traces are scale * flat_traces: decaying multiplies `scale` (no pass over the traces)
        # and a gradient is added divided by it; folded back in when it gets small, and at every reset.
        self.scale = 1.0
        self.u_prev: np.ndarray | None = None  # player-0 view of the last afterstate [n]
        # the race network's own learner (race_net): it takes over from this one when a game becomes a race
        self.race = TDLambda(net.race, head, lam, gamma) if net.race is not None else None

    def reset(self) -> None:
        """Start a new game (or cut the trace): zero traces, no previous afterstate (the race learner's too)."""
        self.flat_traces.fill(0.0)
        self.scale = 1.0
        self.u_prev = None
        if self.race is not None:
            self.race.reset()

    def hand_over(self, target0: np.ndarray, alpha: float) -> None:
        """The game became a race: this network's last afterstate learns `target0` (the race network's value,
        player 0's view) and its trace ends; the race learner goes on."""
        if self.u_prev is not None:
            self.update(self.gamma * target0, alpha)
        self.flat_traces.fill(0.0)
        self.scale = 1.0
        self.u_prev = None

    @property
    def traces(self) -> list[np.ndarray]:
        """The traces, one view [n, *shape] per parameter (in params() order), at their true values."""
        self.materialise()
        return self._traces

    def materialise(self) -> None:
        """Fold the lazy scale into the stored traces (then `traces` hold the true values)."""
        if self.scale != 1.0:
            self.flat_traces *= self.scale
            self.scale = 1.0

    def update(self, target: np.ndarray, alpha: float) -> np.ndarray:
        """w ← w + α δ·e for δ = target − u_prev (target already discounted); returns δ [n]."""
        assert self.u_prev is not None
        delta = (target - self.u_prev).astype(np.float32)  # [n]
        flat, scratch = self.net.flat, self._scratch
        step = (alpha * self.scale) * delta
        if len(delta) == 1:  # elementwise into scratch: no BLAS call, no allocation
            np.multiply(self.flat_traces[0], float(step[0]), out=scratch)
        else:
            np.matmul(step.astype(np.float32), self.flat_traces, out=scratch)  # Σ_k α δ_k e_k in one pass
        w0 = self._w0
        out0, in0 = self.net.W[0].shape
        self.net.W[0] += scratch[:w0].reshape(in0, out0).T  # the first layer's trace is stored transposed
        flat[w0:] += scratch[w0:]
        return delta

    def accumulate(
        self, acts: Sequence[np.ndarray], row: int, mover: int, images: np.ndarray | None = None
    ) -> np.ndarray:
        """e ← γλ e + ∇u for batch row `row` (an afterstate by `mover`); returns its u [n].

        With `images` [S, D] (the afterstate's symmetric observations), ∇u is the sum of their
        gradients: every image takes the full TD step (scale α down by about S).
        """
        h = self.head
        perm, sign = h.perm[mover], h.sign[mover]
        decay = self.gamma * self.lam
        if images is None:
            self.scale *= decay
            if self.scale < 1e-8:
                self.materialise()
            for layer, (d, a) in enumerate(self.net.backprop(acts, row)):  # d [n, out], a [in]
                eW, eb = self._traces[2 * layer], self._traces[2 * layer + 1]
                # output k of the player-0 view is the mover's output perm[k]; stored traces are / scale
                dp = d[perm] * (sign / self.scale)
                if layer == 0:  # rows of the non-zero inputs of the transposed trace: [n, nnz, out]
                    nz = np.flatnonzero(a)
                    self._first[:, nz, :] += a[nz][None, :, None] * dp[:, None, :]
                else:
                    outer = self._outer[layer]
                    assert outer is not None
                    np.multiply(dp[:, :, None], a[None, None, :], out=outer)  # ∇ of W for every output: δ ⊗ input
                    eW += outer
                eb += dp
        else:
            self.materialise()
            sym_acts = self.net.forward_np(images)
            jacobians = [self.net.jacobian(sym_acts, r) for r in range(len(images))]
            grads = [sum(gs) for gs in zip(*jacobians, strict=True)]
            for e, g in zip(self._traces, grads, strict=True):
                if decay != 1.0:
                    e *= decay
                e += g[perm] if sign > 0 else -g[perm]
        self.u_prev = h.to_p0(acts[-1][row], mover)
        return self.u_prev

    def step(
        self, acts: Sequence[np.ndarray], row: int, mover: int, alpha: float, images: np.ndarray | None = None
    ) -> None:
        """One non-final play: update towards the chosen afterstate's value, then extend the trace."""
        u = self.head.to_p0(acts[-1][row], mover)
        if self.u_prev is not None:
            self.update(self.gamma * u, alpha)
        self.accumulate(acts, row, mover, images)

    def finish(self, payoff0: float, alpha: float) -> None:
        """The game ended: update towards the outcome (player 0's payoff) and reset."""
        self.finish_at(self.head.target(payoff0), alpha)

    def finish_at(self, target0: np.ndarray, alpha: float) -> None:
        """The game's value is known from here (player 0's view of the outputs): update towards it and reset.

        In a race (the race learner has taken over) the race network learns it."""
        if self.race is not None and self.race.u_prev is not None:
            self.race.update(self.race.gamma * target0, alpha)
        elif self.u_prev is not None:
            self.update(self.gamma * target0, alpha)
        self.reset()
