"""MCTS over the learned model: decision nodes (pUCT) and chance nodes (afterstates, codes chosen by sigma).

A simulation walks down from the root: at a decision node it picks an action by pUCT (over the legal
actions at the root, whose mask comes from the real game; over all actions below it, as MuZero); at a
chance node (an afterstate) it picks the code maximising sigma(c) / (N(c) + 1), as Stochastic MuZero does.
The first node not yet in the tree is expanded with one model call, and its value is backed up.

Views: a decision node's value is its mover's; an afterstate's is the view of the player who acted (its
parent decision's mover). Going up from a decision node to its afterstate parent the value becomes
`reward + (1 - 2 * switch) * value`, where `switch` is the model's probability that the mover changed
(two-player zero-sum: a change negates the value); from an afterstate to its decision parent it is
unchanged. Q values are min-max normalised over the tree, starting from the known bounds [-1, 1] (MuZero's board-game
setting); an unvisited action's Q is a draw's, 0 (AlphaZero's absolute first-play urgency).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


class Model(Protocol):
    """What the search calls: the learned model, one position at a time (see net.NumpyModel)."""

    def initial(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Observation -> (state, policy [A], value)."""
        ...

    def afterstate(self, state: np.ndarray, action: int) -> tuple[np.ndarray, np.ndarray, float]:
        """(state, action) -> (afterstate, sigma [C], afterstate value)."""
        ...

    def recurrent(self, afterstate: np.ndarray, code: int) -> tuple[np.ndarray, float, float, np.ndarray, float]:
        """(afterstate, code) -> (state, reward, switch probability, policy [A], value)."""
        ...


@dataclass
class SearchParams:
    """The knobs of one search."""

    sims: int = 50
    c1: float = 1.25
    c2: float = 19652.0
    dirichlet_alpha: float = 0.3
    dirichlet_epsilon: float = 0.0  # 0: no root noise (play); self-play sets it


@dataclass
class Node:
    """A decision node (`chance` False: priors over actions) or a chance node (afterstate: priors = sigma)."""

    latent: np.ndarray
    priors: np.ndarray  # [A] policy, or [C] sigma
    chance: bool
    reward: float = 0.0  # decision node: the reward of the transition into it, the acting player's view
    sign: float = 1.0  # decision node: 1 - 2 * switch, turning its value into its parent's view
    visits: int = 0
    value_sum: float = 0.0
    children: dict[int, Node] = field(default_factory=dict)

    def value(self) -> float:
        """Mean backed-up value (0 when unvisited)."""
        return self.value_sum / self.visits if self.visits else 0.0


class MinMax:
    """The range of the Q values seen in the tree, to scale them into [0, 1]; it starts as the known bounds
    of the values (MuZero's `known_bounds`: [-1, 1] for board games) and widens with what the tree sees."""

    def __init__(self, lo: float = -1.0, hi: float = 1.0) -> None:
        self.lo, self.hi = lo, hi

    def update(self, q: float) -> None:
        """Widen the range to hold `q`."""
        self.lo, self.hi = min(self.lo, q), max(self.hi, q)

    def normalize(self, q: float) -> float:
        """`q` scaled into [0, 1] (unchanged while the range is empty)."""
        return (q - self.lo) / (self.hi - self.lo) if self.hi > self.lo else q


@dataclass
class SearchResult:
    """What a search found at the root."""

    visits: np.ndarray  # [A] root visit counts (0 off the legal actions)
    value: float  # root value, the mover's view, in [-1, 1]
    q: np.ndarray  # [A] each root action's mean value (its afterstate's), the mover's view
    prior: np.ndarray  # [A] the masked prior at the root (before noise)
    root: Node

    def policy(self) -> np.ndarray:
        """Visit shares [A]: the policy target."""
        return self.visits / max(self.visits.sum(), 1)

    def best_action(self) -> int:
        """The most visited action (ties: the higher prior, then the lower id)."""
        order = np.lexsort((np.arange(len(self.visits)), -self.prior, -self.visits))
        return int(order[0])


def select_action(node: Node, stats: MinMax, params: SearchParams) -> int:
    """pUCT over the node's actions with a positive prior (MuZero's formula); an unvisited action's Q is a draw's (0)."""
    n = node.visits
    pb_c = (math.log((n + params.c2 + 1) / params.c2) + params.c1) * math.sqrt(n)
    unvisited = stats.normalize(0.0)
    best, best_score = -1, -math.inf
    for a in np.flatnonzero(node.priors > 0):
        child = node.children.get(int(a))
        q, visits = (
            (stats.normalize(child.value()), child.visits) if child is not None and child.visits else (unvisited, 0)
        )
        score = q + pb_c * node.priors[a] / (visits + 1)
        if score > best_score:
            best, best_score = int(a), score
    return best


def select_code(node: Node) -> int:
    """The code maximising sigma(c) / (N(c) + 1) (ties: the lower code)."""
    visits = np.array([node.children[c].visits if c in node.children else 0 for c in range(len(node.priors))])
    return int(np.argmax(node.priors / (visits + 1)))


def run_search(
    model: Model, obs: np.ndarray, legal: np.ndarray, params: SearchParams, rng: np.random.Generator | None = None
) -> SearchResult:
    """`params.sims` simulations from the observation `obs` with legal-action mask `legal` [A] (bool)."""
    latent, policy, _ = model.initial(obs)
    prior = np.where(legal, policy, 0.0)
    prior = prior / prior.sum() if prior.sum() > 0 else legal / legal.sum()
    root_priors = prior
    if params.dirichlet_epsilon > 0 and rng is not None:
        idx = np.flatnonzero(legal)
        noise = rng.dirichlet([params.dirichlet_alpha] * len(idx))
        root_priors = prior.copy()
        root_priors[idx] = (1 - params.dirichlet_epsilon) * prior[idx] + params.dirichlet_epsilon * noise
    root = Node(latent, root_priors, chance=False)
    stats = MinMax()
    for _ in range(params.sims):
        node, path = root, [root]
        while True:
            if not node.chance:
                a = select_action(node, stats, params)
                child = node.children.get(a)
                if child is None:
                    after, sigma, value = model.afterstate(node.latent, a)
                    child = node.children[a] = Node(after, sigma, chance=True)
                    path.append(child)
                    break
            else:
                c = select_code(node)
                child = node.children.get(c)
                if child is None:
                    state, reward, switch, policy, value = model.recurrent(node.latent, c)
                    child = node.children[c] = Node(state, policy, chance=False, reward=reward, sign=1 - 2 * switch)
                    path.append(child)
                    break
            node = child
            path.append(node)
        backup(path, value, stats)
    num_actions = len(legal)
    visits = np.zeros(num_actions)
    q = np.zeros(num_actions)
    for a, child in root.children.items():
        visits[a], q[a] = child.visits, child.value()
    return SearchResult(visits, root.value(), q, prior, root)


def backup(path: list[Node], value: float, stats: MinMax) -> None:
    """Add the leaf's `value` (its own view) to every node of `path`, turned into each node's view."""
    g = value
    for i in range(len(path) - 1, -1, -1):
        node = path[i]
        node.visits += 1
        node.value_sum += g
        if node.chance:
            stats.update(node.value())  # the Q of its parent's action
        elif i > 0:
            g = node.reward + node.sign * g
