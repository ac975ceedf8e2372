"""Arena schedules: determinism, workers, resume, forfeits, agent identity, ratings order."""

import time

import pytest

import games
from games.agent import Agent, RandomAgent
from games.spec import GameSpec
from selfplay import agents as agents_module
from selfplay.arena.runner import AgentCache, pairings, play_task, play_tasks, run_key, schedule
from selfplay.arena.store import Store
from selfplay.cli import main

TTT = GameSpec.parse("tictactoe")


def test_pairs_share_chance_seed_and_opening_and_swap_colours():
    tasks = schedule(TTT, [("random", "minimax")], n_games=6, seed=1)
    for first, second in zip(tasks[0::2], tasks[1::2], strict=True):
        assert first.seed == second.seed and first.opening == second.opening
        assert first.specs == ("random", "minimax") and second.specs == ("minimax", "random")
    assert len({t.opening for t in tasks}) == 3  # each pair its own first move from the book
    assert tasks == schedule(TTT, [("random", "minimax")], n_games=6, seed=1)
    assert tasks != schedule(TTT, [("random", "minimax")], n_games=6, seed=2)


def test_round_robin_and_gauntlet_pairings():
    assert pairings(["a", "b", "c"]) == [("a", "b"), ("a", "c"), ("b", "c")]
    assert pairings(["a", "b", "c"], gauntlet="c") == [("c", "a"), ("c", "b")]
    with pytest.raises(ValueError, match="at least two"):
        pairings(["a"])


def test_workers_play_exactly_the_same_games():
    tasks = schedule(TTT, [("random", "minimax"), ("random", "mcts:sims=20")], n_games=6, seed=4)
    serial = {(t.pairing, t.game_index): r.moves for t, r in play_tasks(tasks, workers=1)}
    parallel = {(t.pairing, t.game_index): r.moves for t, r in play_tasks(tasks, workers=2)}
    assert serial == parallel


def test_resume_plays_only_the_missing_games(tmp_path, capsys):
    db = str(tmp_path / "a.sqlite")
    argv = [
        "arena",
        "--game",
        "tictactoe",
        "--agents",
        "random",
        "minimax",
        "--games",
        "8",
        "--db",
        db,
        "--no-progress",
    ]
    pairs = pairings(["random", "minimax"])  # canonical and sorted: [("minimax", "random")]
    tasks = schedule(TTT, pairs, n_games=8, seed=0)
    # a killed run: only the first 3 games reached the database
    key = run_key("run", "tictactoe", pairs, 0, "auto", None)
    with Store(db) as store:
        for t, r in play_tasks(tasks[:3]):
            store.record(r, run=key, pairing=t.pairing, game_index=t.game_index)
    assert main(argv) == 2  # refuses to double-count without --resume
    assert "--resume" in capsys.readouterr().err
    assert main([*argv, "--resume"]) == 0
    with Store(db) as store:
        stored = store.games(run=key)
    assert sorted(g.game_index for g in stored) == list(range(8))
    full = {t.game_index: r.moves for t, r in play_tasks(tasks)}
    assert {g.game_index: g.moves for g in stored} == full


class Misbehaving(Agent):
    @classmethod
    def from_spec(cls, game, seed, arg, options):
        return cls()


class Crasher(Misbehaving):
    def act(self, state):
        raise RuntimeError("out of cheese")


class Illegal(Misbehaving):
    def act(self, state):
        return 99


class Slow(Misbehaving):
    def act(self, state):
        time.sleep(0.05)
        return state.legal_actions()[0]


@pytest.fixture
def misbehaving_kinds(monkeypatch):
    kinds = dict(agents_module.AGENT_KINDS)
    kinds.update(crasher=Crasher, illegal=Illegal, slow=Slow)
    monkeypatch.setattr(agents_module, "AGENT_KINDS", kinds)


@pytest.mark.parametrize(
    "spec, reason", [("crasher", "crashed: RuntimeError: out of cheese"), ("illegal", "illegal move"), ("slow", "took")]
)
def test_misbehaving_agents_lose_with_the_reason(misbehaving_kinds, spec, reason):
    (task,) = schedule(TTT, [(spec, "random")], n_games=1, seed=0, openings="none", move_time_limit=0.01)
    record = play_task(task, AgentCache())
    assert record.payoffs == (-1.0, 1.0) and record.result == "0-1"
    assert reason in record.extra["forfeit"] and spec in record.extra["forfeit"]


def test_identity_includes_a_hash_of_the_checkpoint_file(tmp_path, monkeypatch):
    kinds = dict(agents_module.AGENT_KINDS)

    class FileAgent(RandomAgent):
        @classmethod
        def from_spec(cls, game, seed, arg, options):
            return cls(seed)

    kinds["file"] = FileAgent
    monkeypatch.setattr(agents_module, "AGENT_KINDS", kinds)
    game = games.make("tictactoe")
    ckpt = tmp_path / "best.pt"
    ckpt.write_bytes(b"weights v1")
    first = agents_module.make_agent(f"file:{ckpt}", game).identity
    ckpt.write_bytes(b"weights v2")
    second = agents_module.make_agent(f"file:{ckpt}", game).identity
    assert first.startswith(f"file:{ckpt}#") and first != second
    assert agents_module.make_agent("random", game).identity == "random"


