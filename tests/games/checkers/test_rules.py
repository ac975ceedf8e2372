"""English checkers: published perft counts, hand-traced rules, notation, FEN, ids, key, openings."""

import random

import numpy as np
import pytest

import games
from games import IllegalActionError, NotationError
from games.base import generic_perft
from games.checkers import NO_PROGRESS_LIMIT, Checkers, ballots, opening_actions, openings, pdn, replay
from games.testing import check_game, random_playout

PDN_GAME = games.make("checkers")  # the game whose records pdn reads and writes

GAME = Checkers()


def fen(text):
    return GAME.from_fen(text)


def moves(state):
    return [state.action_to_string(a) for a in state.legal_actions()]


def play(state, *texts):
    for t in texts:
        for a in state.parse_move(t):
            state = state.apply(a)
    return state


# --- perft (published counts from the initial position) ----------------------------------------


@pytest.mark.parametrize("depth,count", [(1, 7), (2, 49), (3, 302), (4, 1469), (5, 7361), (6, 36768), (7, 179740)])
def test_perft_from_the_start(depth, count):
    assert games.perft(GAME.initial_state(), depth) == count


@pytest.mark.parametrize("depth,count", [(1, 7), (2, 49), (3, 302), (4, 1469), (5, 7361)])
def test_generic_perft_agrees(depth, count):
    assert generic_perft(GAME.initial_state(), depth) == count


@pytest.mark.slow
@pytest.mark.parametrize("depth,count", [(8, 845931), (9, 3963680)])
def test_perft_deep(depth, count):
    assert games.perft(GAME.initial_state(), depth) == count


def test_fast_perft_matches_the_generic_path_in_midgames_with_kings():
    checked = 0
    for seed in range(40):
        states, _ = random_playout(GAME, seed)
        for s in states[20::25]:
            if s.is_terminal():
                continue
            assert games.perft(s, 3) == generic_perft(s, 3), s.to_fen()
            checked += 1
    assert checked > 50


# --- hand-traced rules --------------------------------------------------------------------------


def test_capture_is_forced():
    #     +-----------------+
    #   8 |   .   .   .   . |   1-4
    #   7 | .   .   .   .   |   5-8
    #   6 |   b   .   b   . |   9-12
    #   5 | .   w   .   .   |  13-16
    #   4 |   .   .   .   . |  17-20      11 could step to 15 or 16, but 9 must jump 14.
    s = fen("B:W14:B9,11")
    assert moves(s) == ["9x18"]
    with pytest.raises(IllegalActionError, match="^a capture is mandatory: 9x18$"):
        s.parse_move("11-15")
    after = s.apply(s.legal_actions()[0])
    assert after.to_fen() == "W:W:B11,18" and after.is_terminal() and after.returns() == (1.0, -1.0)


def test_a_mans_multi_jump_must_be_completed_and_may_branch():
    #     +-----------------+
    #   8 |   .   .   .   . |   1-4
    #   7 | .   b   .   .   |   5-8
    #   6 |   .   w   .   . |   9-12
    #   5 | .   .   .   .   |  13-16
    #   4 |   .   w   w   . |  17-20      6x15, then 15x22 (on to 22x31? no: 26 empty) or 15x24
    #   3 | .   .   .   .   |  21-24
    s = fen("B:W10,18,19,32:B6")
    assert moves(s) == ["6x15"]
    mid = s.apply(s.legal_actions()[0])
    assert mid.current_player == 0 and mid.jumper >= 0  # Black again: the jump goes on
    assert moves(mid) == ["15x22", "15x24"]  # either may be chosen (no majority rule)
    assert "continuing the jump from 15" in str(mid)
    assert mid.observation(0)[4, 3, 4] == 1 and mid.observation(0)[4].sum() == 1  # 15: row 3, column 4
    end = mid.apply(mid.parse_move("15x24")[0])
    assert end.current_player == 1 and end.to_fen() == "W:W18,32:B24"
    assert [list(t.actions) for t in games.turns(s)] == [s.parse_move("6x15x22"), s.parse_move("6x15x24")]


