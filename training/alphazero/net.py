"""The policy-value network: a residual tower adapted to `game.observation_shape`, and its evaluator.

Planes [C, H, W] (tic-tac-toe, checkers): 3x3 conv stem, then `blocks` residual blocks
(conv-BN-ReLU-conv-BN, skip, ReLU). Flat vectors [D] (backgammon): the same tower with linear
layers. Heads: policy logits over `game.num_actions` (illegal actions masked before the
softmax), value tanh in [-1, 1] (expected payoff / `game.max_payoff`, from the mover's view).
`NetEvaluator` is the `mcts` evaluator protocol over such a network.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from games import Game, State
from training.alphazero.config import NetConfig

MASKED = -1e9  # logit of an illegal action (finite, so 0 * log p stays 0 in the loss)


class ConvBlock(nn.Module):
    """One residual block of two 3x3 convolutions."""

    def __init__(self, channels: int):
        super().__init__()
        self.conv1 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.bn1 = nn.BatchNorm2d(channels)
        self.conv2 = nn.Conv2d(channels, channels, 3, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """[B, C, H, W] -> [B, C, H, W]."""
        y = F.relu(self.bn1(self.conv1(x)))
        return F.relu(x + self.bn2(self.conv2(y)))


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


class PolicyValueNet(nn.Module):
    """obs [B, *observation_shape] (+ legal mask [B, A]) -> (masked logits [B, A], value [B])."""

    def __init__(self, observation_shape: Sequence[int], num_actions: int, config: NetConfig):
        super().__init__()
        self.observation_shape = tuple(observation_shape)
        self.num_actions = num_actions
        c = config.channels
        if len(self.observation_shape) == 3:
            planes, h, w = self.observation_shape
            self.stem = nn.Sequential(nn.Conv2d(planes, c, 3, padding=1, bias=False), nn.BatchNorm2d(c), nn.ReLU())
            self.tower = nn.Sequential(*[ConvBlock(c) for _ in range(config.blocks)])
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
                nn.Linear(config.value_hidden, 1),
            )
        elif len(self.observation_shape) == 1:
            (d,) = self.observation_shape
            self.stem = nn.Sequential(nn.Linear(d, c, bias=False), nn.BatchNorm1d(c), nn.ReLU())
            self.tower = nn.Sequential(*[LinearBlock(c) for _ in range(config.blocks)])
            self.policy_head = nn.Linear(c, num_actions)
            self.value_head = nn.Sequential(
                nn.Linear(c, config.value_hidden), nn.ReLU(), nn.Linear(config.value_hidden, 1)
            )
        else:
            raise ValueError(f"observation shape {self.observation_shape}: expected planes [C, H, W] or a vector [D]")

    def forward(self, obs: torch.Tensor, mask: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """(logits [B, A] with illegal actions at MASKED, value [B] in [-1, 1])."""
        x = self.tower(self.stem(obs))  # [B, C, H, W] or [B, C]
        logits = self.policy_head(x)  # [B, A]
        if mask is not None:
            logits = logits.masked_fill(~mask, MASKED)
        value = torch.tanh(self.value_head(x)).squeeze(-1)  # [B]
        return logits, value


def make_net(game: Game, config: NetConfig, seed: int | None = None) -> PolicyValueNet:
    """A freshly initialised network for `game` (seeded when `seed` is given)."""
    if seed is not None:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            return PolicyValueNet(game.observation_shape, game.num_actions, config)
    return PolicyValueNet(game.observation_shape, game.num_actions, config)


def encode(states: Sequence[State]) -> tuple[np.ndarray, np.ndarray]:
    """(observations [N, *shape] float32 from each mover's view, legal masks [N, A] bool)."""
    game = states[0].game
    obs = np.stack([s.observation(s.current_player) for s in states])  # [N, *shape]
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

    def __init__(self, cache_size: int = 0):
        self.cache_size = cache_size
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
            obs, mask = encode([states[i] for i in todo])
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
                for j, k in enumerate(keys):
                    self.cache[k] = (p[j], float(v[j]))
        return priors, values

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Encoded states [N, *shape], legal masks [N, A] -> (softmax priors [N, A] float32, values [N] float64)."""
        raise NotImplementedError


class NetEvaluator(CachedEvaluator):
    """The mcts evaluator over a PolicyValueNet in this process (the net must already be on `device`)."""

    def __init__(self, net: PolicyValueNet, device: str = "cpu", cache_size: int = 0):
        super().__init__(cache_size)
        self.net = net.eval()
        self.device = torch.device(device)

    def infer(self, obs: np.ndarray, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The network on encoded states: (softmax priors [N, A], values [N])."""
        return forward(self.net, self.device, obs, mask)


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
