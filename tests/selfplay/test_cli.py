"""The `selfplay` command: listings, the arena table, benchmarks and one-line errors."""

import subprocess
import sys

import pytest

import games
from selfplay.cli import main
from tests.arena_db import stored_games


def test_games_lists_every_game_with_its_facts(capsys):
    assert main(["games"]) == 0
    out = capsys.readouterr().out
    for name in games.names():
        assert name in out
    assert "tictactoe          2       9 2x3x3" in out


def test_arena_prints_results_and_ratings(capsys, tmp_path):
    db = str(tmp_path / "a.sqlite")
    argv = ["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "6", "--no-progress"]
    assert main([*argv, "--db", db]) == 0
    out = capsys.readouterr().out
    assert "1 pairings x 6 games" in out
    pairing, table = out.split("\n\n")
    row = next(line for line in pairing.splitlines() if line.startswith("minimax"))  # pairings in canonical order
    wins, draws, losses = (int(x[1:]) for x in row.split()[2:5])  # "+3 =3 -0"
    assert losses == 0 and wins + draws == 6  # random never beats minimax
    best = table.splitlines()[1].split()
    assert best[0] == "minimax" and best[5].endswith("/0")  # rated first, W/D/L with no losses


def test_bench_engines_reports_rates(capsys):
    assert main(["bench", "engines", "--game", "tictactoe", "--seconds", "0.05", "--repeats", "1"]) == 0
    line = next(line for line in capsys.readouterr().out.splitlines() if line.startswith("tictactoe"))
    games_per_s, decisions_per_s = (float(x.replace(",", "")) for x in line.split()[1:3])
    assert decisions_per_s > games_per_s > 0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["arena", "--game", "chess", "--agents", "random", "minimax"], "unknown game 'chess'; known games:"),
        (["arena", "--game", "tictactoe", "--agents", "random", "nosuch"], "unknown agent 'nosuch'"),
        (["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "0"], "--games must be >= 1"),
        (["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "x"], "invalid int value"),
        (["bench", "engines", "--seconds", "-1"], "--seconds must be > 0"),
        (["nosuchcommand"], "invalid choice"),
    ],
)
def test_bad_input_is_a_one_line_error_without_traceback(argv, message):
    proc = subprocess.run([sys.executable, "-m", "selfplay", *argv], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and message in errors[0]


def test_help_lists_the_commands():
    proc = subprocess.run([sys.executable, "-m", "selfplay", "--help"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    for command in ("games", "arena", "bench"):
        assert command in proc.stdout


def worker_pids(pid: int) -> list[int]:
    """The child processes of `pid` (Linux's /proc; the pool's workers and its resource tracker)."""
    from pathlib import Path

    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(c) for c in path.read_text().split()] if path.exists() else []


def ignores_sigint(pid: int) -> bool:
    """Whether process `pid` ignores SIGINT (its SigIgn mask in /proc): a pool worker does once it is set up."""
    from pathlib import Path

    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next((line.split()[1] for line in status.splitlines() if line.startswith("SigIgn:")), "0")
    return bool(int(mask, 16) & (1 << (2 - 1)))  # SIGINT is signal 2


def workers_ready(pid: int) -> bool:
    """At least two children, every one past its start-up (a child still starting does not ignore SIGINT yet)."""
    children = worker_pids(pid)
    return len(children) >= 2 and all(ignores_sigint(c) for c in children)


def wait_until_playing(proc, db=None, guard_s: float = 300.0) -> None:
    """Block until `proc`'s workers are playing: its children all set up (ignoring SIGINT, as workers do) and a
    stored game (arena, `db`) or the first `iter` line on stdout (training: iteration 0 is evaluated in the
    parent, then self-play starts)."""
    import time

    deadline = time.monotonic() + guard_s  # a guard against a hung run, not a speed target
    if db is None:
        while not proc.stdout.readline().startswith("iter"):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
    while not workers_ready(proc.pid) or (db is not None and stored_games(db) == 0):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.05)


@pytest.mark.parametrize(
    "argv",
    [
        # Minutes of games: the interrupt lands after the first is stored, long before the last.
        ["arena", "--game", "tictactoe", "--agents", "random", "mcts:sims=5000", "--games", "400", "--workers", "2"],
        ["train", "alphazero", "--game", "tictactoe", "--set", "selfplay.workers=2", "--set", "selfplay.games=4000"],
    ],
    ids=["arena", "train-alphazero"],
)
def test_ctrl_c_with_workers_reports_once_without_tracebacks(tmp_path, argv):
    """Issue 16.14: the terminal's SIGINT reaches the whole process group; workers stay quiet, the parent reports."""
    import os
    import signal
    import subprocess
    import sys

    extra = ["--db", str(tmp_path / "a.sqlite")] if argv[0] == "arena" else ["--out", str(tmp_path / "run")]
    proc = subprocess.Popen(
        [sys.executable, "-m", "selfplay", *argv, *extra, "--no-progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a shell job is
        # A job started in the background of a script (as CI may run us) inherits SIGINT ignored, and
        # Python then keeps it ignored: give the child the terminal's default, as an interactive shell does.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    wait_until_playing(proc, tmp_path / "a.sqlite" if argv[0] == "arena" else None)
    assert proc.poll() is None, proc.communicate()
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.count("selfplay: interrupted") == 1


def test_version_flag_and_attribute(capsys):
    """Issue 16.15: `selfplay --version` and `selfplay.__version__`."""
    import selfplay

    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"selfplay {selfplay.__version__}"
    assert selfplay.__version__[0].isdigit()


def test_arena_with_plot_prints_the_table_once_and_make_demo_uses_it(tmp_path, capsys):
    """Issue 16.19: the demo's rating table appears once (arena --plot instead of arena, then ratings)."""
    from pathlib import Path

    db, png = tmp_path / "a.sqlite", tmp_path / "ratings.png"
    argv = ["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--games", "2", "--db", str(db)]
    assert main([*argv, "--plot", str(png), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert out.count("anchor: random = 0 Elo") == 1 and png.read_bytes()[:4] == b"\x89PNG"
    demo = Path(__file__).resolve().parents[2].joinpath("Makefile").read_text().split("\ndemo:")[1].split("\n\n")[0]
    assert "--plot" in demo and "selfplay ratings" not in demo


def test_the_rating_plot_stays_readable_with_twelve_agents():
    """Issue 16.19: with 12 agents the legend sits outside the axes and every curve has its own colour."""
    from selfplay.arena.plots import draw_curves

    curves = {f"agent-{i}": ([1, 2, 3], [10.0 * i, 10.0 * i + 5, 10.0 * i + 3], [5, 5, 5]) for i in range(12)}
    fig = draw_curves(curves, {}, "games", "Elo", "twelve")
    fig.canvas.draw()
    ax = fig.axes[0]
    legend = ax.get_legend()
    assert legend.get_window_extent().x0 >= ax.get_window_extent().x1  # right of the plot, covering nothing
    colours = {tuple(line.get_color()) if not isinstance(line.get_color(), str) else line.get_color()
               for line in ax.get_lines()}  # fmt: skip
    assert len(colours) == 12


def test_a_named_command_starts_without_importing_every_learner():
    # `selfplay arena ...` registers the arena alone: no trainer module, so no torch (~2 s of start-up)
    code = (
        "import sys; from selfplay.cli import build_parser; p = build_parser(['arena', '--help']); "
        "print('torch' in sys.modules, sorted(p._subparsers._group_actions[0].choices)); "
        "build_parser(['--help']); print('torch' in sys.modules)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    lazy, everything = proc.stdout.splitlines()
    assert lazy == "False ['arena']" and everything == "True"
