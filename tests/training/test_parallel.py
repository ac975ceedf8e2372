"""The execution seam (training/parallel.py): local processes and Ray give the same games, samples and weights.

The Ray tests start a local Ray (`ray.init(num_cpus=2)`, loopback only) for the module and stop it
afterwards; they skip where ray is not installed (`pip install 'selfplay[ray]'`). The missing-Ray
error is tested by making `import ray` fail.
"""

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch

import games
from games.spec import GameSpec
from selfplay.arena.evaluate import play_scheduled
from selfplay.arena.runner import pairings, schedule, worker_play
from selfplay.arena.store import Store
from selfplay.cli import main
from training import checkpoints
from training.alphazero.config import load_config
from training.alphazero.net import make_net, state_dict_numpy
from training.alphazero.selfplay import SelfPlayPool
from training.parallel import RAY_MISSING, WORKER_LOST, LocalBackend, RayBackend, make_backend
from training.td import TDConfig, train
from training.td.checkpoint import restore_run

try:
    import ray
except ImportError:
    ray = None

needs_ray = pytest.mark.skipif(ray is None, reason="ray is not installed (pip install 'selfplay[ray]')")


@pytest.fixture(scope="module")
def ray_cluster():
    """A local Ray of 2 CPUs for this module's tests, stopped at the end."""
    if ray.is_initialized():
        ray.shutdown()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    # This module's helpers travel by value: Ray's workers do not have tests/ on their path.
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield ray
    ray.shutdown()


def square(x, offset=0):
    return x * x + offset


def test_local_backend_yields_every_index_once_in_any_chunking():
    with LocalBackend(2) as pool:
        for chunk in (1, 3):
            got = dict(pool.map(square, range(10), shared=(pool.put(1),), chunk=chunk))
            assert got == {i: i * i + 1 for i in range(10)}
        assert [i for i, _ in pool.map(square, range(7), chunk=2, ordered=True)] == list(range(7))


@needs_ray
def test_ray_backend_yields_every_index_once_in_order_when_asked(ray_cluster):
    with make_backend("ray", 0) as pool:
        assert pool.workers == 2  # 0: every CPU the cluster offers
        ref = pool.put(5)
        assert dict(pool.map(square, range(9), shared=(ref,), chunk=2)) == {i: i * i + 5 for i in range(9)}
        assert [r for _, r in pool.map(square, range(9), chunk=4, ordered=True)] == [i * i for i in range(9)]
        with pytest.raises(TypeError, match="multiply sequence"):  # the task's own exception, not retried
            list(pool.map(square, ["a", "b"]))


# --- arena: the same stored games whatever the backend, worker count or chunk ------------------------


def stored(db, key):
    with Store(db) as store:
        return {
            (g.pairing, g.game_index): (g.agents, g.seed, g.opening, g.moves, g.actions, g.players, g.payoffs, g.result)
            for g in store.games(run=key)
        }


def play_into(db, tasks, **execution):
    with Store(db) as store:
        for _ in play_scheduled(store, "k", tasks, **execution):
            pass
    return stored(db, "k")


ARENA = {
    "tictactoe": (["random", "minimax", "mcts:sims=20"], 4),
    "backgammon": (["random", "pubeval", "mcts:sims=4"], 2),
}


@needs_ray
@pytest.mark.parametrize("game", sorted(ARENA))
def test_arena_games_are_the_same_on_every_backend(game, tmp_path, ray_cluster):
    specs, n = ARENA[game]
    tasks = schedule(GameSpec.parse(game), pairings(specs), n, seed=7)
    ways = {
        "one process": {"workers": 1},
        "local x2": {"workers": 2},
        "ray x2": {"workers": 2, "backend": "ray"},
        "ray x1, chunks of 3": {"workers": 1, "backend": "ray", "chunk": 3},
    }
    results = {name: play_into(tmp_path / f"{i}.sqlite", tasks, **ex) for i, (name, ex) in enumerate(ways.items())}
    reference = results.pop("one process")
    assert len(reference) == len(tasks)
    for name, games_ in results.items():
        assert games_ == reference, name


# --- AlphaZero: samples and checkpoints -------------------------------------------------------------


