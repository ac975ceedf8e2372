"""The arena's SQLite store: round trips, WAL, commits, concurrent writers, bad files."""

import multiprocessing
import sqlite3

import pytest

import games
from selfplay.agents import MinimaxAgent, RandomAgent
from selfplay.arena.match import play_game, play_match
from selfplay.arena.store import SCHEMA_VERSION, Store, StoreError

GAME = games.make("tictactoe")


def test_a_game_round_trips_with_every_field(tmp_path):
    record = play_game(GAME, (MinimaxAgent(0), RandomAgent(1)), seed=7, opening=[4])
    record.extra["pair"] = 3
    with Store(tmp_path / "a.sqlite") as store:
        store.record(record, run="r1", pairing=2, game_index=6)
    with Store(tmp_path / "a.sqlite") as store:
        (g,) = store.games()
    assert (g.game, g.run, g.pairing, g.game_index, g.pair, g.seed) == ("tictactoe", "r1", 2, 6, 3, 7)
    assert g.agents == record.agents and g.moves == record.moves and g.actions == record.actions
    assert g.opening == ["b2"] and g.players == record.players and g.payoffs == record.payoffs
    assert g.result == record.result and g.started == record.started and g.finished == record.finished
    assert g.move_seconds == pytest.approx(record.move_seconds, abs=1e-6)


def test_store_is_wal_and_versioned(tmp_path):
    Store(tmp_path / "a.sqlite").close()
    conn = sqlite3.connect(tmp_path / "a.sqlite")
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert dict(conn.execute("SELECT key, value FROM meta"))["schema_version"] == str(SCHEMA_VERSION)


def test_records_are_committed_within_the_interval(tmp_path):
    path = tmp_path / "a.sqlite"
    buffered = Store(path, commit_interval=3600)
    eager = Store(path, commit_interval=0)
    buffered.record(play_game(GAME, (RandomAgent(0), RandomAgent(1)), seed=1))
    eager.record(play_game(GAME, (RandomAgent(0), RandomAgent(1)), seed=2))  # another game: one game is kept once
    reader = sqlite3.connect(path)
    assert reader.execute("SELECT COUNT(*) FROM games").fetchone()[0] == 1  # only the eager one so far
    buffered.flush()
    assert reader.execute("SELECT COUNT(*) FROM games").fetchone()[0] == 2
    buffered.close()
    eager.close()


def test_queries_by_game_agent_and_run(tmp_path):
    with Store(tmp_path / "a.sqlite") as store:
        play_match(GAME, MinimaxAgent(0), RandomAgent(1), 4, seed=0, store=store)
        assert store.agents("tictactoe") == ["MinimaxAgent", "RandomAgent"]
        assert len(store.games(agent="MinimaxAgent")) == 4 and store.games(game="checkers") == []
        assert store.game_names() == ["tictactoe"]


def _writer(path, seed):
    with Store(path, commit_interval=0.05) as store:
        play_match(GAME, RandomAgent(seed), RandomAgent(seed + 1), 150, seed=seed, store=store)


def test_two_processes_write_one_database_at_once(tmp_path):
    path = str(tmp_path / "a.sqlite")
    Store(path).close()
    ctx = multiprocessing.get_context("spawn")
    procs = [ctx.Process(target=_writer, args=(path, s)) for s in (1, 2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0]
    with Store(path) as store:
        assert len(store.games()) == 300


def test_a_file_that_is_not_a_database_is_a_clear_error(tmp_path):
    bad = tmp_path / "notes.sqlite"
    bad.write_text("these are my notes, not a database\n" * 100)
    with pytest.raises(StoreError, match="is not a readable arena database"):
        Store(bad)
    assert bad.read_text().startswith("these are my notes")  # untouched


def test_another_applications_database_is_refused(tmp_path):
    path = tmp_path / "other.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE customers (name TEXT)")
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="not a selfplay arena database"):
        Store(path)


def test_a_newer_schema_is_refused(tmp_path):
    path = tmp_path / "a.sqlite"
    Store(path).close()
    conn = sqlite3.connect(path)
    conn.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="schema version 99"):
        Store(path)


def _v2_database(path):
    """A database as schema v2 left it: the v1 and v2 migrations and one cubeless game row."""
    from selfplay.arena.store import APPLICATION, MIGRATIONS

    conn = sqlite3.connect(path)
    for v in (1, 2):
        for sql in MIGRATIONS[v]:
            conn.execute(sql)
    conn.execute("INSERT INTO meta VALUES ('application', ?)", (APPLICATION,))
    conn.execute("INSERT INTO meta VALUES ('schema_version', '2')")
    conn.execute(
        "INSERT INTO games (game, run, pairing, game_index, pair, agent0, agent1, seed, opening, moves, actions,"
        " players, move_seconds, payoff0, payoff1, result, forfeit, forfeit_kind, started, finished) VALUES"
        " ('backgammon', 'r', 0, 0, 0, 'pubeval', 'random', 5, '[]', '[\"3-1\"]', '[2]', '[-1]', '[]', 2.0, -2.0,"
        " '1-0', NULL, NULL, '2026-12-01T00:00:00', '2026-12-01T00:01:00')"
    )
    conn.commit()
    conn.close()


