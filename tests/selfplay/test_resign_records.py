"""Issue 43, item 7: a resignation is a result, written in every record format and shown by `analyze`;
backgammon resigns a single game, a gammon or a backgammon, its points stated before confirming."""

import io

import pytest

from games.backgammon import Backgammon
from games.backgammon.mat import MatGame, mat_text, read_mat
from games.backgammon.state import START_POSITION_ID
from games.base import apply_all
from games.spec import GameSpec, make_game
from selfplay.analysis import read_records
from selfplay.analysis.runner import analyse_record
from selfplay.cli import main
from selfplay.play import build_session, help_text


def session(lines, opponent, game, start=None, manual_dice=False, seed=1):
    out = io.StringIO()
    s = build_session(GameSpec.parse(game), opponent, "first", seed, start, None, 0.0, manual_dice, False,
                      io.StringIO("".join(f"{x}\n" for x in lines)), out)  # fmt: skip
    return s, out


def test_item7_a_resigned_checkers_game_is_saved_with_its_pdn_result_and_analysed_with_it(tmp_path, capsys):
    path = tmp_path / "resigned.pdn"
    s, out = session(["11-15", "resign", f"save {path}", "n"], "alphabeta:depth=1", "checkers")
    s.run()
    assert "game over: Black (you) resigns; White (alphabeta:depth=1) wins" in out.getvalue()
    text = path.read_text()
    assert '[Result "0-1"]' in text and '[Result "*"]' not in text
    assert '[Termination "Black (you) resigns; White (alphabeta:depth=1) wins"]' in text
    assert text.rstrip().endswith("0-1")
    assert main(["analyze", str(path), "--agent", "alphabeta:depth=1", "--no-progress"]) == 0
    assert "result: 0-1 (Black (you) resigns; White (alphabeta:depth=1) wins)" in capsys.readouterr().out


def test_item7_a_resigned_tictactoe_game_keeps_its_result():
    s, out = session(["b2", "resign", "n", "n"], "minimax", "tictactoe")
    s.run()
    record = s.game.record_text(s.steps, start=s.first_state, tags=s.resignation_tags())
    assert "# Result: X (you) resigns; O (minimax) wins" in record
    _, _, tags = s.game.parse_record(record)
    assert tags["Result"] == "X (you) resigns; O (minimax) wins"


