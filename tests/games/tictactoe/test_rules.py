"""Tic-tac-toe against ground truth: exact state counts, hand-traced boards, notation."""

import numpy as np
import pytest

import games
from games import TERMINAL, IllegalActionError, NotationError

GAME = games.make("tictactoe")


def play(*cells: str):
    """The state after the moves given as cell names, from the empty board."""
    state = GAME.initial_state()
    for cell in cells:
        (action,) = state.parse_move(cell)
        state = state.apply(action)
    return state


def reachable():
    """Every position reachable from the empty board, by key."""
    seen = {}
    stack = [GAME.initial_state()]
    while stack:
        s = stack.pop()
        if s.key() in seen:
            continue
        seen[s.key()] = s
        stack.extend(s.apply(a) for a in s.legal_actions())
    return seen


def count_games(state) -> int:
    if state.is_terminal():
        return 1
    return sum(count_games(state.apply(a)) for a in state.legal_actions())


def test_5478_reachable_positions_958_terminal():
    positions = reachable()
    assert len(positions) == 5478
    assert sum(s.is_terminal() for s in positions.values()) == 958


def test_255168_distinct_complete_games():
    assert count_games(GAME.initial_state()) == 255168


def test_765_positions_up_to_symmetry():
    positions = reachable()
    classes = {min(t.key() for t in GAME.state_symmetries(s)) for s in positions.values()}
    assert len(classes) == 765


def test_perft_counts_move_sequences():
    start = GAME.initial_state()
    assert [games.perft(start, d) for d in range(5)] == [1, 9, 72, 504, 3024]
    # depth 6: the 1,440 five-move games (X wins) have no sixth move, the rest have 4 each
    assert games.perft(start, 6) == (9 * 8 * 7 * 6 * 5 - 1440) * 4


def test_row_win_for_x():
    # 3 | X | X | X |
    # 2 | . | O | . |
    # 1 | O | . | . |
    s = play("a3", "b2", "b3", "a1", "c3")
    assert s.current_player == TERMINAL and s.returns() == (1.0, -1.0)
    assert s.legal_actions() == []
    assert str(s).splitlines()[1] == " 3 | X | X | X |"


def test_diagonal_win_for_o():
    # 3 | X | X | O |
    # 2 | . | O | . |
    # 1 | O | . | X |
    s = play("a3", "c3", "b3", "b2", "c1", "a1")
    assert s.is_terminal() and s.returns() == (-1.0, 1.0)
    assert "O wins" in str(s)


def test_full_board_without_a_line_is_a_draw():
    # 3 | X | O | X |
    # 2 | X | O | O |
    # 1 | O | X | X |
    s = play("a3", "b3", "c3", "b2", "a2", "c2", "b1", "a1", "c1")
    assert s.is_terminal() and s.returns() == (0.0, 0.0)
    assert "draw" in str(s)


def test_win_on_the_last_cell_is_a_win_not_a_draw():
    # 3 | X | O | X |
    # 2 | O | X | O |
    # 1 | O | X | X |   X's ninth mark, c1, completes the diagonal a3-b2-c1
    s = play("a3", "b3", "c3", "a2", "b2", "c2", "b1", "a1", "c1")
    assert s.is_terminal() and s.returns() == (1.0, -1.0)


def test_cell_ids_and_keypad_digits():
    s = GAME.initial_state()
    assert [s.action_to_string(a) for a in range(9)] == ["a3", "b3", "c3", "a2", "b2", "c2", "a1", "b1", "c1"]
    assert s.parse_move("1") == [0] and s.parse_move("9") == [8] and s.parse_move(" B2 ") == [4]


@pytest.mark.parametrize("text", ["d1", "a4", "0", "10", "", "b", "x2"])
def test_unreadable_move_text_is_a_notation_error(text):
    with pytest.raises(NotationError, match="a1..c3"):
        GAME.initial_state().parse_move(text)


def test_a_taken_cell_is_refused_in_words():
    #    +---+---+---+
    #  3 | . | . | . |
    #  2 | . | X | . |      O to move: b2 (keypad 5) is X's
    #  1 | . | . | . |
    #    +---+---+---+
    s = play("b2")
    with pytest.raises(IllegalActionError, match=r"^b2 is taken$"):
        s.parse_move("b2")
    with pytest.raises(IllegalActionError, match=r"^b2 is taken$"):
        s.parse_move("5")
    with pytest.raises(IllegalActionError, match=r"illegal action 4; legal actions are: 0 \(a3\)"):
        s.apply(4)  # ids from code keep the id listing
    with pytest.raises(IllegalActionError):
        play("a3", "b2", "b3", "a1", "c3").apply(8)  # after the game ended


def test_observation_is_from_the_given_players_view():
    s = play("a3", "b2")  # X on a3 (id 0), O on b2 (id 4); X to move
    x_view, o_view = s.observation(0), s.observation(1)
    assert x_view.shape == (2, 3, 3) and x_view.dtype == np.float32
    assert x_view[0, 0, 0] == 1 and x_view[1, 1, 1] == 1 and x_view.sum() == 2
    assert np.array_equal(o_view, x_view[::-1])


def test_symmetries_rotate_observation_and_policy_together():
    s = play("a3")  # X in the top-left corner
    policy = np.arange(9, dtype=np.float32)
    pairs = GAME.symmetries(s.observation(0), policy)
    assert len(pairs) == 8
    corners = {int(np.flatnonzero(obs[0].reshape(9))[0]) for obs, _ in pairs}
    assert corners == {0, 2, 6, 8}
    for (obs, pol), sym_state in zip(pairs, GAME.state_symmetries(s), strict=True):
        assert np.array_equal(obs, sym_state.observation(0))
        cell = int(np.flatnonzero(obs[0].reshape(9))[0])
        assert pol[cell] == 0  # the policy entry follows the marked cell


def test_apply_returns_a_new_state_and_keeps_the_old():
    s = play("a3")
    t = s.apply(4)
    assert s.legal_actions() == [1, 2, 3, 4, 5, 6, 7, 8] and 4 not in t.legal_actions()
    assert s != t and s == play("a3") and hash(s) == hash(play("a3"))


def test_turns_are_single_moves():
    s = play("a3", "b2")
    ts = games.turns(s)
    assert [t.actions for t in ts] == [(a,) for a in s.legal_actions()]
    assert all(t.afterstate.current_player == 1 for t in ts)


def test_a_move_after_the_end_is_refused_saying_the_game_is_over():
    #    +---+---+---+
    #  3 | X | X | X |
    #  2 | O | . | . |      X has the top row
    #  1 | O | . | . |
    #    +---+---+---+
    over = play("a3", "a2", "b3", "a1", "c3")
    with pytest.raises(IllegalActionError, match=r"^the game is over: X wins$"):
        over.parse_move("b2")
