"""`selfplay play`, issue 43: undo keeps the dice, one search per decision, separate hint agents, saves that
ask, the opening double, --watch with --opponent, the money session's score, and tic-tac-toe's words."""

import io
import re
from pathlib import Path

import pytest

import games
from games.spec import GameSpec
from selfplay.agents import make_agent
from selfplay.analysis import GameRecord, format_text
from selfplay.analysis.runner import analyse_record
from selfplay.cli import main
from selfplay.play import build_session, describe_evaluation
from tests.selfplay.test_train_cli import TINY_AZ

TD_TINY = Path(__file__).resolve().parents[1] / "data" / "td-hand-tiny.pt"  # tests/data/README.md


def session(lines, opponent="minimax", game="tictactoe", seed=1, watch=None, manual_dice=False, **kw):
    out = io.StringIO()
    stdin = lines if hasattr(lines, "readline") else io.StringIO("".join(f"{x}\n" for x in lines))
    s = build_session(GameSpec.parse(game), opponent, kw.pop("you", "first"), seed, kw.pop("start", None), watch, 0.0,
                      manual_dice, False, stdin, out, **kw)  # fmt: skip
    return s, out


def rolls(text):
    return re.findall(r"roll: (\d-\d)", text)


@pytest.mark.parametrize("game", ["backgammon,cube=money", "backgammon,match=7"])
def test_issue43_4_undo_restores_the_dice_in_cube_games(game):
    """roll, undo, roll, ... gives the dice rolled the first time (as gnubg), not a fresh roll each time."""
    s, out = session(["roll", "undo", "roll", "undo", "roll", "undo", "roll", "quit"], "pubeval", game, seed=5)
    s.run()
    got = rolls(out.getvalue())
    assert len(got) == 4 and len(set(got)) == 1, got


class Scripted(io.StringIO):
    """Types `script`, where MOVE stands for the first legal move of the position on the board."""

    def __init__(self, get_session, script):
        super().__init__()
        self.get_session, self.script = get_session, iter(script)

    def readline(self):
        word = next(self.script, "quit")
        s = self.get_session()
        if s.state.is_terminal():  # the game is over: no save, no new game
            return "\n"
        if word == "MOVE":
            word = s.state.turn_to_string(games.turns(s.state)[0].actions)
        return word + "\n"


def test_issue43_4_undo_keeps_the_opponents_roll_in_plain_backgammon():
    """Taking back a turn and playing it again: the dice after it are the ones rolled before, and the seeded
    game goes on as it would have without the take-back."""

    def dice(script):
        s, out = session([], "pubeval", "backgammon", seed=3)
        s.stdin = Scripted(lambda: s, script)
        s.run()
        return rolls(out.getvalue())

    plain = dice(["MOVE"] * 3)  # mine, the opponent's, mine, the opponent's, mine
    again = dice(["MOVE", "undo", "MOVE", "MOVE", "MOVE"])  # the second turn taken back at once, then played
    assert len(again) > 4 and again[:3] == plain[:3], (plain, again)
    assert again[3:] == plain[1 : len(again) - 2], (plain, again)  # from the opponent's roll on: as before


def test_issue43_6_the_top_list_comes_from_the_search_that_chose_the_move():
    """One search per decision: the move played leads the ranked moves shown with it."""
    for seed in range(3):
        s, out = session([], None, seed=seed, watch=["mcts:sims=60", "mcts:sims=60"])
        s.run()
        plays = re.findall(r"plays (\S+) .*top: (\S+)", out.getvalue())
        assert plays and all(played == top for played, top in plays), plays


def test_issue43_6_a_hint_leaves_the_opponents_random_stream_and_tree_alone():
    def opponent_moves(script):
        s, out = session([], "mcts:sims=30", seed=4)
        s.stdin = Scripted(lambda: s, script)
        s.run()
        return re.findall(r"O \(mcts:sims=30\) plays (\S+)", out.getvalue())

    plain = opponent_moves(["MOVE"] * 5)
    hinted = opponent_moves(["hint", "MOVE"] * 5)
    assert len(plain) >= 2 and plain == hinted


def test_issue43_6_hint_agent_gives_the_hints():
    s, out = session(["hint", "quit"], "random", hint_agent="minimax")
    s.run()
    assert "hint (value, best first):" in out.getvalue()  # minimax ranks the moves; random cannot
    s, out = session(["hint", "quit"], "human", hint_agent="minimax")
    s.run()
    assert "hint (value, best first):" in out.getvalue()  # two humans may ask an agent too


