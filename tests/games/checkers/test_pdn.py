"""PDN files for checkers: round trip, reading standard files, errors that name the line."""

import pytest

import games
from games.checkers import Checkers, pdn
from games.testing import random_playout

PDN_GAME = games.make("checkers")  # the game whose records pdn reads and writes

GAME = Checkers()

SAMPLE = """[Event "Sample"]
[Site "?"]
[Date "2026.12.12"]
[Round "1"]
[Black "Alpha"]
[White "Beta"]
[Result "0-1"]
[GameType "21"]

1. 11-15 23-19 {a comment
over two lines} 2. 8-11 22-17 3. 9-13 17-14 4. 10x17 21x14 ( 4... 19x10 ) 5. 6-10 $1
25-21! 0-1

[Event "Set-up"]
[Black "?"]
[White "?"]
[Result "*"]
[SetUp "1"]
[FEN "W:W18,19,26,27:B15,K1"]
[GameType "21"]

1... 18x11 2. 1-6 *
"""


def test_reading_a_standard_file(tmp_path):
    path = tmp_path / "sample.pdn"
    path.write_text(SAMPLE)
    first, second = pdn.read(path, PDN_GAME)
    assert first.tags["Black"] == "Alpha" and first.result == "0-1"
    assert first.moves == ["11-15", "23-19", "8-11", "22-17", "9-13", "17-14", "10x17", "21x14", "6-10", "25-21"]
    assert first.final_state().to_fen() == "B:W14,19,21,24,26,27,28,29,30,31,32:B1,2,3,4,5,7,10,11,12,13,15"
    assert second.start().current_player == 1 and second.moves == ["18x11", "1-6"]


def test_round_trip_of_random_games_including_a_set_up_start(tmp_path):
    records = []
    for seed in range(6):
        _, actions = random_playout(GAME, seed)
        records.append(pdn.PdnGame.from_actions(PDN_GAME, actions, Black="random", White="random", Round=str(seed)))
    start = GAME.from_fen("W:W18,19,26,27,K5:B15,K32")
    records.append(pdn.PdnGame.from_actions(PDN_GAME, [start.legal_actions()[0]], start=start))
    path = tmp_path / "games.pdn"
    pdn.write(records, path)
    text = path.read_text()
    assert '[GameType "21"]' in text and '[FEN "W:WK5,18,19,26,27:B15,K32"]' in text
    back = pdn.read(path, PDN_GAME)
    assert len(back) == len(records)
    for original, read in zip(records, back, strict=True):
        assert read.moves == original.moves and read.result == original.result
        assert read.actions() == original.actions()
        assert read.tags["Black"] == original.tags["Black"]
    assert back[-1].tags["SetUp"] == "1" and back[-1].start().key() == start.key()
    assert {r.result for r in back[:-1]} <= {"1-0", "0-1", "1/2-1/2"}


def test_from_actions_writes_multi_jumps_as_full_paths():
    s = GAME.from_fen("B:W10,18,19,32:B6")
    record = pdn.PdnGame.from_actions(PDN_GAME, s.parse_move("6x15x24"), start=s)
    assert record.moves == ["6x15x24"]
    assert "1. 6x15x24 *" in pdn.writes([record])


@pytest.mark.parametrize(
    "text,line,problem",
    [
        ('[Event "x"]\n[Result "*"]\n\n1. 11-15 23-19 2. 11-16 *\n', 4, "not legal"),
        ('[Event "x"]\n[Result "*"\n\n1. 11-15 *\n', 2, "malformed tag"),
        ('[Event "x"]\n\n1. 11-15 {never closed\n23-19 *\n', 3, "never closed"),
        ('[Event "x"]\n\n1. 11-15 23-19\n', 3, "no result"),
        ('[Event "x"]\n\n1. 11-15 banana *\n', 3, "cannot read 'banana'"),
        ('[Event "x"]\n[GameType "20"]\n\n1. 32-28 *\n', 2, "GameType"),
        ('[Event "x"]\n[FEN "B:W21"]\n\n1. 11-15 *\n', 2, "bad FEN"),
        ('[Event "x"]\n[FEN "B:W18:B15"]\n\n1. 15x24 *\n', 4, "not legal"),
    ],
)
def test_malformed_pdn_names_the_line_and_the_problem(tmp_path, text, line, problem):
    path = tmp_path / "bad.pdn"
    path.write_text(text)
    with pytest.raises(ValueError, match=rf"bad\.pdn line {line}: .*{problem}"):
        pdn.read(path, PDN_GAME)