def test_a_kings_multi_jump_turns_corners_and_goes_backwards():
    #     +-----------------+
    #   8 |   .   .   .   . |   1-4
    #   7 | .   .   .   w   |   5-8
    #   6 |   .   .   .   . |   9-12
    #   5 | .   B   .   .   |  13-16      K14 x18 -> 23 (forward right), x26 -> 30 (forward left),
    #   4 |   .   w   .   . |  17-20      x25 -> 21 (backward left): 14x23x30x21
    #   3 | .   .   .   .   |  21-24
    #   2 |   w   w   .   . |  25-28
    #   1 | .   .   .   .   |  29-32
    s = fen("B:W8,18,25,26:BK14")
    ts = games.turns(s)
    assert len(ts) == 1
    assert s.parse_move("14x23x30x21") == list(ts[0].actions)
    assert s.parse_move("14x21") == list(ts[0].actions)  # from-to only: one path fits
    assert ts[0].afterstate.to_fen() == "W:W8:BK21"


def test_crowning_ends_the_move():
    #   3 | .   b   .   .   |  21-24      22x31 crowns; the new king could jump 27 (31x24)
    #   2 |   .   w   w   . |  25-28      but the move ends on the crowning row.
    #   1 | .   .   .   .   |  29-32
    s = fen("B:W26,27:B22")
    assert moves(s) == ["22x31"]
    after = s.apply(s.legal_actions()[0])
    assert after.current_player == 1 and after.to_fen() == "W:W27:BK31"
    # a king already would go on: K22x31 then 31x24
    k = fen("B:W26,27:BK22")
    assert [len(t.actions) for t in games.turns(k)] == [2]


def test_a_man_does_not_capture_backwards():
    #   5 | .   w   .   .   |  13-16      the white man on 14 is behind the black man on 18:
    #   4 |   .   b   .   . |  17-20      a man only steps on; a king would have to jump (18x9).
    assert moves(fen("B:W14:B18")) == ["18-22", "18-23"]
    assert moves(fen("B:W14:BK18")) == ["18x9"]
    # and for White: a white man on 18 with a black man on 22 behind it just steps
    assert moves(fen("W:W18:B22")) == ["18-15", "18-14"]  # in id order


def test_threefold_repetition_is_a_draw():
    #   8 |   .   .   .   B |   1-4       the kings shuffle 4-8 29-25 8-4 25-29: the start
    #   ...                               position comes back after 4 and 8 plies;
    #   1 | W   .   .   .   |  29-32      the third time it is on the board the game is drawn.
    s = fen("B:WK29:BK4")
    first_key = s.key()
    s = play(s, "4-8", "29-25", "8-4", "25-29")
    assert s.to_fen() == "B:WK29:BK4" and not s.is_terminal()
    assert s.key() != first_key  # the repetition count is part of the key
    assert s.observation(0)[6, 0, 0] == 0.5  # seen once before
    s = play(s, "4-8", "29-25", "8-4")
    assert not s.is_terminal()
    s = play(s, "25-29")
    assert s.is_terminal() and s.returns() == (0.0, 0.0) and s.end_reason == "threefold repetition"
    assert "draw" in str(s)


