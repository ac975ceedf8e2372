"""AlphaZero runs: kill -9 mid-iteration and resume (same buffer, step and weights), config checks, learning."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

import games
from selfplay.agents import RandomAgent, make_agent
from selfplay.arena.match import play_match
from selfplay.cli import main
from selfplay.trainers.alphazero import make_evaluator
from training import checkpoints
from training.alphazero import buffer as replay
from training.alphazero.config import load_config
from training.alphazero.evaluation import minimax_agreement
from training.alphazero.loop import train_run
from training.alphazero.net import make_net

GAME = games.make("tictactoe")
# Three small iterations; the minimax baseline makes each evaluation last a moment, so a kill lands mid-iteration.
SETS = ["iterations=3", "net.channels=8", "net.blocks=1", "net.value_hidden=8", "mcts.sims=8", "selfplay.games=12",
        "selfplay.workers=1", "selfplay.parallel_games=6", "train.batch_size=32", "train.buffer_size=1500",
        "train.steps=20", "eval.sims=4", "eval.games=6", 'eval.baselines=["minimax"]', "eval.best_games=0",
        "eval.minimax_check=false"]  # fmt: skip


pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py


def command(out, *extra):
    args = ["train", "alphazero", "--game", "tictactoe", "--out", str(out), "--no-progress"]
    for s in SETS:
        args += ["--set", s]
    return [sys.executable, "-m", "selfplay", *args, *extra]


def window(out, upto):
    return replay.load_window(out / "buffer", 1500, GAME.observation_shape, GAME.num_actions, upto).data()


def test_kill_9_mid_iteration_then_resume_gives_the_same_run(tmp_path):
    clean, crashed = tmp_path / "clean", tmp_path / "crashed"
    cfg = load_config("configs/alphazero-tictactoe.toml", SETS)  # the CLI default
    train_run(cfg, clean, progress=False, evaluate=make_evaluator(cfg, clean, progress=False))
    proc = subprocess.Popen(command(crashed), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 600  # a guard against a hung run, not a speed target
    while not (crashed / "buffer" / "iter-0003.npz").exists():  # iteration 3's self-play is saved
        assert proc.poll() is None, "the run ended before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.005)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert checkpoints.load(crashed / "latest.pt")["step"] == 2  # killed inside iteration 3
    # Resuming continues from iteration 2's state exactly.
    assert np.array_equal(window(crashed, 2).obs, window(clean, 2).obs)
    assert subprocess.run(command(crashed, "--resume"), capture_output=True).returncode == 0
    a, b = checkpoints.load(clean / "latest.pt"), checkpoints.load(crashed / "latest.pt")
    assert a["step"] == b["step"] == 3
    wa, wb = window(clean, 3), window(crashed, 3)  # iteration 3's self-play used the very same weights
    assert (
        np.array_equal(wa.obs, wb.obs) and np.array_equal(wa.policy, wb.policy) and np.array_equal(wa.value, wb.value)
    )
    assert len((crashed / "metrics.jsonl").read_text().splitlines()) == 4  # iterations 0 (the initial net) to 3
    # The same training batches from the same state; CPU backward kernels are not bitwise reproducible
    # after a reload (measured: last-digit differences), so the weights agree closely, not exactly.
    for k in a["model"]:
        assert torch.allclose(a["model"][k].float(), b["model"][k].float(), atol=1e-4), k


def test_resume_errors_are_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "alphazero", "--out", str(out), "--resume", "--no-progress"]) == 2
    assert "has no latest.pt" in capsys.readouterr().err
    train_run(load_config(None, [*SETS, "iterations=1", "eval.games=0"]), out, progress=False)
    assert main(["train", "alphazero", "--out", str(out), "--no-progress"]) == 2
    assert "already holds a run: pass --resume" in capsys.readouterr().err
    assert main(["train", "alphazero", "--out", str(out), "--resume", "--set", "net.channels=16", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "cannot resume: the run has net.channels = 8, the new config says 16" in err and err.count("\n") == 1
    assert main(["train", "alphazero", "--out", str(out), "--resume", "--game", "checkers", "--no-progress"]) == 2
    assert "is for 'tictactoe', not --game 'checkers'" in capsys.readouterr().err


def test_resume_extends_a_finished_run(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(command(out)[3:] + ["--set", "iterations=1", "--set", "eval.games=0"]) == 0
    assert main(command(out)[3:] + ["--set", "iterations=2", "--set", "eval.games=0", "--resume"]) == 0
    assert checkpoints.load(out / "latest.pt")["step"] == 2
    assert "iter   2:" in capsys.readouterr().out


def test_a_short_run_improves_against_random(tmp_path):
    """The bare network (argmax, no search) before and after four small iterations."""
    sets = ["iterations=4", "net.channels=16", "net.blocks=1", "net.value_hidden=16", "mcts.sims=25",
            "selfplay.games=60", "selfplay.workers=1", "selfplay.parallel_games=30", "train.batch_size=128",
            "train.steps=80", "train.lr=0.003", "eval.games=0", "eval.best_games=0", "eval.minimax_check=false"]  # fmt: skip
    out = tmp_path / "run"
    cfg = load_config("configs/alphazero-tictactoe.toml", sets)
    train_run(cfg, out, progress=False)

    def score(path):
        agent = make_agent(f"az:{path},sims=0", GAME, seed=0)
        return play_match(GAME, agent, RandomAgent(1), n_games=100, seed=5).score

    before, after = score(out / "checkpoints" / "iter-0000.pt"), score(out / "best.pt")
    print(f"bare network vs random: score {before:.2f} before, {after:.2f} after")
    assert after >= 0.85 and after > before + 0.15, (before, after)
    untrained = minimax_agreement(GAME, make_net(GAME, cfg.net, seed=0)).fraction
    trained = minimax_agreement(GAME, make_agent(f"az:{out / 'best.pt'},sims=0", GAME).evaluator.net).fraction
    print(f"argmax minimax-optimal: {untrained:.3f} untrained, {trained:.3f} trained")
    assert trained > untrained + 0.15, (untrained, trained)


def test_export_writes_the_chosen_network_with_its_play_defaults(tmp_path, capsys):
    out, pt = tmp_path / "run", tmp_path / "shipped.pt"
    base = command(out)[3:] + ["--set", "iterations=1", "--set", "eval.games=0"]
    assert main([*base, "--play-defaults", "sims=5"]) == 2  # without --export
    assert "--export-from and --play-defaults need --export PT" in capsys.readouterr().err
    assert main([*base, "--export", str(pt), "--play-defaults", "simz=5"]) == 2  # refused before training
    assert "has no option 'simz'" in capsys.readouterr().err and not out.exists()
    assert main([*base, "--export", str(pt), "--play-defaults", "sims=5"]) == 0
    assert f"exported: {pt} (from {out / 'best.pt'})" in capsys.readouterr().out
    assert checkpoints.load(pt)["extra"]["play_defaults"] == {"sims": 5}
    first = out / "checkpoints" / "iter-0000.pt"
    assert main([*base, "--resume", "--export", str(pt), "--export-from", str(first)]) == 0  # nothing left to train
    assert checkpoints.load(pt)["step"] == 0 and checkpoints.load(pt)["extra"]["play_defaults"] == {}


def test_a_backgammon_run_keeps_its_game_options_and_its_network_plays_the_plain_game(tmp_path, capsys):
    out = tmp_path / "run"
    sets = ["iterations=1", "net.channels=8", "net.blocks=1", "net.value_hidden=8", "net.value_head=levels",
            "mcts.sims=2", "selfplay.games=2", "selfplay.workers=1", "selfplay.parallel_games=2",
            "train.batch_size=16", "train.steps=2", "eval.games=0", "eval.best_games=0"]  # fmt: skip
    base = ["train", "alphazero", "--out", str(out), "--no-progress", *[a for s in sets for a in ("--set", s)]]
    assert main([*base, "--game", "backgammon,features=hand"]) == 0
    assert 'game = "backgammon,features=hand"' in (out / "config.toml").read_text()
    ckpt = checkpoints.load(out / "latest.pt")
    assert ckpt["game"] == "backgammon" and ckpt["game_options"] == {"scoring": "gammons", "features": "hand"}
    # each sample keeps its game's final payoff to the mover (what the levels head learns): whole points
    data = replay.load_window(out / "buffer", 10_000, (223,), games.make("backgammon").num_actions, 1).data()
    assert len(data) and set(np.unique(np.abs(data.outcome))) <= {1.0, 2.0, 3.0}
    # a bare --game keeps the run's options (the resume gets as far as its iteration count); others are refused
    capsys.readouterr()
    assert main([*base, "--game", "backgammon", "--resume"]) == 2
    assert "nothing to train: the run in" in capsys.readouterr().err
    assert main([*base, "--game", "backgammon,features=extended", "--resume", "--set", "iterations=3"]) == 2
    err = capsys.readouterr().err
    assert (
        "is for 'backgammon,features=hand', not --game 'backgammon,features=extended'" in err and err.count("\n") == 1
    )
    # the network plays plain backgammon (its inputs encoded by the game it was trained on)
    plain = games.make("backgammon")
    agent = make_agent(f"az:{out / 'best.pt'},sims=2", plain, seed=0)
    assert agent.evaluator.net.observation_shape == (223,)
    result = play_match(plain, agent, RandomAgent(1), n_games=2, seed=3)
    assert result.n_games == 2 and all(r.payoffs[0] != 0 for r in result.records)
