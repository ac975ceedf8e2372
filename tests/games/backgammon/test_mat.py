"""`selfplay arena export --mat`: backgammon matches and money sessions as gnubg .mat text, read back by gnubg."""

import random
import re
import subprocess

import pytest

from games.agent import Agent
from games.backgammon import Backgammon
from games.backgammon.mat import MatGame, mat_text, play_text
from games.spec import make_game
from selfplay.baselines.gnubg import find_gnubg
from selfplay.cli import main
from tests.gnubg_testing import needs_gnubg


class CubeHappy(Agent):
    """Random checker play; at a cube decision a random cube action, so doubles, takes, drops and beavers occur."""

    def __init__(self, seed):
        self.rng = random.Random(seed)

    def act(self, state):
        return self.rng.choice(state.legal_actions())


def steps(state, *texts):
    """Apply moves, cube words and dice ('X3 O1', '6 5') in order; the actions."""
    out = []
    for text in texts:
        if state.is_chance():
            d = [int(c) for c in text if c.isdigit()]
            a = Backgammon.roll_outcome(d[0], d[1], opening=state.turn < 0)
            actions = [a]
        else:
            actions = state.parse_move(text)
        for a in actions:
            state = state.apply(a)
            out.append(a)
    return state, out


def test_a_hand_traced_match_game_with_a_double_and_a_drop():
    game = make_game("backgammon,match=3")
    start = game.initial_state()
    # X opens 3-1 (8/5 6/5); O, about to roll, doubles; X drops: O wins 1 point and game 2 begins
    end, actions = steps(start, "X3 O1", "8/5 6/5", "double", "drop")
    assert end.game_number == 1 and end.score == (0, 1)
    (g1, a1), *_ = game.split_games(start, actions)
    text = mat_text([MatGame(g1, a1, 0)], ("td:builtin", "gnubg ply 0"), 3)
    assert (
        text.splitlines()
        == [
            "",
            " 3 point match",
            "",
            " Game 1",
            " td_builtin : 0                 gnubg_ply_0 : 0",  # ':' and spaces would end gnubg's name
            f"  1) {'31: ' + play_text(start.apply(actions[0]), actions[1:3]):<27}  Doubles => 2",
            "  2)  Drops                       Wins 1 point",  # the winner's column, on the drop's line
            "",
        ]
    )


def test_plays_are_written_one_checker_move_per_die_with_bar_25_and_off_0():
    game = make_game("backgammon,cube=money")
    # X: one checker on the bar, two on the 6-point; O: two on X's 24-point; X rolls 6-5
    state = game.from_points({6: 2, 25: 1}, {1: 2}, dice=(6, 5), player=0)
    texts = {play_text(state, t.actions) for t in state.plays()}
    assert texts == {"25/19 19/14 ", "25/19 6/1 "}  # one play per distinct result; no 6/0: not all home
    # bearing off the last two checkers with 6-5: one move per die, off is 0
    home = game.from_points({2: 1, 1: 1}, {1: 2}, dice=(6, 5), player=0)
    assert {play_text(home, t.actions) for t in home.plays()} <= {"2/0 1/0 ", "1/0 2/0 "}


def _normal(text):
    """A .mat file's games as gnubg reads them: per line its items, moves sorted, hit marks dropped."""
    out = []
    for line in text.splitlines():
        if not line.strip() or line.startswith(";"):
            continue
        out.append(" ".join(sorted(re.sub(r"\*", "", line).split())))
    return out


def _gnubg_reexport(tmp_path, path):
    back = tmp_path / f"{path.stem}-back.mat"  # a new file: gnubg would ask before overwriting one
    script = f"import mat {path}\nshow score\nexport match mat {back}\n"
    done = subprocess.run([find_gnubg(), "-t", "-q"], input=script, capture_output=True, text=True, timeout=120)
    return done.stdout, back.read_text()


@needs_gnubg
@pytest.mark.parametrize("spec", ["backgammon,match=5", "backgammon,cube=money,beavers=false", "backgammon,cube=money"])
def test_gnubg_reads_an_exported_match_back_move_for_move(tmp_path, spec):
    from selfplay.arena.match import play_game

    game = make_game(spec)
    record = play_game(game, (CubeHappy(1), CubeHappy(2)), seed=3)
    pieces = game.split_games(game.initial_state(), record.actions)
    text = mat_text([MatGame(s, a, 0) for s, a in pieces], ("alpha", "beta"), game.match_length)
    assert "Doubles =>" in text  # the random cube actions doubled at least once
    path = tmp_path / "ours.mat"
    path.write_text(text)
    out, back = _gnubg_reexport(tmp_path, path)
    assert _normal(back) == _normal(text)  # every roll, play, double, take, drop and result as gnubg sees it
    if game.match_length:
        s = record.score
        assert f"alpha {s[0]}, beta {s[1]} (match to {game.match_length} points)" in out


