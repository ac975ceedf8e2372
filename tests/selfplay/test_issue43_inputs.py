"""Issue 43, items 8, 9, 10, 12, 13, 15 and 20 (second part): bad input is one line naming the flag, before any work."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from games.agent import AgentSpecError, Number, check_options
from games.spec import GameSpec, options_text
from selfplay.cli import main
from tests.arena_db import stored_games
from training.run import check_more_to_do


def cli(argv: list[str], capsys) -> tuple[int, str]:
    """(exit status, stderr) of `selfplay ARGV` run here; argparse's exits count as a status."""
    try:
        status = main(argv)
    except SystemExit as e:
        status = int(e.code or 0)
    return status, capsys.readouterr().err


ARENA = ["arena", "--game", "tictactoe", "--games", "2", "--no-progress"]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--agents", "random", "mcts:sims=5,c=nan"], "option c='nan' is not a finite number"),
        (["--agents", "random", "mcts:sims=5,c=inf"], "option c='inf' is not a finite number"),
        (["--agents", "random", "mcts:sims=5,c=-1"], "option c='-1' must be >= 0"),
        (["--agents", "random", "alphabeta:time=nan"], "option time='nan' is not a finite number"),
        (["--agents", "random", "minimax", "--move-time", "nan"], "argument --move-time: 'nan' is not a finite number"),
        (["--agents", "random", "minimax", "--move-time", "-1"], "argument --move-time: '-1' must be > 0"),
    ],
)
def test_item8_bad_numbers_are_refused(extra, message, tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    status, err = cli([*ARENA, "--db", str(db), *extra], capsys)
    assert status == 2 and message in err and len(err.splitlines()) == 1
    assert stored_games(db) == 0


def test_item8_one_number_check_for_options_and_flags():
    assert Number(float, low=0)("1.4") == 1.4 and Number(int, 0, 1)("1") == 1
    for bad in ("nan", "inf", "-inf", "1e999"):
        with pytest.raises(ValueError, match="finite"):
            Number(float)(bad)
    with pytest.raises(AgentSpecError, match=r"option x='nan' is not a finite number"):
        check_options("k", None, {"x": "nan"}, {"x": float})  # a plain float option is checked too
    with pytest.raises(AgentSpecError, match=r"option n='3' must be 0 or 1"):
        check_options("k", None, {"n": "3"}, {"n": Number(int, 0, 1)})


def test_item9_workers_capped_at_the_games_and_bounded_by_the_cpus(tmp_path, capsys, monkeypatch):
    db = tmp_path / "a.sqlite"
    status, err = cli([*ARENA, "--db", str(db), "--agents", "random", "minimax", "--workers", "100000"], capsys)
    assert status == 2 and "--workers 100000" in err and "CPUs" in err and len(err.splitlines()) == 1
    assert stored_games(db) == 0

    import selfplay.commands.arena as arena

    used = []
    real = arena.play_scheduled

    def spy(store, key, tasks, workers, *rest, **kw):
        used.append(workers)
        return real(store, key, tasks, 1, *rest, **kw)

    monkeypatch.setattr(arena, "play_scheduled", spy)
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    status, err = cli([*ARENA, "--db", str(db), "--agents", "random", "minimax", "--workers", "50"], capsys)
    assert status == 0 and used == [2]
    assert "--workers 50: 2 games to play" in err and "using 2 workers" in err


def test_item10_tabular_refusal_offers_no_resume_and_a_failed_run_leaves_nothing(tmp_path, capsys):
    out = tmp_path / "tab"
    base = ["train", "tabular", "--game", "tictactoe", "--games", "20", "--eval-every", "10", "--no-progress"]
    assert cli([*base, "--out", str(out)], capsys)[0] == 0
    status, err = cli([*base, "--out", str(out)], capsys)
    assert status == 2 and "already holds a run" in err and "--resume" not in err and "another --out" in err

    failed = tmp_path / "failed"
    status, err = cli([*base, "--out", str(failed), "--max-states", "100"], capsys)
    assert status == 2 and "too many for a table" in err
    assert not failed.exists()  # no config.toml (nor folder) left behind to block the next try


@pytest.mark.parametrize(
    "argv, wanted, leaked",
    [
        (["train", "dqn", "--game", "tictactoe", "--out", "r", "--hidden", "abc"], "argument --hidden:", "<lambda>"),
        (["train", "td", "--game", "tictactoe", "--out", "r", "--hidden", "0"], "argument --hidden:", "<lambda>"),
        ([*ARENA, "--agents", "random", "mcts:sims=-1"], "option sims='-1' must be >= 1", "num_simulations"),
        ([*ARENA, "--agents", "random", "mcts:sims=abc"], "option sims='abc' is not an int", "a int"),
        ([*ARENA, "--agents", "random", "alphabeta:depth=0"], "option depth='0' must be >= 1", "a int"),
    ],
)
def test_item12_messages_name_what_the_user_typed(argv, wanted, leaked, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    status, err = cli(argv, capsys)
    assert status == 2 and wanted in err and leaked not in err and len(err.splitlines()) == 1


@pytest.fixture
def read_only(tmp_path, monkeypatch):
    """A folder nothing can be written in (whoever runs the tests, root included): files made there fail."""
    folder = tmp_path / "ro"
    folder.mkdir()
    real = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kw):  # noqa: A002 - tempfile's own keyword
        if dir is not None and Path(dir).resolve() == folder.resolve():
            raise PermissionError(13, "Permission denied")
        return real(*args, dir=dir, **kw)

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    return folder


def test_item13_unwritable_outputs_are_refused_before_the_work(read_only, tmp_path, capsys):
    db = tmp_path / "a.sqlite"
    argv = [*ARENA, "--agents", "random", "minimax"]
    status, err = cli([*argv, "--db", str(db), "--plot", str(read_only / "p.png")], capsys)
    assert status == 2 and "--plot" in err and "cannot write" in err and ".tmp" not in err
    assert stored_games(db) == 0  # no game played first
    status, err = cli([*argv, "--db", str(read_only / "a.sqlite")], capsys)
    assert status == 2 and "--db" in err and "cannot write" in err
    status, err = cli(["train", "dqn", "--game", "tictactoe", "--out", str(read_only / "run"), "--no-progress"], capsys)
    assert status == 2 and "--out" in err and not (read_only / "run").exists()
    tab = ["train", "tabular", "--game", "tictactoe", "--games", "10", "--no-progress", "--out", str(tmp_path / "t")]
    status, err = cli([*tab, "--plot", str(read_only / "c.png")], capsys)
    assert status == 2 and "--plot" in err and not (tmp_path / "t").exists()

    assert cli([*argv, "--db", str(db)], capsys)[0] == 0
    status, err = cli(["arena", "export", "--db", str(db), "--pdn", str(read_only / "g.pdn")], capsys)
    assert status == 2 and "--pdn" in err and "cannot write" in err
    record = tmp_path / "g.txt"
    record.write_text(GameSpec.parse("tictactoe").make().record_text([4, 0, 8]))
    for flag in ("--out", "--plot"):
        status, err = cli(
            ["analyze", str(record), "--agent", "random", flag, str(read_only / "r.txt"), "--no-progress"], capsys
        )
        assert status == 2 and flag in err and "cannot write" in err, err


def test_item8_play_delay_is_a_checked_number(capsys):
    """`play --delay` is a float flag like the others: nan, inf and negatives are refused in one line."""
    for bad, message in (("nan", "is not a finite number"), ("-1", "must be >= 0")):
        status, err = cli(["play", "--game", "tictactoe", "--watch", "random", "random", "--delay", bad], capsys)
        assert status == 2 and f"argument --delay: '{bad}' {message}" in err and len(err.splitlines()) == 1, err


def test_item15_a_bad_game_is_one_line_and_options_show_real_defaults(capsys):
    status, err = cli(["arena", "--game", "nosuch", "--agents", "random"], capsys)
    assert status == 2 and "usage:" not in err and len(err.splitlines()) == 1
    assert err.startswith("selfplay arena run: error: argument --game: unknown game 'nosuch'")
    text = options_text("backgammon")
    assert "jacoby=<value> (default true with cube=money)" in text and "(default none)" not in text.split("features")[0]
    money = GameSpec.parse("backgammon,cube=money").make()
    assert money.jacoby is True and money.beavers is True  # what the text says


def test_item20_resume_to_no_more_games_says_so(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["train", "dqn", "--game", "tictactoe", "--out", str(out), "--games", "32", "--eval-every", "32",
            "--hidden", "16", "--min-replay", "32", "--set", "eval_games=2", "--set", 'eval_opponents=["random"]',
            "--no-progress"]  # fmt: skip
    assert cli(args, capsys)[0] == 0
    status, err = cli(["train", "dqn", "--out", str(out), "--games", "16", "--resume", "--no-progress"], capsys)
    assert status == 2 and "is at 32 games" in err and "--games 16" in err and "above 32" in err
    assert len(err.splitlines()) == 1
    with pytest.raises(ValueError, match=r"is at 5 iterations and --iterations 5"):
        check_more_to_do("runs/az", 5, 5, "--iterations", "iterations")
    check_more_to_do("runs/az", 5, 6, "--iterations", "iterations")  # more to do: no error
