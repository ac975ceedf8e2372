"""Issue 43 items 1 and 2: an agent is its canonical spec, and a game is stored (and rated) once."""

import json
import re
import sqlite3

import pytest

import games
from games.spec import GameSpec
from selfplay.agents import AgentSpec, AgentSpecError, canonical_identity, canonical_spec, make_agent
from selfplay.arena.evaluate import play_scheduled
from selfplay.arena.match import play_game
from selfplay.arena.runner import check_specs, pairings, play_tasks, schedule
from selfplay.arena.store import APPLICATION, MIGRATIONS, SCHEMA_VERSION, Store
from selfplay.cli import main

TTT = GameSpec.parse("tictactoe")
SPELLINGS = ("mcts:sims=10,c=1.0", "mcts:c=1.0,sims=10", "mcts:sims=010,c=1.00", " mcts:c=1,sims=10 ")


def _v3_database(path, rows):
    """A database as schema v3 left it, holding `rows`: (run, pairing, game_index, agent0, agent1, seed, game)."""
    conn = sqlite3.connect(path)
    for v in (1, 2, 3):
        for sql in MIGRATIONS[v]:
            conn.execute(sql)
    conn.execute("INSERT INTO meta VALUES ('application', ?)", (APPLICATION,))
    conn.execute("INSERT INTO meta VALUES ('schema_version', '3')")
    for run, pairing, index, a0, a1, seed, g in rows:
        conn.execute(
            "INSERT INTO games (game, run, pairing, game_index, pair, agent0, agent1, seed, opening, moves, actions,"
            " players, move_seconds, payoff0, payoff1, result, forfeit, forfeit_kind, started, finished) VALUES"
            " ('tictactoe', ?, ?, ?, 0, ?, ?, ?, ?, ?, ?, ?, '[]', ?, ?, ?, NULL, NULL, ?, ?)",
            (run, pairing, index, a0, a1, seed, json.dumps(g.opening), json.dumps(g.moves), json.dumps(g.actions),
             json.dumps(g.players), g.payoffs[0], g.payoffs[1], g.result, g.started, g.finished),
        )  # fmt: skip
    conn.commit()
    conn.close()


def test_agent_identity_is_the_canonical_spec_not_the_raw_string(tmp_path, capsys):
    """Issue 43.1: one canonical spec per agent (sorted, normalised, defaults left out); a repeated key is an error;
    what plays is the same; the arena refuses two spellings of one agent; old databases are renamed."""
    game = games.make("tictactoe")
    assert {str(canonical_spec(s)) for s in SPELLINGS} == {"mcts:c=1.0,sims=10"}
    assert str(canonical_spec("mcts:sims=400,c=1.4")) == "mcts"  # the declared defaults are left out
    assert str(canonical_spec("alphabeta:depth=04")) == "alphabeta:depth=4"
    made = [make_agent(s, game, seed=3) for s in SPELLINGS]
    assert {a.identity for a in made} == {"mcts:c=1.0,sims=10"}
    # what plays is unchanged: every spelling plays the very moves of the spelling as typed
    moves = {tuple(play_game(game, (a, make_agent("random", game, seed=4)), seed=1).moves) for a in made}
    assert len(moves) == 1
    with pytest.raises(AgentSpecError, match="gives option 'sims' twice"):
        AgentSpec.parse("mcts:sims=5,sims=10")
    db = str(tmp_path / "a.sqlite")
    assert main(["arena", "--game", "tictactoe", "--agents", "random", "mcts:sims=5,sims=10", "--db", db]) == 2
    err = capsys.readouterr().err
    assert "twice" in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    argv = ["arena", "--game", "tictactoe", "--agents", *SPELLINGS[:2], "--db", db, "--no-progress"]
    assert main(argv) == 2
    assert "the same agent twice" in capsys.readouterr().err
    # an old database: every spelling (and the repeated key, which played its last value) becomes one name
    old = tmp_path / "old.sqlite"
    g = play_game(game, (made[0], make_agent("random", game, seed=0)), seed=0)
    _v3_database(old, [("r1", 0, 0, SPELLINGS[0], "random", 1, g), ("r2", 0, 0, SPELLINGS[2], "random", 2, g),
                       ("r3", 0, 0, "mcts:c=1.0,sims=5,sims=10", "random", 3, g),
                       ("r4", 0, 0, "td:builtin,ply=02#0123abcd", "random", 4, g)])  # fmt: skip
    with Store(old, readonly=True) as store:  # read-only: not migrated, but read under the canonical names
        assert store.agents() == ["mcts:c=1.0,sims=10", "random", "td:builtin,ply=2#0123abcd"]
    with Store(old) as store:
        assert store.version == SCHEMA_VERSION == 5  # v5 (issue 44) added the luck cache
        assert store.agents() == ["mcts:c=1.0,sims=10", "random", "td:builtin,ply=2#0123abcd"]
        assert len(store.games()) == 4  # no game lost
    assert canonical_identity("RandomAgent") == "RandomAgent"  # a name that is no spec stays as it is


