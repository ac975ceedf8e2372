"""`selfplay solve` and `selfplay train tabular` end to end, the tabular agent, and one-line errors."""

import json

import pytest

import games
from selfplay.agents import MinimaxAgent, make_agent
from selfplay.arena.match import play_match
from selfplay.cli import main

GAME = games.make("tictactoe")


def test_solve_prints_the_report_saves_a_table_and_plots(tmp_path, capsys):
    table, png = tmp_path / "vi.npz", tmp_path / "value.png"
    argv = ["solve", "--game", "tictactoe", "--method", "value-iteration", "--opponent", "minimax", "--symmetry"]
    assert main(argv + ["--save", str(table), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "solved over 765 symmetry classes" in out
    assert "value of the empty board: +0.000000 for player 0 (X); +0.000000 for player 1 (O)" in out
    assert "policy-iteration gives max |ΔV| = 0, the same optimal actions in 4520/4520 positions" in out
    assert "without symmetry max |ΔQ| = 0" in out
    assert "never loses: yes" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The table is an agent for the arena: it never loses to minimax.
    agent = make_agent(f"tabular:{table}", GAME, seed=0)
    result = play_match(GAME, agent, MinimaxAgent(1), n_games=10, seed=3)
    assert all(r.winner() is None for r in result.records)


def test_solve_policy_iteration_against_random_discounted(capsys):
    assert main(["solve", "--method", "policy-iteration", "--opponent", "random", "--gamma", "0.9", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "policy evaluations (" in out and "evaluation sweeps); positions changed: [" in out
    value_x = float(out.split("value of the empty board: ")[1].split()[0])
    assert 0.5 < value_x < 0.99  # a discounted win against random
    assert "value-iteration gives max |ΔV| = " in out and "4520/4520 positions" in out


@pytest.mark.slow
def test_solve_policy_iteration_with_linear_solves(capsys):
    argv = ["solve", "--method", "policy-iteration", "--opponent", "random", "--symmetry", "--evaluation", "linear"]
    assert main(argv + ["--gamma", "0.9", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "policy evaluations (each one dense linear solve per player)" in out
    assert "without symmetry max |ΔQ|" in out and "4520/4520 positions" in out


def test_train_tabular_writes_runs_tables_curves_and_plays(tmp_path, capsys):
    out_dir = tmp_path / "run"
    argv = ["train", "tabular", "--game", "tictactoe", "--method", "td0,qlearning", "--games", "600"]
    assert main(argv + ["--eval-every", "200", "--out", str(out_dir), "--no-progress", "--alpha", "1/n"]) == 0
    printed = capsys.readouterr().out
    for method in ("td0", "qlearning"):
        rows = [json.loads(line) for line in (out_dir / method / "metrics.jsonl").read_text().splitlines()]
        assert [r["games"] for r in rows] == [0, 200, 400, 600]
        assert {"random_win", "minimax_loss", "optimal_fraction", "epsilon"} <= set(rows[0])
        assert "alpha = 0.0" in (out_dir / method / "config.toml").read_text()
        assert f"tabular:{out_dir / method / 'table.npz'}" in printed
    assert (out_dir / "curves.png").read_bytes()[:4] == b"\x89PNG"
    agent = make_agent(f"tabular:{out_dir / 'qlearning' / 'table.npz'}", GAME, seed=0)
    state = GAME.initial_state()
    while not state.is_terminal():
        state = state.apply(agent.act(state))


def test_train_reads_a_config_file_and_flags_override_it(tmp_path, capsys):
    config = tmp_path / "c.toml"
    config.write_text('method = "sarsa"\ngames = 300\neval_every = 300\nopponent = "self"\n')
    assert (
        main(["train", "tabular", "--config", str(config), "--games", "200", "--out", str(tmp_path), "--no-progress"])
        == 0
    )
    assert "sarsa     200 games vs self" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", "--method", "value-iteration", "--gamma", "1.5"], "--gamma must be in [0, 1]"),
        (["solve", "--method", "value-iteration", "--opponent", "nobody"], "unknown agent 'nobody'"),
        (["solve", "--method", "value-iteration", "--opponent", "tabular:missing.npz"], "no such table file"),
        (
            ["solve", "--game", "checkers", "--method", "value-iteration", "--max-states", "1000"],
            "more than 1,000 positions",
        ),
        (["train", "tabular", "--method", "dqn"], "unknown method 'dqn'"),
        (["train", "tabular", "--alpha", "fast"], "--alpha must be a number or 1/n"),
        (["train", "tabular", "--epsilon", "2"], "epsilon must be in [0, 1]"),
    ],
)
def test_bad_flags_give_one_line_errors(argv, message, capsys, tmp_path):
    assert main(argv + (["--out", str(tmp_path)] if argv[0] == "train" else [])) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_a_corrupt_table_gives_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"\x00" * 64)
    assert main(["solve", "--method", "value-iteration", "--opponent", f"tabular:{bad}"]) == 2
    err = capsys.readouterr().err
    assert "not a tabular table" in err and err.count("\n") == 1


def test_the_tabular_spec_needs_a_path():
    with pytest.raises(ValueError, match="needs an argument"):
        make_agent("tabular", GAME)


def test_any_agent_with_a_policy_can_be_the_opponent(tmp_path, capsys):
    table = tmp_path / "self.npz"
    assert main(["solve", "--method", "value-iteration", "--save", str(table)]) == 0
    capsys.readouterr()
    # The saved two-player solution plays uniformly over its optimal moves: a minimax opponent.
    assert main(["solve", "--method", "value-iteration", "--opponent", f"tabular:{table}"]) == 0
    assert "value of the empty board: +0.000000 for player 0 (X); +0.000000 for player 1 (O)" in capsys.readouterr().out
    argv = ["train", "tabular", "--method", "td0", "--games", "200", "--eval-every", "200", "--no-progress"]
    assert main(argv + ["--opponent", f"tabular:{table}", "--out", str(tmp_path / "run")]) == 0
    assert f"200 games vs tabular:{table}" in capsys.readouterr().out


def test_the_value_plot_takes_positions_and_refuses_bad_moves(tmp_path, capsys):
    png = tmp_path / "v.png"
    argv = ["solve", "--method", "value-iteration", "--plot", str(png), "--position", "b2", "--position", "b2 a1"]
    assert main(argv) == 0 and png.read_bytes()[:4] == b"\x89PNG"
    assert main(["solve", "--method", "value-iteration", "--plot", str(png), "--position", "z9"]) == 2
    err = capsys.readouterr().err
    assert "cannot read move 'z9'" in err and err.count("\n") == 1
