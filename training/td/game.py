"""One self-play game: greedy (ε-greedy) plays over afterstates, learning after every play."""

from __future__ import annotations

import hashlib
import random
from pathlib import Path

import numpy as np

from games import Game, NotationError, State
from games.base import sample_outcome
from training.td.config import TDConfig
from training.td.heads import Head
from training.td.learner import TDLambda
from training.td.lookahead import RaceActs, afterstates, best_index, evaluate_afterstates
from training.td.network import TDNetwork


def self_play_game(
    game: Game, net: TDNetwork, head: Head, td: TDLambda, cfg: TDConfig, rng: random.Random, alpha: float
) -> int:
    """Play one greedy (ε-greedy) self-play game, learning after every play; returns the plays made."""
    td.reset()
    state = random_start(game, cfg, rng)
    plays = 0
    while not state.is_terminal():
        if state.is_chance():
            state = state.apply(sample_outcome(state, rng))
            continue
        mover = state.current_player
        ts = afterstates(state)
        eq, acts = evaluate_afterstates(net, head, ts, mover)
        greedy = best_index(eq, rng)
        explore = cfg.epsilon > 0 and len(ts) > 1 and rng.random() < cfg.epsilon
        i = rng.randrange(len(ts)) if explore else greedy
        state = ts[i].afterstate
        plays += 1
        if explore and cfg.cut_traces and i != greedy:
            # Watkins-style: back up the greedy play's value, then restart the trace at the explored play
            if td.u_prev is not None:
                g = ts[greedy].afterstate
                target = td.head.target(g.returns()[0]) if g.is_terminal() else td.head.to_p0(acts[-1][greedy], mover)
                td.update(cfg.gamma * target, alpha)
            td.reset()
            if state.is_terminal():
                return plays
            td.accumulate(acts, i, mover, _images(game, state, mover, cfg))
        elif state.is_terminal():
            break
        else:
            learner, chosen = td, acts
            if isinstance(acts, RaceActs):
                chosen = acts.contact
                if acts.is_race[i]:  # a race: the race network learns from here on
                    if td.u_prev is not None:
                        td.hand_over(td.head.to_p0(acts.race[-1][i], mover), alpha)
                    learner, chosen = td.race, acts.race
            learner.step(chosen, i, mover, alpha, _images(game, state, mover, cfg))  # type: ignore[union-attr]
            exact = game.exact_value(state, 0) if cfg.exact else None
            if exact is not None:  # the rest of the game is known: learn its value and stop here
                td.finish_at(td.head.gammonless_target(exact), alpha)
                return plays
    td.finish(state.returns()[0], alpha)
    return plays


def random_start(game: Game, cfg: TDConfig, rng: random.Random) -> State:
    """The opening state of a self-play game: with cfg.start_positions, a listed position for a cfg.start_share
    of the games; else the initial state, or (cfg.random_start > 0) a live state 0..random_start random plays in."""
    if cfg.start_positions:  # the draw only happens with a list, so runs without one replay as before
        starts = start_states(game, cfg.start_positions)
        if rng.random() < cfg.start_share:
            return starts[rng.randrange(len(starts))]
    if cfg.random_start <= 0:
        return game.initial_state()
    while True:
        k = rng.randint(0, cfg.random_start)
        node = game.initial_state()
        while k and not node.is_terminal():
            if node.is_chance():
                node = node.apply(sample_outcome(node, rng))
                continue
            node = rng.choice(afterstates(node)).afterstate
            k -= 1
        if not node.is_terminal():
            return node


_STARTS: dict[tuple[str, str, str], tuple[list[State], str]] = {}


def start_states(game: Game, path: str | Path) -> list[State]:
    """The live positions listed in `path` (one per line in the game's notation), read once per process.

    ValueError naming the file, the line and what is accepted when a line does not parse or is a finished game.
    """
    return _starts(game, path)[0]


def start_positions_sha256(game: Game, path: str | Path) -> str:
    """The SHA-256 of the list `start_states` read (what this process's games open from), as hex."""
    return _starts(game, path)[1]


def _starts(game: Game, path: str | Path) -> tuple[list[State], str]:
    key = (game.name, repr(sorted(game.options.items())), str(path))
    if key not in _STARTS:
        _STARTS[key] = _read_starts(game, Path(path))
    return _STARTS[key]


def _read_starts(game: Game, path: Path) -> tuple[list[State], str]:
    try:
        data = path.read_bytes()
        lines = data.decode("utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"start_positions: cannot read {path} ({e.__class__.__name__}): give a text file with one "
                         f"{game.name} position per line") from None  # fmt: skip
    states = []
    for lineno, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        try:
            state = game.parse_position(text)
        except NotationError as e:
            raise ValueError(f"start_positions: {path}, line {lineno}: {e}") from None
        if state.is_terminal():
            raise ValueError(
                f"start_positions: {path}, line {lineno}: {text!r} is a finished game; list live positions"
            )
        states.append(state)
    if not states:
        raise ValueError(f"start_positions: {path} lists no positions (one {game.name} position per line)")
    return states, hashlib.sha256(data).hexdigest()


def _images(game: Game, after: State, mover: int, cfg: TDConfig) -> np.ndarray | None:
    """The symmetric observations [S, D] of an afterstate when cfg.symmetry (identity first), else None."""
    if not cfg.symmetry:
        return None
    obs = after.observation(mover)
    return np.stack([o.ravel() for o, _ in game.symmetries(obs, np.zeros(game.num_actions, np.float32))])