def test_the_same_games_are_not_stored_and_rated_twice(tmp_path, capsys):
    """Issue 43.2: the agents in another order are the same schedule; --resume of an unknown schedule is an error
    naming the stored ones; a game already stored (pairing, seed, colours, opening) is never stored again."""
    db = str(tmp_path / "a.sqlite")
    base = ["arena", "--game", "tictactoe", "--games", "4", "--db", db, "--no-progress"]
    assert main([*base, "--agents", "random", "minimax"]) == 0
    capsys.readouterr()
    assert main([*base, "--agents", "minimax", "random"]) == 2  # the same schedule: refused without --resume
    assert "already holds 4 games of this schedule" in capsys.readouterr().err
    assert main([*base, "--agents", "minimax", "random", "--resume"]) == 0  # nothing left to play
    assert re.search(r"^minimax +\S+ +\S+ +4 ", capsys.readouterr().out, re.M)  # rated on 4 games, not 8
    with Store(db) as store:
        assert len(store.games()) == 4
        (stored_key,) = {g.run for g in store.games()}
    assert main([*base, "--agents", "random", "minimax", "--seed", "7", "--resume"]) == 2
    err = capsys.readouterr().err
    assert "holds no games of this schedule" in err and stored_key in err and len(err.strip().splitlines()) == 1
    # whatever the schedule key, play_scheduled plays no stored game and the store keeps a game once
    tasks = schedule(TTT, pairings(["random", "minimax"]), n_games=4, seed=0)  # the games stored above
    with Store(db) as store:
        identities = check_specs(TTT, ["random", "minimax"])
        assert list(play_scheduled(store, "another key", tasks, identities=identities)) == []
        assert list(play_scheduled(store, "a third key", tasks)) == []  # (the identities made there)
        for task, record in play_tasks(tasks):
            store.record(record, run="yet another", pairing=task.pairing, game_index=task.game_index)
        assert len(store.games()) == 4
    # an old database holding one game twice (under two schedule keys): migrated, it is read and rated once
    old = tmp_path / "old.sqlite"
    game = games.make("tictactoe")
    g = play_game(game, (make_agent("minimax", game), make_agent("random", game, seed=1)), seed=5)
    _v3_database(old, [("old-1", 0, 0, "minimax", "random", 5, g), ("old-2", 0, 1, "minimax", "random", 5, g)])
    with Store(old) as store:
        (kept,) = store.games()
        assert kept.run == "old-1"
        assert main(["ratings", "--db", str(old), "--game", "tictactoe"]) == 0
    assert re.search(r"^minimax +\S+ +\S+ +1 ", capsys.readouterr().out, re.M)  # rated on 1 game, not 2
    assert sqlite3.connect(old).execute("SELECT COUNT(*) FROM games").fetchone()[0] == 2  # kept, marked a copy
