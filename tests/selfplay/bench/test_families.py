"""`selfplay bench families`: run folders read, checkpoints spread over CPU time, one arena, the table and the plot."""

import json
from pathlib import Path

import pytest

from selfplay.arena.store import Store
from selfplay.bench.families import (
    Family,
    Fixed,
    Point,
    pairing_index,
    pairings,
    read_points,
    spread,
    tasks_for,
)
from selfplay.cli import main


def write_run(folder: Path, rows: list[dict], names: list[str]) -> None:
    (folder / "checkpoints").mkdir(parents=True)
    (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    for name in names:
        (folder / "checkpoints" / name).write_bytes(b"x")


def test_read_points_takes_each_rows_checkpoint_games_and_cpu_seconds(tmp_path):
    rows = [{"games": 0, "cpu_s": 1.5}, {"games": 100, "cpu_s": 9.0}, {"games": 200, "cpu_s": 20.0}]
    write_run(tmp_path / "dqn", rows, ["iter-00000000.pt", "iter-00000200.pt"])  # iteration 100's was removed
    points = read_points("dqn", tmp_path / "dqn", az_sims=0)
    assert [(p.step, p.games, p.cpu_s) for p in points] == [(0, 0, 1.5), (200, 200, 20.0)]
    assert points[1].spec == f"dqn:{tmp_path / 'dqn' / 'checkpoints' / 'iter-00000200.pt'}"


def test_alphazero_games_are_the_self_play_games_of_the_iterations_so_far(tmp_path):
    rows = [{"iteration": 0}, {"iteration": 1, "selfplay": {"games": 200}, "cpu_s": 30.0, "wall_s": 40.0},
            {"iteration": 2, "selfplay": {"games": 150}, "cpu_s": 61.0, "wall_s": 35.5}]  # fmt: skip
    write_run(tmp_path / "az", rows, ["iter-0000.pt", "iter-0001.pt", "iter-0002.pt"])
    points = read_points("alphazero", tmp_path / "az", az_sims=25)
    assert [(p.step, p.games, p.cpu_s) for p in points] == [(0, 0, None), (1, 200, 30.0), (2, 350, 61.0)]
    assert [p.wall_s for p in points] == [0.0, 40.0, 75.5]  # its rows give each iteration's wall time
    assert points[2].spec.endswith("iter-0002.pt,sims=25")


def test_a_tabular_run_is_found_in_its_method_folder_and_its_tables_are_the_checkpoints(tmp_path):
    write_run(tmp_path / "tab" / "qlearning", [{"games": 0, "cpu_s": 0.1}, {"games": 50, "cpu_s": 0.2}],
              ["table-00000000.npz", "table-00000050.npz"])  # fmt: skip
    points = read_points("tabular", tmp_path / "tab", az_sims=0)
    assert [p.spec.rsplit("/", 1)[1] for p in points] == ["table-00000000.npz", "table-00000050.npz"]


def test_bad_run_folders_are_one_line_errors(tmp_path):
    with pytest.raises(ValueError, match=r"--run td=.*: no metrics.jsonl there"):
        read_points("td", tmp_path, az_sims=0)
    write_run(tmp_path / "pg", [{"iteration": 3}], [])
    with pytest.raises(ValueError, match="a row without 'games' \\(is this a ppo run\\?\\)"):
        read_points("ppo", tmp_path / "pg", az_sims=0)


def pts(costs: list[float]) -> list[Point]:
    return [Point("td", i, i, c, None, f"td:{i}") for i, c in enumerate(costs)]


def test_spread_keeps_the_ends_and_the_points_nearest_even_steps_of_log_cpu_time():
    # log1p of the costs: 0, 0.69, 1.39, 2.40, 3.04, 4.62; targets for 4 points: 0, 1.54, 3.08, 4.62
    chosen = spread(pts([0, 1, 3, 10, 20, 100]), 4)
    assert [p.step for p in chosen] == [0, 2, 4, 5]
    assert [p.step for p in spread(pts([0, 1, 3]), 6)] == [0, 1, 2]


def test_pairings_anchors_round_robin_each_point_against_the_anchors_finals_among_themselves():
    family = Family("tictactoe", fixed=[Fixed("random", "random", True), Fixed("minimax", "minimax", True),
                                        Fixed("m", "az:m.pt", False)])  # fmt: skip
    family.points = {"td": pts([0, 5])[:2], "dqn": [Point("dqn", 9, 9, 1.0, None, "dqn:9")]}
    assert pairings(family) == [
        ("random", "minimax"),
        ("td:0", "random"), ("td:0", "minimax"), ("td:1", "random"), ("td:1", "minimax"),
        ("dqn:9", "random"), ("dqn:9", "minimax"),
        ("az:m.pt", "random"), ("az:m.pt", "minimax"),
        ("td:1", "dqn:9"), ("td:1", "az:m.pt"), ("dqn:9", "az:m.pt"),
    ]  # fmt: skip


def test_a_pairings_games_do_not_depend_on_the_other_pairings():
    alone = tasks_for("tictactoe", [("random", "minimax")], 4, 3, "auto")
    together = tasks_for("tictactoe", [("td:x", "random"), ("random", "minimax")], 4, 3, "auto")
    assert alone == together[4:]
    assert pairing_index("a", "b") != pairing_index("b", "a")
    assert len({t.seed for t in alone}) == 2  # two colour-swapped pairs, each sharing its chance seed


def test_the_benchmark_rates_a_trained_run_in_one_database_and_writes_table_and_plot(tmp_path, capsys):
    runs = tmp_path / "runs"
    assert main(["train", "tabular", "--out", str(runs / "tabular"), "--games", "400", "--eval-every", "100",
                 "--no-progress"]) == 0  # fmt: skip
    db, png, md = tmp_path / "f.sqlite", tmp_path / "f.png", tmp_path / "f.md"
    args = ["bench", "families", "--game", "tictactoe", "--run", f"tabular={runs / 'tabular'}", "--points", "3",
            "--games", "4", "--db", str(db), "--plot", str(png), "--table", str(md)]  # fmt: skip
    capsys.readouterr()
    assert main(args) == 0
    out = capsys.readouterr().out
    # pairings: random-minimax, three tables x two anchors: 7 x 4 games
    assert "7 pairings x 4 games, 28 to play" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    table = md.read_text()
    assert "| tabular (final, games 400) |" in table and "| `random` (anchor) | 0 |" in table
    with Store(db, readonly=True) as store:
        first = [(g.agents, g.moves) for g in store.games()]
    assert len(first) == 28
    assert main(args) == 0  # a rerun finds every game in the database
    assert "7 pairings x 4 games, 0 to play" in capsys.readouterr().out
    # random plays minimax and the three tables: 16 games; rated on the first 2 of each pairing's 4: 8
    assert "| `random` (anchor) | 0 | 0 | — | — | 16 |" in table
    assert main([*args[:8], "--games", "2", *args[10:]]) == 0
    assert "| `random` (anchor) | 0 | 0 | — | — | 8 |" in md.read_text()  # the file's other games left out
    again = tmp_path / "g.sqlite"
    assert main([*args[:-6], "--db", str(again), "--plot", str(png)]) == 0  # the same seed, the same games
    with Store(again, readonly=True) as store:
        assert sorted((g.agents, g.moves) for g in store.games()) == sorted(first)


def test_bad_flags_are_one_line_errors(tmp_path, capsys):
    assert main(["bench", "families", "--game", "tictactoe", "--run", "sarsa=x"]) == 2
    assert "unknown learner 'sarsa'; known: tabular, td, alphazero, dqn, reinforce, ppo" in capsys.readouterr().err
    assert main(["bench", "families", "--game", "tictactoe", "--run", "td"]) == 2
    assert "--run takes NAME=VALUE, got 'td'" in capsys.readouterr().err
    assert main(["bench", "families", "--game", "checkers", "--train", "tabular"]) == 2
    assert "no committed config for tabular on checkers" in capsys.readouterr().err
    assert main(["bench", "families", "--game", "tictactoe", "--agent", "a=random", "--budget", "b=10"]) == 2
    assert "--budget b: no --agent has that label" in capsys.readouterr().err


def test_a_live_runs_half_written_last_row_is_left_out_and_a_bad_row_named(tmp_path):
    write_run(tmp_path / "td", [{"games": 0, "cpu_s": 1.0}], ["iter-00000000.pt", "iter-00000010.pt"])
    with (tmp_path / "td" / "metrics.jsonl").open("a") as f:
        f.write('{"games": 10, "cpu')  # the trainer is writing it
    assert [p.step for p in read_points("td", tmp_path / "td", az_sims=0)] == [0]
    (tmp_path / "td" / "metrics.jsonl").write_text('{"games": 0}\nnot json\n')
    with pytest.raises(ValueError, match=r"metrics.jsonl:2: not a JSON row"):
        read_points("td", tmp_path / "td", az_sims=0)


def test_train_runs_the_committed_config_once_then_rates_the_run(tmp_path, capsys):
    runs = tmp_path / "runs"
    args = ["bench", "families", "--game", "tictactoe", "--train", "tabular", "--runs", str(runs), "--points", "2",
            "--games", "2", "--db", str(tmp_path / "f.sqlite"), "--plot", str(tmp_path / "f.png")]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "training: -m selfplay train tabular --game tictactoe --config configs/tabular-tictactoe.toml" in out
    rows = [json.loads(line) for line in (runs / "tabular" / "qlearning" / "metrics.jsonl").read_text().splitlines()]
    assert rows[-1]["games"] == 20000 and rows[-1]["cpu_s"] > 0  # the committed config's budget
    assert "| tabular (final, games 20,000) |" in out
    assert main(args) == 0
    assert "training:" not in capsys.readouterr().out  # a finished run is kept
