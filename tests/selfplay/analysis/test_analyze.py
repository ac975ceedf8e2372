"""`selfplay analyze` and `selfplay.analysis`: records read back, hand-made games with known errors, gnubg agreement."""

import io
import json
import random
import re

import pytest

import games
from games.base import sample_outcome, split_turns
from selfplay.agents import make_agent
from selfplay.analysis import AnalysisError, analyse
from selfplay.baselines.gnubg import Gnubg, GnubgAgent
from selfplay.cli import main
from selfplay.play import PlaySession, Seat
from tests.gnubg_testing import needs_gnubg


def random_actions(game, start, rng, limit):
    state, actions = start, []
    while not state.is_terminal() and len(actions) < limit:
        a = sample_outcome(state, rng) if state.is_chance() else rng.choice(state.legal_actions())
        actions.append(a)
        state = state.apply(a)
    return actions


def boundaries(start, actions):
    """The state at every turn boundary (a backgammon play may come back with its checker moves reordered)."""
    return [s.key() for s, _ in split_turns(start, actions)]


@pytest.mark.parametrize("name", ["tictactoe", "checkers", "backgammon"])
def test_parse_record_reads_back_what_record_text_writes_for_random_games(name):
    game = games.make(name)
    rng = random.Random(7)
    starts = [game.initial_state()]
    if name == "checkers":
        starts.append(game.from_fen("W:W21,22,K30:B1,2,K5"))
    if name == "backgammon":
        starts += [game.parse_position("4HPwATDgc/ABMA O 31"), game.parse_position("4HPwATDgc/ABMA O")]
    for start in starts:
        for limit in (0, 1, 5, 12, 10_000):
            actions = random_actions(game, start, rng, limit)
            groups = split_turns(start, actions)
            if groups and groups[-1][0].is_chance():  # a roll not yet played is not written (no play line)
                actions = actions[: len(actions) - len(groups[-1][1])]
            tags = {"Event": "test: one", "White": "w"}
            text = game.record_text(actions, start, tags)
            got_start, got_actions, got_tags = game.parse_record(text)
            assert got_start.key() == start.key()
            assert all(got_tags[k] == v for k, v in tags.items())
            if name == "backgammon":  # the same plays, checker moves perhaps in another order
                assert boundaries(got_start, got_actions) == boundaries(start, actions)
                assert games.apply_all(got_start, got_actions).key() == games.apply_all(start, actions).key()
            else:
                assert got_actions == actions
            again = game.record_text(got_actions, got_start, got_tags if name == "checkers" else tags)
            assert again == text


# X b2, O a1, X c3, O b1 (the losing move: X forks after c1), X c1, O c2, X a3 wins:
#    +---+---+---+          after O's b1:  X must block c1, which makes two threats (c2 and a3)
#  3 | X | . | X |
#    +---+---+---+
#  2 | . | X | O |
#    +---+---+---+
#  1 | O | O | X |
#    +---+---+---+
#      a   b   c
TTT_GAME = ["b2", "a1", "c3", "b1", "c1", "c2", "a3"]


def ttt_record(tmp_path):
    game = games.make("tictactoe")
    state, actions = game.initial_state(), []
    for move in TTT_GAME:
        (a,) = state.parse_move(move)
        actions.append(a)
        state = state.apply(a)
    path = tmp_path / "ttt.txt"
    path.write_text(game.record_text(actions, tags={"X": "alice", "O": "bob"}))
    return path


