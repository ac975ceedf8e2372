"""The Stochastic MuZero networks: representation h, afterstate dynamics phi, afterstate prediction psi,
dynamics g, prediction f and the chance encoder e; and `NumpyModel`, their fast batch-of-one inference for search.

Every network is a two-layer MLP over flat vectors (the games' observations flattened). Latent
(after)states are min-max scaled to [0, 1] per position, as in MuZero. Views: a state's value and
policy are the mover's (the player to move at that decision); an afterstate's value and the reward of
the transition out of it are the view of the player who acted; `switch` is the probability that the
next decision's mover is the other player (its sign turns the next value into this view).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from games import Game
from training.muzero.config import NetConfig


def mlp(inputs: int, hidden: int, outputs: int) -> nn.Sequential:
    """Linear -> ReLU -> Linear."""
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, outputs))


def scale_latent(x: torch.Tensor) -> torch.Tensor:
    """Each row min-max scaled to [0, 1] (MuZero's hidden-state normalisation). [B, L] -> [B, L]."""
    lo = x.min(dim=-1, keepdim=True).values
    hi = x.max(dim=-1, keepdim=True).values
    return (x - lo) / (hi - lo).clamp_min(1e-5)


def chance_code(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(straight-through one-hot code, encoder probabilities, hard one-hot) of encoder logits [B, C].

    The forward value of the code is the one-hot of the most probable code; its gradient is that of the
    probabilities (VQ-VAE's straight-through estimator over a fixed codebook of one-hot vectors).
    """
    probs = F.softmax(logits, dim=-1)  # [B, C]
    onehot = F.one_hot(probs.argmax(dim=-1), probs.shape[-1]).to(probs.dtype)  # [B, C]
    return onehot + probs - probs.detach(), probs, onehot


class MuZeroNet(nn.Module):
    """h, phi, psi, g, f and e of Stochastic MuZero for one game's observation size and action count."""

    def __init__(self, obs_size: int, num_actions: int, cfg: NetConfig):
        super().__init__()
        h, lat, c = cfg.hidden, cfg.latent, cfg.codebook_size
        self.num_actions, self.codebook_size, self.latent = num_actions, c, lat
        self.representation = mlp(obs_size, h, lat)  # h: observation -> state
        self.afterstate_dynamics = mlp(lat + num_actions, h, lat)  # phi: (state, action) -> afterstate
        self.afterstate_prediction = mlp(lat, h, c + 1)  # psi: afterstate -> (sigma logits, Q)
        self.dynamics = mlp(lat + c, h, lat + 2)  # g: (afterstate, code) -> (state, reward, switch logit)
        self.prediction = mlp(lat, h, num_actions + 1)  # f: state -> (policy logits, value)
        self.encoder = mlp(obs_size, h, c)  # e: next observation -> code logits

    def initial(self, obs: torch.Tensor) -> torch.Tensor:
        """h: observations [B, O] -> states [B, L]."""
        return scale_latent(self.representation(obs))

    def afterstate(self, state: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """phi: states [B, L], actions [B] -> afterstates [B, L]."""
        a = F.one_hot(action.long(), self.num_actions).to(state.dtype)  # [B, A]
        return scale_latent(self.afterstate_dynamics(torch.cat([state, a], dim=-1)))

    def afterstate_predict(self, afterstate: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """psi: afterstates [B, L] -> (sigma logits [B, C], afterstate value [B] in [-1, 1], the actor's view)."""
        out = self.afterstate_prediction(afterstate)
        return out[:, :-1], torch.tanh(out[:, -1])

    def step(self, afterstate: torch.Tensor, code: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """g: afterstates [B, L], codes [B, C] -> (states [B, L], rewards [B] in [-1, 1], switch logits [B])."""
        out = self.dynamics(torch.cat([afterstate, code], dim=-1))
        return scale_latent(out[:, : self.latent]), torch.tanh(out[:, self.latent]), out[:, self.latent + 1]

    def predict(self, state: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """f: states [B, L] -> (policy logits [B, A], value [B] in [-1, 1], the mover's view)."""
        out = self.prediction(state)
        return out[:, :-1], torch.tanh(out[:, -1])

    def encode(self, next_obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """e: next observations [B, O] -> (straight-through codes, probabilities, one-hots), each [B, C]."""
        return chance_code(self.encoder(next_obs))


def obs_size(game: Game) -> int:
    """The length of a flattened observation."""
    return int(math.prod(game.observation_shape))


def make_net(game: Game, cfg: NetConfig, seed: int = 0) -> MuZeroNet:
    """A freshly initialised network for `game` (same seed, same weights)."""
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        return MuZeroNet(obs_size(game), game.num_actions, cfg)


def _softmax(x: np.ndarray) -> np.ndarray:
    e = np.exp(x - x.max())
    return e / e.sum()


def _scale(x: np.ndarray) -> np.ndarray:
    lo, hi = x.min(), x.max()
    return (x - lo) / max(hi - lo, 1e-5)


class NumpyModel:
    """The trained model for search, one position at a time in numpy (no torch call per simulation).

    The three calls of the search: `initial(obs)`, `afterstate(state, action)`, `recurrent(afterstate, code)`.
    """

    def __init__(self, net: MuZeroNet):
        sd = {k: v.detach().cpu().double().numpy() for k, v in net.state_dict().items()}
        self.num_actions, self.codebook_size, self.latent = net.num_actions, net.codebook_size, net.latent
        self.layers = {
            name: (sd[f"{name}.0.weight"].T, sd[f"{name}.0.bias"], sd[f"{name}.2.weight"].T, sd[f"{name}.2.bias"])
            for name in ("representation", "afterstate_dynamics", "afterstate_prediction", "dynamics", "prediction")
        }

    def _mlp(self, name: str, x: np.ndarray) -> np.ndarray:
        w1, b1, w2, b2 = self.layers[name]
        return np.maximum(x @ w1 + b1, 0.0) @ w2 + b2

    def _predict(self, state: np.ndarray) -> tuple[np.ndarray, float]:
        out = self._mlp("prediction", state)
        return _softmax(out[:-1]), float(np.tanh(out[-1]))

    def initial(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Observation [O] -> (state [L], policy over all actions [A], value)."""
        state = _scale(self._mlp("representation", obs.reshape(-1).astype(np.float64)))
        return (state, *self._predict(state))

    def afterstate(self, state: np.ndarray, action: int) -> tuple[np.ndarray, np.ndarray, float]:
        """(state [L], action) -> (afterstate [L], sigma over codes [C], afterstate value)."""
        a = np.zeros(self.num_actions)
        a[action] = 1.0
        after = _scale(self._mlp("afterstate_dynamics", np.concatenate([state, a])))
        out = self._mlp("afterstate_prediction", after)
        return after, _softmax(out[:-1]), float(np.tanh(out[-1]))

    def recurrent(self, afterstate: np.ndarray, code: int) -> tuple[np.ndarray, float, float, np.ndarray, float]:
        """(afterstate [L], code) -> (state [L], reward, switch probability, policy [A], value)."""
        c = np.zeros(self.codebook_size)
        c[code] = 1.0
        out = self._mlp("dynamics", np.concatenate([afterstate, c]))
        state = _scale(out[: self.latent])
        reward, switch = float(np.tanh(out[self.latent])), float(1.0 / (1.0 + np.exp(-out[self.latent + 1])))
        return (state, reward, switch, *self._predict(state))
