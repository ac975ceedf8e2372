"""The TD value network: an MLP with torch parameters and numpy arithmetic on one flat buffer.

Forward and backward passes are hand-written numpy (a turn's few afterstates are far too small
for torch's per-call overhead); the torch parameters share the buffer's memory, so
`state_dict()` is the checkpoint and an in-place numpy update is a torch update.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from torch import nn

from games import Game
from training.td.config import TDConfig
from training.td.heads import Head


def _act(name: str) -> tuple[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray], np.ndarray]]:
    """(f, f' written in terms of f's output) for a hidden activation."""
    if name == "tanh":
        return np.tanh, lambda a: 1.0 - a * a
    return (lambda z: 1.0 / (1.0 + np.exp(-z))), (lambda a: a * (1.0 - a))


class TDNetwork(nn.Module):
    """An MLP D -> hidden... -> n sigmoids; torch parameters, numpy forward/backward on shared memory."""

    def __init__(self, inputs: int, hidden: Sequence[int], outputs: int, activation: str = "sigmoid"):
        super().__init__()
        sizes = [inputs, *hidden, outputs]
        self.sizes = sizes
        self.activation = activation
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes, sizes[1:], strict=False))
        self.encoder: Game | None = None  # the game whose observations the network reads (set by its builder)
        self.exact = False  # play: the game's exact values where it has them (backgammon's bear-off database)
        self.race: TDNetwork | None = None  # the race network (race_net): positions of the game's class 1
        self._f, self._df = _act(activation)
        self._views()

    def _views(self) -> None:
        # One flat float32 buffer holds every parameter ([W0, b0, W1, b1, ...]); the torch
        # parameters and the numpy views W, b share its memory, so in-place numpy updates are
        # torch updates and a TD step is a single pass over `flat`.
        params = [p for layer in self.layers for p in (layer.weight, layer.bias)]
        self.flat = np.concatenate([p.detach().numpy().ravel() for p in params]).astype(np.float32)  # [P]
        views = split_flat(self.flat, [tuple(p.shape) for p in params])
        for p, v in zip(params, views, strict=True):
            p.data = torch.from_numpy(v)
        self.W = views[0::2]  # [out, in] each
        self.b = views[1::2]  # [out] each

    def __setattr__(self, name: str, value: Any) -> None:
        # the race network is a companion, not a submodule: its weights stay out of this one's state_dict
        if name == "race":
            object.__setattr__(self, name, value)
        else:
            super().__setattr__(name, value)

    def init_weights(self, rng: np.random.Generator, scale: float) -> None:
        """Uniform weights in ±scale/sqrt(fan_in), zero biases, from a seeded generator."""
        for W, b in zip(self.W, self.b, strict=True):
            W[...] = rng.uniform(-1.0, 1.0, W.shape) * (scale / math.sqrt(W.shape[1]))
            b[...] = 0.0

    def load_state_dict(self, state_dict: Any, strict: bool = True, assign: bool = False) -> Any:
        """torch's load_state_dict, keeping the numpy views valid."""
        result = super().load_state_dict(state_dict, strict=strict, assign=assign)
        self._views()
        return result

    def params(self) -> list[np.ndarray]:
        """Every parameter as a numpy view, in [W0, b0, W1, b1, ...] order."""
        return [p for pair in zip(self.W, self.b, strict=True) for p in pair]

    def forward_np(self, X: np.ndarray) -> list[np.ndarray]:
        """Activations of every layer for a batch X [N, D]: [X, A1, ..., outputs [N, n]]."""
        acts = [X]
        last = len(self.W) - 1
        for i, (W, b) in enumerate(zip(self.W, self.b, strict=True)):
            z = acts[-1] @ W.T + b  # [N, out]
            acts.append(1.0 / (1.0 + np.exp(-z)) if i == last else self._f(z))
        return acts

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """The same network in torch (for autograd checks): [N, D] -> [N, n]."""
        for i, layer in enumerate(self.layers):
            x = layer(x)
            x = torch.sigmoid(x) if i == len(self.layers) - 1 or self.activation == "sigmoid" else torch.tanh(x)
        return x

    def backprop(self, acts: Sequence[np.ndarray], row: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per layer (first to last): (d output_k / d pre-activation [n, out], the layer's input [in]) for one row.

        The weight gradient of layer l is the outer product δ_l[k] ⊗ input_l, the bias gradient δ_l[k].
        """
        a = [x[row] for x in acts]  # per-layer activations of this row
        out = a[-1]  # [n]
        delta = np.diag(out * (1.0 - out)).astype(np.float32)  # [n, n]: d out_k / d z_L
        pairs: list[tuple[np.ndarray, np.ndarray]] = []
        for layer in range(len(self.W) - 1, -1, -1):
            pairs.append((delta, a[layer]))
            if layer:
                delta = ((delta @ self.W[layer]) * self._df(a[layer])).astype(np.float32)  # [n, in]
        pairs.reverse()
        return pairs

    def jacobian(self, acts: Sequence[np.ndarray], row: int) -> list[np.ndarray]:
        """d output_k / d parameter for one batch row: [n, *shape] per parameter, in params() order."""
        grads: list[np.ndarray] = []
        for delta, a in self.backprop(acts, row):
            grads += [delta[:, :, None] * a[None, None, :], delta]  # weight [n, out, in], bias [n, out]
        return grads


def split_flat(flat: np.ndarray, shapes: Sequence[tuple[int, ...]]) -> list[np.ndarray]:
    """Views of consecutive slices of `flat`'s last axis, reshaped to `shapes` (leading axes kept)."""
    views, at = [], 0
    lead = flat.shape[:-1]
    for shape in shapes:
        size = math.prod(shape)
        views.append(flat[..., at : at + size].reshape(*lead, *shape))
        at += size
    return views


def input_size(game: Game) -> int:
    """Length of the flattened observation the network reads."""
    return int(np.prod(game.observation_shape))


def build_network(game: Game, cfg: TDConfig) -> tuple[TDNetwork, Head]:
    """A freshly initialised network and its head for `game`, seeded by cfg.seed."""
    head = Head(cfg.outputs, game.max_payoff)
    net = TDNetwork(input_size(game), cfg.hidden, head.n, cfg.activation)
    net.init_weights(np.random.default_rng(cfg.seed), cfg.init_scale)
    net.encoder = game
    if cfg.race_net:
        net.race = TDNetwork(input_size(game), cfg.hidden, head.n, cfg.activation)
        net.race.init_weights(np.random.default_rng((cfg.seed, 1)), cfg.init_scale)
        net.race.encoder = game
    return net, head


def model_flat(net: TDNetwork) -> np.ndarray:
    """Every weight of the model in one vector: the network's flat buffer, then the race network's (a copy)."""
    return net.flat.copy() if net.race is None else np.concatenate([net.flat, net.race.flat])


def set_model_flat(net: TDNetwork, flat: np.ndarray) -> None:
    """Write `model_flat`'s vector back into the network (and its race network)."""
    net.flat[...] = flat[: net.flat.size]
    if net.race is not None:
        net.race.flat[...] = flat[net.flat.size :]


def copy_as_race(net: TDNetwork) -> TDNetwork:
    """A race network that starts as a copy of `net` (a warm start for a run that adds one)."""
    race = TDNetwork(net.sizes[0], net.sizes[1:-1], net.sizes[-1], net.activation)
    race.flat[...] = net.flat
    race.encoder = net.encoder
    return race


def widened(net: TDNetwork, hidden: Sequence[int], rng: np.random.Generator, spread: float = 0.01) -> TDNetwork:
    """`net` with wider hidden layers that computes the same function (Net2WiderNet, Chen et al. 2016).

    Each new unit of a layer copies a random old unit's incoming weights and bias; the outgoing weights of
    a unit and its copies are its old ones shared out among them, each share moved by a zero-sum offset
    (normal, `spread` × the weight's scale) so the copies learn apart — the copies' activations are equal,
    so the offsets cancel and the outputs do not change (up to float rounding). Same depth, no layer narrower.
    """
    old = net.sizes[1:-1]
    if len(hidden) != len(old) or any(h < o for h, o in zip(hidden, old, strict=True)):
        raise ValueError(
            f"can widen hidden layers {list(old)} only to as many layers, none narrower; got {list(hidden)}"
        )
    W = [w.astype(np.float64) for w in net.W]
    b = [x.astype(np.float64) for x in net.b]
    for i, (width, was) in enumerate(zip(hidden, old, strict=True)):
        src = np.concatenate([np.arange(was), rng.integers(0, was, width - was)])  # [width]: the unit each copies
        counts = np.bincount(src, minlength=was)  # [was]
        W[i], b[i] = W[i][src], b[i][src]
        out = W[i + 1][:, src] / counts[src]  # [next, width]
        scale = spread * (np.abs(out).mean() or 1.0)
        for unit in np.flatnonzero(counts > 1):
            group = np.flatnonzero(src == unit)
            offsets = rng.normal(0.0, scale, (out.shape[0], len(group)))
            out[:, group] += offsets - offsets.mean(axis=1, keepdims=True)
        W[i + 1] = out
    wide = TDNetwork(net.sizes[0], hidden, net.sizes[-1], net.activation)
    for dst, w in zip(wide.W, W, strict=True):
        dst[...] = w
    for dst, x in zip(wide.b, b, strict=True):
        dst[...] = x
    wide.encoder, wide.exact = net.encoder, net.exact
    if net.race is not None:
        wide.race = widened(net.race, hidden, rng, spread)
    return wide


def with_inputs(net: TDNetwork, inputs: int) -> TDNetwork:
    """`net` reading `inputs` units, the new ones appended after its own with zero weights: the same function."""
    if inputs < net.sizes[0]:
        raise ValueError(f"can add inputs to a network of {net.sizes[0]} only, not drop them to {inputs}")
    wide = TDNetwork(inputs, net.sizes[1:-1], net.sizes[-1], net.activation)
    for dst, w in zip(wide.W, net.W, strict=True):
        dst[...] = 0.0
        dst[:, : w.shape[1]] = w
    for dst, x in zip(wide.b, net.b, strict=True):
        dst[...] = x
    wide.encoder, wide.exact = net.encoder, net.exact
    if net.race is not None:
        wide.race = with_inputs(net.race, inputs)
    return wide


def ensemble(nets: Sequence[TDNetwork], weights: Sequence[float] | None = None) -> TDNetwork:
    """One network whose outputs are the sigmoids of the members' weighted mean output logits.

    The members' hidden layers sit side by side (block-diagonal between hidden layers), each reading the
    same inputs, so the result is an ordinary TDNetwork: every player, search and export reads it unchanged.
    The members need the same inputs, depth, outputs and activation; `weights` (default equal) sum to 1.
    """
    first = nets[0]
    shape = (first.sizes[0], len(first.sizes), first.sizes[-1], first.activation)
    for net in nets:
        if (net.sizes[0], len(net.sizes), net.sizes[-1], net.activation) != shape:
            raise ValueError(
                f"ensemble members need the same inputs, depth, outputs and activation: {net.sizes} "
                f"{net.activation} against {first.sizes} {first.activation}"
            )
    if len({net.race is None for net in nets}) > 1:
        raise ValueError("ensemble members need race networks all or none")
    weights = [1.0 / len(nets)] * len(nets) if weights is None else list(weights)
    if len(weights) != len(nets) or min(weights) < 0 or abs(sum(weights) - 1.0) > 1e-6:
        raise ValueError(f"ensemble weights must be one per member, >= 0, summing to 1; got {weights}")
    hidden = [sum(net.sizes[i] for net in nets) for i in range(1, len(first.sizes) - 1)]
    out = TDNetwork(first.sizes[0], hidden, first.sizes[-1], first.activation)
    last = len(out.W) - 1
    for layer, (W, b) in enumerate(zip(out.W, out.b, strict=True)):
        blocks = [net.W[layer] for net in nets]
        if layer == last:  # every output sums its members' weighted logits
            W[...] = np.hstack([w * block for w, block in zip(weights, blocks, strict=True)])
            b[...] = sum(w * net.b[layer] for net, w in zip(nets, weights, strict=True))
            continue
        if layer == 0:  # every member reads all the inputs
            W[...] = np.vstack(blocks)
        else:  # hidden to hidden: each member's block on the diagonal
            W[...] = 0.0
            row = col = 0
            for block in blocks:
                W[row : row + block.shape[0], col : col + block.shape[1]] = block
                row, col = row + block.shape[0], col + block.shape[1]
        b[...] = np.concatenate([net.b[layer] for net in nets])
    out.encoder, out.exact = first.encoder, first.exact
    if first.race is not None:
        out.race = ensemble([net.race for net in nets], weights)
    return out