@needs_gnubg
def test_arena_export_writes_matches_and_money_sessions_gnubg_imports(tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    assert main(["arena", "--game", "backgammon", "--match", "1", "--agents", "random", "pubeval", "--games", "2",
                 "--db", str(db), "--no-progress"]) == 0  # fmt: skip
    assert main(["arena", "--game", "backgammon,cube=money", "--agents", "random", "pubeval", "--games", "2",
                 "--db", str(db), "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["arena", "export", "--mat", str(tmp_path / "x.mat"), "--db", str(db)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 3 and "2 money games" in lines[0] and "1-point match" in lines[1]
    money = (tmp_path / "x-001.mat").read_text()
    assert (
        " 0 point match" in money and " Game 2" in money and '; [Player 1 "pubeval"]' in money
    )  # pairings in canonical order
    out, back = _gnubg_reexport(tmp_path, tmp_path / "x-001.mat")
    # gnubg's own writer puts the board's value (cube x 1/2/3) on a Wins line, ignoring the Jacoby rule; ours
    # writes the points won (a gammon with the cube centred counts 1 under Jacoby): compare everything else
    assert [x for x in _normal(back) if "Wins" not in x] == [x for x in _normal(money) if "Wins" not in x]
    out, back = _gnubg_reexport(tmp_path, tmp_path / "x-002.mat")
    assert "(match to 1 point" in out


def test_export_refuses_what_it_cannot_write_in_one_line(tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    assert main(["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "2", "--db", str(db),
                 "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["arena", "export", "--mat", str(tmp_path / "x.mat"), "--db", str(db)]) == 2
    assert "has no backgammon games to export as .mat" in capsys.readouterr().err
    assert main(["arena", "export", "--mat", str(tmp_path / "y.mat"), "--db", str(db), "--game", "tictactoe"]) == 2
    assert "--mat exports backgammon" in capsys.readouterr().err
    assert main(["arena", "export", "--mat", str(tmp_path), "--db", str(db)]) == 2  # checked before any work
    assert "is a folder; give a file name" in capsys.readouterr().err


GNUBG_SELF_PLAY = """set player 0 gnubg
set player 1 gnubg
set player 0 chequerplay evaluation plies 0
set player 1 chequerplay evaluation plies 0
set player 0 cubedecision evaluation plies 0
set player 1 cubedecision evaluation plies 0
set seed {seed}
new match {length}
export match mat {path}
"""


def _gnubg_plays_itself(tmp_path, length, seed):
    path = tmp_path / f"gnubg-{length}-{seed}.mat"
    script = GNUBG_SELF_PLAY.format(seed=seed, length=length, path=path)
    subprocess.run([find_gnubg(), "-t", "-q"], input=script, capture_output=True, text=True, timeout=300)
    return path.read_text()


def _lines(text):
    return [line.rstrip() for line in text.splitlines() if line.strip() and not line.startswith(";")]


@needs_gnubg
def test_our_writer_reproduces_a_match_gnubg_played_and_exported_itself(tmp_path):
    from games.backgammon.mat import read_mat

    # gnubg 0-ply against itself, a 7-point match from seed 11 (2 games: a double, a drop, a redouble, a gammon)
    theirs = _gnubg_plays_itself(tmp_path, 7, 11)
    game = make_game("backgammon,match=7")
    names, pieces = read_mat(theirs, game)
    assert len(pieces) >= 2 and "Doubles => 4" in theirs
    ours = mat_text([MatGame(start, steps, 0) for start, steps in pieces], names, 7)
    assert _lines(ours) == _lines(theirs)  # line for line, column for column (trailing blanks aside)


@needs_gnubg
def test_reading_a_match_that_ends_by_resignation_is_one_line(tmp_path):
    from games.backgammon.mat import read_mat

    theirs = _gnubg_plays_itself(tmp_path, 3, 7)  # gnubg resigns the second game (one checker left to bear off)
    with pytest.raises(ValueError, match="ends by resignation") as e:
        read_mat(theirs, make_game("backgammon,match=3"))
    assert "\n" not in str(e.value)
