"""`selfplay play`: scripted sessions through stdin/stdout, and one through a pseudo-terminal."""

import io
import os
import pty
import select
import subprocess
import sys
import time
from pathlib import Path

import pytest

import games
from games.spec import GameSpec
from selfplay.agents import MinimaxAgent
from selfplay.cli import main
from selfplay.play import PlaySession, Seat, build_session, match_outcome

# A fixed tiny network for the traced match below (tests/data/README.md), so shipping a new td:builtin leaves the trace valid.
TD_TINY = Path(__file__).resolve().parents[1] / "data" / "td-hand-tiny.pt"


def session(lines, opponent="minimax", you="first", game="tictactoe", seed=1, **kw):
    out = io.StringIO()
    s = build_session(GameSpec.parse(game), opponent, you, seed, kw.pop("start", None), kw.pop("watch", None), 0.0,
                      kw.pop("manual_dice", False), False, io.StringIO("".join(f"{x}\n" for x in lines)), out)  # fmt: skip
    return s, out


def test_a_full_game_to_the_end_against_minimax():
    # the human tries the cells in turn (a3, b3, ... round again); taken cells are refused
    cells = ["a3", "b3", "c3", "a2", "b2", "c2", "a1", "b1", "c1"]
    s, out = session([], seed=3)

    class Human(io.StringIO):
        def __init__(self):
            super().__init__()
            self.tries = iter(cells * 5)

        def readline(self):  # cells while the game runs; then Enter (no save) and "n" (no new game)
            if not s.state.is_terminal():
                return next(self.tries) + "\n"
            self.tries = iter(["\n", "n\n"]) if not hasattr(self, "done") else self.tries
            self.done = True
            return next(self.tries, "")

    s.stdin = Human()
    assert s.run() == 0
    text = out.getvalue()
    assert s.state.is_terminal() and s.state.returns()[1] >= 0  # minimax never loses
    assert "game over: O (minimax) wins" in text or "game over: draw" in text
    assert text.rstrip().endswith("goodbye")


def test_every_command_works_and_bad_input_changes_nothing(tmp_path):
    record = tmp_path / "game.txt"
    s, out = session(["help", "moves", "hint", "zz", "d4", "b2", "b2", f"save {record}", "save", "quit"])
    s.run()
    text = out.getvalue()
    assert "commands:" in text and "9 legal moves: a3, b3, c3, a2, b2, c2, a1, b1, c1" in text
    assert "hint (value, best first):" in text  # minimax ranks every complete move
    assert "not a legal move: cannot read move 'zz'" in text and "cannot read move 'd4'" in text
    assert "not a legal move: b2 is taken" in text  # after the first b2
    assert "save needs a file name" in text and f"saved to {record}" in text
    assert record.read_text().splitlines()[-2:][0] == "b2"  # the record: tags, then b2 and O's reply
    assert s.steps[0] == 4 and len(s.steps) == 2  # only b2 and O's reply were played
    assert text.rstrip().endswith("goodbye")


def test_undo_restores_the_exact_position():
    s, out = session(["b2", "c1", "undo", "quit"], seed=5)  # O answers b2 with a1 (seed 5)
    s.run()
    assert s.steps == [4, 6]  # X c1 and O's reply taken back: after X b2, O a1
    s2, _ = session(["b2", "quit"], seed=5)
    s2.run()
    assert s.state.key() == s2.state.key()


def test_undo_at_the_first_move_says_so():
    s, out = session(["undo", "quit"])
    s.run()
    assert "nothing to undo" in out.getvalue()


def test_resign_ends_the_game_for_the_resigner():
    s, out = session(["resign", "", "n"])
    s.run()
    assert "game over: X (you) resigns; O (minimax) wins" in out.getvalue()


def test_end_of_input_exits_cleanly():
    s, out = session([])
    assert s.run() == 0
    assert out.getvalue().rstrip().endswith("goodbye")


def test_two_humans_and_watch_mode():
    s, out = session(["b2", "a1", "quit"], opponent="human")
    s.run()
    assert "O (human) to move" in out.getvalue()
    s, out = session([], watch=["minimax", "random"], seed=2)
    s.run()
    text = out.getvalue()
    assert "game over: X (minimax) wins" in text or "game over: draw" in text