def test_eighty_plies_without_capture_or_man_move_is_a_draw():
    #     +-----------------+
    #   8 |   .   B   .   . |   1-4       Black's king cycles 2-6-9-13-17-14-10-7-2 (8 moves),
    #   ...                               White's 32-28-24-19-23-27-32 (6 moves): positions
    #   1 | .   .   .   W   |  29-32      repeat only every 48 plies, so no threefold before
    #                                     the 80th ply, which draws.
    black = ["2-6", "6-9", "9-13", "13-17", "17-14", "14-10", "10-7", "7-2"]
    white = ["32-28", "28-24", "24-19", "19-23", "23-27", "27-32"]
    s = fen("B:WK32:BK2")
    for ply in range(NO_PROGRESS_LIMIT):
        assert not s.is_terminal(), ply
        assert s.no_progress == ply
        move = black[(ply // 2) % 8] if ply % 2 == 0 else white[(ply // 2) % 6]
        s = play(s, move)
    assert s.is_terminal() and s.returns() == (0.0, 0.0)
    assert s.end_reason == "80 plies without capture or man move"


def test_a_man_move_resets_the_no_progress_count():
    s = play(fen("B:WK32,20:BK2"), "2-6", "32-28", "6-9")
    assert s.no_progress == 3 and s.observation(1)[5, 0, 0] == pytest.approx(3 / 80)
    s = play(s, "20-16")  # a white man steps
    assert s.no_progress == 0 and len(s.key()[1]) == 1


def test_a_player_with_no_move_loses():
    #   3 | .   b   .   .   |  21-24      White to move: 29's only step (25) is taken and
    #   2 |   b   .   .   . |  25-28      the jump over 25 lands on 22, also taken.
    #   1 | w   .   .   .   |  29-32
    s = fen("W:W29:B22,25")
    assert s.is_terminal() and s.legal_actions() == [] and s.returns() == (1.0, -1.0)
    assert "Black wins" in str(s)
    none_left = fen("B:W5:B")  # Black has no pieces at all
    assert none_left.is_terminal() and none_left.returns() == (-1.0, 1.0)


# --- ids, observation, key ----------------------------------------------------------------------


def test_action_ids_are_in_the_movers_frame():
    start = GAME.initial_state()
    assert dict(zip(moves(start), start.legal_actions(), strict=True)) == {
        "9-13": 32,
        "9-14": 33,
        "10-14": 36,
        "10-15": 37,
        "11-15": 40,
        "11-16": 41,
        "12-16": 44,
    }
    # White to move in the start position sees exactly what Black sees: the same ids and planes.
    white = fen("W:W21-32:B1-12")
    assert white.legal_actions() == start.legal_actions()
    assert moves(white) == ["24-20", "24-19", "23-19", "23-18", "22-18", "22-17", "21-17"]
    assert np.array_equal(white.observation(1), start.observation(0))
    assert white.parse_move("22-18") == [40]  # turned: 11-15


def test_observation_planes():
    s = fen("W:WK1,22:B9,K31")
    obs = s.observation(1)  # White's view: turned, so White's 22 sits where 11 would
    assert obs.shape == (7, 8, 8) and obs.dtype == np.float32
    assert obs[0, 2, 5] == 1 and obs[0].sum() == 1  # own man: 22 turned is 11 = row 2, column 5
    assert obs[1, 7, 6] == 1 and obs[1].sum() == 1  # own king: 1 turned is 32 = row 7, column 6
    assert obs[2, 5, 6] == 1 and obs[3, 0, 3] == 1  # opponent man 9 -> 24; king 31 -> 2
    assert obs[4].sum() == 0 and obs[5].max() == 0
    black_view = s.observation(0)  # Black's view: not turned
    assert black_view[0, 2, 1] == 1 and black_view[1, 7, 4] == 1  # own man 9, own king 31
    assert black_view[2, 5, 2] == 1 and black_view[3, 0, 1] == 1  # White's man 22 and king 1


def test_key_distinguishes_history_and_jump_state():
    s = fen("B:W10,18,19,32:B6")
    mid = s.apply(s.legal_actions()[0])
    assert mid.key() != fen(mid.to_fen()).key()  # same board, but mid-jump
    a = play(fen("B:WK29:BK4"), "4-8", "29-25")
    b = play(fen("B:WK29:BK4"), "4-8", "29-25")
    assert a.key() == b.key() and a == b
    assert a.no_progress == 2 and a.key() != fen(a.to_fen()).key()  # same board, other count


def test_positions_transposing_after_a_man_move_share_a_key():
    a = replay(["11-15", "24-20", "12-16"])
    b = replay(["12-16", "24-20", "11-15"])
    assert a.key() == b.key() and a.to_fen() == "W:W20,21,22,23,25,26,27,28,29,30,31,32:B1,2,3,4,5,6,7,8,9,10,15,16"


# --- notation and FEN ---------------------------------------------------------------------------


def test_from_to_capture_is_accepted_when_unambiguous_and_names_paths_when_not():
    #   5 | .   .   b   .   |  13-16      15x22x31 and 15x24x31 both end on 31
    #   4 |   .   w   w   . |  17-20
    #   3 | .   .   .   .   |  21-24
    #   2 |   .   w   w   . |  25-28
    s = fen("B:W18,19,26,27:B15")
    with pytest.raises(NotationError, match=r"15x22x31, 15x24x31"):
        s.parse_move("15x31")
    assert len(s.parse_move("15x22x31")) == 2
    assert s.parse_move("15x22") == [s.legal_actions()[0]]  # a jump that begins the turn
    m = fen("B:W10,18,19,32:B6")
    assert m.parse_move("6x22") == m.parse_move("6x15x22")


def test_bad_move_text_and_illegal_moves():
    s = GAME.initial_state()
    for bad in ("hello", "9", "9-", "9-13-17", "0-4", "33-29", "9x13x"):
        with pytest.raises(NotationError, match="accepted|numbered|cannot read"):
            s.parse_move(bad)
    with pytest.raises(NotationError, match="not diagonal neighbours"):
        s.parse_move("9-15")
    with pytest.raises(IllegalActionError, match="^no piece of yours on 13$"):
        s.parse_move("13-17")  # a step from an empty square
    with pytest.raises(IllegalActionError):
        s.apply(0)
    with pytest.raises(IllegalActionError):
        s.apply(128)


def test_fen_round_trip_and_errors():
    for text in ("B:W18,24,27,28,K10,K15:B12,16,20,K22,K25,K29", "W:WK3:B28", "B:W21-32:B1-12"):
        s = fen(text)
        assert fen(s.to_fen()).key() == s.key()
    assert fen("B:W21-32:B1-12").key() == GAME.initial_state().key()
    for bad, problem in [
        ("X:W1:B2", "3 fields"),
        ("B:W1", "3 fields"),
        ("B:W21,21:B1", "given twice"),
        ("B:W21:B33", "outside 1-32"),
        ("B:Wq:B1", "cannot read square"),
        ("B:W21:W22", "appears twice"),
        ("B:W21:B30", "crowning row"),
    ]:
        with pytest.raises(ValueError, match=problem):
            fen(bad)


def test_board_text():
    text = str(GAME.initial_state())
    assert text.splitlines()[1] == "  8 |   b   b   b   b |   1-4"
    assert text.splitlines()[8] == "  1 | w   w   w   w   |  29-32"
    assert text.endswith("Black to move")


# --- openings, heuristic, conformance -----------------------------------------------------------


def test_three_move_ballots():
    deck = ballots()
    assert len(deck) == 174 and sum(barred for _, _, barred in deck) == 18
    states = openings("ballot3")
    assert len(states) == 156
    numbered = opening_actions("ballot3")
    assert [n for n, _ in numbered][:3] == [1, 2, 4]  # ballot 3 is barred
    for (number, actions), state in zip(numbered, states, strict=True):
        replayed = GAME.initial_state()
        for a in actions:
            assert a in replayed.legal_actions(), number
            replayed = replayed.apply(a)
        assert replayed.key() == state.key() and state.current_player == 1  # White to move
    assert len({s.key() for s in states}) == 156
    with pytest.raises(ValueError, match="unknown"):
        openings("ballot2")


def test_heuristic_is_bounded_and_from_the_movers_view():
    assert GAME.heuristic(GAME.initial_state()) == pytest.approx(0.0, abs=1e-9)
    ahead = fen("B:W30:B1,2,K20")
    assert 0.5 < GAME.heuristic(ahead) <= 0.9
    assert GAME.heuristic(fen("W:W30:B1,2,K20")) == pytest.approx(-GAME.heuristic(ahead))
    assert GAME.heuristic(fen("B:WK30:B20")) < GAME.heuristic(fen("B:W30:BK20"))  # kings > men
    rng = random.Random(0)
    for seed in range(10):
        states, _ = random_playout(GAME, seed)
        for s in rng.sample(states, 10):
            if not s.is_terminal():
                assert -0.9 <= GAME.heuristic(s) <= 0.9


def test_conformance_suite():
    report = check_game(games.make("checkers"), n_games=20, seed=3)
    assert report["games"] == 20 and report["decisions"] > 500


def test_random_games_end_by_the_rules():
    ends = set()
    for seed in range(60):
        states, actions = random_playout(GAME, seed)
        last = states[-1]
        ends.add(last.end_reason)
        assert len(actions) <= GAME.max_game_length
    assert "no move" in ends and "threefold repetition" in ends


# --- the play/arena hooks -----------------------------------------------------------------------


def test_turn_text_result_text_and_the_rendered_board():
    s = fen("B:W10,18,19,32:B6")
    actions = s.parse_move("6x15x24")
    assert s.turn_to_string(actions) == "6x15x24" and s.turn_to_string(actions[:1]) == "6x15"
    end = s
    for a in actions:
        end = end.apply(a)
    board = end.render(last=actions).splitlines()
    #   7 | .    [.]    .     .    |   5-8      the jump's squares are bracketed:
    #   5 | .     .    [.]    .    |  13-16     from 6 over 10 to 15, over 19 to 24
    #   3 | .     .     .    [b]   |  21-24
    assert board[2] == "  7 | .    [.]    .     .    |   5-8"
    assert board[4] == "  5 | .     .    [.]    .    |  13-16"
    assert board[6] == "  3 | .     .     .    [b]   |  21-24"
    turned = GAME.initial_state().render(viewer=0).splitlines()  # Black's side at the bottom
    assert turned[1] == "  1 |    w     w     w     w |  32-29" and turned[8] == "  8 | b     b     b     b    |   4-1"
    assert fen("W:W29:B22,25").result_text() == "Black wins (White has no move)"
    assert GAME.initial_state().result_text() == ""
    assert play(fen("B:WK29:BK4"), *["4-8", "29-25", "8-4", "25-29"] * 2).result_text() == "draw (threefold repetition)"


def test_position_record_and_opening_hooks():
    assert GAME.parse_position("W:W21-32:B1-12").to_fen().startswith("W:W21,22")
    with pytest.raises(NotationError, match="3 fields"):
        GAME.parse_position("junk")
    start = fen("B:W10,18,19,32:B6")
    text = GAME.record_text(start.parse_move("6x15x24"), start=start, tags={"Black": "me", "White": "you"})
    (record,) = pdn.reads(text, PDN_GAME)
    assert record.moves == ["6x15x24"] and record.tags["Black"] == "me" and record.tags["FEN"] == start.to_fen()
    book = GAME.opening_book()
    assert len(book) == 156 and book[0] == (32, 44, 17)  # ballot 1: 9-13 21-17 5-9
    assert GAME.player_names == ("Black", "White")


def test_a_step_and_a_jump_in_one_direction_share_an_id_but_not_their_notation():
    #   5 | .   .   b   .   |  13-16      Black must jump 15x24 (over 19); 15-19 is no move
    #   4 |   .   w   w   . |  17-20
    s = fen("B:W18,19,26,27:B15")
    with pytest.raises(IllegalActionError):
        s.parse_move("15-19")
    quiet = fen("B:W32:B15")  # no capture: 15-19 is a step and 15x24 no jump
    assert len(quiet.parse_move("15-19")) == 1
    with pytest.raises((IllegalActionError, NotationError)):
        quiet.parse_move("15x24")


# --- refused moves, in the game's words -----------------------------------------------------


def refusal(state, text):
    with pytest.raises(IllegalActionError) as err:
        state.parse_move(text)
    return str(err.value)


def test_a_step_while_a_capture_is_forced_lists_the_captures():
    #     +-----------------+
    #   6 |   .   .   .   b |   9-12
    #   5 | .   b   b   .   |  13-16      14x23 and 15x22 (both over 18) are the only moves
    #   4 |   .   w   .   . |  17-20
    #   3 | .   .   .   .   |  21-24
    s = fen("B:W18,30:B12,14,15")
    assert refusal(s, "12-16") == "a capture is mandatory: 14x23 or 15x22"


def test_a_blocked_or_backward_step_and_an_empty_square_are_refused_in_words():
    #     +-----------------+
    #   6 |   .   .   .   b |   9-12      12-16 runs into Black's own man on 16,
    #   5 | .   .   .   b   |  13-16      16-12 goes backwards; 8 is empty
    #   4 |   .   .   .   . |  17-20
    s = fen("B:W30:B12,16")
    assert refusal(s, "12-16") == "12-16 is not a move: 16 is occupied"
    assert refusal(s, "16-12") == "16-12 is not a move: men move forward only"
    assert refusal(s, "8-12") == "no piece of yours on 8"
    assert refusal(s, "30-26") == "no piece of yours on 30"  # White's man
    assert refusal(fen("B:W30:BK16,12"), "12-16") == "12-16 is not a move: 16 is occupied"
    assert len(fen("B:W30:BK16,12").parse_move("16-11")) == 1  # a king steps back


def test_a_jump_that_stops_early_must_continue():
    #     +-----------------+
    #   6 |   .   .   .   b |   9-12
    #   5 | .   .   b   .   |  13-16      15x22 must go on over 26 to 31: 15x22x31
    #   4 |   .   w   .   . |  17-20
    #   3 | .   .   .   .   |  21-24
    #   2 |   .   w   .   . |  25-28
    #   1 | .   .   .   w   |  29-32
    s = fen("B:W18,26,32:B12,15")
    assert refusal(s, "12-16") == "a capture is mandatory: 15x22x31"
    mid = play(s, "15x22")  # a beginning is accepted; then only the continuation is
    assert refusal(mid, "12-16") == "the jump must continue: 22x31"
    assert refusal(mid, "22x29") == "22x29 is not a move: no White piece on 25 to jump"
    assert refusal(s, "15x22x29") == "15x22x29 is not a move: no White piece on 25 to jump"
    text = '[GameType "21"]\n[SetUp "1"]\n[FEN "B:W18,26,32:B12,15"]\n\n1. 15x22 *\n'
    with pytest.raises(ValueError, match=r"line 5: .*it must continue: 15x22x31$"):
        pdn.reads(text, PDN_GAME)


def test_a_jump_over_nothing_backwards_or_past_its_end_is_refused_in_words():
    #     +-----------------+
    #   6 |   b   .   .   . |   9-12      White to move: 14x5 is the capture; a White man
    #   5 | .   w   .   .   |  13-16      cannot take 18 backwards
    #   4 |   .   b   .   . |  17-20
    white = fen("W:W14:B9,18")
    assert refusal(white, "14x23") == "14x23 is not a move: men capture forward only"
    assert refusal(white, "14-10") == "a capture is mandatory: 14x5"
    #   5 | .   .   .   b   |  13-16      no capture anywhere: 16x23 has nothing on 19
    quiet = fen("B:W30:B16")
    assert refusal(quiet, "16x23") == "16x23 is not a move: no White piece on 19 to jump"
    #   5 | .   .   b   .   |  13-16      15x22 takes 18 and ends on 22
    #   4 |   .   w   .   . |  17-20
    assert refusal(fen("B:W18,30:B15"), "15x22x31") == "15x22x31 is not a move: the jump ends on 22"
    #   3 | .   b   b   .   |  21-24      22x31 crowns on 31: the move ends there
    #   2 |   .   w   w   . |  25-28
    crown = fen("B:W26,27:B22,23")
    assert refusal(crown, "22x31x24") == "22x31x24 is not a move: the man is crowned on 31 and the move ends there"


def test_a_move_after_the_end_says_the_game_is_over():
    over = fen("W:W:B11,18")
    assert over.is_terminal()
    assert refusal(over, "11-15") == "the game is over: Black wins (White has no move)"
