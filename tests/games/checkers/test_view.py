"""Checkers' board view (docs/web.md, "The board view"): squares "1".."32", b/w men, B/W kings, [from, to] per action.

Diagrams show the 32 dark squares as the engine's render does: square 1 is b8, 4 is h8, 29 is a1, 32 is g1;
Black (player 0, 'b') starts on 1-12 at the top and moves towards 32.
"""

import json

import pytest

import games
from games import IllegalActionError
from games.testing import random_playout

GAME = games.make("checkers")
SQUARES = [str(s) for s in range(1, 33)]


def squares(**pieces: str) -> dict[str, str]:
    """The `squares` of a view with `pieces` given as s9="b" etc., every other square empty."""
    out = dict.fromkeys(SQUARES, "")
    out.update({k[1:]: v for k, v in pieces.items()})
    return out


def only(state, text: str) -> int:
    """The one action of `state` that `text` (a single step or jump) names."""
    (action,) = state.parse_move(text)
    return action


def test_the_start_has_black_men_on_1_to_12_white_men_on_21_to_32_and_black_to_move():
    view = GAME.board_view(GAME.initial_state())
    assert view == {
        "kind": "checkers",
        "squares": {str(s): "b" if s <= 12 else "w" if s >= 21 else "" for s in range(1, 33)},
        "to_move": 0,
    }
    assert list(view["squares"]) == SQUARES


def test_the_first_moves_are_steps_from_9_to_12_and_white_answers_in_absolute_numbers():
    start = GAME.initial_state()
    steps = sorted(GAME.action_squares(start, a) for a in start.legal_actions())
    assert steps == [["10", "14"], ["10", "15"], ["11", "15"], ["11", "16"], ["12", "16"], ["9", "13"], ["9", "14"]]
    after = start.apply(only(start, "11-15"))
    assert GAME.board_view(after)["squares"]["11"] == "" and GAME.board_view(after)["squares"]["15"] == "b"
    # White's action ids are in its turned frame (22-18 is id 40), its squares are the board's own numbers.
    assert only(after, "22-18") == 40
    assert GAME.action_squares(after, 40) == ["22", "18"]
    assert GAME.board_view(after)["to_move"] == 1


def test_kings_are_capitals_for_both_colours():
    #  8 |    b     .     .     . |   1-4      b8 = 1: a Black man
    #  7 | B     .     .     .    |   5-8      a7 = 5: a Black king
    #  3 | .     w     .     .    |  21-24     c3 = 22: a White man
    #  1 | .     W     .     .    |  29-32     c1 = 30: a White king
    view = GAME.board_view(GAME.parse_position("W:WK30,22:BK5,1"))
    assert view["squares"] == squares(s1="b", s5="B", s22="w", s30="W")
    assert view["to_move"] == 1


def test_a_man_stepping_onto_the_far_row_shows_as_a_king():
    #  7 | w     .     .     .    |   a7 = 5
    #  2 |    .     .     b     . |   f2 = 27: steps to e1 = 31 or g1 = 32
    state = GAME.parse_position("B:W5:B27")
    assert sorted(GAME.action_squares(state, a) for a in state.legal_actions()) == [["27", "31"], ["27", "32"]]
    view = GAME.board_view(state.apply(only(state, "27-32")))
    assert view["squares"] == squares(s5="w", s32="B")
    assert view["to_move"] == 1


def test_a_king_jumps_both_ways_and_each_jump_names_its_start_and_landing():
    #  6 |    b     .     .     . |   b6 = 9
    #  5 | .     W     .     .    |   c5 = 14: the White king jumps 14x5 (over 9) or 14x23 (over 18)
    #  4 |    .     b     .     . |   d4 = 18
    state = GAME.parse_position("W:WK14:B18,9")
    assert sorted(GAME.action_squares(state, a) for a in state.legal_actions()) == [["14", "23"], ["14", "5"]]
    view = GAME.board_view(state.apply(only(state, "14x23")))
    assert view["squares"] == squares(s9="b", s23="W")


def test_a_double_jump_is_two_actions_each_with_its_own_squares_and_the_same_player_moves_on():
    #  7 | .     .     .     w    |   g7 = 8
    #  5 | .     .     b     .    |   e5 = 15: 15x22 over d4 = 18, then 22x29 over b2 = 25 (crowned on a1)
    #  4 |    .     w     .     . |   d4 = 18
    #  2 |    w     .     .     . |   b2 = 25
    state = GAME.parse_position("B:W8,18,25:B15")
    (turn,) = games.turns(state)
    first, second = turn.actions
    assert GAME.action_squares(state, first) == ["15", "22"]
    middle = state.apply(first)
    # The jumped man is gone at once; Black is still to move, with the continuation only.
    assert GAME.board_view(middle) == {"kind": "checkers", "squares": squares(s8="w", s22="b", s25="w"), "to_move": 0}
    assert middle.legal_actions() == [second]
    assert GAME.action_squares(middle, second) == ["22", "29"]
    end = middle.apply(second)
    assert GAME.board_view(end) == {"kind": "checkers", "squares": squares(s8="w", s29="B"), "to_move": 1}


def test_a_finished_game_has_nobody_to_move_and_an_illegal_action_has_no_squares():
    #  5 | .     .     b     .    |   e5 = 15 takes the last White man: 15x22 over d4 = 18
    state = GAME.parse_position("B:W18:B15")
    end = state.apply(only(state, "15x22"))
    assert GAME.board_view(end) == {"kind": "checkers", "squares": squares(s22="b"), "to_move": None}
    # 15-19 is a step id, yet a capture is compulsory: no squares for an action the position does not allow.
    with pytest.raises(IllegalActionError):
        GAME.action_squares(state, (15 - 1) * 4 + 1)


def test_every_legal_action_of_random_games_moves_the_mover_s_own_piece_to_an_empty_square_and_views_are_json():
    checked = 0
    for seed in range(6):
        states, _ = random_playout(GAME, seed)
        for state in states:
            view = GAME.board_view(state)
            assert json.loads(json.dumps(view)) == view and list(view["squares"]) == SQUARES
            own = "bB" if view["to_move"] == 0 else "wW"
            for a in state.legal_actions():
                source, target = GAME.action_squares(state, a)
                assert view["squares"][source] in own and view["squares"][target] == ""
                checked += 1
    assert checked > 500