@needs_ray
def test_alphazero_samples_are_the_same_on_every_backend(ray_cluster):
    game = games.make("tictactoe")
    cfg = load_config(None, ["mcts.sims=6", "selfplay.games=6", "selfplay.parallel_games=2", "net.channels=8",
                             "net.blocks=1", "net.value_hidden=8"])  # fmt: skip
    weights = state_dict_numpy(make_net(game, cfg.net, seed=0))
    results = {}
    for name, (workers, backend) in {"one": (1, "local"), "local2": (2, "local"), "ray2": (2, "ray"),
                                     "ray1": (1, "ray")}.items():  # fmt: skip
        pool = SelfPlayPool(workers, backend)
        try:
            results[name] = pool.play(game, cfg, weights, seeds=[11, 12, 13])
        finally:
            pool.close()
    ref, ref_stats = results.pop("one")
    for name, (s, stats) in results.items():
        assert stats.games == ref_stats.games == 6 and stats.decisions == ref_stats.decisions, name
        for field in ("obs", "policy", "value", "legal"):
            assert getattr(s, field).tobytes() == getattr(ref, field).tobytes(), (name, field)


AZ_SETS = ["iterations=2", "net.channels=8", "net.blocks=1", "net.value_hidden=8", "mcts.sims=6", "selfplay.games=8",
           "selfplay.parallel_games=3", "train.batch_size=16", "train.buffer_size=800", "train.steps=5",
           "eval.sims=2", "eval.games=4", 'eval.baselines=["random"]', "eval.best_games=2", "eval.minimax_check=false",
           "eval.workers=2"]  # fmt: skip


def az_run(out, *extra):
    args = ["train", "alphazero", "--game", "tictactoe", "--out", str(out), "--no-progress", *extra]
    for s in AZ_SETS:
        args += ["--set", s]
    assert main(args) == 0


@pytest.mark.slow  # a minute; the samples and TD weights are compared on Ray in the fast tests above
@needs_ray
def test_alphazero_run_reaches_the_same_weights_and_games_with_ray(tmp_path, ray_cluster, one_torch_thread):
    az_run(tmp_path / "local", "--set", "selfplay.workers=2")
    az_run(tmp_path / "ray", "--set", "selfplay.workers=2", "--backend", "ray")
    assert 'backend = "ray"' in (tmp_path / "ray" / "config.toml").read_text()  # --resume keeps it
    for name in ("checkpoints/iter-0001.pt", "checkpoints/iter-0002.pt", "latest.pt", "best.pt"):
        a = checkpoints.load(tmp_path / "local" / name)["model"]
        b = checkpoints.load(tmp_path / "ray" / name)["model"]
        assert a.keys() == b.keys()
        for k in a:
            assert torch.equal(a[k], b[k]), (name, k)
    for it in (1, 2):
        a = np.load(tmp_path / "local" / "buffer" / f"iter-{it:04d}.npz")
        b = np.load(tmp_path / "ray" / "buffer" / f"iter-{it:04d}.npz")
        assert all(a[k].tobytes() == b[k].tobytes() for k in a.files)

    def moves(run):
        with Store(run / "arena.sqlite") as store:
            # the schedule key names the run folder; the games themselves must match
            return sorted((g.run.replace(str(run), "RUN"), g.game_index, g.moves, g.payoffs) for g in store.games())

    assert moves(tmp_path / "local") == moves(tmp_path / "ray")


TINY_AZ = ["mcts.sims=6", "selfplay.games=6", "selfplay.parallel_games=2", "net.channels=8", "net.blocks=1",
           "net.value_hidden=8"]  # fmt: skip


@needs_ray
def test_ray_inference_actor_gives_the_samples_of_the_local_server(ray_cluster):
    game = games.make("tictactoe")
    cfg = load_config(None, [*TINY_AZ, 'selfplay.inference="server"'])
    weights = state_dict_numpy(make_net(game, cfg.net, seed=0))
    results = {}
    for name, (workers, backend) in {"local server": (1, "local"), "ray actor": (2, "ray")}.items():
        pool = SelfPlayPool(workers, backend)
        try:
            results[name] = pool.play(game, cfg, weights, seeds=[11, 12, 13])
        finally:
            pool.close()
    (a, sa), (b, sb) = results["local server"], results["ray actor"]
    assert sa.decisions == sb.decisions and sb.server.requests >= sb.server.passes >= 1
    for field in ("obs", "policy", "value", "legal"):
        assert getattr(a, field).tobytes() == getattr(b, field).tobytes(), field