def test_playing_second_lets_the_agent_open():
    s, out = session(["quit"], you="second")
    s.run()
    assert out.getvalue().count("X (minimax) plays") == 1


def test_match_outcome_reads_dice_in_either_order():
    state = games.make("tictactoe").initial_state()  # no chance here: nothing matches
    assert match_outcome(state, [], "5 3") is None


def test_bad_flags_are_one_line_errors(capsys):
    assert main(["play", "--game", "tictactoe", "--opponent", "nosuch"]) == 2
    assert main(["play", "--game", "tictactoe", "--you", "middle"]) == 2
    assert main(["play", "--game", "tictactoe", "--from", "xyz"]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 3 and all("error:" in e for e in errors)


def test_interactive_session_in_a_pseudo_terminal():
    env = {**os.environ, "TERM": "xterm"}
    env.pop("NO_COLOR", None)
    pid, fd = pty.fork()
    if pid == 0:
        os.execve(sys.executable, [sys.executable, "-m", "selfplay", "play", "--game", "tictactoe", "--opponent",
                                   "minimax", "--seed", "1"], env)  # fmt: skip
    output = b""

    def read_until(marker: bytes, timeout: float = 30.0) -> bytes:
        nonlocal output
        deadline = time.time() + timeout
        while marker not in output and time.time() < deadline:
            ready, _, _ = select.select([fd], [], [], 0.2)
            if ready:
                try:
                    output += os.read(fd, 4096)
                except OSError:
                    break
        return output

    read_until(b"to move>")
    os.write(fd, b"b2\n")
    read_until(b"plays")
    os.write(fd, b"quit\n")
    read_until(b"goodbye")
    os.waitpid(pid, 0)
    assert b"\x1b[1m" in output  # a terminal gets colour
    assert b"goodbye" in output and b"Traceback" not in output


def test_no_color_flag_and_env_give_plain_text():
    proc = subprocess.run([sys.executable, "-m", "selfplay", "play", "--game", "tictactoe", "--no-color"],
                          input="quit\n", capture_output=True, text=True, timeout=60)  # fmt: skip
    assert proc.returncode == 0 and "\x1b[" not in proc.stdout and "goodbye" in proc.stdout


def test_session_with_explicit_seats():
    game = games.make("tictactoe")
    out = io.StringIO()
    s = PlaySession(game, [Seat("A", MinimaxAgent(0)), Seat("B", MinimaxAgent(1))], io.StringIO(), out, seed=0)
    final = s.play_one()
    assert final.returns() == (0.0, 0.0)


@pytest.mark.parametrize("name", ["tictactoe"])
def test_default_opponent_is_made(name):
    s, out = session(["quit"], opponent=None, game=name)
    s.run()
    assert "goodbye" in out.getvalue()


class TypingHuman(io.StringIO):
    """Types the text of the first legal move whenever asked during the game; then Enter, then 'n'."""

    def __init__(self, get_session, pick=0):
        super().__init__()
        self.get_session = get_session
        self.after = iter(["\n", "n\n"])
        self.pick = pick

    def readline(self):
        s = self.get_session()
        if not s.state.is_terminal():
            options = games.turns(s.state)
            return s.state.turn_to_string(options[self.pick % len(options)].actions) + "\n"
        return next(self.after, "")


@pytest.mark.parametrize(
    "name, opponent", [("tictactoe", "minimax"), ("checkers", "alphabeta:depth=1"), ("backgammon", "pubeval")]
)
def test_a_full_game_of_each_game_typed_in_notation(name, opponent):
    s, out = session([], opponent=opponent, game=name, seed=7)
    s.stdin = TypingHuman(lambda: s)
    assert s.run() == 0
    text = out.getvalue()
    assert s.state.is_terminal() and "game over: " in text and text.rstrip().endswith("goodbye")
    assert "not a legal move" not in text  # every typed move was accepted


def test_checkers_bad_input_and_undo_keep_the_position():
    s, out = session(["moves", "11-16", "1-5", "nonsense", "undo", "quit"], opponent="alphabeta:depth=1",
                     game="checkers", seed=1)  # fmt: skip
    s.run()
    text = out.getvalue()
    assert "7 legal moves: 9-13, 9-14, 10-14, 10-15, 11-15, 11-16, 12-16" in text
    assert text.count("not a legal move") == 2  # 1-5 (no such move) and the unreadable text
    assert "taken back" in text
    assert s.steps == [] and s.state.key() == games.make("checkers").initial_state().key()


def test_backgammon_manual_dice_save_and_forced_pass(tmp_path):
    record = tmp_path / "bg.txt"
    # X (you) to roll with one checker on the bar; O holds X's 19-point (its own 6-point), so 6-6 cannot enter
    start = games.make("backgammon").from_points({25: 1, 6: 14}, {6: 2, 13: 13}, player=0)
    s, out = session(["6 6", "x", "4 2", "3 1", f"save {record}", "quit"], opponent="pubeval", game="backgammon",
                     seed=0, manual_dice=True, start=start.position_id() + " X")  # fmt: skip
    s.run()
    text = out.getvalue()
    assert "roll: 6-6" in text and "only one legal move, played for you: pass" in text  # X cannot enter
    assert "cannot read dice 'x'" in text and "roll: 4-2" in text and "roll: 3-1" in text  # typed by hand
    assert "pips X" in text and "last: " in text
    lines = record.read_text().splitlines()
    first = next(line for line in lines if line.strip().startswith("1."))
    assert lines[0].startswith("; selfplay backgammon record") and first.split()[:4] == ["1.", "X", "66:", "pass"]
    assert start.position_id() in first  # each play with the Position ID before it


def test_an_ambiguous_capture_names_the_paths_and_changes_nothing():
    #   5 | .   .   b   .   |  13-16      15x22x31 and 15x24x31 both end on 31
    #   4 |   .   w   w   . |  17-20
    #   3 | .   .   .   .   |  21-24
    #   2 |   .   w   w   . |  25-28
    s, out = session(
        ["15x31", "15-19", "quit"], opponent="alphabeta:depth=1", game="checkers", start="B:W18,19,26,27:B15"
    )
    s.run()
    text = out.getvalue()
    assert "not a legal move: " in text and "15x22x31, 15x24x31" in text
    assert "legal moves from 15: 15x22x31, 15x24x31" in text  # 15-19 is no move: the jumps from 15 are listed
    assert s.steps == [] and s.state.to_fen() == "B:W18,19,26,27:B15"


def test_undo_goes_back_past_a_forced_turn():
    """Issue 16.6: undo takes back the human's last decision with the forced move and replies after it.

    #   5 |    w     .     .     w |  16-13     Black (you) plays 17-21; White captures 13x6;
    #   4 | .     .     .     b    |  20-17     your only move is then 21-25 (played for you);
    #   6 | .     .     .     b    |  12-9      White replies; `undo` returns to this position.
    """
    start = "B:W13,16,26:B9,17"
    s, out = session(["17-21", "undo", "quit"], opponent="alphabeta:depth=1", game="checkers", start=start)
    s.run()
    text = out.getvalue()
    assert "only one legal move, played for you: 21-25" in text and "taken back" in text
    assert s.steps == [] and s.state.to_fen() == start  # not stuck replaying the forced 21-25


@pytest.mark.parametrize(
    "typed, dice",
    [("3 1", (3, 1)), ("1 3", (1, 3)), ("X3 O1", (3, 1)), ("o1 x3", (3, 1)), ("X1 O3", (1, 3)), ("31", (3, 1))],
)
def test_manual_opening_dice_give_the_first_die_to_the_player_shown_first(typed, dice):
    """Issue 16.7: '3 1' at the opening means X3 O1 (gnubg's order); labelled dice are read as labelled."""
    bg = games.make("backgammon")
    state = bg.initial_state()
    outcomes = [o for o, _ in state.chance_outcomes()]
    got = match_outcome(state, outcomes, typed)
    assert got == bg.roll_outcome(*dice, opening=True)
    assert state.action_to_string(got) == f"opening X{dice[0]} O{dice[1]}"


def test_manual_dice_of_an_ordinary_roll_take_either_order_and_refuse_nonsense():
    bg = games.make("backgammon")
    state = bg.initial_state().apply(bg.roll_outcome(3, 1, opening=True))
    while not state.is_chance():
        state = state.apply(state.legal_actions()[0])
    outcomes = [o for o, _ in state.chance_outcomes()]
    assert match_outcome(state, outcomes, "3 5") == match_outcome(state, outcomes, "5 3") == bg.roll_outcome(5, 3)
    assert match_outcome(state, outcomes, "7 1") is None and match_outcome(state, outcomes, "X5 O3") is None
    opening = bg.initial_state()
    assert match_outcome(opening, [o for o, _ in opening.chance_outcomes()], "3 3") is None  # no double opens


def test_manual_opening_roll_is_echoed_as_understood():
    s, out = session(["3 1", "quit"], opponent="pubeval", game="backgammon", manual_dice=True)
    s.run()
    assert "roll: opening X3 O1" in out.getvalue()


def test_save_to_a_folder_is_refused_and_leaves_no_temp_file(tmp_path):
    """Issue 16.13: `save DIR` says it is a folder; nothing is written beside it."""
    folder = tmp_path / "games"
    folder.mkdir()
    s, out = session([f"save {folder}", f"save {tmp_path / 'none' / 'g.txt'}", f"save {tmp_path / 'g.txt'}", "quit"])
    s.run()
    text = out.getvalue()
    assert f"could not save to {folder}: it is a folder" in text
    assert f"could not save to {tmp_path / 'none' / 'g.txt'}" in text and f"saved to {tmp_path / 'g.txt'}" in text
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["g.txt", "games"]


def test_a_refused_checkers_move_reads_as_the_reason_alone():
    #   6 |   .   .   .   b |   9-12      12-16 runs into Black's own man; 16-12 goes back
    #   5 | .   .   .   b   |  13-16
    s, out = session(["12-16", "16-12", "quit"], opponent="random", game="checkers", start="B:W30:B12,16")
    s.run()
    text = out.getvalue()
    assert "not a legal move: 16 is occupied  (type 'moves'" in text  # not "12-16 is not a move: ..."
    assert "not a legal move: men move forward only; legal moves from 16: 16-19, 16-20" in text
    assert s.steps == []


def test_backgammon_hint_lists_complete_plays_best_first_without_duplicates():
    """Issue 16.9: like gnubg's hint: whole plays in gnubg notation with equities, best first, each once."""
    s, out = session(["3 1", "hint", "quit"], opponent="td:builtin", game="backgammon", seed=0, manual_dice=True)
    s.run()
    lines = out.getvalue().split("hint (equity, best first):\n")[1].splitlines()
    ranked = [line.split() for line in lines if line.startswith("  ") and line.strip()[0].isdigit()]
    plays = [" ".join(parts[1:-2]) for parts in ranked]
    equities = [float(parts[-2]) for parts in ranked]
    plies = [int(parts[-1].removesuffix("-ply")) for parts in ranked]  # like gnubg's hint: each play's depth
    assert len(plays) == 8 and len(set(plays)) == 8  # no duplicates
    assert plies == sorted(plies, reverse=True) and plies[0] == 2  # the searched plays first (ply=2 by default)
    for depth in set(plies):  # best first within each depth
        tier = [e for e, p in zip(equities, plies, strict=True) if p == depth]
        assert tier == sorted(tier, reverse=True)
    assert plays[0] == "8/5 6/5"  # the opening 3-1 makes the 5-point, as every strong player knows
    opening = games.make("backgammon").initial_state()
    after_roll = opening.apply(games.make("backgammon").roll_outcome(3, 1, opening=True))
    legal = {after_roll.turn_to_string(t.actions) for t in games.turns(after_roll, distinct=True)}
    assert set(plays) <= legal  # complete plays, not single checker steps


def test_a_match_between_two_humans_with_a_double_a_drop_and_the_next_game():
    # X opens 3-1 (8/5 6/5); O, on roll, types a play (refused), doubles; X drops: game 1 is O's, 1 point;
    # game 2 opens (X 3, O 1 again) and X resigns the match (confirmed)
    lines = ["X3 O1", "8/5 6/5", "13/11", "double", "hint", "drop", "X3 O1", "resign match", "y", "", "n"]
    s, out = session(lines, opponent="human", game="backgammon,match=3", manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "O (human): roll or double> " in text
    assert "you are on roll: type 'roll' or 'double'" in text  # the checker play typed at the cube decision
    assert "X (human): take or drop> " in text
    assert "cube 1, centred   match to 3: X 0, O 0" in text
    assert "game 1 over: O (human) wins 1 point (the opponent dropped)" in text
    assert "match to 3: X (human) 0, O (human) 1; game 2 begins" in text
    assert "cube 1, centred   match to 3: X 0, O 1" in text  # the board of game 2 shows the score
    assert "game over: X (human) resigns the match; O (human) wins" in text


def test_money_play_hint_at_a_cube_decision_shows_the_agents_cube_equities():
    # against td:builtin (a cube model): X opens 3-1, td plays, then X is on roll and asks for a hint
    s, out = session(["X3 O1", "8/5 6/5", "6 5", "hint", "quit"], opponent="td:builtin", game="backgammon,cube=money",
                     manual_dice=True)  # fmt: skip
    s.run()
    text = out.getvalue()
    assert "X (you): roll or double> " in text
    assert "hint (points, cubeful, from the doubler's side):" in text
    assert "no double" in text and "double, take" in text and "double, drop" in text
    assert "proper cube action: " in text


def test_a_cube_hint_from_an_agent_without_cube_equities_names_its_choice():
    s, out = session(["X3 O1", "8/5 6/5", "6 5", "hint", "quit"], opponent="random", game="backgammon,cube=money",
                     manual_dice=True)  # fmt: skip
    s.run()
    assert "hint: roll (random gives no cube equities)" in out.getvalue()


def test_undo_goes_back_across_the_end_of_a_match_game():
    # game 1: X opens 3-1, O doubles, X drops; game 2 opens 3-1: X undoes (back to the drop) and takes instead
    lines = ["X3 O1", "8/5 6/5", "double", "drop", "X3 O1", "undo", "take", "quit"]
    s, out = session(lines, opponent="human", game="backgammon,match=3", manual_dice=True)
    s.run()
    text = out.getvalue()
    assert "game 1 over: O (human) wins 1 point" in text and "taken back" in text
    assert s.state.game_number == 0 and s.state.cube_value == 2 and s.state.cube_owner == 0  # X took: X owns 2
    assert s.state.score == (0, 0)


def test_watching_a_whole_match_game_after_game():
    # seed 5: X doubles in game 1, O takes and wins the doubled game (0-2), so game 2 is the Crawford game;
    # X wins it (1-2) and doubles at once in game 3, as the trailer should after the Crawford game; O takes
    # and wins the match with a gammon on the doubled cube
    td = f"td:{TD_TINY},ply=0"
    s, out = session([], game="backgammon,match=3", watch=[td, "pubeval"], seed=5)
    assert s.run() == 0
    text = out.getvalue()
    first = text.split("game 1 over")[0]
    assert f"X ({td}): double  (no double " in first and "O (pubeval): take" in first
    assert "game 1 over: O (pubeval) wins 2 points (single)" in text
    assert "O (pubeval) 2; game 2 begins — the Crawford game (no doubling)" in text  # O reached 2 of 3 first
    crawford = text.split("the Crawford game")[1].split("game 2 over")[0]
    assert "): double" not in crawford  # nobody may double in the Crawford game
    assert f"game 2 over: X ({td}) wins 1 point (single)" in text
    post = text.split(f"X ({td}) 1, O (pubeval) 2; game 3 begins")[1]
    assert f"X ({td}): double  (no double " in post and "O (pubeval): take" in post
    assert s.state.is_terminal() and s.state.score == (1, 6)
    assert "game over: O (pubeval) wins (gammon, cube 2, 4 points) and the match 6-1\n" in text  # issue 43.18
