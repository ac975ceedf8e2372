"""`format_play`'s quick path for whole plays gives what replaying each move gives: the same text, the same errors."""

import random

import pytest

import games
from games.backgammon.state import (
    PASS,
    BackgammonState,
    action_source_die,
    blocked_points,
    format_moves,
    move_sources,
    step_checker,
)
from games.base import sample_outcome
from games.spec import make_game

BIG_DOUBLES = ["fxYgYSCmhWSFEQ X 11", "//4AAACoqqqqAA X 11"]


def replayed(state: BackgammonState, actions: list[int]) -> str:
    """`format_play` as it was: every move replayed through `apply`, its legality checked where it is made."""
    if list(actions) == [PASS]:
        return "pass"
    mover, node, pairs = state.current_player, state, []
    for a in actions:
        if node.current_player != mover:
            raise ValueError(f"format_play: actions {list(actions)} run past the end of the turn")
        if a not in node.legal_actions():
            raise node.illegal(a)
        s, d = action_source_die(a)
        pairs.append((s, max(s - d, 0)))
        node = node.apply(a)
    return format_moves(pairs, state.boards[1 - mover])


def outcome(f, *args) -> tuple[str, str]:
    """('ok', the text) or (the error's type, its message)."""
    try:
        return "ok", f(*args)
    except ValueError as e:
        return type(e).__name__, str(e)


def decisions(seed: int, n: int) -> list[BackgammonState]:
    """Decision positions of random backgammon games (the start of a turn and within one)."""
    game, rng, out = make_game("backgammon"), random.Random(seed), []
    state = game.initial_state()
    while len(out) < n:
        if state.is_terminal():
            state = game.initial_state()
        elif state.is_chance():
            state = state.apply(sample_outcome(state, rng))
        else:
            out.append(state)
            state = state.apply(rng.choice(state.legal_actions()))
    return out


def test_every_order_of_every_play_reads_as_replayed():
    for state in decisions(5, 300):
        for turn in games.turns(state):
            assert state.format_play(list(turn.actions)) == replayed(state, list(turn.actions))


def test_beginnings_wrong_dice_and_illegal_moves_fail_or_read_as_replayed():
    rng = random.Random(7)
    for state in decisions(9, 400):
        legal = state.legal_actions()
        tries = [[rng.randrange(-2, PASS + 3) for _ in range(rng.randint(1, 5))] for _ in range(12)]
        tries += [[*t.actions, a] for t in games.turns(state)[:3] for a in legal[:2]]  # past the end of the turn
        tries += [list(t.actions[:-1]) for t in games.turns(state)[:3] if len(t.actions) > 1]  # beginnings
        tries += [list(reversed(t.actions)) for t in games.turns(state)[:5]]  # orders that may be illegal
        tries += [[legal[0], *([legal[0]] * (state.left - 1))]]
        for actions in tries:
            assert outcome(state.format_play, actions) == outcome(replayed, state, actions), actions


@pytest.mark.parametrize("start", BIG_DOUBLES)
def test_the_plays_of_a_big_double_read_as_replayed(start):
    state = make_game("backgammon").parse_position(start)
    for turn in state.plays():
        assert state.turn_to_string(turn.actions) == replayed(state, list(turn.actions))


def possible_plays(me: list[int], blk: tuple[bool, ...], dice: list[int], actions: tuple[int, ...], left: int):
    """Every continuation of `actions` to `left` moves, each move possible (`move_sources`) with an unused die."""
    if len(actions) == left:
        yield actions
        return
    for d in sorted(set(dice)):
        for s in move_sources(me, blk, d):
            t = step_checker(me, s, d)
            rest = list(dice)
            rest.remove(d)
            yield from possible_plays(me, blk, rest, (*actions, (s - 1) * 6 + d - 1), left)
            me[t] -= 1
            me[s] += 1


def test_a_whole_play_of_possible_moves_begun_legally_is_legal():
    # The fact the quick path stands on: a first move that is legal, then moves each possible with an unused die,
    # as many as the turn has, are a legal order (every move of it legal where it is made).
    checked = 0
    for state in [*decisions(3, 600), make_game("backgammon").parse_position(BIG_DOUBLES[0])]:
        if not state.left or state.legal_actions() == [PASS]:
            continue
        legal_orders = {t.actions for t in games.turns(state)}
        mover = state.current_player
        blk = blocked_points(state.boards[1 - mover])
        for first in state.legal_actions():
            me, (s, d) = list(state.boards[mover]), action_source_die(first)
            step_checker(me, s, d)
            rest = list(state.dice)
            rest.remove(d)
            if me[0] == 15:  # borne off: the play ends here, so a longer one goes the slow way
                continue
            for actions in possible_plays(me, blk, rest, (first,), state.left):
                assert actions in legal_orders, (state, actions)
                checked += 1
    assert checked > 1000