def test_a_v2_database_is_migrated_to_v3_without_losing_a_game(tmp_path):
    path = tmp_path / "old.sqlite"
    _v2_database(path)
    with Store(path, readonly=True) as store:  # read-only: read as it is, the new columns as NULL
        (old,) = store.games()
        assert store.version == 2 and old.game_options is None and old.cube_value is None
    with Store(path) as store:  # opened for writing: migrated in place
        assert store.version == SCHEMA_VERSION >= 3
        (g,) = store.games(game="backgammon")
        assert (g.agents, g.payoffs, g.actions, g.seed, g.result) == (("pubeval", "random"), (2.0, -2.0), [2], 5, "1-0")
        assert g.game_options is None and g.final_score is None  # a v2 row was played with the default options
    conn = sqlite3.connect(path)
    assert dict(conn.execute("SELECT key, value FROM meta"))["schema_version"] == str(SCHEMA_VERSION)


def test_an_older_reader_is_refused_by_a_v3_file_with_one_line(tmp_path):
    # what a v2 selfplay sees: its SCHEMA_VERSION is 2, the file says 3
    path = tmp_path / "a.sqlite"
    Store(path).close()
    import selfplay.arena.store as store_module

    saved = store_module.SCHEMA_VERSION
    store_module.SCHEMA_VERSION = 2
    try:
        with pytest.raises(StoreError, match=f"has schema version {saved}; this selfplay reads up to 2"):
            Store(path)
    finally:
        store_module.SCHEMA_VERSION = saved


def test_a_cube_game_keeps_its_spec_options_final_cube_and_score(tmp_path):
    from games.spec import make_game

    money = make_game("backgammon,cube=money,beavers=false")
    cubeless = games.make("backgammon")
    with Store(tmp_path / "a.sqlite") as store:
        for g, seed in ((money, 1), (cubeless, 2)):
            store.record(play_game(g, (RandomAgent(1), RandomAgent(2)), seed=seed))
    with Store(tmp_path / "a.sqlite") as store:
        assert store.game_names() == ["backgammon", "backgammon,cube=money,jacoby=true,beavers=false"]
        (m,) = store.games(game="backgammon,cube=money,jacoby=true,beavers=false")
        (c,) = store.games(game="backgammon")
    assert m.game_options == {"scoring": "gammons", "cube": "money", "jacoby": True, "beavers": False}
    assert m.cube_value == 1  # random agents never double (the simple cube policy)
    # a money game's score is gnubg's running session score: the points the winner took, here 1 (Jacoby: no
    # gammons with the cube not turned)
    winner = 0 if m.payoffs[0] > 0 else 1
    assert m.final_score[winner] == abs(m.payoffs[0]) == 1.0 and m.final_score[1 - winner] == 0
    assert c.game_options == {"scoring": "gammons"}


def test_page_counts_filters_and_pages_in_sql(tmp_path):
    """`Store.page`: one COUNT(*) and one LIMIT/OFFSET query per page, with the same filters for both."""
    path = tmp_path / "a.sqlite"
    with Store(path) as store:
        for seed in range(6):
            agents = (MinimaxAgent(0), RandomAgent(seed)) if seed % 2 else (RandomAgent(seed), MinimaxAgent(0))
            store.record(play_game(GAME, agents, seed=seed))
    with Store(path, readonly=True) as store:
        every = store.games()
        total, first = store.page(limit=4)
        assert total == 6 and [g.id for g in first] == [g.id for g in every[:4]]
        total, rest = store.page(offset=4, limit=4)
        assert total == 6 and [g.id for g in rest] == [g.id for g in every[4:]]
        minimax = every[0].agents[1]
        wins = [g for g in every if g.score(g.agents.index(minimax)) == 1]
        assert store.page(agent=minimax, result="win")[0] == len(wins)
        assert store.page(result="1-0")[0] == sum(g.result == "1-0" for g in every)
        short = [g for g in every if len(g.actions) <= 7]
        assert store.page(max_plies=7)[0] == len(short)
        assert store.page(min_plies=8)[0] == len(every) - len(short)
        assert store.page(game="checkers") == (0, [])
        with pytest.raises(ValueError, match="give 1-0, 0-1 or 1/2-1/2"):
            store.page(result="won")


def test_results_are_the_games_without_their_move_lists(tmp_path):
    with Store(tmp_path / "a.sqlite") as store:
        for seed in range(4):
            store.record(play_game(GAME, (MinimaxAgent(0), RandomAgent(seed)), seed=seed))
        full, light = store.games(game="tictactoe"), store.results("tictactoe")
    assert [g.id for g in light] == [g.id for g in full]
    for a, b in zip(full, light, strict=True):
        assert (b.agents, b.payoffs, b.result, b.pair, b.run, b.seed) == (
            a.agents,
            a.payoffs,
            a.result,
            a.pair,
            a.run,
            a.seed,
        )
        assert a.actions and b.actions == [] and b.moves == [] and b.players == [] and b.move_seconds == []


def test_pages_use_the_index_of_a_games_stored_games_in_id_order(tmp_path):
    with Store(tmp_path / "a.sqlite") as store:
        plan = store.conn.execute(
            "EXPLAIN QUERY PLAN SELECT id FROM games WHERE duplicate_of IS NULL AND game = ? ORDER BY id LIMIT 5",
            ("tictactoe",),
        ).fetchall()
    assert any("games_by_game_id" in row[-1] for row in plan) and not any("TEMP B-TREE" in row[-1] for row in plan)