def test_issue43_6_a_bad_hint_agent_is_a_one_line_error(capsys):
    assert main(["play", "--game", "tictactoe", "--hint-agent", "nosuch"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nosuch" in err[0]


def test_issue43_5_save_asks_before_replacing_a_file(tmp_path):
    record = tmp_path / "game.txt"
    record.write_text("keep me\n")
    s, out = session(["b2", f"save {record}", "maybe", "n", f"save {record}", "", "quit"])
    s.run()
    text = out.getvalue()
    assert text.count("exists; replace it? [y/N]") == 3 and "answer y or n (Enter: no), not 'maybe'" in text
    assert text.count(f"not saved: {record} is kept as it was") == 2 and record.read_text() == "keep me\n"
    s, out = session(["b2", f"save {record}", "y", "quit"])
    s.run()
    assert f"saved to {record}" in out.getvalue() and record.read_text() != "keep me\n"


class EndOfGame(io.StringIO):
    """Plays a3, b3, ... (refused where taken) until the game ends, then types `after`."""

    def __init__(self, get_session, after):
        super().__init__()
        self.get_session, self.after = get_session, iter(after)
        self.cells = iter(["a3", "b3", "c3", "a2", "b2", "c2", "a1", "b1", "c1"] * 5)

    def readline(self):
        return (next(self.cells) if not self.get_session().state.is_terminal() else next(self.after, "")) + "\n"


@pytest.mark.parametrize("word", ["no", "n", "", "quit", "NO"])
def test_issue43_5_the_end_of_game_prompt_takes_no_word_as_a_file_name(tmp_path, monkeypatch, word):
    monkeypatch.chdir(tmp_path)
    s, out = session([], seed=3)
    s.stdin = EndOfGame(lambda: s, [word, "n"])
    assert s.run() == 0
    assert list(tmp_path.iterdir()) == []  # no file called 'no', 'n' or 'quit'
    text = out.getvalue()
    assert "save this game? [y/N, analyze, quit]" in text and text.rstrip().endswith("goodbye")
    assert ("play again?" in text) == (word != "quit")  # quit leaves at once


def test_issue43_5_a_name_is_read_only_where_one_is_asked_for(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s, out = session([], seed=3)
    s.stdin = EndOfGame(lambda: s, ["game.txt", "y", "mine.txt", "n"])
    s.run()
    text = out.getvalue()
    assert "answer y or n (or Enter: no), analyze, or quit; not 'game.txt'" in text
    assert "file name (Enter: do not save): " in text and "saved to mine.txt" in text
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


@pytest.mark.parametrize("typed", ["3 3", "X3 O3", "33"])
def test_issue43_14_a_double_typed_as_the_opening_roll_is_named_as_such(typed):
    s, out = session([typed, "6 6", "3 1", "quit"], "pubeval", "backgammon", manual_dice=True)
    s.run()
    text = out.getvalue()
    assert text.count("the opening roll cannot be one (equal dice are rolled again)") == 2
    assert "cannot read dice" not in text and "roll: opening X3 O1" in text


@pytest.mark.parametrize("flag", [["--opponent", "random"], ["--hint-agent", "minimax"]])
def test_issue43_20_opponent_with_watch_is_refused_in_one_line(capsys, flag):
    assert main(["play", "--game", "tictactoe", "--watch", "minimax", "random", *flag]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag[0] in err[0] and "--watch" in err[0]


def test_issue43_money_sessions_keep_a_running_score():
    """After each money game: the session's net points per side (a resignation costs the cube's value)."""
    # resign (confirmed), do not save, play again; resign (confirmed), do not save, leave
    lines = ["resign", "y", "n", "y", "resign", "y", "n", "n"]
    s, out = session(lines, "pubeval", "backgammon,cube=money", seed=2)
    assert s.run() == 0
    text = out.getvalue()
    assert "session after 1 game: X (you) -1, O (pubeval) +1" in text
    assert "session after 2 games: X (you) -2, O (pubeval) +2" in text
    s, out = session(["resign", "y", "n", "n"], "pubeval", "backgammon", seed=2)  # no cube: no session score
    s.run()
    assert "session after" not in out.getvalue()


def test_issue43_18_tictactoe_help_lists_only_its_own_commands():
    s, out = session(["help", "quit"])
    s.run()
    text = out.getvalue()
    assert "commands:" in text and "resign" in text
    assert "doubling cube" not in text and "double" not in text and "backgammon" not in text and "match" not in text
    s, out = session(["help", "quit"], "pubeval", "backgammon,cube=money")
    s.run()
    assert "with the doubling cube" in out.getvalue()  # where there is a cube, its commands are listed


def test_issue43_18_a_match_result_reads_with_balanced_brackets():
    s, _ = session(["quit"], "pubeval", "backgammon,match=3")

    class Over:  # the end of a match as the game words it
        def returns(self):
            return (1.0, -1.0)

        def result_text(self):
            return "X wins (gammon, cube 2, 4 points); X wins the match 3-0"

    s.state = Over()
    assert s.describe_result() == "X (you) wins (gammon, cube 2, 4 points) and the match 3-0"


def test_issue43_18_one_move_is_one_move():
    ttt = games.make("tictactoe")
    report = format_text(analyse_record(GameRecord(ttt, ttt.initial_state(), [4, 0], {}, "two plies", ("a", "b")),
                                        progress=False))  # fmt: skip
    assert "X (a): 1 move (1 unforced)" in report and "1 moves" not in report


def test_issue43_18_one_iteration_is_one_iteration(tmp_path, capsys):
    assert (
        main(["train", "alphazero", "--game", "tictactoe", *TINY_AZ, "--out", str(tmp_path / "az"), "--no-progress"])
        == 0
    )
    out = capsys.readouterr().out
    assert "1 iteration in " in out and "iterations" not in out.splitlines()[-1]
    # the run's network, as an az agent: one search both plays and ranks (issue 43.6)
    ttt = games.make("tictactoe")
    agent = make_agent(f"az:{tmp_path / 'az' / 'best.pt'},sims=8", ttt, seed=0)
    action, info = agent.act_with_info(ttt.initial_state())
    assert info is not None and info.top[0][0] == action and info.simulations == 8


def test_issue43_17_checkers_on_the_bar_are_drawn_in_the_bar_column():
    bg = games.make("backgammon")
    board = bg.from_points({25: 2, 6: 13}, {25: 1, 6: 2, 13: 12}, player=0).render(viewer=0).splitlines()
    middle = next(i for i, line in enumerate(board) if "|BAR|" in line)
    assert [board[middle - k][21:24] for k in (1, 2, 3)] == [" X ", " X ", "   "]  # X's two, above the middle
    assert [board[middle + k][21:24] for k in (1, 2)] == [" O ", "   "]  # O's one, below it


def test_issue43_17_last_play_keeps_its_hit_marker():
    bg = games.make("backgammon")
    before = bg.from_points({13: 15}, {18: 1, 6: 14}, dice=(6, 5), player=0)  # O's blot on X's 7-point
    play = before.parse_move("13/7* 13/8")
    after = before
    for a in play:
        after = after.apply(a)
    assert before.turn_to_string(play) == "13/8 13/7*"
    assert " last: X 13/8 13/7*\n" in after.render(viewer=0, last=play, before=before)
    assert " last: X 13/8 13/7\n" in after.render(viewer=0, last=play)  # without `before` the hits are unknown


def test_issue43_17_one_board_per_opponent_turn_and_whole_plays_in_the_top_list():
    s, out = session([], "pubeval", "backgammon", seed=3)
    s.stdin = Scripted(lambda: s, ["MOVE", "MOVE", "quit"])
    s.run()
    text = out.getvalue()
    chunks = text.split("O (pubeval) plays ")[1:]
    assert chunks and all(chunk.count("Position ID") == 1 for chunk in chunks)  # one board until the next play
    bg = games.make("backgammon")
    state = bg.initial_state().apply(bg.roll_outcome(3, 1, opening=True))
    shown = describe_evaluation(make_agent(f"td:{TD_TINY}", bg).evaluate(state), state)
    top = shown.split("top: ", 1)[1].removesuffix(")")
    entries = top.split(", ")
    assert len(entries) == 3 and sum(" " in e.rsplit(" ", 1)[0] for e in entries) >= 2  # whole plays of 3-1
    assert all(re.fullmatch(r"\S+( \S+)? [+-]\d\.\d{3}", e) for e in entries), entries  # one number format
