"""GNU Backgammon as the oracle: our distinct legal plays equal gnubg's, for every roll of random positions."""

import random

import pytest

import games
from games.backgammon import REGULAR_ROLLS, encode_position_id
from games.base import sample_outcome
from selfplay.baselines.gnubg import Gnubg, find_gnubg

pytestmark = pytest.mark.skipif(find_gnubg() is None, reason="GNU Backgammon (gnubg) is not installed")


def random_positions(n: int, seed: int) -> list:
    """`n` distinct positions with a player about to roll, met in uniformly random games."""
    game = games.make("backgammon")
    rng = random.Random(seed)
    seen, out = set(), []
    while len(out) < n:
        state = game.initial_state()
        while not state.is_terminal() and len(out) < n:
            if state.is_chance():
                if state.turn >= 0 and rng.random() < 0.25 and state.position_id() not in seen:
                    seen.add(state.position_id())
                    out.append(state)
                state = state.apply(sample_outcome(state, rng))
            else:
                state = state.apply(rng.choice(state.legal_actions()))
    return out


def ours(state, d1: int, d2: int) -> dict[str, str]:
    """Our distinct plays for a roll: afterstate Position ID (gnubg's orientation) -> gnubg-style text."""
    game = state.game
    node = game.from_position_id(state.position_id(), dice=(d1, d2))
    out = {}
    for turn in node.plays():
        after = turn.afterstate.boards
        key = encode_position_id(after[0], after[1])  # the mover stays "on roll", as gnubg leaves it
        out[key] = node.format_play(turn.actions)
    return out


def check_positions(positions: list) -> None:
    items = [(s.position_id(), a, b) for s in positions for a, b in REGULAR_ROLLS]
    with Gnubg() as gnubg:
        answers = []
        for i in range(0, len(items), 210):
            answers.extend(gnubg.legal_plays(items[i : i + 210]))
    for (pid, a, b), theirs in zip(items, answers, strict=True):
        state = games.make("backgammon").from_position_id(pid)
        mine = ours(state, a, b)
        if not theirs:  # gnubg lists nothing when the roll cannot be played
            theirs_map = {encode_position_id(*games.make("backgammon").from_position_id(pid).boards): "pass"}
        else:
            theirs_map = {after: text for text, after in theirs}
        assert set(mine) == set(theirs_map), (
            f"{pid} roll {a}-{b}: ours {sorted(mine.values())} gnubg {sorted(theirs_map.values())}"
        )
        assert mine == theirs_map, f"{pid} roll {a}-{b}: move texts differ"


def test_our_legal_afterstates_equal_gnubgs_on_60_random_positions():
    """Every roll of 60 random positions (1,260 positions with dice); the slow test below takes 2,000."""
    check_positions(random_positions(60, seed=4))


@pytest.mark.slow
def test_our_legal_afterstates_equal_gnubgs_on_2000_random_positions():
    check_positions(random_positions(2000, seed=44))
