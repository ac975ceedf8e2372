"""The policy-value network: a residual tower adapted to `game.observation_shape`, and its evaluator.

Planes [C, H, W] (tic-tac-toe, checkers): 3x3 conv stem, then `blocks` residual blocks
(conv-BN-ReLU-conv-BN, skip, ReLU; with `global_pool` = k every k-th block adds, after its first
convolution, a per-channel bias computed from the mean and max of each channel over the board).
Flat vectors [D] (backgammon): the same tower with linear layers. Heads: policy logits over `game.num_actions` (illegal actions masked before the
softmax), value in [-1, 1] (expected payoff / `game.max_payoff`, from the mover's view): a tanh ("scalar"), or
("levels", m = max_payoff) the equity of 2m sigmoids P(payoff >= k), P(payoff <= -k), k = 1..m (`head_value`).
`NetEvaluator` is the `mcts` evaluator protocol over such a network, run through an `InferenceNet`:
a copy with batch norm folded into the layers before it, channels-last planes, and optionally
bfloat16 arithmetic on CPUs that multiply it in hardware (AMX, AVX-512 BF16).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.utils.fusion import fuse_conv_bn_eval, fuse_linear_bn_eval

from games import Game, State
from training.alphazero.config import NetConfig

MASKED = -1e9  # logit of an illegal action (finite, so 0 * log p stays 0 in the loss)


class ConvBlock(nn.Module):
    """One residual block of two 3x3 convolutions (with `pool`, a global pooling bias between them)."""

    def __init__(self, channels: int, pool: bool = False):
        super().__init__()
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(channels)
        self.pool = nn.Linear(2 * channels, channels) if pool else None
        self.conv2 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[B, C, H, W] -> [B, C, H, W]."""
        y = F.relu(self.bn1(self.conv1(x)))
        if self.pool is not None:
            y = y + global_bias(y, self.pool.weight, self.pool.bias)
        return F.relu(x + self.bn2(self.conv2(y)))


