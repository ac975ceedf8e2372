"""Dynamic programming on tic-tac-toe: hand-solved positions, VI = PI, symmetry = full, draws, tables."""

import numpy as np
import pytest

import games
from games.tictactoe import TicTacToeState
from selfplay.agents import MinimaxAgent
from training.tabular import (
    TableError,
    TabularAgent,
    build_mdp,
    enumerate_states,
    load_table,
    outcome_probabilities,
    save_table,
    solve,
)
from training.tabular.dp import named_opponent

GAME = games.make("tictactoe")
FULL = enumerate_states(GAME)
OPPONENTS = ("self", "minimax", "random")


def board(picture: str) -> TicTacToeState:
    """A position from three rows of X/O/. (top row first), e.g. 'XOX OO. .X.'."""
    cells = "".join(picture.split())
    assert len(cells) == 9
    x = sum(1 << i for i, c in enumerate(cells) if c == "X")
    o = sum(1 << i for i, c in enumerate(cells) if c == "O")
    return TicTacToeState(GAME, x, o)


def q_of(solution, state) -> dict[str, float]:
    row = solution.space.row(state)
    return {state.action_to_string(a): float(solution.q[row, a]) for a in state.legal_actions()}


def test_the_state_space_has_the_known_sizes():
    assert FULL.counts() == {"rows": 5478, "decision": 4520, "chance": 0, "terminal": 958}
    assert enumerate_states(GAME, symmetry=True).n == 765  # the classic count of essentially different positions


# X to move, three empty cells; against a *random* O:
#   3 | X | O | X |
#   2 | O | O | . |     c2 blocks: O a1 -> X c1 wins (+1); O c1 -> X a1, draw (0)      => 1/2
#   1 | . | X | . |     a1: O c2 wins row 2 (-1); O c1 -> X c2, draw (0)                 => -1/2
#       a   b   c       c1: O c2 wins (-1); O a1 -> X c2 wins column c (+1)               => 0
BLOCK = board("XOX OO. .X.")


@pytest.mark.parametrize("method", ["value-iteration", "policy-iteration"])
def test_random_opponent_values_of_a_hand_solved_position(method):
    sol = solve(GAME, method, "random", full_space=FULL)
    assert q_of(sol, BLOCK) == pytest.approx({"c2": 0.5, "a1": -0.5, "c1": 0.0}, abs=1e-12)
    # γ = 0.5 discounts X's own later win (one more own move), not O's immediate reply:
    # c2: ½·γ·1 + ½·γ·0 = 0.25;  a1: ½·(-1) + ½·γ·0 = -0.5;  c1: ½·(-1) + ½·γ·1 = -0.25
    half = solve(GAME, method, "random", gamma=0.5, full_space=FULL)
    assert q_of(half, BLOCK) == pytest.approx({"c2": 0.25, "a1": -0.5, "c1": -0.25}, abs=1e-9)


def test_two_player_values_of_hand_solved_positions():
    sol = solve(GAME, "value-iteration", "self", full_space=FULL)
    # In BLOCK, against best play c2 draws (O answers c1) and a1/c1 lose to O c2.
    assert q_of(sol, BLOCK) == pytest.approx({"c2": 0.0, "a1": -1.0, "c1": -1.0})
    #   3 | X | X | . |
    #   2 | O | O | . |   X to move wins at c3 (+1); any other move lets O win at c2
    #   1 | . | . | . |
    win = board("XX. OO. ...")
    values = q_of(sol, win)
    assert values["c3"] == 1.0 and sol.v[FULL.row(win)] == 1.0
    assert max(v for move, v in values.items() if move != "c3") < 1.0  # nothing else is as good
    #   3 | X | . | X |
    #   2 | . | O | . |   O to move against two threats (b3 and a2): lost, -1;
    #   1 | X | . | O |   with γ = 0.9 per ply the loss comes one ply later: -0.9
    fork = board("X.X .O. X.O")
    assert sol.v[FULL.row(fork)] == -1.0
    assert solve(GAME, "value-iteration", "self", gamma=0.9, full_space=FULL).v[FULL.row(fork)] == pytest.approx(-0.9)


@pytest.mark.parametrize("opponent", OPPONENTS)
@pytest.mark.parametrize(
    "evaluation, symmetry",
    [("iterative", False), ("linear", True), pytest.param("linear", False, marks=pytest.mark.slow)],
)
def test_value_iteration_equals_policy_iteration(opponent, evaluation, symmetry):
    vi = solve(GAME, "value-iteration", opponent, full_space=FULL)
    pi = solve(GAME, "policy-iteration", opponent, symmetry, evaluation=evaluation, seed=3, full_space=FULL)
    assert np.abs(vi.v - pi.v).max() < 1e-9
    assert (vi.optimal() == pi.optimal()).all()
    assert pi.changes[0] > 0 and pi.changes[-1] == 0  # it started from a random policy and stopped when stable
    assert vi.start_values == pytest.approx(pi.start_values, abs=1e-9)


