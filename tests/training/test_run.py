"""training/run.py: the run's CPU clock (this process and its workers), `cpu_s` in every learner's rows, across resumes."""

import os
import time
from pathlib import Path

import pytest

import games
from training.alphazero.config import load_config
from training.alphazero.loop import train_run
from training.dqn.config import DQNConfig
from training.dqn.loop import train as train_dqn
from training.pg.config import PGConfig
from training.pg.loop import train as train_pg
from training.processes import spawn_pool
from training.run import CpuClock, RunFolder
from training.tabular.learn import TabularConfig
from training.tabular.learn import train as train_tabular
from training.td import TDConfig
from training.td import train as train_td

TTT = games.make("tictactoe")
LINUX_PROC = Path("/proc/self/stat").is_file()


def burn(seconds: float) -> float:
    """Spin until this process has used `seconds` more CPU; returns the CPU it used (its own clock)."""
    t0 = time.process_time()
    x = 0
    while time.process_time() - t0 < seconds:
        x += 1
    return time.process_time() - t0


def own_cpu() -> float:
    t = os.times()
    return t.user + t.system


def test_the_clock_grows_by_the_cpu_this_process_spends():
    clock = CpuClock(carried=5.0)
    assert 5.0 <= clock.seconds() < 5.05
    used = burn(0.3)
    assert clock.seconds() >= 5.0 + used - 0.02  # os.times and process_time round differently (10 ms ticks)


@pytest.mark.skipif(not LINUX_PROC, reason="a live worker's CPU is read from /proc (Linux)")
def test_the_clock_counts_a_live_workers_cpu():
    pool = spawn_pool(1)
    try:
        pool.apply(burn, (0.0,))  # the worker has started (its imports are before the clock starts)
        clock, mine = CpuClock(), own_cpu()
        worker_used = pool.apply(burn, (0.5,))
        here = own_cpu() - mine  # the parent only waited
        assert worker_used >= 0.5 and here < 0.2
        assert clock.seconds() >= worker_used - 0.02 + here  # the worker is still alive: read from /proc
    finally:
        pool.close()
        pool.join()


def test_a_joined_workers_cpu_stays_counted():
    clock = CpuClock()
    pool = spawn_pool(1)
    worker_used = pool.apply(burn, (0.4,))
    pool.close()
    pool.join()  # reaped: from now on in this process's children times (os.times), on any Unix
    assert clock.seconds() >= worker_used - 0.02


def test_rows_carry_cpu_s_on_from_the_last_row_kept_by_a_resume(tmp_path):
    run = RunFolder(tmp_path / "run").open(resume=False)
    run.append_metrics({"games": 0})
    burn(0.1)
    run.append_metrics({"games": 10})
    first, second = (r["cpu_s"] for r in run.read_metrics())
    assert 0 <= first < second
    # Pretend the run had spent 100 s by game 10 and 900 s by game 20 (a row past the resume point).
    run.metrics.write_text('{"games": 0, "cpu_s": 1.0}\n{"games": 10, "cpu_s": 100.0}\n{"games": 20, "cpu_s": 900.0}\n')
    (run.path / "latest.pt").write_bytes(b"")
    resumed = RunFolder(tmp_path / "run").open(resume=True)
    resumed.truncate_metrics("games", 10)  # game 20 is redone: its CPU is not carried
    resumed.append_metrics({"games": 20})
    assert 100.0 <= resumed.read_metrics()[-1]["cpu_s"] < 101.0
    resumed.append_metrics({"games": 30, "cpu_s": 7.0})  # a row that brings its own value keeps it
    assert resumed.read_metrics()[-1]["cpu_s"] == 7.0


def test_a_half_written_last_row_is_not_read_and_a_resume_drops_it(tmp_path):
    run = RunFolder(tmp_path / "run").open(resume=False)
    run.metrics.write_text('{"games": 0, "cpu_s": 1.0}\n{"games": 10, "cpu_s": 100.0}\n{"games": 20, "cpu_')
    assert [r["games"] for r in run.read_metrics()] == [0, 10]  # the run was killed while writing game 20's row
    run.truncate_metrics("games", 10)
    assert run.metrics.read_text() == '{"games": 0, "cpu_s": 1.0}\n{"games": 10, "cpu_s": 100.0}\n'
    run.metrics.write_text('{"games": 0}\nnot json\n{"games": 10}\n')  # damage before the end is an error
    with pytest.raises(ValueError, match=r"metrics.jsonl: line 2 is not a JSON row \('not json'\)"):
        run.read_metrics()


AZ_SETS = ["iterations=2", "net.channels=8", "net.blocks=1", "net.value_hidden=8", "mcts.sims=4", "selfplay.games=6",
           "selfplay.workers=1", "selfplay.parallel_games=6", "train.batch_size=16", "train.buffer_size=500",
           "train.steps=5", "eval.games=0", "eval.best_games=0", "eval.minimax_check=false"]  # fmt: skip


def run_learner(name: str, out: Path, total: int, resume: bool = False) -> None:
    """Train a tiny run of learner `name` in `out` up to `total` (games; AlphaZero: iterations)."""
    if name == "td":
        train_td(TTT, TDConfig(games=total, hidden=[8], eval_every=20, seed=1), out, resume=resume)
    elif name == "dqn":
        cfg = DQNConfig(games=total, eval_every=16, hidden=[8], min_replay=16, batch_size=16, parallel_games=8,
                        eval_games=0, minimax_check=False)  # fmt: skip
        train_dqn(cfg, out, resume=resume)
    elif name in ("ppo", "reinforce"):
        cfg = PGConfig(algorithm=name, games=total, eval_every=16, hidden=[8], games_per_batch=8, minibatch=16,
                       league_every=16, league_size=2, eval_games=0, minimax_check=False)  # fmt: skip
        train_pg(cfg, out, resume=resume)
    else:
        cfg = load_config("configs/alphazero-tictactoe.toml", [*AZ_SETS, f"iterations={total}"])
        train_run(cfg, out, resume=resume, progress=False)


@pytest.mark.usefixtures("one_torch_thread")
@pytest.mark.parametrize("name,first,total", [("td", 20, 40), ("dqn", 16, 32), ("ppo", 16, 32),
                                              ("reinforce", 16, 32), ("alphazero", 1, 2)])  # fmt: skip
def test_every_learners_rows_have_a_growing_cpu_s_that_survives_a_resume(tmp_path, name, first, total):
    out = tmp_path / name
    run_learner(name, out, first)
    before = RunFolder(out).read_metrics()
    run_learner(name, out, total, resume=True)
    rows = RunFolder(out).read_metrics()
    assert len(rows) > len(before) and rows[: len(before)] == before
    cpu = [r["cpu_s"] for r in rows]
    assert cpu == sorted(cpu) and cpu[-1] > cpu[0] >= 0
    assert cpu[len(before)] >= before[-1]["cpu_s"]  # carried on, not restarted at 0


def test_tabular_rows_have_a_growing_cpu_s_and_snapshots_at_each_row(tmp_path):
    tables: list[int] = []
    cfg = TabularConfig(method="qlearning", games=300, eval_every=100, seed=0)
    result = train_tabular(TTT, cfg, snapshot=lambda g, space, q: tables.append(g))
    cpu = [row["cpu_s"] for row in result.curve]
    assert [row["games"] for row in result.curve] == tables == [0, 100, 200, 300]
    assert cpu == sorted(cpu) and cpu[-1] > cpu[0] >= 0
