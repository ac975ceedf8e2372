"""Issue 43, item 7: a resignation is a result, written in every record format and shown by `analyze`;
backgammon resigns a single game, a gammon or a backgammon, its points stated before confirming."""

import io

import pytest

from games.backgammon import Backgammon
from games.backgammon.mat import MatGame, mat_text, read_mat
from games.backgammon.state import START_POSITION_ID
from games.spec import GameSpec, make_game
from selfplay.analysis import read_records
from selfplay.analysis.runner import analyse_record
from selfplay.cli import main
from selfplay.play import build_session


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