@needs_ray
def test_weights_go_to_the_object_store_once_per_iteration(ray_cluster, monkeypatch):
    game = games.make("tictactoe")
    cfg = load_config(None, TINY_AZ)  # 3 chunks: 3 tasks
    weights = state_dict_numpy(make_net(game, cfg.net, seed=0))
    puts, shared_args = [], []
    real_put, real_map = RayBackend.put, RayBackend.map

    def put(self, obj):
        puts.append(obj)
        return real_put(self, obj)

    def map_(self, fn, items, shared=(), **kw):
        shared_args.append(shared)
        return real_map(self, fn, items, shared=shared, **kw)

    monkeypatch.setattr(RayBackend, "put", put)
    monkeypatch.setattr(RayBackend, "map", map_)
    pool = SelfPlayPool(2, "ray")
    try:
        for _ in range(2):  # two iterations
            pool.play(game, cfg, weights, seeds=[1, 2, 3])
    finally:
        pool.close()
    assert len(puts) == 2 and all(p is weights for p in puts)
    assert all(len(s) == 1 and isinstance(s[0], ray.ObjectRef) for s in shared_args)  # a reference, not the arrays


# --- TD: weights after averaged rounds ---------------------------------------------------------------


@needs_ray
def test_td_weights_are_the_same_with_ray(tmp_path, ray_cluster):
    ttt = games.make("tictactoe")
    cfg = dict(games=60, hidden=[12], epsilon=0.1, eval_every=30, workers=2, sync_games=10, seed=3)
    train(ttt, TDConfig(**cfg), tmp_path / "local", evaluate_runs=False)
    train(ttt, TDConfig(**cfg, backend="ray"), tmp_path / "ray", evaluate_runs=False)
    a = restore_run(tmp_path / "local" / "latest.pt", ttt, TDConfig(**cfg))
    b = restore_run(tmp_path / "ray" / "latest.pt", ttt, TDConfig(**cfg))
    assert a[4] == b[4] == 60 and a[5] == b[5]
    assert a[0].flat.tobytes() == b[0].flat.tobytes()


# --- faults: a killed worker's task runs again; no game lost or stored twice --------------------------


def play_slowly_once(task, marker):
    """The arena worker's entry, except that game 3 first records its pid and sleeps (to be killed)."""
    if task.game_index == 3 and not os.path.exists(marker):
        with open(marker + ".tmp", "w") as f:
            f.write(str(os.getpid()))
        os.replace(marker + ".tmp", marker)
        time.sleep(120)
    return worker_play(task)


@needs_ray
def test_a_killed_ray_worker_has_its_task_retried(tmp_path, ray_cluster):
    tasks = schedule(GameSpec.parse("tictactoe"), [("random", "minimax")], 8, seed=1)
    marker = str(tmp_path / "pid")
    killed = []

    def killer():
        deadline = time.monotonic() + 300  # a guard against a hung test, not a speed target
        while not os.path.exists(marker) and time.monotonic() < deadline:
            time.sleep(0.05)
        pid = int(open(marker).read())
        os.kill(pid, signal.SIGKILL)
        killed.append(pid)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    with make_backend("ray", 2) as pool, Store(tmp_path / "ray.sqlite") as store:
        for index, record in pool.map(play_slowly_once, tasks, shared=(marker,)):
            t = tasks[index]
            store.record(record, run="k", pairing=t.pairing, game_index=t.game_index)
    thread.join(5)
    assert killed and killed[0] != os.getpid()
    got = stored(tmp_path / "ray.sqlite", "k")
    with Store(tmp_path / "ray.sqlite") as store:
        assert len(store.games(run="k")) == len(tasks)  # each game once
    assert got == play_into(tmp_path / "ref.sqlite", tasks, workers=1)


def die_on_three(x):
    if x == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


def test_a_killed_local_worker_is_a_one_line_error_not_a_hang():
    with LocalBackend(2) as pool:
        with pytest.raises(RuntimeError) as err:
            list(pool.map(die_on_three, range(6)))
    message = str(err.value)
    assert message == WORKER_LOST.format(code=-signal.SIGKILL) and "\n" not in message


# --- a dead head node: one line, the run folder intact, --resume finishes the run ---------------------

