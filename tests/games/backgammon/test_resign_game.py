"""Issue 43, item 7: a game of a match resigned (`Game.resign_game`), without an action: the opponent scores the
points conceded, the Crawford rule is applied as after any game, and the match goes on or ends; the records
(`record_text` and `.mat`) write the resigned game's result and read the match back in pieces."""

import random

import pytest

from games.backgammon import Backgammon
from games.backgammon.cube import NUM_CUBE_ACTIONS
from games.backgammon.mat import MatGame, mat_text, read_mat
from games.backgammon.matchid import GAME_RESIGNED, decode_match_id
from games.base import GameResult, sample_outcome
from games.spec import make_game


def after_opening(game, hi=3, lo=1):
    """The first game's state after X's opening roll hi-lo (X to play)."""
    return game.initial_state().apply(Backgammon.roll_outcome(hi, lo, True))


def play_out(state, seed):
    """The steps of random play from `state` to the end of its game (the match's end or the next opening)."""
    rng, steps, number = random.Random(seed), [], state.cube.game_number
    while not state.is_terminal() and state.cube.game_number == number:
        a = sample_outcome(state, rng) if state.is_chance() else rng.choice(state.legal_actions())
        state = state.apply(a)
        steps.append(a)
    return state, steps


def test_a_resigned_gammon_scores_two_points_and_the_next_game_opens_as_the_crawford_game():
    game = make_game("backgammon,match=3")
    nxt = game.resign_game(after_opening(game), 0, game.resign_points(after_opening(game), "gammon"))
    assert nxt.is_chance() and nxt.turn < 0 and not nxt.is_terminal()  # the opening roll of game 2
    assert (nxt.cube.score, nxt.cube.game_number, nxt.cube.crawford) == ((0, 2), 1, True)
    assert nxt.cube.game_result == GameResult(winner=1, points=2, kind="resign", cube_value=1)
    assert (nxt.cube.value, nxt.cube.owner) == (1, None)
    assert "O wins (X resigned a gammon, 2 points); game 2" in nxt.render()
    assert game.num_actions == NUM_CUBE_ACTIONS  # no resignation action: the action ids are as before


def test_after_the_crawford_game_a_resignation_makes_no_second_crawford_game():
    game = make_game("backgammon,match=3")
    roll = Backgammon.roll_outcome(3, 1, True)
    crawford = game.resign_game(after_opening(game), 0, 2)  # X 0, O 2: the Crawford game
    post = game.resign_game(crawford.apply(roll), 1, 1)  # O resigns it: X 1, O 2, post-Crawford
    assert (post.cube.score, post.cube.crawford) == ((1, 2), False)
    again = game.resign_game(post.apply(roll), 1, 1)  # X 2, O 2: still no Crawford game
    assert (again.cube.score, again.cube.crawford, again.cube.game_number) == ((2, 2), False, 3)


def test_a_resignation_that_reaches_the_match_length_ends_the_match_for_the_opponent():
    game = make_game("backgammon,match=3")
    end = game.resign_game(after_opening(game), 1, 3)  # O resigns a backgammon at 0-0
    assert end.is_terminal() and end.returns() == (1.0, -1.0) and end.cube.score == (3, 0)
    assert end.result_text() == "X wins (O resigned a backgammon, 3 points); X wins the match 3-0"
    assert decode_match_id(end.match_id()).game_state == GAME_RESIGNED


def test_a_resignation_concedes_one_two_or_three_cubes_and_nothing_else():
    game = make_game("backgammon,match=7")
    doubled = game.from_position_id("4HPwATDgc/ABMA", player=0, cube_value=2, cube_owner=1)
    assert game.resign_game(doubled, 0, 4).cube.score == (0, 4)
    for points in (0, 1, 3, 7):
        with pytest.raises(ValueError, match="concedes 2, 4, 6 points"):
            game.resign_game(doubled, 0, points)
    end = game.resign_game(doubled, 0, 6)  # 6 of 7 points: not the end
    assert not end.is_terminal() and end.cube.crawford
    with pytest.raises(ValueError, match="the match is over"):
        game.resign_game(game.resign_game(end, 0, 1), 0, 1)