def test_item7_money_resign_states_its_points_at_cube_16_and_the_record_keeps_them(tmp_path):
    game = make_game("backgammon,cube=money")
    start = game.from_position_id(START_POSITION_ID, player=0, cube_value=16, cube_owner=0)
    path = tmp_path / "money.txt"
    # X (owning the cube at 16) rolls 3-1 and plays; pubeval rolls 6-5 and plays; X, on roll, resigns:
    # first a gammon declined, a word that is no resignation, then a gammon confirmed
    lines = ["roll", "3 1", "8/5 6/5", "6 5", "resign gammon", "n", "resign all", "resign gammon", "y",
             f"save {path}", "n"]  # fmt: skip
    s, out = session(lines, "pubeval", "backgammon,cube=money", start=start.gnubg_id(), manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "resign a gammon with the cube at 16: O (pubeval) wins 32 points. resign? [y/N] " in text
    assert "not resigned; the game goes on" in text and "cannot resign 'all': type resign (a single game)" in text
    assert "game over: X (you) resigns a gammon; O (pubeval) wins 32 points" in text
    assert "X (you) -32" in text and "O (pubeval) +32" in text  # the session's running score
    record = path.read_text()
    assert record.rstrip().splitlines()[-1] == "; result: X (you) resigns a gammon; O (pubeval) wins 32 points"
    (rec,) = read_records(path)
    assert rec.tags["Result"] == "X (you) resigns a gammon; O (pubeval) wins 32 points"
    analysis = analyse_record(rec, "td:builtin,ply=0", "td:builtin,ply=0", progress=False)
    assert analysis.result == "X (you) resigns a gammon; O (pubeval) wins 32 points"


@pytest.mark.parametrize(
    "spec, kind, points",
    [("backgammon", "single", 1), ("backgammon", "gammon", 2), ("backgammon", "backgammon", 3),
     ("backgammon,scoring=winloss", "gammon", 1), ("backgammon,cube=money,jacoby=true", "gammon", 1),
     ("backgammon,cube=money,jacoby=false", "backgammon", 3)],
)  # fmt: skip
def test_item7_what_a_backgammon_resignation_is_worth(spec, kind, points):
    game = make_game(spec)
    state = game.initial_state().apply(Backgammon.roll_outcome(3, 1, True))
    assert game.resign_points(state, kind) == points
    with pytest.raises(ValueError, match="resign single, gammon or backgammon"):
        game.resign_points(state, "everything")


def test_item7_a_mat_file_writes_and_reads_a_resigned_money_game(tmp_path, capsys):
    game = make_game("backgammon,cube=money")
    start = game.initial_state()
    state, actions = start, []
    for step in ([Backgammon.roll_outcome(3, 1, True)], "8/5 6/5"):  # X opens; O resigns a gammon (2 points)
        for a in state.parse_move(step) if isinstance(step, str) else step:
            state = state.apply(a)
            actions.append(a)
    text = mat_text([MatGame(start, actions, 0, resigned=(0, 2))], ("alpha", "beta"), 0)
    assert text.rstrip().splitlines()[-1].strip() == "Wins 2 points"
    with pytest.raises(ValueError, match="ends by resignation"):
        read_mat(text, game)  # without the list the caller asks for resignations with: refused, as before
    resigned = []
    _, pieces = read_mat(text, game, resigned)
    assert resigned == [(0, 0, 2)] and pieces[0][1] == actions
    path = tmp_path / "session.mat"
    path.write_text(text)
    assert main(["analyze", str(path), "--agent", "td:builtin,ply=0", "--luck-agent", "td:builtin,ply=0",
                 "--no-progress"]) == 0  # fmt: skip
    assert "result: O resigns; X wins 2 points" in capsys.readouterr().out


def test_item7_in_a_match_resign_gammon_scores_two_points_and_game_2_is_played_on(tmp_path, capsys):
    path = tmp_path / "match.txt"
    # a 3-point match: X rolls 3-1 and resigns a gammon (cube 1): O 2 points, game 2 (the Crawford game)
    # begins; X opens 3-1 again and plays, pubeval rolls 6-5 and plays, X rolls 5-2, saves and leaves
    lines = ["3 1", "resign gammon", "y", "3 1", "8/5 6/5", "6 5", "5 2", f"save {path}", "quit"]
    s, out = session(lines, "pubeval", "backgammon,match=3", manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "resign a gammon: O (pubeval) wins 2 points. resign? [y/N] " in text
    assert ("X (you) resigns a gammon; O (pubeval) wins 2 points; match to 3: X (you) 0, O (pubeval) 2; "
            "game 2 begins — the Crawford game (no doubling)") in text  # fmt: skip
    assert "cube 1, centred   match to 3: X 0, O 2, Crawford game" in text  # game 2's board
    assert "O (pubeval) plays" in text and "game over" not in text  # the match goes on
    assert s.state.cube.score == (0, 2) and s.state.cube.game_number == 1
    # the saved record: game 1's result line, then game 2 at 0-2; analyze reads both pieces back
    record = path.read_text().splitlines()
    at = record.index("; result: X (you) resigns a gammon; O (pubeval) wins 2 points")
    assert record[at + 1] == "; game 2: X 0, O 2, Crawford"
    first, second = read_records(path)
    assert first.tags["Result"] == "X (you) resigns a gammon; O (pubeval) wins 2 points"
    assert first.start.cube.score == (0, 0) and "Result" not in second.tags
    assert second.start.cube == s.first_state.cube  # game 2's opening: the score, Crawford, the result before it
    assert len(second.actions) == len(s.steps) - 1  # all but X's 5-2, rolled and not played (a record has no line)
    played = apply_all(s.first_state, s.steps[:-1])  # a play's checker moves may come back in another order
    assert apply_all(second.start, second.actions).key() == played.key()
    assert second.names == ("X (you)", "O (pubeval)")
    assert main(["analyze", str(path), "--agent", "td:builtin,ply=0", "--luck-agent", "td:builtin,ply=0",
                 "--no-progress"]) == 0  # fmt: skip
    report = capsys.readouterr().out
    assert "result: X (you) resigns a gammon; O (pubeval) wins 2 points" in report
    assert "8/5 6/5" in report and "24/13" in report  # game 2's plays are analysed


def test_item7_a_resignation_that_reaches_the_match_length_ends_the_match_with_the_right_winner(tmp_path):
    path = tmp_path / "over.txt"
    # a 3-point match at X 0, O 1 (gnubg's IDs of game 2's opening): X, second, resigns a gammon
    game = make_game("backgammon,match=3")
    start = game.opening((0, 1), game_number=1)
    lines = ["3 1", "resign gammon", "y", f"save {path}", "n"]
    s, out = session(lines, "pubeval", "backgammon,match=3", start=start.gnubg_id(), manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "resign a gammon: O (pubeval) wins 2 points and the match 3-0. resign? [y/N] " in text
    assert "game over: X (you) resigns a gammon; O (pubeval) wins 2 points and the match 3-0" in text
    assert "begins" not in text.split("resign? [y/N]")[1]  # no next game
    (rec,) = read_records(path)
    assert rec.tags["Result"] == "X (you) resigns a gammon; O (pubeval) wins 2 points and the match 3-0"


def test_item7_resign_match_concedes_the_match_and_only_in_a_match():
    lines = ["3 1", "resign match", "n", "resign match", "y", "", "n"]
    s, out = session(lines, "pubeval", "backgammon,match=5", manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "resign the match: O (pubeval) wins it. resign? [y/N] " in text and "not resigned; the match goes on" in text
    assert "game over: X (you) resigns the match; O (pubeval) wins" in text
    assert s.pieces == [] and s.state.cube.score == (0, 0)  # no game was scored
    s, out = session(["resign match", "quit"], "pubeval", "backgammon,cube=money", seed=2)
    s.run()
    assert "resign match is for a match; this is one game: type resign" in out.getvalue()


def test_item7_help_names_the_match_resignation_only_in_a_match():
    text = help_text(make_game("backgammon,match=3"))
    assert "resign match" in text and "in a match the score moves on, the next game begins" in text
    text = help_text(make_game("backgammon,cube=money"))
    assert "resign [single|gammon|backgammon]" in text and "resign match" not in text and "in a match" not in text
    assert "  resign      give up this game" in help_text(make_game("checkers")).splitlines()


def test_item7_a_match_resigned_game_by_game_is_analysed_and_saved_piece_by_piece(tmp_path):
    path = tmp_path / "two.txt"
    # X resigns game 1 as a gammon (0-2), then the Crawford game as a single game: O wins the match 3-0
    lines = ["3 1", "resign gammon", "y", "3 1", "resign", "y", "analyze", f"save {path}"]
    s, out = session(lines, "pubeval", "backgammon,match=3", manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "game over: X (you) resigns a single game; O (pubeval) wins 1 point and the match 3-0" in text
    assert "analysing this match, part 1 of 2 ..." in text and "analysing this match, part 2 of 2 ..." in text
    results = [line for line in path.read_text().splitlines() if line.startswith("; result:")]
    assert results == ["; result: X (you) resigns a gammon; O (pubeval) wins 2 points",
                       "; result: X (you) resigns a single game; O (pubeval) wins 1 point and the match 3-0"]  # fmt: skip
    first, second = read_records(path)
    assert second.start.cube.score == (0, 2) and second.start.cube.crawford
    assert second.tags["Result"].endswith("and the match 3-0")


def test_item7_a_mat_match_with_a_resigned_game_in_the_middle_is_analysed_game_by_game(tmp_path, capsys):
    lines = ["3 1", "8/5 6/5", "6 5", "resign gammon", "y", "3 1", "8/5 6/5", "6 5", "quit"]
    s, out = session(lines, "pubeval", "backgammon,match=3", manual_dice=True)
    s.run()  # X plays, pubeval plays, X on roll resigns a gammon (O 2); game 2 is played on
    ((start, steps, _),) = s.pieces
    games_ = [MatGame(start, steps, 0, resigned=(1, 2))]
    games_ += [MatGame(a, b, 0) for a, b in s.game.split_games(s.first_state, s.steps)]
    path = tmp_path / "match.mat"
    path.write_text(mat_text(games_, ("you", "pubeval"), 3))
    first, second = read_records(path)
    assert first.tags["Result"] == "X resigns; O wins 2 points"
    assert second.start.cube == s.first_state.cube  # game 2's opening at 0-2, the Crawford game
    assert main(["analyze", str(path), "--agent", "td:builtin,ply=0", "--luck-agent", "td:builtin,ply=0",
                 "--no-progress"]) == 0  # fmt: skip
    assert "result: X resigns; O wins 2 points" in capsys.readouterr().out
