"""`selfplay bench error-rate`: each agent's loss per play and per cube decision over its own stored games."""

from __future__ import annotations

import json

import pytest

from games.spec import GameSpec
from selfplay.agents import make_agent
from selfplay.analysis.core import analyse
from selfplay.arena.store import Store
from selfplay.bench.error_rate import game_kind, seat_of, tally_games
from selfplay.cli import main

JUDGE = "td:builtin,ply=0"


@pytest.fixture(scope="module")
def money_db(tmp_path_factory) -> str:
    """Two money games with the cube (a colour-swapped pair) of pubeval against td at 0-ply."""
    db = str(tmp_path_factory.mktemp("errors") / "money.sqlite")
    argv = ["arena", "--game", "backgammon,cube=money", "--agents", "pubeval", JUDGE, "--games", "2", "--seed", "3"]
    assert main([*argv, "--db", db, "--no-progress"]) == 0
    return db


def test_an_agent_judged_by_itself_makes_no_errors_and_the_other_side_is_counted(money_db):
    td, pubeval = tally_games(money_db, [JUDGE, "pubeval"], JUDGE, games_per=10)
    assert (td.kind, td.games, pubeval.games) == ("money", 2, 2)
    assert td.plays and all(loss == 0.0 for loss, _ in td.plays)  # its plays and cube actions are its own maxima
    assert td.cubes and all(loss == 0.0 for loss, _ in td.cubes)
    assert td.row()["play_rate"] == 0.0 and td.row()["cube_errors"] == 0
    assert pubeval.row()["play_rate"] > 0.0  # pubeval's plays differ from td's somewhere
    # The tally is exactly the analysis' unforced decisions of the agent's seat, plays and cube actions apart.
    with Store(money_db, readonly=True) as store:
        games = store.games()
    expected_plays, expected_cubes = 0, 0
    for g in games:
        game = GameSpec.parse(g.game).make()
        moves = analyse(game, game.initial_state(), g.actions, make_agent(JUDGE, game)).moves
        seat = seat_of(g, "pubeval")
        mine = [m for m in moves if m.player == seat and not m.forced]
        expected_plays += sum(not m.cube_action for m in mine)
        expected_cubes += sum(m.cube_action for m in mine)
    assert (len(pubeval.plays), len(pubeval.cubes)) == (expected_plays, expected_cubes)
    one = tally_games(money_db, ["pubeval"], JUDGE, games_per=1)[0]
    assert one.games == 1 and len(one.plays) < len(pubeval.plays)


def test_game_kinds_and_stored_names():
    assert game_kind(GameSpec.parse("backgammon").make()) == "cubeless"
    assert game_kind(GameSpec.parse("backgammon,cube=money").make()) == "money"
    assert game_kind(GameSpec.parse("backgammon,match=5").make()) == "match"


def test_the_command_prints_the_table_and_json(money_db, capsys):
    argv = ["bench", "error-rate", "--db", money_db, "--agents", "pubeval", "--judge", JUDGE, "--no-progress"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "| `pubeval` | 2 | money |" in out
    assert main([*argv, "--json"]) == 0
    row = json.loads(capsys.readouterr().out.splitlines()[0])
    assert row["agent"] == "pubeval" and row["games"] == 2 and row["play_rate"] > 0


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--db", "missing.sqlite", "--agents", "pubeval"], "no such file"),
        (["--agents", "gnubg:ply=0"], "has no backgammon game of gnubg:ply=0"),
        (["--agents", "pubeval", "--games", "0"], "--games must be >= 1"),
    ],
)
def test_bad_input_is_one_line(money_db, capsys, extra, message):
    argv = ["bench", "error-rate", "--judge", JUDGE, "--no-progress"]
    if "--db" not in extra:
        argv += ["--db", money_db]
    assert main([*argv, *extra]) != 0
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
