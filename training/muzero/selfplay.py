"""Self-play with the real engine: each decision searched over the learned model, the game played for real.

A trajectory keeps, for each of its T decisions t: the mover's observation, the action, the root visit
shares and value, the reward of the transition (0, or the acting player's payoff at the end, scaled by
the game's max_payoff) and whether the next decision's mover differs; plus the observation after the
last decision (T + 1 observations). Chance outcomes (dice) are played by the engine and never stored: the
chance encoder infers a code from the next observation. Each observation is the mover's view; the final
one is the next player's view of the end position.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from games import Game, State
from training.deeprl import through_chance
from training.muzero.config import MuZeroConfig
from training.muzero.search import Model, SearchParams, run_search


@dataclass
class Trajectory:
    """One self-play game, T decisions."""

    obs: np.ndarray  # [T + 1, O] float32: each decision's observation (the mover's view), then the final one
    actions: np.ndarray  # [T] int64
    policies: np.ndarray  # [T, A] float32 root visit shares
    values: np.ndarray  # [T] float32 root values, the mover's view
    rewards: np.ndarray  # [T] float32 reward of transition t, the acting player's view, in [-1, 1]
    switch: np.ndarray  # [T] float32 1 where decision t + 1's mover is not decision t's (1 after the last)
    players: np.ndarray  # [T] int8 the mover of each decision (player 0 or 1)
    outcome: float  # player 0's payoff (0 for an adjudicated draw)

    def __len__(self) -> int:
        return len(self.actions)


def search_params(cfg: MuZeroConfig, noise: bool) -> SearchParams:
    """The search of self-play (`noise`: with the root's Dirichlet noise) or of play."""
    m = cfg.mcts
    return SearchParams(m.sims, m.c1, m.c2, m.dirichlet_alpha, m.dirichlet_epsilon if noise else 0.0)


def decision_limit(game: Game, cfg: MuZeroConfig) -> int:
    """The most decisions a self-play game may take before it is adjudicated a draw (0: none)."""
    return cfg.selfplay.max_decisions or game.max_game_length


def legal_mask(state: State, num_actions: int) -> np.ndarray:
    """[A] bool: the legal actions of a decision state."""
    mask = np.zeros(num_actions, dtype=bool)
    mask[state.legal_actions()] = True
    return mask


def play_game(game: Game, model: Model, cfg: MuZeroConfig, rng: np.random.Generator) -> Trajectory:
    """One self-play game of `game` with searches over `model`."""
    params = search_params(cfg, noise=True)
    limit = decision_limit(game, cfg)
    state = through_chance(game.initial_state(), rng)
    obs, actions, policies, values, players = [], [], [], [], []
    while not state.is_terminal() and not (limit and len(actions) >= limit):
        mover = state.current_player
        o = state.observation(mover).reshape(-1)
        result = run_search(model, o, legal_mask(state, game.num_actions), params, rng)
        pi = result.policy()
        if len(actions) < cfg.selfplay.temperature_moves:
            action = int(rng.choice(len(pi), p=pi))
        else:
            action = result.best_action()
        obs.append(o)
        actions.append(action)
        policies.append(pi)
        values.append(result.value)
        players.append(mover)
        state = through_chance(state.apply(action), rng)
    last = players[-1] if players else 0
    final_view = (last + 1) % game.num_players if state.is_terminal() else state.current_player
    obs.append(state.observation(final_view).reshape(-1))
    t = len(actions)
    rewards = np.zeros(t, dtype=np.float32)
    outcome = 0.0
    if state.is_terminal() and t:
        returns = state.returns()
        rewards[-1] = returns[last] / game.max_payoff
        outcome = float(returns[0])
    switch = np.ones(t, dtype=np.float32)
    switch[:-1] = np.array(players[1:]) != np.array(players[:-1])
    return Trajectory(
        np.asarray(obs, dtype=np.float32), np.asarray(actions, dtype=np.int64),
        np.asarray(policies, dtype=np.float32).reshape(t, game.num_actions), np.asarray(values, dtype=np.float32),
        rewards, switch, np.asarray(players, dtype=np.int8), outcome,
    )  # fmt: skip


def play_games(
    game: Game, model: Model, cfg: MuZeroConfig, seeds: list[int], progress: bool = False, desc: str = ""
) -> list[Trajectory]:
    """One game per seed, in this process."""
    out = []
    for seed in tqdm(seeds, desc=desc, unit="game", disable=not progress, leave=False):
        out.append(play_game(game, model, cfg, np.random.default_rng(seed)))
    return out


def symmetric_trajectories(game: Game, tr: Trajectory) -> list[Trajectory]:
    """`tr` under each of the game's symmetries (`game.symmetries`, identity first): one symmetry for the whole
    game, applied to every observation, search policy and action (tic-tac-toe: 8 games; most games: `tr` alone)."""
    shape, num_actions = game.observation_shape, game.num_actions
    eye = np.eye(num_actions, dtype=np.float32)
    obs = [game.symmetries(o.reshape(shape), np.zeros(num_actions, np.float32)) for o in tr.obs]  # [T+1][S]
    pol = [game.symmetries(o.reshape(shape), p) for o, p in zip(tr.obs, tr.policies, strict=False)]  # [T][S]
    act = [game.symmetries(o.reshape(shape), eye[a]) for o, a in zip(tr.obs, tr.actions, strict=False)]  # [T][S]
    if len(obs[0]) == 1:
        return [tr]
    out = []
    for i in range(len(obs[0])):
        out.append(
            Trajectory(
                np.stack([o[i][0].reshape(-1) for o in obs]).astype(np.float32),
                np.array([int(np.argmax(a[i][1])) for a in act], dtype=np.int64),
                np.stack([p[i][1] for p in pol]).astype(np.float32).reshape(len(tr), num_actions),
                tr.values,
                tr.rewards,
                tr.switch,
                tr.players,
                tr.outcome,
            )  # fmt: skip
        )
    return out


def summary(trajectories: list[Trajectory]) -> dict[str, float]:
    """Games, decisions, and player 0's wins/draws/losses of a batch of games."""
    outcomes = np.array([t.outcome for t in trajectories])
    return {
        "games": len(trajectories),
        "decisions": int(sum(len(t) for t in trajectories)),
        "p0_wins": int((outcomes > 0).sum()),
        "draws": int((outcomes == 0).sum()),
        "p0_losses": int((outcomes < 0).sum()),
        "mean_length": float(np.mean([len(t) for t in trajectories])) if trajectories else 0.0,
    }
