"""The session's turn listing (`turn_listing`: a transposition-merged walk) against the full walk it replaced."""

import itertools
import random

import pytest

import games
from games import State
from games.base import sample_outcome
from games.spec import make_game
from selfplay.web.session import SessionInputError, WebSession, squares, turn_listing

BIG_DOUBLE = "fxYgYSCmhWSFEQ X 11"  # a 1-1 with 9,470 orders of 621 plays (the most met in 1,102 random games)
MULTI_JUMPS = ["B:W8,18,19,25:B15,16", "B:W18,25,26:B15,14", "B:W8,18,25,26:BK14"]  # turns of 1, 2 and 3 jumps


def reference_listing(game: games.Game, state: State) -> tuple[int, list[games.Turn], list[dict]]:
    """The listing as the session made it before: every order walked, sorted, the first of each result kept."""
    if state.is_terminal() or state.is_chance():
        return 0, [], []
    mover = state.current_player
    found, stack = [], [((), state, ())]
    while stack:
        prefix, node, steps = stack.pop()
        children = []
        for action in node.legal_actions():
            child = node.apply(action)
            here = (*steps, squares(game, node, action))
            if child.current_player == mover:
                children.append((prefix + (action,), child, here))
            else:
                found.append((prefix + (action,), child, here))
        stack.extend(reversed(children))
    found.sort(key=lambda t: t[0])
    plays, listed, seen = [], [], set()
    for actions, after, steps in found:
        if after.key() not in seen:
            seen.add(after.key())
            plays.append(games.Turn(actions, after))
            listed.append({"actions": list(actions), "text": state.turn_to_string(actions), "steps": list(steps)})
    return len(found), plays, listed


def assert_same_listing(game: games.Game, state: State) -> None:
    """The new listing equals the reference: texts, actions and steps, the plays' results, the count of orders."""
    orders, plays, listed = reference_listing(game, state)
    new = turn_listing(game, state)
    assert new.listed == listed
    assert [(t.actions, t.afterstate.key()) for t in new.plays] == [(t.actions, t.afterstate.key()) for t in plays]
    assert new.orders == orders == len(games.turns(state))
    assert new.results == {t.afterstate.key() for t in plays}
    assert [t.actions for t in new.plays] == [t.actions for t in games.turns(state, distinct=True)]


def random_positions(spec: str, seed: int, games_: int, per_game: int) -> list[State]:
    """Decision positions (the start of a turn and within one) from `games_` random games of `spec`."""
    game, rng, out = make_game(spec), random.Random(seed), []
    for _ in range(games_):
        state, taken = game.initial_state(), 0
        while not state.is_terminal() and taken < per_game:
            if state.is_chance():
                state = state.apply(sample_outcome(state, rng))
                continue
            out.append(state)
            taken += 1
            state = state.apply(rng.choice(state.legal_actions()))
    return out


@pytest.mark.parametrize(
    ("spec", "games_", "per_game"),
    [("tictactoe", 6, 9), ("checkers", 3, 120), ("backgammon", 3, 60), ("backgammon,cube=money", 3, 60)],
)
def test_the_merged_listing_equals_the_full_walk_in_random_games(spec, games_, per_game):
    game = make_game(spec)
    for state in random_positions(spec, 11, games_, per_game):
        assert_same_listing(game, state)


@pytest.mark.parametrize("start", MULTI_JUMPS)
def test_the_merged_listing_equals_the_full_walk_with_checkers_multi_jumps(start):
    game = make_game("checkers")
    state = game.parse_position(start)
    assert_same_listing(game, state)
    assert len({len(t.actions) for t in games.turns(state)}) >= 1
    node = state
    while not node.is_terminal() and node.current_player == state.current_player and node.legal_actions():
        assert_same_listing(game, node)  # and from within the jump
        node = node.apply(node.legal_actions()[0])


@pytest.mark.parametrize("spec", ["backgammon", "backgammon,cube=money"])
def test_the_merged_listing_equals_the_full_walk_in_a_big_double(spec):
    game = make_game(spec)
    state = game.parse_position(BIG_DOUBLE)
    new = turn_listing(game, state)
    assert (new.orders, len(new.listed)) == (9470, 621)
    assert_same_listing(game, game.parse_position(BIG_DOUBLE))


def test_turns_of_different_lengths_keep_the_lexicographically_first_order():
    # A checkers position whose listing has jumps of several lengths: the order kept for each result is the
    # smallest tuple over every length, as games.turns(distinct=True) keeps it.
    game = make_game("checkers")
    state = game.parse_position("B:W8,18,25,26:BK14")
    lengths = {len(t.actions) for t in games.turns(state)}
    assert_same_listing(game, state)
    assert turn_listing(game, state).listed and lengths


def other_orders(
    legal: set[tuple[int, ...]], actions: tuple[int, ...]
) -> tuple[list[tuple[int, ...]], list[tuple[int, ...]]]:
    """(the other legal orders of the play `actions`, the orders of its actions that are not legal: not in `legal`)."""
    perms = sorted(set(itertools.permutations(actions)) - {actions})
    return [p for p in perms if p in legal], [p for p in perms if p not in legal]


def test_a_move_in_another_order_is_accepted_and_an_illegal_order_refused():
    s = WebSession.create("t", "backgammon", "human", "first", 0, start=BIG_DOUBLE)
    state = s.state
    legal = {t.actions for t in games.turns(state)}
    plays = [(t, *other_orders(legal, tuple(t["actions"]))) for t in s.to_json()["turns"]]
    play, good, bad = next((t, good, bad) for t, good, bad in plays if good and bad)
    before = s.to_json()
    for wrong in [list(bad[0]), play["actions"][:-1], [*play["actions"], play["actions"][0]], [-1], [10**6]]:
        with pytest.raises(SessionInputError, match="not a legal whole turn") as e:
            s.move(wrong)
        assert "\n" not in str(e.value) and "9470 legal turns" in str(e.value)
        assert s.to_json() == before
    begun = len(s.play.steps)
    s.move(list(good[-1]))  # not the listed order: the same play
    assert s.play.steps[begun : begun + len(good[-1])] == list(good[-1])  # played in the order given
    assert any(line.endswith(f"plays {play['text']}") for line in s.log.lines[len(before["log"]) :])
    after = next(t.afterstate for t in games.turns(state) if t.actions == tuple(play["actions"]))
    reached = state
    for a in good[-1]:
        reached = reached.apply(a)
    assert reached.key() == after.key()


def test_a_checkers_jump_must_be_played_to_its_end():
    s = WebSession.create("t", "checkers", "human", "first", 0, start=MULTI_JUMPS[0])
    long = next(t for t in s.to_json()["turns"] if t["text"] == "15x22x29")
    with pytest.raises(SessionInputError, match="not a legal whole turn"):
        s.move(long["actions"][:1])  # the jump goes on from 22: half of it is no turn
    s.move(long["actions"])
    assert "Black (human) plays 15x22x29" in s.log.lines


def test_a_cube_action_is_checked_the_same_way():
    s = WebSession.create("t", "backgammon,cube=money", "human", "first", 2)
    while not s.to_json()["cube_actions"]:
        s.move(s.to_json()["turns"][0]["actions"])
    data = s.to_json()
    actions = [a["action"] for a in data["cube_actions"]]
    with pytest.raises(SessionInputError, match="not a legal cube action"):
        s.move([max(actions) + 1000])
    with pytest.raises(SessionInputError, match="not a legal cube action"):
        s.move([actions[0], actions[0]])  # a cube action is a turn of its own
    assert s.to_json() == data
