"""Tic-tac-toe's board view (docs/web.md, "The board view"): cells in id order a3 b3 c3 a2 .. c1, clicks on one cell."""

import json

import pytest

import games
from games import IllegalActionError
from games.base import Game
from games.testing import random_playout

GAME = games.make("tictactoe")
IDS = ["a3", "b3", "c3", "a2", "b2", "c2", "a1", "b1", "c1"]


def play(*cells: str):
    """The state after the moves given as cell names, from the empty board."""
    state = GAME.initial_state()
    for cell in cells:
        (action,) = state.parse_move(cell)
        state = state.apply(action)
    return state


def test_the_empty_board_has_nine_empty_cells_in_reading_order_and_x_to_move():
    assert GAME.board_view(GAME.initial_state()) == {"kind": "tictactoe", "cells": [""] * 9, "ids": IDS, "to_move": 0}


def test_cells_read_the_board_top_row_first_and_o_is_to_move_after_two_x():
    #  3 | . | . | X |      cells, top row first:
    #  2 | . | X | . |      a3 b3 c3 / a2 b2 c2 / a1 b1 c1
    #  1 | O | . | . |
    #      a   b   c
    view = GAME.board_view(play("b2", "a1", "c3"))
    assert view["cells"] == ["", "", "X", "", "X", "", "O", "", ""]
    assert view["to_move"] == 1


def test_a_finished_game_has_nobody_to_move():
    #  3 | X | X | X |     X has the top row
    #  2 | O | O | . |
    #  1 | . | . | . |
    view = GAME.board_view(play("a3", "a2", "b3", "b2", "c3"))
    assert view["cells"] == ["X", "X", "X", "O", "O", "", "", "", ""]
    assert view["to_move"] is None


def test_a_move_is_a_click_on_one_cell():
    state = GAME.initial_state()
    (centre,) = state.parse_move("b2")
    assert GAME.action_squares(state, centre) == [None, "b2"]
    (corner,) = state.parse_move("c1")
    assert GAME.action_squares(state, corner) == [None, "c1"]
    with pytest.raises(IllegalActionError):
        GAME.action_squares(state, 9)


def test_every_legal_move_of_random_games_clicks_a_cell_of_the_view_and_views_are_json():
    for seed in range(20):
        states, _ = random_playout(GAME, seed)
        for state in states:
            view = GAME.board_view(state)
            assert json.loads(json.dumps(view)) == view
            for a in state.legal_actions():
                source, target = GAME.action_squares(state, a)
                assert source is None and target in view["ids"] and view["cells"][view["ids"].index(target)] == ""


def test_a_game_without_a_board_view_says_so_with_its_name():
    class Bare(Game):
        name = "bare"

        def initial_state(self):
            return GAME.initial_state()

    with pytest.raises(NotImplementedError, match="bare declares no board view"):
        Bare().board_view(GAME.initial_state())
    with pytest.raises(NotImplementedError, match="bare declares no board view"):
        Bare().action_squares(GAME.initial_state(), 4)
