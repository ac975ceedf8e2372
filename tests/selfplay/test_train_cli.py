"""`selfplay train`: the one run-folder guard and the one override syntax, for all three learners."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

import games
from selfplay.cli import build_parser, main

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # tests/conftest.py

# a tiny hand-features backgammon network (223-4-6 levels, 1,000 self-play games; tests/data/README.md)
HAND_NET = Path(__file__).resolve().parents[1] / "data" / "td-hand-tiny.pt"
HAND_STEP = 1000  # its games

TINY_AZ = ["--set", "iterations=1", "--set", "net.channels=4", "--set", "net.blocks=0", "--set", "net.value_hidden=4",
           "--set", "mcts.sims=2", "--set", "selfplay.games=2", "--set", "selfplay.workers=1",
           "--set", "selfplay.parallel_games=2", "--set", "train.batch_size=8", "--set", "train.buffer_size=100",
           "--set", "train.steps=1", "--set", "eval.games=0", "--set", "eval.best_games=0"]  # fmt: skip
RUNS = {
    "td": ["train", "td", "--game", "tictactoe", "--games", "4", "--eval-every", "2", "--eval-games", "2",
           "--hidden", "4"],
    "alphazero": ["train", "alphazero", "--game", "tictactoe", *TINY_AZ],
    "tabular": ["train", "tabular", "--game", "tictactoe", "--method", "td0", "--games", "20", "--eval-every", "20"],
}  # fmt: skip


def hashes(folder: Path) -> dict[str, str]:
    """sha256 of every file under `folder`, by relative path."""
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest() for p in
            sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


@pytest.mark.parametrize("learner", ["td", "alphazero"])
def test_resume_of_a_missing_run_creates_nothing(tmp_path, learner, capsys):
    out = tmp_path / "nope" / learner
    assert main([*RUNS[learner], "--out", str(out), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "cannot resume" in err and "has no latest.pt" in err and err.count("\n") == 1
    assert not (tmp_path / "nope").exists()


@pytest.mark.parametrize("learner", sorted(RUNS))
def test_a_second_run_into_a_folder_is_refused_and_changes_nothing(tmp_path, learner, capsys):
    out = tmp_path / "run"
    assert main([*RUNS[learner], "--out", str(out), "--no-progress"]) == 0
    before = hashes(out)
    assert before
    capsys.readouterr()
    assert main([*RUNS[learner], "--out", str(out), "--no-progress"]) == 2
    assert "already holds a run" in capsys.readouterr().err
    assert hashes(out) == before


def test_td_evaluation_games_go_to_the_run_folder_by_default(tmp_path):
    out = tmp_path / "run"
    assert main([*RUNS["td"], "--out", str(out), "--no-progress"]) == 0
    assert (out / "arena.sqlite").is_file() and (out / "elo.png").is_file()


def parse(argv: list[str]):
    return build_parser().parse_args(argv)


def test_td_precedence_saved_then_file_then_flags_then_set(tmp_path):
    from selfplay.trainers.td import build_config

    out = tmp_path / "run"
    out.mkdir()
    (out / "config.toml").write_text("games = 10\nlam = 0.1\nalpha = 0.2\neval_games = 6\n")
    file = tmp_path / "c.toml"
    file.write_text("games = 20\nalpha = 0.3\n")
    argv = ["train", "td", "--game", "tictactoe", "--out", str(out), "--config", str(file), "--games", "30",
            "--eval-every", "5", "--set", "games=40", "--set", 'eval_opponents=["minimax", "random"]']  # fmt: skip
    values = build_config(parse([*argv, "--resume"]))
    assert values["games"] == 40 and values["alpha"] == 0.3 and values["lam"] == 0.1 and values["eval_games"] == 6
    assert values["eval_every"] == 5 and values["eval_opponents"] == ["minimax", "random"]
    fresh = build_config(parse(argv))  # without --resume the saved config is not read
    assert fresh["lam"] == 0.7 and fresh["eval_games"] == 200


def test_alphazero_precedence_and_generated_flags(tmp_path):
    from selfplay.trainers.alphazero import build_config

    file = tmp_path / "c.toml"
    file.write_text('game = "tictactoe"\niterations = 2\n[mcts]\nsims = 5\nc_puct = 2.0\n')
    base = ["train", "alphazero", "--out", str(tmp_path / "run"), "--config", str(file)]
    cfg = build_config(parse([*base, "--iterations", "3", "--set", "mcts.sims=7", "--threads", "2"]))
    assert cfg.iterations == 3 and cfg.mcts.sims == 7 and cfg.mcts.c_puct == 2.0 and cfg.threads == 2
    assert build_config(parse([*base, "--iterations", "3", "--set", "iterations=4"])).iterations == 4
    assert build_config(parse([*base, "--device", "cpu"])).device == "cpu"
    with pytest.raises(ValueError, match="'mctz' is not a config section"):
        build_config(parse([*base, "--set", "mctz.sims=3"]))


def test_tabular_precedence_and_set(tmp_path):
    from selfplay.trainers.tabular import build_config

    file = tmp_path / "c.toml"
    file.write_text("epsilon = 0.4\ngames = 100\n")
    base = ["train", "tabular", "--config", str(file)]
    values = build_config(parse([*base, "--games", "200", "--alpha", "1/n", "--set", "epsilon=0.2"]))
    assert values["games"] == 200 and values["alpha"] == 0.0 and values["epsilon"] == 0.2
    assert build_config(parse([*base, "--alpha", "0.3", "--set", "alpha=0.5"]))["alpha"] == 0.5


def test_train_help_documents_the_precedence(capsys):
    with pytest.raises(SystemExit):
        main(["train", "--help"])
    text = capsys.readouterr().out
    assert "--config FILE < --field flags < --set KEY=VALUE" in text and "mcts.sims=64" in text


def test_td_trains_on_a_game_spec_and_resume_keeps_its_options(tmp_path, capsys):
    from selfplay.arena.store import Store

    out = tmp_path / "run"
    argv = ["train", "td", "--out", str(out), "--games", "2", "--eval-every", "2", "--eval-games", "2", "--no-progress"]
    assert main([*argv, "--game", "backgammon,match=1"]) == 0
    with Store(out / "arena.sqlite", readonly=True) as store:  # the evaluation games are 1-point matches
        assert store.game_names() == ["backgammon,match=1"]
    capsys.readouterr()
    assert main([*argv, "--game", "backgammon", "--resume", "--games", "4"]) == 2
    assert "is for backgammon with options {'scoring': 'gammons', 'match': 1}, not --game backgammon" in (
        capsys.readouterr().err)  # fmt: skip


def test_td_init_forks_a_new_run_from_a_network_with_its_config_and_game_count(tmp_path, capsys):
    import torch

    from training import checkpoints

    source = tmp_path / "source"
    assert main([*RUNS["td"], "--out", str(source), "--set", "alpha=0.05", "--set", "lam=0.3", "--no-progress"]) == 0
    shipped = tmp_path / "net.pt"
    assert main([*RUNS["td"], "--out", str(source), "--resume", "--export", str(shipped), "--export-from",
                 str(source / "checkpoints" / "iter-00000002.pt"), "--no-progress"]) == 0  # fmt: skip
    assert "(from " in capsys.readouterr().out
    fork = tmp_path / "fork"
    argv = ["train", "td", "--game", "tictactoe", "--out", str(fork), "--init", str(shipped), "--games", "6",
            "--eval-every", "2", "--eval-games", "2", "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    first = checkpoints.load(fork / "checkpoints" / "iter-00000002.pt")  # its opening row: the network it forked
    start = torch.load(shipped, weights_only=True)
    assert all(torch.equal(first["model"][k], v) for k, v in start["model"].items())
    assert first["step"] == 2 and checkpoints.load(fork / "latest.pt")["step"] == 6
    saved = (fork / "config.toml").read_text()  # hidden 4, α and λ come from the network; --games from the flag
    assert "hidden = [4]" in saved and "alpha = 0.05" in saved and "lam = 0.3" in saved and "games = 6" in saved
    wide = tmp_path / "wide"  # a wider --hidden widens the network it forks, keeping its values
    assert main([*argv[:5], str(wide), *argv[6:], "--hidden", "7", "--games", "2"]) == 0
    widened = checkpoints.load(wide / "checkpoints" / "iter-00000002.pt")
    assert widened["model"]["layers.0.weight"].shape == (7, 18)
    from training.td import load_checkpoint
    from training.td.lookahead import evaluate_states

    game = games.make("tictactoe")
    states = [game.initial_state().apply(a) for a in range(9)]
    values = [evaluate_states(*load_checkpoint(p, game)[:2], states, 0)[0] for p in (shipped, wide / "latest.pt")]
    assert np.allclose(values[0], values[1], atol=1e-5)
    capsys.readouterr()
    assert main([*argv[:5], str(tmp_path / "narrow"), *argv[6:], "--hidden", "3"]) == 2
    assert "only to as many layers, none narrower" in capsys.readouterr().err
    assert main([*argv[:-1], "--resume", "--no-progress"]) == 2
    assert "--init starts a new run" in capsys.readouterr().err
    assert main(["train", "td", "--game", "backgammon", "--out", str(tmp_path / "bg"), "--init", str(shipped)]) == 2
    err = capsys.readouterr().err
    assert "trained on" in err or "tictactoe" in err
    assert err.count("\n") == 1
    assert main([*RUNS["td"], "--out", str(tmp_path / "x"), "--export-from", str(shipped)]) == 2
    assert "--export-from and --play-defaults need --export PT" in capsys.readouterr().err


def test_td_init_onto_an_extended_observation_keeps_a_hand_networks_values(tmp_path, capsys):
    from training.td import load_checkpoint
    from training.td.lookahead import evaluate_states

    out = tmp_path / "ext"
    argv = ["train", "td", "--game", "backgammon,features=extended", "--out", str(out), "--init", str(HAND_NET),
            "--games", str(HAND_STEP + 1), "--eval-games", "2", "--set", 'eval_opponents=["random"]', "--no-progress"]  # fmt: skip
    assert main(argv) == 0
    opening = out / "checkpoints" / f"iter-{HAND_STEP:08d}.pt"  # the forked network, before any training
    hand, ext = games.make("backgammon", features="hand"), games.make("backgammon", features="extended")
    net, head, _, _ = load_checkpoint(opening, ext)
    assert net.sizes[0] == 204 + 41
    start = ext.initial_state().apply(ext.roll_outcome(3, 1, opening=True))
    states = [start.apply(a) for a in start.legal_actions()]
    before = evaluate_states(*load_checkpoint(HAND_NET, hand)[:2], states, 0)[0]
    assert np.allclose(evaluate_states(net, head, states, 0)[0], before, atol=1e-5)
    capsys.readouterr()
    argv[3] = "backgammon"  # fewer inputs than the network reads: refused in one line
    assert main([*argv[:5], str(tmp_path / "plain"), *argv[6:]]) == 2
    err = capsys.readouterr().err
    assert "extends its own (backgammon: features none -> hand -> extended)" in err and err.count("\n") == 1


def test_td_ensemble_of_a_hand_and_an_extended_network_averages_their_logits(tmp_path, capsys):
    from training.td import load_checkpoint
    from training.td.lookahead import forward, outputs

    ext = games.make("backgammon", features="extended")
    fork = tmp_path / "ext"
    assert main(["train", "td", "--game", "backgammon,features=extended", "--out", str(fork), "--init", str(HAND_NET),
                 "--games", str(HAND_STEP + 10), "--eval-games", "2", "--set", 'eval_opponents=["random"]', "--no-progress"]) == 0  # fmt: skip
    trained = fork / "checkpoints" / f"iter-{HAND_STEP + 10:08d}.pt"  # ten games on: new inputs, own weights
    dest = tmp_path / "ens.pt"
    argv = ["train", "td", "--ensemble", str(HAND_NET), str(trained), "--ensemble-weights", "0.25,0.75", "--export", str(dest),
            "--play-defaults", "ply=2,exact=true"]  # fmt: skip
    assert main(argv) == 0
    net, head, cfg, payload = load_checkpoint(dest, ext)
    assert net.sizes == [245, 8, 6] and cfg.hidden == [8] and payload["step"] == HAND_STEP + (HAND_STEP + 10)
    start = ext.initial_state().apply(ext.roll_outcome(6, 5, opening=True))
    states = [start.apply(a) for a in start.legal_actions()]
    logit = lambda p: np.log(p / (1 - p))  # noqa: E731
    members = [outputs(forward(load_checkpoint(path, ext)[0], states, 0)) for path in (HAND_NET, trained)]
    want = 1 / (1 + np.exp(-(0.25 * logit(members[0]) + 0.75 * logit(members[1]))))
    assert np.allclose(outputs(forward(net, states, 0)), want, atol=1e-5)
    capsys.readouterr()
    assert main(["train", "td", "--ensemble", str(HAND_NET), "--export", str(tmp_path / "one.pt")]) == 2
    assert main(["train", "td", "--ensemble", str(HAND_NET), str(trained)]) == 2  # no --export
    err = capsys.readouterr().err.splitlines()
    assert err == [
        "selfplay train: error: an ensemble needs at least two td networks, got 1",
        "selfplay train: error: --ensemble writes a network from others: give --export PT, and not --resume, --init or --export-from",
    ]