def test_arena_ratings_are_ordered(tmp_path, capsys):
    db = str(tmp_path / "a.sqlite")
    argv = ["arena", "--game", "tictactoe", "--agents", "random", "minimax", "mcts:sims=100", "--games", "12"]
    assert main([*argv, "--db", db, "--no-progress"]) == 0
    table = capsys.readouterr().out.split("\n\n")[1].splitlines()
    order = [line.split()[0] for line in table[1:4]]
    assert order[-1] == "random" and set(order[:2]) == {"minimax", "mcts:sims=100"}
    assert main(["ratings", "--db", db, "--game", "tictactoe", "--plot", str(tmp_path / "elo.png")]) == 0
    assert (tmp_path / "elo.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["ratings", "--db", db, "--game", "tictactoe", "--only", "m*"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()[2:-1]]
    assert sorted(listed) == ["mcts:sims=100", "minimax"]  # random is fitted (the anchor) but not listed
    assert main(["ratings", "--db", db, "--game", "tictactoe", "--only", "gnubg*"]) == 2
    assert "no agent of tictactoe matches --only gnubg*" in capsys.readouterr().err


def test_ratings_pairs_print_each_head_to_head_with_points_per_game(tmp_path, capsys):
    db = str(tmp_path / "a.sqlite")
    argv = ["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "10", "--db", db]
    assert main([*argv, "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["ratings", "--db", db, "--pairs"]) == 0
    line = capsys.readouterr().out.splitlines()[-1]
    # minimax never loses a game of tic-tac-toe; a win scores 1 point, a draw 0
    head, rest = line.split(": 10 games  +")
    wins, draws, losses = (int(x.strip("=-")) for x in rest.split()[:3])
    assert head == "minimax vs random" and losses == 0 and wins + draws == 10
    assert f"wins {10 * wins:.1f}%" in rest and f"ppg +{wins / 10:.3f} ± " in rest


def test_sprt_command_reaches_a_verdict(tmp_path, capsys):
    db = str(tmp_path / "a.sqlite")
    argv = ["arena", "sprt", "minimax", "random", "--game", "tictactoe", "--elo0", "0", "--elo1", "200"]
    assert main([*argv, "--db", db, "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "LLR bounds (-2.94, 2.94)" in out and "verdict: H1 accepted" in out


def test_bad_arena_input_is_one_line(tmp_path, capsys):
    bad = tmp_path / "x.sqlite"
    bad.write_text("not a database" * 100)
    assert main(["ratings", "--db", str(bad)]) == 2
    assert main(["ratings", "--db", str(tmp_path / "missing.sqlite")]) == 2
    assert main(["arena", "--game", "tictactoe", "--agents", "random", "random", "--db", str(tmp_path / "b")]) == 2
    assert main(["arena", "--game", "tictactoe", "--agents", "a", "random", "--openings", "zz"]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 4 and all(line.startswith("selfplay ") and "error:" in line for line in errors)


def test_an_agent_naming_its_own_checkpoint_gets_its_hash(tmp_path, monkeypatch):
    ckpt = tmp_path / "shipped.pt"
    ckpt.write_bytes(b"net")

    class Shipped(RandomAgent):
        @classmethod
        def from_spec(cls, game, seed, arg, options):
            agent = cls(seed)
            agent.checkpoint_path = ckpt  # like td:builtin, which names no path in its spec
            return agent

    kinds = dict(agents_module.AGENT_KINDS)
    kinds["shipped"] = Shipped
    monkeypatch.setattr(agents_module, "AGENT_KINDS", kinds)
    identity = agents_module.make_agent("shipped:builtin", games.make("tictactoe")).identity
    assert identity.startswith("shipped:builtin#") and len(identity.split("#")[1]) == 8


def test_asking_for_more_games_extends_the_schedule_without_duplicates(tmp_path, capsys):
    """Issue 16.1: --games 6 then --games 10 --resume plays only games 6..9 of the same schedule."""
    db = str(tmp_path / "a.sqlite")
    argv = ["arena", "--game", "tictactoe", "--agents", "random", "mcts:sims=10", "--seed", "7", "--db", db,
            "--no-progress"]  # fmt: skip
    assert main([*argv, "--games", "6"]) == 0
    with Store(db) as store:
        first = {g.game_index: g.moves for g in store.games()}
    assert main([*argv, "--games", "10"]) == 2  # without --resume: refused, nothing played
    assert "--resume" in capsys.readouterr().err
    assert main([*argv, "--games", "10", "--resume"]) == 0
    with Store(db) as store:
        stored = store.games()
    assert sorted(g.game_index for g in stored) == list(range(10))  # 10 games, not 6 + 10
    assert {g.game_index: g.moves for g in stored if g.game_index < 6} == first
    assert main(["ratings", "--db", db, "--game", "tictactoe"]) == 0
    assert " 10 " in capsys.readouterr().out.splitlines()[-3]  # each agent: 10 games


def test_the_store_refuses_a_second_copy_of_a_scheduled_game(tmp_path):
    """Issue 16.1: (schedule, pairing, game index) is a unique key in the schema, not only in code."""
    import sqlite3

    db = tmp_path / "a.sqlite"
    (task,) = schedule(TTT, [("random", "minimax")], n_games=1, seed=0)
    ((_, record),) = list(play_tasks([task]))
    with Store(db) as store:
        store.record(record, run="k", pairing=0, game_index=0)
        store.record(record, run="k", pairing=0, game_index=0)  # the code path ignores the duplicate
    with Store(db) as store:
        assert len(store.games()) == 1
    con = sqlite3.connect(db)
    row = con.execute("SELECT * FROM games").fetchone()
    with pytest.raises(sqlite3.IntegrityError):
        con.execute(f"INSERT INTO games VALUES (NULL, {', '.join('?' * (len(row) - 1))})", row[1:])


def test_crash_forfeits_are_stored_as_crashes_and_ratings_can_exclude_them(misbehaving_kinds, tmp_path, capsys):
    """Issue 16.2: an agent raising (a bug in code) is told apart from an illegal move or a timeout."""
    db = tmp_path / "a.sqlite"
    for spec in ("crasher", "illegal"):
        (task,) = schedule(TTT, [(spec, "random")], n_games=1, seed=0, openings="none")
        with Store(db) as store:
            store.record(play_task(task, AgentCache()), run=spec, pairing=0, game_index=0)
    with Store(db) as store:
        kinds = {g.agents[0]: g.forfeit_kind for g in store.games()}
    assert kinds == {"crasher": "crash", "illegal": "illegal"}
    assert main(["ratings", "--db", str(db), "--game", "tictactoe", "--exclude-crashes"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines()[2:-1]]
    assert sorted(listed) == ["illegal", "random"]  # the crash is left out, the illegal move counts


def test_minimax_on_a_game_it_cannot_solve_is_refused_before_any_game(tmp_path, capsys):
    """Issue 16.2: no crash-forfeits stored; one line, exit 2."""
    db = tmp_path / "a.sqlite"
    for game in ("checkers", "backgammon"):
        assert main(["arena", "--game", game, "--agents", "random", "minimax", "--games", "2", "--db", str(db)]) == 2
        err = capsys.readouterr().err.strip()
        assert err == f"selfplay arena: error: agent 'minimax' cannot solve {game} (too many positions); " \
            "use alphabeta:depth=N or mcts instead"  # fmt: skip
    assert not db.exists() or Store(db).games() == []


def test_an_unknown_anchor_is_named_with_the_agents(tmp_path, capsys):
    """Issue 16.3: --anchor nobody does not fall back silently."""
    db = str(tmp_path / "a.sqlite")
    assert main(["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "2", "--db", db,
                 "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["ratings", "--db", db, "--anchor", "nobody"]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        err
        == f"selfplay ratings: error: --anchor 'nobody' is not an agent of tictactoe in {db}; agents: minimax, random"
    )


def test_ratings_read_a_read_only_database(tmp_path, capsys):
    """Issue 16.17: reading ratings opens the file read-only and leaves it byte-identical."""
    import hashlib
    import os
    import stat

    db = tmp_path / "a.sqlite"
    assert main(["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "2", "--db", str(db),
                 "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    before = hashlib.sha256(db.read_bytes()).hexdigest()
    os.chmod(db, stat.S_IRUSR | stat.S_IRGRP)
    os.chmod(tmp_path, stat.S_IRUSR | stat.S_IXUSR)  # not even a -wal or -shm file can be made
    try:
        status = main(["ratings", "--db", str(db)])
    finally:
        os.chmod(tmp_path, stat.S_IRWXU)
        os.chmod(db, stat.S_IRUSR | stat.S_IWUSR)
    assert status == 0, capsys.readouterr().err
    assert "minimax" in capsys.readouterr().out
    assert hashlib.sha256(db.read_bytes()).hexdigest() == before


@pytest.mark.parametrize("where", ["dir", "missing"])
def test_ratings_plot_refuses_a_folder_or_a_missing_folder(tmp_path, capsys, where):
    """Issue 16.13: one line, nothing created, no temp file left."""
    db = str(tmp_path / "a.sqlite")
    assert main(["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "2", "--db", db,
                 "--no-progress"]) == 0  # fmt: skip
    capsys.readouterr()
    target = tmp_path / "plots" if where == "dir" else tmp_path / "nonexistent" / "x.png"
    if where == "dir":
        target.mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main(["ratings", "--db", db, "--game", "tictactoe", "--plot", str(target)]) == 2
    assert "--plot" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