def test_money_play_and_the_cubeless_game_go_on_no_further_after_a_resignation():
    for spec in ("backgammon", "backgammon,cube=money"):
        game = make_game(spec)
        assert game.resign_game(after_opening(game), 0, 1) is None  # the resignation ends the game
        assert game.resign_kinds == ("single", "gammon", "backgammon")
    assert make_game("tictactoe").resign_kinds == ()


def match_with_a_resigned_game(seed=5):
    """A 3-point match: X opens and O resigns a gammon (X 2, O 0), then game 2 (the Crawford game) is played
    out at random: [(start, steps)] of the two pieces and the match's final state."""
    game = make_game("backgammon,match=3")
    first = game.initial_state()
    state = first
    steps1 = [Backgammon.roll_outcome(3, 1, True)]
    state = state.apply(steps1[0])
    for a in state.parse_move("8/5 6/5"):
        state = state.apply(a)
        steps1.append(a)
    second = game.resign_game(state, 1, 2)
    final = second
    steps2 = []
    while not final.is_terminal():  # game 2 and any after it, to the match's end
        final, more = play_out(final, seed + len(steps2))
        steps2 += more
    return game, [(first, steps1), (second, steps2)], final


def same_play(start, read, played):
    """Whether two step lists from `start` pass through the same states at every chance node and at the end."""

    def chance_nodes(steps):
        state, keys = start, []
        for a in steps:
            if state.is_chance():
                keys.append(state.key())
            state = state.apply(a)
        return keys + [state.key()]

    return len(read) == len(played) and chance_nodes(read) == chance_nodes(played)


def test_the_record_of_a_match_with_a_resigned_game_in_the_middle_reads_back_in_pieces():
    game, ((first, steps1), (second, steps2)), final = match_with_a_resigned_game()
    note = "O resigns a gammon; X wins 2 points"
    text = game.record_pieces_text([(first, steps1, {"Result": note}), (second, steps2, {})], {"Event": "test"})
    lines = text.splitlines()
    at = lines.index(f"; result: {note}")
    assert lines[at + 1] == "; game 2: X 2, O 0, Crawford"  # the score after the resignation, then game 2
    assert lines[-1] == f"; result: {final.result_text()}"
    (s1, a1, t1), (s2, a2, t2) = game.parse_records(text)
    assert s1 == first and t1 == {"Event": "test", "Result": note}
    assert s2.key() == second.key() and s2.cube == second.cube and t2 == {"Event": "test"}
    # the same plays (a play's checker moves may come back in another order): the same states after them
    assert same_play(s1, a1, steps1) and same_play(s2, a2, steps2)
    # a record whose score after the result line is not one side's points added is refused in one line
    bad = text.replace("; game 2: X 2, O 0, Crawford", "; game 2: X 2, O 1")
    with pytest.raises(ValueError, match="does not add one side's points") as e:
        game.parse_records(bad)
    assert "\n" not in str(e.value)


def test_a_mat_file_of_a_match_with_a_resigned_game_in_the_middle_reads_back():
    game, ((first, steps1), (second, steps2)), final = match_with_a_resigned_game()
    pieces = [MatGame(first, steps1, 0, resigned=(0, 2))]
    pieces += [MatGame(start, steps, 0) for start, steps in game.split_games(second, steps2)]
    text = mat_text(pieces, ("alpha", "beta"), 3)
    blocks = text.split(" Game ")
    assert blocks[1].rstrip().splitlines()[-1].strip() == "Wins 2 points"  # gnubg: the loser resigned
    assert " alpha : 2 " in blocks[2].splitlines()[1]  # game 2 starts at the score the resignation gave
    with pytest.raises(ValueError, match="ends by resignation"):
        read_mat(text, game)  # without the list the caller asks for resignations with: refused, as before
    resigned = []
    _, read = read_mat(text, game, resigned)
    assert resigned == [(0, 0, 2)]
    assert [steps for _, steps in read] == [p.actions for p in pieces]
    assert read[1][0].cube == second.cube  # the opening of game 2, score and Crawford as the engine made them
    wrong = text.replace(" alpha : 2 ", " alpha : 1 ", 1)
    with pytest.raises(ValueError, match="the score line says 1-0"):
        read_mat(wrong, game, [])
