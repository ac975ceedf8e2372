"""`selfplay rollout`: a position or a stored game's position rolled out; a table or JSON; one-line errors."""

from __future__ import annotations

import json

import pytest

import games
from selfplay.agents import make_agent
from selfplay.arena.match import play_game
from selfplay.arena.store import Store
from selfplay.cli import main
from selfplay.commands.rollout import agent_spec

# X to roll with one checker on its 6 point, O one on its 1 point: X wins 27 of the 36 rolls (equity 0.5).
ONE_ROLL = "AQAAgAAAAAAAAA"


def test_a_position_by_json_and_as_a_table(capsys):
    assert main(["rollout", ONE_ROLL, "--trials", "36", "--no-vr", "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["agent"] == "td:builtin,ply=0" and data["trials"] == 36 and data["player"] == 0
    assert data["equity"] == pytest.approx(0.5)  # quasi-random dice: each first roll once in 36 trials
    assert data["probabilities"]["win"]["p"] == pytest.approx(27 / 36)
    assert len(data["trial_equities"]) == 36 and data["variance_reduction"] is False
    assert main(["rollout", ONE_ROLL, "--trials", "4", "--seed", "3", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "equity for X: +0.5000 ± 0.0000" in out  # the bear-off database: every reduced trial exact
    assert "gammon" in out and "backgammon" in out and "4 trials" in out and "seed 3" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["zzz"], "cannot read backgammon position 'zzz'"),
        ([ONE_ROLL, "--cubeful", "--truncate", "3"], "truncation is not supported with the cube"),
        ([ONE_ROLL, "--cubeful", "--game", "backgammon,match=7"], "--cubeful is for money play"),
        ([ONE_ROLL, "--cubeful", "--game", "tictactoe"], "tictactoe has no cube"),
        ([ONE_ROLL, "--cubeful", "--agent", "random"], "gives no values"),
        (["--db", "x.sqlite"], "--db needs --game-id N"),
        ([ONE_ROLL, "--game-id", "3"], "--game-id and --ply-index go with --db DB"),
        ([], "give a POSITION or --db DB"),
        ([ONE_ROLL, "--agent", "random", "--ply", "1"], "--ply sets the agent's ply option"),
        ([ONE_ROLL, "--agent", "random"], "gives no values"),
        ([ONE_ROLL, "--game", "backgammon,cube=money"], "rollouts are cubeless unless --cubeful"),
    ],
)
def test_bad_input_is_one_line_naming_what_is_accepted(argv, message, capsys):
    assert main(["rollout", *argv, "--no-progress", "--trials", "2"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_cubeful_money_rollouts_by_table_and_json(capsys):
    # X to roll, 27 of 36 rolls win, O certain next: no double +0.5, double/take +1.0 = double/pass (O takes at a tie)
    assert main(["rollout", ONE_ROLL, "--cubeful", "--trials", "36", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "cubeful rollout of AQAAgAAAAAAAAA: 36 trials" in out and "cube 1 centred" in out
    assert "no double       +0.5000 ± 0.0000" in out and "double, take    +1.0000 ± 0.0000" in out
    assert "double, pass    +1.0000" in out and "proper cube action: double, take" in out
    assert main(["rollout", ONE_ROLL, "--cubeful", "--trials", "36", "--no-vr", "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["cubeful"] is True and data["played_as"] == "double, take" and data["equity"] == pytest.approx(1.0)
    decision = data["cube_decision"]
    assert decision["no_double"]["equity"] == pytest.approx(0.5) and decision["action"] == "double, take"
    assert len(decision["no_double_trials"]) == 36 and data["variance_reduction"] is False


def test_cubeful_from_a_match_id_with_the_cube_owned(capsys):
    cube = games.make("backgammon", cube="money")
    owned = cube.from_points({6: 1}, {1: 1}, cube_value=2, cube_owner=1)  # O's cube: X may not double
    assert main(["rollout", owned.gnubg_id(), "--cubeful", "--trials", "36", "--json", "--no-progress"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["cube"] == 2 and data["played_as"] == "" and "cube_decision" not in data
    assert data["equity"] == pytest.approx(0.5)  # per unit of the cube: 27 wins, 9 losses


def test_trials_must_be_positive(capsys):
    with pytest.raises(SystemExit) as e:
        main(["rollout", ONE_ROLL, "--trials", "0"])
    assert e.value.code == 2 and "must be >= 1" in capsys.readouterr().err


def test_the_ply_option():
    assert agent_spec("td:builtin", None) == "td:builtin,ply=0"
    assert agent_spec("td:builtin,ply=1", None) == "td:builtin,ply=1"
    assert agent_spec("td:builtin,ply=1", 2) == "td:builtin,ply=2"
    assert agent_spec("random", None) == "random"


def test_a_stored_games_position(tmp_path, capsys):
    game = games.make("tictactoe")
    db = tmp_path / "arena.sqlite"
    with Store(db) as store:
        store.record(play_game(game, [make_agent("random", game, seed=1), make_agent("random", game, seed=2)], seed=5))
    with Store(db, readonly=True) as store:
        (stored,) = store.games()
    argv = ["rollout", "--db", str(db), "--game-id", str(stored.id), "--no-progress", "--agent", "minimax"]
    assert main([*argv, "--ply-index", "2", "--trials", "3", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["position"].endswith("after 2 plays") and data["equity_se"] == 0.0  # perfect play: one value
    assert main([*argv, "--ply-index", "99"]) == 2
    assert "--ply-index must be 0.." in capsys.readouterr().err


def test_a_stored_cubeless_games_position_rolled_out_cubeful(tmp_path, capsys):
    game = games.make("backgammon")
    db = tmp_path / "arena.sqlite"
    with Store(db) as store:
        store.record(play_game(game, [make_agent("random", game, seed=1), make_agent("random", game, seed=2)], seed=5))
    with Store(db, readonly=True) as store:
        (stored,) = store.games()
    argv = ["rollout", "--db", str(db), "--game-id", str(stored.id), "--no-progress", "--agent", "random", "--no-vr"]
    assert main([*argv, "--ply-index", "4", "--trials", "2", "--cubeful", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["cubeful"] is True and data["position"].endswith("after 4 plays") and data["trials"] == 2
    assert data["played_as"] == "no double"  # the random agent's simple cube policy