def test_the_one_losing_tictactoe_move_is_marked_with_minimax_exact_loss(tmp_path, capsys):
    path = ttt_record(tmp_path)
    assert main(["analyze", str(path), "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    marked = [m for m in data["moves"] if m["mark"]]
    assert [(m["ply"], m["player"], m["move"]) for m in marked] == [(4, 1, "b1")]
    assert marked[0]["loss"] == 0.5  # a draw (win probability 0.5) thrown into a loss (0): exactly half a point
    assert marked[0]["mark"] == "very bad" and marked[0]["best"] != "b1"
    assert all(m["loss"] == 0.0 for m in data["moves"] if not m["mark"])
    assert [m["move"] for m in data["moves"]] == TTT_GAME
    players = data["summary"]["players"]
    assert players[1]["errors"] == {"doubtful": 0, "bad": 0, "very bad": 1} and players[1]["total_loss"] == 0.5
    assert players[0]["total_loss"] == 0.0 and players[0]["name"] == "alice"
    assert set(data["moves"][0]) >= {"ply", "player", "move", "best", "loss", "mark"}


def test_text_report_and_plot(tmp_path, capsys):
    path = ttt_record(tmp_path)
    out = tmp_path / "report.txt"
    assert main(["analyze", str(path), "--out", str(out), "--no-progress"]) == 0
    text = out.read_text()
    assert "win-probability points" in text and "very bad" in text
    assert "O (bob): 3 moves" in text and "1 very bad" in text
    assert (tmp_path / "report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# Black to move; 14-18 drops the man on 14 to White's 23x14, 14-17 keeps it:
#     +-----------------+
#   8 |   b   .   .   . |   1-4
#   7 | .   .   .   .   |   5-8
#   6 |   .   .   .   . |   9-12
#   5 | .   b   .   .   |  13-16
#   4 |   .   .   .   . |  17-20
#   3 | .   .   w   .   |  21-24
#   2 |   .   .   .   . |  25-28
#   1 | .   .   .   w   |  29-32
#     +-----------------+
def test_alphabeta_marks_the_checkers_move_that_drops_a_piece(tmp_path, capsys):
    path = tmp_path / "shot.pdn"
    path.write_text('[Event "shot"]\n[SetUp "1"]\n[FEN "B:W23,32:B1,14"]\n\n1. 14-18 23x14 *\n')
    assert main(["analyze", str(path), "--agent", "alphabeta:depth=6", "--json", "--no-progress"]) == 0
    moves = json.loads(capsys.readouterr().out)["moves"]
    assert moves[0]["move"] == "14-18" and moves[0]["best"] == "14-17" and moves[0]["mark"] == "very bad"
    assert moves[1] == {**moves[1], "move": "23x14", "loss": 0.0, "mark": "", "forced": True}


def test_every_game_of_a_pdn_file_is_analysed(tmp_path, capsys):
    path = tmp_path / "two.pdn"
    path.write_text('[Event "a"]\n\n1. 11-15 23-19 *\n\n[Event "b"]\n\n1. 9-13 22-18 *\n')
    assert main(["analyze", str(path), "--agent", "alphabeta:depth=2", "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [[m["move"] for m in g["moves"]] for g in data["games"]] == [["11-15", "23-19"], ["9-13", "22-18"]]


def gnubg_game(seed):
    """A whole game between gnubg (0-ply, X) and a random player (O): errors to find on one side at least."""
    game = games.make("backgammon")
    rng = random.Random(seed)
    state, actions = game.initial_state(), []
    agent = make_agent("gnubg:ply=0", game)
    try:
        while not state.is_terminal():
            if state.is_chance():
                a = sample_outcome(state, rng)
            elif state.current_player == 0:
                a = agent.act(state)
            else:
                a = rng.choice(state.legal_actions())
            actions.append(a)
            state = state.apply(a)
    finally:
        agent.close()
    return game, actions


@needs_gnubg
@pytest.mark.parametrize("ply", [0, pytest.param(1, marks=pytest.mark.slow)])  # 1-ply: the same check, 8 s
def test_backgammon_errors_agree_with_gnubgs_own_analysis(ply):
    game, actions = gnubg_game(3)
    start = game.initial_state()
    with Gnubg() as gnubg:
        theirs = gnubg.analyse_game(start, actions, ply=ply)  # gnubg's `analyse game`, its thresholds
        agent = GnubgAgent(ply=ply, gnubg=gnubg)
        ours = analyse(game, start, actions, agent, luck_agent=GnubgAgent(ply=0, gnubg=gnubg))
        luck = gnubg.analyse_game(start, actions, ply=0)
    moved = [m for m in ours.moves if m.move != "pass"]
    assert len(moved) == len(theirs)
    assert [m.mark for m in moved] == [t["skill"] for t in theirs]
    assert sum(bool(m.mark) for m in moved) >= 5 and sum(not m.mark for m in moved) >= 5
    assert all(m.loss >= 0 for m in ours.moves)
    # luck: gnubg's definition at 0-ply, cubeless, roll by roll
    assert [round(m.luck, 5) for m in moved] == [round(t["luck"], 5) for t in luck]
    summary = ours.summary()["players"]
    assert summary[1]["error_rate_mp"] > summary[0]["error_rate_mp"]  # the random player errs more


@needs_gnubg
def test_backgammon_record_from_the_cli_with_luck(tmp_path, capsys):
    game, actions = gnubg_game(4)
    path = tmp_path / "bg.txt"
    path.write_text(game.record_text(actions[:40]))
    assert main(["analyze", str(path), "--agent", "gnubg:ply=0", "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["summary"]["unit"] == "equity" and data["summary"]["luck_agent"] == "gnubg:ply=0"
    assert all(m["dice"] and m["luck"] is not None for m in data["moves"])
    assert {"error_rate_mp", "luck"} <= set(data["summary"]["players"][0])


def test_backgammon_with_td_when_gnubg_is_absent(tmp_path, capsys):
    game = games.make("backgammon")
    actions = random_actions(game, game.initial_state(), random.Random(2), 30)
    path = tmp_path / "bg.txt"
    path.write_text(game.record_text(actions))
    args = [
        "analyze",
        str(path),
        "--agent",
        "td:builtin",
        "--luck-agent",
        "td:builtin,ply=0",
        "--json",
        "--no-progress",
    ]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["moves"] and all(m["loss"] >= 0 for m in data["moves"])


@pytest.mark.parametrize(
    "content, expected",
    [
        ("", "is empty"),
        ("b2\nb2\n", "line 2: cannot read 'b2': b2 is taken"),
        ("zz\n", "cannot tell the game of"),
        ("# Event: x\nzz\n", "line 2: cannot read 'zz'"),
        ('[Event "x"]\n\n1. 11-19 *\n', "not a readable checkers record"),
        ("; start: 4HPwATDgc/ABMA\n  1. X 31: 8/5 6/5   0OvgATDgc/ABMA   (opening X3 O1)\n", "differs from the replay"),
        ("; start: 4HPwATDgc/ABMA\n  1. X 31: 8/2   4HPwATDgc/ABMA   (opening X3 O1)\n", "line 2: cannot read '8/2'"),
    ],
)
def test_bad_files_get_one_line_errors(tmp_path, capsys, content, expected):
    path = tmp_path / "bad.txt"
    path.write_text(content)
    assert main(["analyze", str(path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("selfplay analyze: error: ") and expected in err and "\n" not in err


def test_missing_file_folder_and_binary_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "bin").write_bytes(b"\x00\x01\x02")
    for target in (tmp_path / "nope.txt", tmp_path, tmp_path / "bin"):
        assert main(["analyze", str(target), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("selfplay analyze: error: ") and "\n" not in err


def test_an_agent_without_evaluate_is_a_clear_error(tmp_path, capsys):
    path = ttt_record(tmp_path)
    assert main(["analyze", str(path), "--agent", "random", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "agent 'random' gives no values" in err
    game = games.make("tictactoe")
    with pytest.raises(AnalysisError):
        analyse(game, game.initial_state(), [4], make_agent("random", game))


def test_a_stored_arena_game(tmp_path, capsys):
    from selfplay.arena.match import play_game
    from selfplay.arena.store import Store

    game = games.make("tictactoe")
    db = tmp_path / "arena.sqlite"
    with Store(db) as store:
        store.record(play_game(game, [make_agent("random", game, seed=1), make_agent("minimax", game, seed=2)], seed=5))
    with Store(db, readonly=True) as store:
        (stored,) = store.games()
    assert main(["analyze", "--db", str(db), "--game-id", str(stored.id), "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [m["move"] for m in data["moves"]] == [m for m in stored.moves]
    assert data["summary"]["players"][1]["total_loss"] == 0.0  # minimax makes no error
    assert main(["analyze", "--db", str(db), "--game-id", "999", "--no-progress"]) == 2
    assert "has no game with id 999" in capsys.readouterr().err


def test_stored_states_replay_a_databases_games_and_chance_afterstates_are_the_other_side_to_roll(tmp_path):
    from selfplay.analysis.records import chance_afterstates, stored_states
    from selfplay.arena.match import play_game
    from selfplay.arena.store import Store

    bg, ttt = games.make("backgammon"), games.make("tictactoe")
    db = tmp_path / "arena.sqlite"
    with Store(db) as store:
        for seed in (3, 4):
            store.record(play_game(bg, [make_agent("random", bg, seed=seed), make_agent("pubeval", bg)], seed=seed))
        store.record(play_game(ttt, [make_agent("random", ttt, seed=1), make_agent("random", ttt, seed=2)], seed=1))
    with Store(db, readonly=True) as store:
        recorded = [g for g in store.games() if g.game == "backgammon"]
    replayed = list(stored_states(db, bg))
    assert len(replayed) == 2 and len(list(stored_states(db, ttt))) == 1
    assert len(list(stored_states(db, bg, agent="pubeval"))) == 2 and not list(stored_states(db, bg, agent="td:"))
    for stored, states in zip(recorded, replayed, strict=True):
        assert states[0] == bg.initial_state() and len(states) == len(stored.actions) + 1
        assert states[-1].is_terminal() and states[-1].returns() == stored.payoffs
        turns = split_turns(states[0], stored.actions)
        decided = [start for start, _ in turns if not start.is_chance()]
        after = chance_afterstates(states)
        assert len(after) == len(decided) - 1  # every play but the last, which ended the game
        starts_after_rolls = [start for start, _ in turns if start.is_chance()][1:]  # the opening roll follows no play
        assert [s.key() for s in after] == [s.key() for s in starts_after_rolls]
    assert chance_afterstates(list(stored_states(db, ttt))[0]) == []  # no chance: no afterstates before a roll
    with pytest.raises(ValueError, match="no arena database"):
        list(stored_states(tmp_path / "none.sqlite", bg))


def test_play_offers_analyze_after_a_finished_game(tmp_path):
    game = games.make("tictactoe")
    moves = iter(["b2", "c3", "b1", "a2"])  # X's moves; O is scripted by a minimax seat

    class Script(io.StringIO):
        def readline(self):
            if not session.state.is_terminal():
                return next(moves, "quit") + "\n"
            return next(after, "")

    after = iter(["analyze\n", "\n", "n\n"])
    out = io.StringIO()
    session = PlaySession(
        game, [Seat("X (you)"), Seat("O (minimax)", make_agent("minimax", game, seed=0))], Script(), out
    )
    session.run()
    text = out.getvalue()
    assert "analysing the game" in text and "analysis of this game: tictactoe, agent minimax" in text
    assert "O (minimax): " in text and "X (you): " in text
    assert text.rstrip().endswith("goodbye")


@pytest.mark.parametrize(
    "name, agents, analyser",
    [
        ("tictactoe", ("random", "minimax"), None),
        ("checkers", ("alphabeta:depth=1", "alphabeta:depth=2"), "alphabeta:depth=2"),
        ("backgammon", ("pubeval", "td:builtin,ply=0"), "td:builtin,ply=0"),  # the network at 0-ply: seconds, not 20
    ],
)
def test_a_game_saved_by_play_is_analysed(tmp_path, capsys, name, agents, analyser):
    game = games.make(name)
    seats = [Seat(f"{game.player_names[i]} ({s})", make_agent(s, game, seed=i)) for i, s in enumerate(agents)]
    session = PlaySession(game, seats, io.StringIO(), io.StringIO(), seed=3)
    session.play_one()
    path = tmp_path / "saved.txt"
    session.save(str(path))
    args = ["analyze", str(path), "--json", "--no-progress"] + (["--agent", analyser] if analyser else [])
    if name == "backgammon":
        args += ["--luck-agent", "td:builtin,ply=0"]
    assert main(args) == 0
    data = json.loads(capsys.readouterr().out)
    turns = [(s, t) for s, t in split_turns(session.first_state, session.steps) if not s.is_chance()]
    assert [m["move"] for m in data["moves"]] == [s.turn_to_string(t) for s, t in turns]
    assert all(m["loss"] >= 0 for m in data["moves"])


class _CubeFake:
    """An agent that values every play 0 and, when `cube` is given, states those cube equities (doubler's view)."""

    name = spec = "fake"

    def __init__(self, cube=None):
        self.cube = cube

    def evaluate(self, state):
        from games.agent import Evaluation

        if getattr(state, "cube_decision", None) is not None:
            return Evaluation(0.0, cube=dict(self.cube or {}), cube_units="points")
        return Evaluation(0.0, unit="equity", turns=tuple((t.actions, 0.0) for t in state.plays()))


def _money_steps():
    from games.backgammon import Backgammon
    from games.spec import make_game

    game = make_game("backgammon,cube=money")
    state = start = game.initial_state()
    actions = []
    # X opens 3-1 and plays 8/5 6/5; O, on roll, does not double; O rolls 6-5
    for step in ([Backgammon.roll_outcome(3, 1, True)], "8/5 6/5", "roll", [Backgammon.roll_outcome(6, 5)]):
        for a in state.parse_move(step) if isinstance(step, str) else step:
            state = state.apply(a)
            actions.append(a)
    return game, start, actions


def test_cube_decisions_are_scored_from_the_agents_cube_equities():
    from selfplay.analysis.core import analyse

    game, start, actions = _money_steps()
    # O's equities: no double +0.1, double/take +0.3, double/drop +1.0 -> doubling was right by 0.3 - 0.1 = 0.2
    a = analyse(game, start, actions, _CubeFake({"no double": 0.1, "double, take": 0.3, "double, drop": 1.0}))
    cube = [m for m in a.moves if m.move in ("roll", "double")]
    assert len(cube) == 1 and cube[0].move == "roll" and cube[0].best == "double"
    assert cube[0].loss == pytest.approx(0.2) and cube[0].mark == "very bad" and not a.notes


def test_cube_decisions_without_cube_equities_are_skipped_with_a_note():
    from selfplay.analysis.core import analyse
    from selfplay.analysis.report import format_text

    game, start, actions = _money_steps()
    a = analyse(game, start, actions, _CubeFake(None))
    assert all(m.move not in ("roll", "double") for m in a.moves)
    assert a.notes == ["1 cube decision not analysed: fake gives no cube equities (td and gnubg agents do)"]
    assert "note: 1 cube decision not analysed" in format_text(a)


def test_a_saved_match_record_is_read_as_its_match_and_its_cube_decisions_scored(tmp_path, capsys):
    from games.backgammon import Backgammon
    from games.spec import make_game
    from selfplay.analysis.records import sniff_game
    from selfplay.cli import main

    game = make_game("backgammon,match=3")
    state = start = game.initial_state()
    actions = []
    # X opens 3-1 (8/5 6/5); O doubles; X drops: game 1 to O, then game 2's opening is next
    for step in ([Backgammon.roll_outcome(3, 1, True)], "8/5 6/5", "double", "drop"):
        for a in state.parse_move(step) if isinstance(step, str) else step:
            state = state.apply(a)
            actions.append(a)
    path = tmp_path / "match.txt"
    path.write_text(game.record_text(actions, start=start))
    assert sniff_game(path.read_text()) == "backgammon,match=3"
    assert (
        main(["analyze", str(path), "--agent", "td:builtin", "--luck-agent", "td:builtin,ply=0", "--no-progress"]) == 0
    )
    out = capsys.readouterr().out
    assert re.search(r"\b2\s+O\s+double\b", out) and re.search(r"\b3\s+X\s+drop\b", out)


def test_item19_money_losses_and_error_rates_are_normalised_by_the_cube_value():
    from games.backgammon import Backgammon
    from games.backgammon.state import START_POSITION_ID
    from games.spec import make_game
    from selfplay.analysis.core import analyse
    from selfplay.analysis.report import format_text

    game = make_game("backgammon,cube=money")
    # X owns the cube at 16 and is on roll: the same decision as at cube 1, every equity 16 times larger
    start = game.from_position_id(START_POSITION_ID, player=0, cube_value=16, cube_owner=0)
    assert start.cube_decision == "double"
    actions = [start.legal_actions()[0]]  # roll (no double)
    if start.action_to_string(actions[0]) != "roll":
        actions = [next(a for a in start.legal_actions() if start.action_to_string(a) == "roll")]
    actions.append(Backgammon.roll_outcome(6, 5))
    a = analyse(game, start, actions, _CubeFake({"no double": 1.6, "double, take": 4.8, "double, drop": 16.0}))
    (cube,) = [m for m in a.moves if m.move in ("roll", "double")]
    assert cube.loss == pytest.approx(0.2) and cube.cube == 16  # 3.2 points at cube 16 is 0.2 normalised
    x = a.summary()["players"][0]
    assert x["error_rate_mp"] == pytest.approx(200.0)  # not 3,200 mp/move
    assert "per cube value" in format_text(a)


def _match_with_two_games():
    from games.backgammon import Backgammon
    from games.spec import make_game

    game = make_game("backgammon,match=3")
    state = start = game.initial_state()
    actions = []
    # game 1: X opens 3-1 (8/5 6/5), O doubles, X drops; game 2: X opens 3-1 again, O replies 6-5
    steps = ([Backgammon.roll_outcome(3, 1, True)], "8/5 6/5", "double", "drop",
             [Backgammon.roll_outcome(3, 1, True)], "8/5 6/5", "roll", [Backgammon.roll_outcome(6, 5)], "24/13")  # fmt: skip
    for step in steps:
        for a in state.parse_move(step) if isinstance(step, str) else step:
            state = state.apply(a)
            actions.append(a)
    return game, start, actions


def test_item19_a_match_is_analysed_in_match_winning_chance_with_a_break_between_games(tmp_path, capsys):
    game, start, actions = _match_with_two_games()
    path = tmp_path / "match.txt"
    path.write_text(game.record_text(actions, start=start))
    args = ["analyze", str(path), "--agent", "td:builtin,ply=0", "--luck-agent", "td:builtin,ply=0", "--no-progress"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "loss in match-winning chance" in out and "points per game" not in out
    lines = out.splitlines()
    at = lines.index("-- game 2 --")
    assert lines[at - 1] == "result of game 1: O wins (X dropped the double, 1 point)"
    assert re.search(r"\bX\s+31\s+8/5 6/5", lines[at + 1]) and "% match-winning chance/move" in out
    assert main([*args, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["summary"]["unit"] == "match-winning chance"
    assert [m["game_number"] for m in data["moves"]][:4] == [0, 0, 0, 1]
    assert all(0.0 <= m["played"] <= 1.0 for m in data["moves"])  # match-winning chances


def test_item11_analyze_reads_every_game_of_a_mat_file_and_says_when_it_cannot_tell_the_game(tmp_path, capsys):
    from games.backgammon.mat import MatGame, mat_text

    game, start, actions = _match_with_two_games()
    pieces = game.split_games(start, actions)
    tags = {"Player 1": "td:builtin", "Player 2": "gnubg:ply=0", "Rules": "backgammon,match=3"}
    path = tmp_path / "match.mat"
    path.write_text(mat_text([MatGame(s, a, 0) for s, a in pieces], ("td:builtin", "gnubg:ply=0"), 3, tags))
    args = ["analyze", str(path), "--agent", "td:builtin,ply=0", "--luck-agent", "td:builtin,ply=0", "--no-progress"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert f"analysis of {path}, game 1: backgammon" in out and f"analysis of {path}, game 2: backgammon" in out
    assert "result: O wins (X dropped the double, 1 point)" in out and "X (td:builtin): " in out
    # gnubg's own header alone (no Rules comment) is enough to tell the match
    path.write_text(path.read_text().replace('; [Rules "backgammon,match=3"]\n', ""))
    assert main(args) == 0 and "game 2: backgammon" in capsys.readouterr().out
    other = tmp_path / "notes.txt"
    other.write_text("hello world\nthis is no game\n")
    assert main(["analyze", str(other), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert f"cannot tell the game of {other}" in err and "tictactoe" not in err and "\n" not in err