REPO = Path(__file__).resolve().parents[2]
RAY_CLI = Path(sys.executable).with_name("ray")
HEAD_SETS = [*AZ_SETS[1:], "iterations=3", "selfplay.workers=2", "eval.workers=1", "train.buffer_size=100000"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_head(temp: str) -> tuple[subprocess.Popen, int]:
    """A Ray head node in its own process group (so the test can kill the whole cluster), and its port."""
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    head = subprocess.Popen(
        [str(RAY_CLI), "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
         f"--temp-dir={temp}", "--block", "--disable-usage-stats"],
        cwd=REPO, env=env, start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.monotonic() + 120  # a guard against a cluster that never comes up, not a speed target
    while True:
        assert head.poll() is None, "ray start failed"
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return head, port
        except OSError:
            assert time.monotonic() < deadline, "the Ray head did not open its port"
            time.sleep(0.2)


def kill_head(head: subprocess.Popen) -> None:
    try:
        os.killpg(head.pid, signal.SIGKILL)  # gcs_server, raylet and the workers share the group
    except ProcessLookupError:
        pass
    head.wait()


def train_command(out: Path, *extra: str) -> list[str]:
    args = [sys.executable, "-m", "selfplay", "train", "alphazero", "--game", "tictactoe", "--out", str(out),
            "--no-progress", *extra]  # fmt: skip
    for s in HEAD_SETS:
        args += ["--set", s]
    return args


@needs_ray
@pytest.mark.slow
def test_a_dead_head_node_is_one_line_and_resume_finishes_the_run(tmp_path):
    if ray.is_initialized():  # this test's drivers are subprocesses with clusters of their own
        ray.shutdown()
    temp = tempfile.mkdtemp(prefix="ray-", dir="/tmp")  # Ray's socket paths must stay short
    out, clean = tmp_path / "run", tmp_path / "clean"
    heads = []
    try:
        head, port = start_head(temp)
        heads.append(head)
        driver = subprocess.Popen(train_command(out, "--backend", "ray", "--ray-address", f"127.0.0.1:{port}"),
                                  cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)  # fmt: skip
        deadline = time.monotonic() + 600  # a guard against a hung run, not a speed target
        while not (out / "buffer" / "iter-0002.npz").exists():  # iteration 1 is done, 2's self-play saved
            assert driver.poll() is None, driver.stderr.read()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        kill_head(head)
        _, err = driver.communicate(timeout=120)  # the driver notices within seconds; Ray alone waits 60 s
        assert driver.returncode == 2
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, err
        assert lines[0].startswith("selfplay train: error: the Ray cluster is gone (")
        assert lines[0].endswith("; start it again and rerun with --resume (finished work is kept)")
        # The run folder holds iteration 1 whole: what --resume needs, nothing half-written.
        step = checkpoints.load(out / "latest.pt")["step"]
        assert step in (1, 2)  # the kill lands in iteration 2 (its training or evaluation), rarely after it
        assert all((out / "checkpoints" / f"iter-{i:04d}.pt").exists() for i in range(step + 1))
        assert not list(out.rglob("*.tmp"))
        head, port = start_head(temp)
        heads.append(head)
        resumed = subprocess.run(train_command(out, "--resume", "--ray-address", f"127.0.0.1:{port}"),
                                 cwd=REPO, capture_output=True, text=True, timeout=600)  # fmt: skip
        assert resumed.returncode == 0, resumed.stderr
    finally:
        for head in heads:
            kill_head(head)
        shutil.rmtree(temp, ignore_errors=True)
    # The same run, never interrupted (local: the backend does not change results).
    assert subprocess.run(train_command(clean), cwd=REPO, capture_output=True, timeout=600).returncode == 0
    a, b = checkpoints.load(clean / "latest.pt"), checkpoints.load(out / "latest.pt")
    assert a["step"] == b["step"] == 3
    rows = (out / "metrics.jsonl").read_text().splitlines()
    assert len(rows) == 4  # iterations 0 to 3, each once
    for it in (1, 2, 3):  # the self-play of every iteration, the one the head took down included
        x, y = np.load(clean / "buffer" / f"iter-{it:04d}.npz"), np.load(out / "buffer" / f"iter-{it:04d}.npz")
        assert all(x[k].tobytes() == y[k].tobytes() for k in x.files), it
    for k in a["model"]:  # CPU backward kernels after a reload round differently (test_alphazero_loop)
        assert torch.allclose(a["model"][k].float(), b["model"][k].float(), atol=1e-4), k


# --- no Ray: a one-line error naming the extra -------------------------------------------------------


def test_missing_ray_is_a_one_line_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    db = tmp_path / "a.sqlite"
    argv = ["arena", "--game", "tictactoe", "--agents", "random", "minimax", "--backend", "ray", "--db", str(db)]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == f"selfplay arena: error: {RAY_MISSING}"
    assert RAY_MISSING == "--backend ray needs Ray: pip install 'selfplay[ray]'"
    assert main(["arena", "sprt", "random", "minimax", "--game", "tictactoe", "--backend", "ray"]) == 2
    assert capsys.readouterr().err.strip() == f"selfplay arena: error: {RAY_MISSING}"
    out = tmp_path / "td"
    assert main(["train", "td", "--game", "tictactoe", "--out", str(out), "--backend", "ray", "--games", "10"]) == 2
    assert capsys.readouterr().err.strip() == f"selfplay train: error: {RAY_MISSING}"
    assert not db.exists() and not (out / "latest.pt").exists()  # refused before anything was written
