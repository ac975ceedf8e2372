"""Issue 43, items 3, 16 and 18 (part): unconnected ratings, output at exit, an all-draws pairing."""

import os
import signal
import subprocess
import sys
import time

import pytest

from selfplay.arena import ratings
from selfplay.arena.match import GameRecord
from selfplay.arena.stats import HeadToHead
from selfplay.arena.store import Store
from selfplay.cli import main
from tests.arena_db import stored_games

PAYOFFS = {"1-0": (1.0, -1.0), "0-1": (-1.0, 1.0), "1/2-1/2": (0.0, 0.0)}


def record(a: str, b: str, result: str, seed: int) -> GameRecord:
    """A hand-made tic-tac-toe game of `a` (first) against `b`."""
    return GameRecord(game="tictactoe", agents=(a, b), seed=seed, opening=[], moves=[], actions=[], players=[],
                      move_seconds=[], payoffs=PAYOFFS[result], result=result, started="2026-01-01T00:00:00Z",
                      finished="2026-01-01T00:00:01Z")  # fmt: skip


def two_arenas(path) -> None:
    """Two arenas in one file that share no agent: minimax vs mcts:sims=10, random vs alphabeta:depth=1."""
    seed = 0
    with Store(path) as store:
        for i in range(10):
            for a, b, result in (("minimax", "mcts:sims=10", "1-0" if i % 3 else "1/2-1/2"),
                                 ("mcts:sims=10", "minimax", "0-1"),
                                 ("random", "alphabeta:depth=1", "0-1" if i % 4 else "1-0"),
                                 ("alphabeta:depth=1", "random", "1-0")):  # fmt: skip
                store.record(record(a, b, result, seed), run="hand", pairing=0, game_index=seed)
                seed += 1


def test_issue43_3_agents_never_connected_by_games_are_rated_in_separate_groups(tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    two_arenas(db)
    with Store(db, readonly=True) as store:
        table = ratings.fit(store, "tictactoe", anchor="minimax")
    assert table.groups == 2 and table.anchors == ["minimax", "random"]
    assert {r.agent: r.group for r in table.ratings} == {
        "minimax": 0, "mcts:sims=10": 0, "random": 1, "alphabeta:depth=1": 1
    }  # fmt: skip
    for anchor in table.anchors:  # each group's anchor is its zero, not a number floating on the prior
        assert table.rating(anchor).elo == 0 and table.rating(anchor).ci95 == 0
    assert table.rating("alphabeta:depth=1").ci95 < 1000  # no ±4158 from the prior alone
    assert table.los("minimax", "mcts:sims=10") > 0.5
    with pytest.raises(ValueError, match="never connected by games"):
        table.los("minimax", "random")

    assert main(["ratings", "--db", str(db), "--anchor", "minimax"]) == 0
    out = capsys.readouterr().out
    warning = [line for line in out.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and "2 groups never connected by games" in warning[0]
    first, second = out.split("group 2 of 2:")
    assert "group 1 of 2:" in first and "anchor: minimax = 0 Elo" in first and "mcts:sims=10" in first
    assert "random" not in first and "alphabeta" not in first
    assert "anchor: random = 0 Elo" in second and "alphabeta:depth=1" in second and "minimax" not in second


def test_issue43_3_a_connected_arena_keeps_one_table(tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    two_arenas(db)
    with Store(db) as store:  # one game links the two arenas
        store.record(record("random", "minimax", "0-1", 999), run="link", pairing=0, game_index=0)
    assert main(["ratings", "--db", str(db)]) == 0
    out = capsys.readouterr().out
    assert "warning" not in out and "group" not in out and out.count("anchor: random = 0 Elo") == 1


def test_issue43_3_the_rating_plot_has_one_panel_per_group(tmp_path, monkeypatch):
    db = tmp_path / "a.sqlite"
    two_arenas(db)
    drawn = {}
    monkeypatch.setattr(
        ratings, "plot_panels", lambda path, panels, xlabel, title: drawn.update(panels=panels, title=title)
    )
    with Store(db, readonly=True) as store:
        ratings.plot_history(store, "tictactoe", str(tmp_path / "p.png"), anchor="random")
    (label0, curves0), (label1, curves1) = drawn["panels"]
    assert label0 == "Elo (random = 0)" and set(curves0) == {"random", "alphabeta:depth=1"}
    assert label1 == "Elo (mcts:sims=10 = 0)" and set(curves1) == {"minimax", "mcts:sims=10"}
    assert "2 groups never connected by games" in drawn["title"]
    monkeypatch.undo()
    with Store(db, readonly=True) as store:  # and the real figure is written
        ratings.plot_history(store, "tictactoe", str(tmp_path / "p.png"), anchor="random")
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_issue43_16_the_header_reaches_a_redirected_file_before_an_interrupt(tmp_path):
    """Redirected to a file, stdout was block-buffered: the SPRT header stayed in memory and a kill lost it."""
    out, db = tmp_path / "out.txt", tmp_path / "a.sqlite"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    argv = ["arena", "sprt", "mcts:sims=200", "mcts:sims=100", "--game", "tictactoe", "--max-pairs", "100000"]
    with out.open("w") as sink:
        proc = subprocess.Popen([sys.executable, "-m", "selfplay", *argv, "--db", str(db), "--no-progress"],
                                stdout=sink, stderr=subprocess.PIPE, env=env)  # fmt: skip
    try:
        deadline = time.monotonic() + 120  # a guard against a hung start, not a speed target
        while stored_games(db) == 0:  # games are being played, long after the header was printed
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        assert proc.poll() is None  # still playing (no verdict after a game or two)
        assert out.read_text().startswith("SPRT mcts:sims=200 vs mcts:sims=100 on tictactoe")
    finally:
        proc.send_signal(signal.SIGTERM)  # a kill runs no exit handler: only what was flushed is kept
        proc.communicate(timeout=60)
    assert out.read_text().startswith("SPRT mcts:sims=200 vs mcts:sims=100 on tictactoe")


def test_issue43_16_a_closed_pipe_ends_quietly_with_status_141(tmp_path):
    """`selfplay ratings | head` ended with 'error: [Errno 32] Broken pipe'."""
    db = tmp_path / "a.sqlite"
    two_arenas(db)
    for argv in (["ratings", "--db", str(db), "--pairs"], ["games"]):
        read, write = os.pipe()
        os.close(read)  # the reader has gone before the first line
        try:
            proc = subprocess.run([sys.executable, "-m", "selfplay", *argv], stdout=write, stderr=subprocess.PIPE,
                                  text=True, timeout=120)  # fmt: skip
        finally:
            os.close(write)
        assert proc.returncode == 141 and proc.stderr == "", (argv, proc.stderr)


def test_issue43_16_a_broken_pipe_to_another_process_is_still_an_error(tmp_path, monkeypatch, capsys):
    """Only a closed stdout is quiet: a pipe to a child (gnubg) that breaks stays a one-line error."""
    import selfplay.commands.ratings as command

    def broken(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(command, "run", broken)
    assert main(["ratings", "--db", str(tmp_path / "a.sqlite")]) == 2
    assert "selfplay ratings: error: [Errno 32] Broken pipe" in capsys.readouterr().err


def test_issue43_18_four_draws_give_no_zero_width_interval():
    line = HeadToHead(0, 4, 0).summary()
    assert "± 0.0" not in line and "Elo +0.0 (every game drawn: no interval)" in line
    assert "Elo +inf (every game won)" in HeadToHead(4, 0, 0).summary()
    assert "Elo +0.0 ± " in HeadToHead(1, 2, 1).summary()  # one decisive game each way: an interval again