def test_a_capture_written_with_a_dash_is_read():
    text = '[Event "x"]\n[SetUp "1"]\n[FEN "B:W10,18,32:B6"]\n\n1. 6-22 *\n'
    (game,) = pdn.reads(text, PDN_GAME)
    assert game.moves == ["6-22"] and len(game.actions()) == 2


def test_a_jump_that_stops_halfway_is_an_error():
    text = '[Event "x"]\n[SetUp "1"]\n[FEN "B:W10,18,32:B6"]\n\n1. 6x15 *\n'
    with pytest.raises(ValueError, match="line 5: .*middle of a multi-jump"):
        pdn.reads(text, PDN_GAME, source="half.pdn")


# --- results: the left score is the first mover's (Black in English draughts) ---------------


def one_game(result_tag, terminator="*", extra=""):
    tag = f'[Result "{result_tag}"]\n' if result_tag is not None else ""
    (game,) = pdn.reads(f'[Event "x"]\n{tag}{extra}\n1. 11-15 23-19 {terminator}\n', PDN_GAME)
    return game


@pytest.mark.parametrize(
    "result, winner",
    [("1-0", 0), ("0-1", 1), ("1/2-1/2", -1), ("*", None), ("2-0", 0), ("0-2", 1), ("1-1", -1), ("0-0", None),
     ("resigned", None)],
)  # fmt: skip
def test_each_result_notation_reads_as_the_right_winner(result, winner):
    assert one_game(result).winner() == winner
    assert one_game(result, extra='[GameType "21"]\n').winner() == winner
    assert one_game(result, extra='[GameType "21,B,8,8,N1,0"]\n').winner() == winner


def test_international_result_codes_and_terminators_without_a_tag_are_honoured():
    international = '[GameType "21"]\n[ResultType "International"]\n'
    assert one_game("2-0", extra=international).winner() == 0
    assert one_game("0-2", extra=international).winner() == 1
    assert one_game("1-1", extra=international).winner() == -1
    assert one_game(None, "0-1").winner() == 1 and one_game(None, "2-0").winner() == 0
    assert one_game(None, "0-1").tags["Result"] == "0-1"


def test_the_result_tag_wins_over_a_disagreeing_terminator():
    assert one_game("1-0", "0-1").winner() == 0
    assert one_game("0-1", "1-0").winner() == 1
    assert one_game("1/2-1/2", "*").winner() == -1


@pytest.mark.parametrize("game_type", ["20", "25", "26", "21,W,8,8,N1,0", "20,W,10,10,N2,0"])
def test_a_game_type_where_white_moves_first_is_refused_in_one_line(game_type):
    text = f'[Event "x"]\n[GameType "{game_type}"]\n[Result "1-0"]\n\n1. 11-15 *\n'
    with pytest.raises(ValueError, match=rf"line 2: GameType '{game_type}' has White moving first") as err:
        pdn.reads(text, PDN_GAME)
    assert "\n" not in str(err.value)


def test_a_black_first_game_type_other_than_english_is_refused():
    with pytest.raises(ValueError, match=r"line 2: GameType '23' is not 21"):
        pdn.reads('[Event "x"]\n[GameType "23"]\n\n1. 11-15 *\n', PDN_GAME)


def test_writing_a_black_win_gives_1_0_and_game_type_21():
    _, actions = random_playout(GAME, 0)
    record = pdn.PdnGame.from_actions(PDN_GAME, actions)
    text = pdn.writes([record])
    assert '[GameType "21"]' in text
    final = record.final_state()
    expected = {0: "1-0", 1: "0-1", -1: "1/2-1/2"}[final.winner()]
    assert f'[Result "{expected}"]' in text and pdn.reads(text, PDN_GAME)[0].winner() == final.winner()