def global_bias(y: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """[B, C, H, W] -> [B, C, 1, 1]: a linear map of each channel's mean and max over the board (KataGo's pooling)."""
    pooled = torch.cat([y.mean(dim=(2, 3)), y.amax(dim=(2, 3))], dim=1)  # [B, 2C]
    return F.linear(pooled, weight, bias)[:, :, None, None]


class LinearBlock(nn.Module):
    """One residual block of two linear layers (the flat-vector twin of ConvBlock)."""

    def __init__(self, width: int):
        super().__init__()
        self.fc1 = nn.Linear(width, width, bias=False)
        self.bn1 = nn.BatchNorm1d(width)
        self.fc2 = nn.Linear(width, width, bias=False)
        self.bn2 = nn.BatchNorm1d(width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[B, W] -> [B, W]."""
        y = F.relu(self.bn1(self.fc1(x)))
        return F.relu(x + self.bn2(self.fc2(y)))


def level_count(value_head: str, max_payoff: float) -> int:
    """m, the payoff levels of a "levels" value head (round(max_payoff), at least 1); 0 for a scalar head."""
    return max(1, round(max_payoff)) if value_head == "levels" else 0


def head_value(raw: torch.Tensor, levels: int, max_payoff: float) -> torch.Tensor:
    """The value head's raw outputs [B, 1 or 2m] -> value [B] in [-1, 1]: tanh, or the levels' equity / max_payoff."""
    if not levels:
        return torch.tanh(raw).squeeze(-1)
    p = torch.sigmoid(raw.float())  # [B, 2m]: P(payoff >= k), then P(payoff <= -k)
    return ((p[:, :levels].sum(-1) - p[:, levels:].sum(-1)) / max_payoff).to(raw.dtype)


def level_targets(outcome: torch.Tensor, levels: int) -> torch.Tensor:
    """Final payoffs [B] (points, mover's view) -> the levels' targets [B, 2m]: payoff >= k, then payoff <= -k."""
    ks = torch.arange(1, levels + 1, device=outcome.device, dtype=outcome.dtype)
    return torch.cat([outcome[:, None] >= ks - 1e-6, outcome[:, None] <= -ks + 1e-6], dim=1).to(outcome.dtype)


class PolicyValueNet(nn.Module):
    """obs [B, *observation_shape] (+ legal mask [B, A]) -> (masked logits [B, A], value [B])."""

    def __init__(self, observation_shape: Sequence[int], num_actions: int, config: NetConfig, max_payoff: float = 1.0):
        super().__init__()
        self.observation_shape = tuple(observation_shape)
        self.num_actions = num_actions
        self.levels = level_count(config.value_head, max_payoff)
        self.max_payoff = float(max_payoff)
        outputs = 2 * self.levels or 1
        c = config.channels
        if len(self.observation_shape) == 3:
            planes, h, w = self.observation_shape
            self.stem = nn.Sequential(nn.Conv2d(planes, c, 3, padding=1, bias=False), nn.BatchNorm2d(c), nn.ReLU())
            k = config.global_pool
            self.tower = nn.Sequential(*[ConvBlock(c, pool=k > 0 and (i + 1) % k == 0) for i in range(config.blocks)])
            self.policy_head = nn.Sequential(
                nn.Conv2d(c, 2, 1, bias=False),
                nn.BatchNorm2d(2),
                nn.ReLU(),
                nn.Flatten(),
                nn.Linear(2 * h * w, num_actions),
            )
            self.value_head = nn.Sequential(
                nn.Conv2d(c, 1, 1, bias=False),
                nn.BatchNorm2d(1),
                nn.ReLU(),
                nn.Flatten(),
                nn.Linear(h * w, config.value_hidden),
                nn.ReLU(),
                nn.Linear(config.value_hidden, outputs),
            )
        elif len(self.observation_shape) == 1:
            (d,) = self.observation_shape
            self.stem = nn.Sequential(nn.Linear(d, c, bias=False), nn.BatchNorm1d(c), nn.ReLU())
            self.tower = nn.Sequential(*[LinearBlock(c) for _ in range(config.blocks)])
            self.policy_head = nn.Linear(c, num_actions)
            self.value_head = nn.Sequential(
                nn.Linear(c, config.value_hidden), nn.ReLU(), nn.Linear(config.value_hidden, outputs)
            )
        else:
            raise ValueError(f"observation shape {self.observation_shape}: expected planes [C, H, W] or a vector [D]")

    def forward(self, obs: torch.Tensor, mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits [B, A] with illegal actions at MASKED, value [B] in [-1, 1])."""
        logits, raw = self.heads(obs, mask)
        return logits, head_value(raw, self.levels, self.max_payoff)

    def heads(self, obs: torch.Tensor, mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits [B, A] with illegal actions at MASKED, the value head's raw outputs [B, 1 or 2m])."""
        x = self.tower(self.stem(obs))  # [B, C, H, W] or [B, C]
        logits = self.policy_head(x)  # [B, A]
        if mask is not None:
            logits = logits.masked_fill(~mask, MASKED)
        return logits, self.value_head(x)


def make_net(game: Game, config: NetConfig, seed: int | None = None) -> PolicyValueNet:
    """A freshly initialised network for `game` (seeded when `seed` is given)."""
    if seed is not None:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            return PolicyValueNet(game.observation_shape, game.num_actions, config, game.max_payoff)
    return PolicyValueNet(game.observation_shape, game.num_actions, config, game.max_payoff)


def encode(states: Sequence[State], encoder: Game | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(observations [N, *shape] float32 from each mover's view, legal masks [N, A] bool).

    `encoder`: the game the network was trained on when it is not the states' own (a network trained with
    an observation option, backgammon's hand features, playing the game without it); it encodes the states.
    """
    game = states[0].game
    encoder = encoder or game
    movers = np.array([s.current_player for s in states])
    obs = np.empty((len(states), *encoder.observation_shape), dtype=np.float32)  # [N, *shape]
    for player in np.unique(movers):  # one batched call per mover (hand features are computed in one numpy pass)
        rows = np.flatnonzero(movers == player)
        obs[rows] = encoder.observations([states[i] for i in rows], int(player))
    mask = np.zeros((len(states), game.num_actions), dtype=bool)  # [N, A]
    for i, s in enumerate(states):
        mask[i, s.legal_actions()] = True
    return obs, mask


class CachedEvaluator:
    """The mcts evaluator protocol over some `infer(obs, mask)`: priors [N, A] (softmax over legal), values [N].

    Evaluations are cached by `state.key()` (at most `cache_size`; the cache is cleared when full),
    so load new weights into a new evaluator. Time spent encoding and inferring is counted.
    Subclasses supply `infer`: the network in this process (`NetEvaluator`) or an inference server
    (`training.alphazero.inference.ServerEvaluator`).
    """

    def __init__(self, cache_size: int = 0, encoder: Game | None = None):
        self.cache_size = cache_size
        self.encoder = encoder  # the trained game, where it encodes states of another (see `encode`)
        self.cache: dict[object, tuple[np.ndarray, float]] = {}
        self.encode_seconds = 0.0
        self.net_seconds = 0.0
        self.calls = 0
        self.evaluated = 0

    def evaluate(self, states: Sequence[State]) -> tuple[np.ndarray, np.ndarray]:
        """(priors [N, A] float32, values [N] float64, mover's view)."""
        n = len(states)
        num_actions = states[0].game.num_actions
        priors = np.empty((n, num_actions), dtype=np.float32)  # [N, A]
        values = np.empty(n, dtype=np.float64)  # [N]
        todo: list[int] = []
        keys: list[object] = []
        if self.cache_size:
            for i, s in enumerate(states):
                k = s.key()
                hit = self.cache.get(k)
                if hit is None:
                    todo.append(i)
                    keys.append(k)
                else:
                    priors[i], values[i] = hit
        else:
            todo = list(range(n))
        if todo:
            t0 = time.perf_counter()
            obs, mask = encode([states[i] for i in todo], self.encoder)
            t1 = time.perf_counter()
            p, v = self.infer(obs, mask)
            self.net_seconds += time.perf_counter() - t1
            self.encode_seconds += t1 - t0
            priors[todo], values[todo] = p, v
            self.calls += 1
            self.evaluated += len(todo)
            if self.cache_size:
                if len(self.cache) + len(todo) > self.cache_size:
                    self.cache.clear()
                # rows of `priors` (numpy's own memory), not of `p`: a view of a network output keeps the
                # torch storage behind it alive, and an agent's batch-of-one calls grew ~35 MB a move that way
                for i, k in zip(todo, keys, strict=True):
                    self.cache[k] = (priors[i], float(values[i]))
        return priors, values

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Encoded states [N, *shape], legal masks [N, A] -> (softmax priors [N, A] float32, values [N] float64)."""
        raise NotImplementedError


class NetEvaluator(CachedEvaluator):
    """The mcts evaluator over a PolicyValueNet in this process (the net must already be on `device`).

    It evaluates through an `InferenceNet` made here: load new weights into a new evaluator.
    """

    def __init__(
        self, net: PolicyValueNet, device: str = "cpu", cache_size: int = 0, precision: str = "fp32",
        encoder: Game | None = None,
    ):  # fmt: skip
        super().__init__(cache_size, encoder)
        self.net = net.eval()
        self.device = torch.device(device)
        self.inference = InferenceNet(net, device, precision)

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The network on encoded states: (softmax priors [N, A], values [N])."""
        return self.inference(obs, mask)


PRECISIONS = ("fp32", "bf16", "auto")


def bf16_is_fast() -> bool:
    """Whether this CPU multiplies bfloat16 in hardware (AMX tiles or AVX-512 BF16), so bf16 inference pays."""
    cpu = torch.cpu
    checks = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
    return any(bool(getattr(cpu, name, lambda: False)()) for name in checks)


def fold_batch_norm(net: PolicyValueNet) -> PolicyValueNet:
    """A copy of `net` (in eval mode) whose batch norms are folded into the convolution or linear layer before them.

    The same function up to rounding: y = gamma * (Wx - mean) / sqrt(var + eps) + beta is one layer
    with scaled weights and a bias, so inference skips a pass over every activation.
    """
    folded = copy.deepcopy(net).eval()
    for module in folded.modules():
        if isinstance(module, ConvBlock):
            module.conv1, module.bn1 = fuse_conv_bn_eval(module.conv1, module.bn1), nn.Identity()
            module.conv2, module.bn2 = fuse_conv_bn_eval(module.conv2, module.bn2), nn.Identity()
        elif isinstance(module, LinearBlock):
            module.fc1, module.bn1 = fuse_linear_bn_eval(module.fc1, module.bn1), nn.Identity()
            module.fc2, module.bn2 = fuse_linear_bn_eval(module.fc2, module.bn2), nn.Identity()
        elif isinstance(module, nn.Sequential):
            layers = list(module)
            for i in range(len(layers) - 1):
                layer, bn = layers[i], layers[i + 1]
                if isinstance(layer, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d):
                    module[i], module[i + 1] = fuse_conv_bn_eval(layer, bn), nn.Identity()
                elif isinstance(layer, nn.Linear) and isinstance(bn, nn.BatchNorm1d):
                    module[i], module[i + 1] = fuse_linear_bn_eval(layer, bn), nn.Identity()
    return folded


class InferenceNet:
    """`net` prepared for inference: (obs [N, *shape], mask [N, A]) -> (priors [N, A] float32, values [N] float64).

    A snapshot of the weights (make a new one after training): batch norm folded (`fold_batch_norm`);
    for planes, channels-last order (the layout oneDNN's CPU convolutions run fastest on) and the
    tower run as plain functional calls (a module call's bookkeeping costs about as much as a small
    convolution); with precision "bf16" (or "auto" on a CPU where `bf16_is_fast`) batches of at least
    `bf16_min_batch` positions run in bfloat16 on the CPU: about 8 significant bits, priors and values
    within ~1 % (the tests bound it). Smaller batches stay float32, where bf16's format changes cost
    more than they save.
    """

    def __init__(self, net: PolicyValueNet, device: str = "cpu", precision: str = "fp32", bf16_min_batch: int = 8):
        if precision not in PRECISIONS:
            raise ValueError(f"precision {precision!r}: expected one of {', '.join(PRECISIONS)}")
        self.device = torch.device(device)
        self.planes = len(net.observation_shape) == 3
        self.levels, self.max_payoff = net.levels, net.max_payoff
        folded = fold_batch_norm(net).to(self.device)
        use_bf16 = self.device.type == "cpu" and (precision == "bf16" or (precision == "auto" and bf16_is_fast()))
        self.fp32 = self._prepare(folded)
        self.bf16 = self._prepare(copy.deepcopy(folded).to(torch.bfloat16)) if use_bf16 else None
        self.bf16_min_batch = bf16_min_batch

    def _prepare(self, folded: PolicyValueNet) -> Any:
        """The folded net itself (flat vectors), or its tower's tensors in channels-last order (planes)."""
        if not self.planes:
            return folded

        def conv(c: nn.Conv2d) -> tuple[torch.Tensor, torch.Tensor]:
            return c.weight.detach().contiguous(memory_format=torch.channels_last), c.bias.detach()

        def linear(fc: nn.Linear) -> tuple[torch.Tensor, torch.Tensor]:
            return fc.weight.detach(), fc.bias.detach()

        blocks = [(conv(b.conv1), conv(b.conv2), None if b.pool is None else linear(b.pool)) for b in folded.tower]
        ph, vh = folded.policy_head, folded.value_head
        return conv(folded.stem[0]), blocks, conv(ph[0]), linear(ph[4]), conv(vh[0]), linear(vh[4]), linear(vh[6])

    def _planes(self, weights: Any, x: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """PolicyValueNet.forward on planes, folded: (masked logits [N, A], value [N])."""
        stem, blocks, p_conv, p_fc, v_conv, v_fc1, v_fc2 = weights
        x = F.relu_(F.conv2d(x, *stem, padding=1))  # [N, C, H, W]
        for c1, c2, pool in blocks:
            y = F.relu_(F.conv2d(x, *c1, padding=1))
            if pool is not None:
                y = y + global_bias(y, *pool)
            x = F.relu_(F.conv2d(y, *c2, padding=1).add_(x))
        logits = F.linear(F.relu_(F.conv2d(x, *p_conv)).flatten(1), *p_fc).masked_fill_(~mask, MASKED)  # [N, A]
        v = F.relu_(F.linear(F.relu_(F.conv2d(x, *v_conv)).flatten(1), *v_fc1))
        return logits, head_value(F.linear(v, *v_fc2), self.levels, self.max_payoff)

    @torch.inference_mode()
    def __call__(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Softmax priors [N, A] float32 and values [N] float64, mover's view."""
        x = torch.from_numpy(obs).to(self.device)
        m = torch.from_numpy(mask).to(self.device)
        weights = self.fp32
        if self.bf16 is not None and len(obs) >= self.bf16_min_batch:
            weights, x = self.bf16, x.to(torch.bfloat16)
        if self.planes:
            logits, value = self._planes(weights, x.contiguous(memory_format=torch.channels_last), m)
        else:
            logits, value = weights(x, m)
        priors = torch.softmax(logits.float(), dim=-1)
        return priors.cpu().numpy(), value.float().cpu().double().numpy()  # mps has no float64


@torch.inference_mode()
def forward(
    net: PolicyValueNet, device: torch.device, obs: np.ndarray, mask: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One forward pass of `net` (in eval mode, on `device`): (softmax priors [N, A] float32, values [N] float64)."""
    logits, value = net(torch.from_numpy(obs).to(device), torch.from_numpy(mask).to(device))
    return torch.softmax(logits, dim=-1).cpu().numpy(), value.cpu().double().numpy()  # mps has no float64


DEVICES = ("cpu", "cuda", "mps")


def resolve_device(name: str) -> str:
    """The device `name` if this machine has it, else "cpu" (cuda/mps asked for but absent)."""
    if name == "cuda" and torch.cuda.is_available():
        return "cuda"
    if name == "mps" and getattr(torch.backends, "mps", None) is not None and torch.backends.mps.is_available():
        return "mps"
    return "cpu"


def count_parameters(net: nn.Module) -> int:
    """Trainable parameters."""
    return sum(p.numel() for p in net.parameters() if p.requires_grad)


def l2_penalty(net: nn.Module) -> torch.Tensor:
    """Sum of squared weights (batch-norm and biases excluded)."""
    return sum((p.pow(2).sum() for n, p in net.named_parameters() if p.dim() > 1), torch.zeros(()))


def state_dict_numpy(net: nn.Module) -> dict[str, np.ndarray]:
    """The weights as numpy arrays (picklable for worker processes without torch sharing)."""
    return {k: v.detach().cpu().numpy().copy() for k, v in net.state_dict().items()}


def load_numpy_state(net: nn.Module, weights: dict[str, np.ndarray]) -> None:
    """Load weights given as numpy arrays (read-only ones too: Ray's object store hands out read-only views)."""
    net.load_state_dict({k: torch.from_numpy(np.array(v, copy=not v.flags.writeable)) for k, v in weights.items()})