@pytest.mark.parametrize("opponent", OPPONENTS)
@pytest.mark.parametrize("method", ["value-iteration", "policy-iteration"])
def test_symmetry_reduction_gives_the_full_solution(opponent, method):
    full = solve(GAME, method, opponent, full_space=FULL)
    sym = solve(GAME, method, opponent, symmetry=True, full_space=FULL)
    assert sym.rows_solved == 765 and full.rows_solved == 5478
    assert np.array_equal(np.isnan(sym.q), np.isnan(full.q))  # the policy maps back onto the legal moves
    assert np.nanmax(np.abs(sym.q - full.q)) < 1e-12
    assert (sym.optimal() == full.optimal()).all()
    if method == "value-iteration":
        assert sym.iterations == full.iterations


@pytest.mark.parametrize("opponent", ["minimax", "self"])
def test_against_minimax_and_in_self_play_the_empty_board_is_a_draw(opponent):
    sol = solve(GAME, "value-iteration", opponent, full_space=FULL)
    assert sol.start_values == (0.0, 0.0)
    assert sol.v[FULL.row(GAME.initial_state())] == 0.0


def test_random_opponent_values_are_wins_on_average():
    sol = solve(GAME, "value-iteration", "random", full_space=FULL)
    x, o = sol.start_values
    assert 0.9 < x < 1.0 and 0.8 < o < x  # moving first against random is worth more
    assert solve(GAME, "value-iteration", "random", gamma=0.9, full_space=FULL).start_values[0] < x


@pytest.mark.parametrize("opponent", ["minimax", "self"])
@pytest.mark.parametrize("method", ["value-iteration", "policy-iteration"])
def test_the_learned_policy_never_loses_to_minimax(opponent, method):
    sol = solve(GAME, method, opponent, full_space=FULL)
    mdp = build_mdp(FULL, named_opponent(FULL, "minimax"))
    for choice in (mdp.choice_from_q(sol.q), mdp.choice_from_q(-np.where(sol.optimal(), 0.0, np.inf))):
        # first of the optimal actions, and the last of them (the same table read the other way round)
        for player in (0, 1):
            assert outcome_probabilities(mdp, choice, player)["loss"] == 0.0


def test_the_policy_best_against_random_can_lose_to_minimax():
    """Maximising the expected score against random takes risks a perfect opponent punishes."""
    sol = solve(GAME, "value-iteration", "random", full_space=FULL)
    mdp = build_mdp(FULL, named_opponent(FULL, "minimax"))
    assert outcome_probabilities(mdp, mdp.choice_from_q(sol.q), 1)["loss"] > 0.1


def test_the_minimax_opponent_is_uniform_over_minimax_agents_best_moves():
    policy, agent = named_opponent(FULL, "minimax"), MinimaxAgent(0)
    for row in FULL.decision_rows[::7]:
        s = FULL.states[row]
        assert policy(s) == agent.policy(s)


def test_outcome_probabilities_sum_to_one_and_match_the_value():
    sol = solve(GAME, "value-iteration", "random", full_space=FULL)
    mdp = build_mdp(FULL, named_opponent(FULL, "random"))
    choice = mdp.choice_from_q(sol.q)
    for player in (0, 1):
        o = outcome_probabilities(mdp, choice, player)
        assert sum(o.values()) == pytest.approx(1.0)
        assert o["win"] - o["loss"] == pytest.approx(sol.start_values[player])


def test_a_table_round_trips_and_plays(tmp_path):
    sol = solve(GAME, "value-iteration", "self", symmetry=True, full_space=FULL)
    path = save_table(tmp_path / "sub" / "t.npz", FULL, sol.q, {"method": "vi"})
    assert [p.name for p in path.parent.iterdir()] == ["t.npz"]  # no temp file left behind
    table = load_table(path, GAME)
    assert table.meta == {"method": "vi"} and np.array_equal(table.q, sol.q, equal_nan=True)
    agent = TabularAgent(table, seed=1)
    assert agent.act(BLOCK) == BLOCK.parse_move("c2")[0]
    assert agent.evaluate(GAME.initial_state()).value == 0.0


def test_bad_table_files_give_one_line_errors(tmp_path):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file at all")
    other = tmp_path / "other.npz"
    np.savez(other, weights=np.zeros(3))
    for path, words in ((tmp_path / "missing.npz", "no such"), (garbage, "not a tabular table"), (other, "missing")):
        with pytest.raises(TableError) as e:
            load_table(path, GAME)
        assert words in str(e.value) and "\n" not in str(e.value)


def test_a_bad_opponent_policy_is_refused():
    with pytest.raises(ValueError, match="not a distribution"):
        build_mdp(FULL, lambda s: {s.legal_actions()[0]: 0.5})
