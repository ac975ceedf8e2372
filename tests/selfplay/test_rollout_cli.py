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
        ([ONE_ROLL, "--cubeful"], "--cubeful is not available yet"),
        (["--db", "x.sqlite"], "--db needs --game-id N"),
        ([ONE_ROLL, "--game-id", "3"], "--game-id and --ply-index go with --db DB"),
        ([], "give a POSITION or --db DB"),
        ([ONE_ROLL, "--agent", "random", "--ply", "1"], "--ply sets the agent's ply option"),
        ([ONE_ROLL, "--agent", "random"], "gives no values"),
        ([ONE_ROLL, "--game", "backgammon,cube=money"], "rollouts are cubeless"),
    ],
)
def test_bad_input_is_one_line_naming_what_is_accepted(argv, message, capsys):
    assert main(["rollout", *argv, "--no-progress", "--trials", "2"]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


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
