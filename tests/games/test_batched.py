"""Batched engines equal the scalar ones: random games in lockstep, round trips, targeted positions.

Ground truth is the scalar engine of each game. At every decision of every row the batched
engine's legal mask, current player, observations (both views), rewards, termination and the
scalar key of `to_state(i)` must equal the scalar twin's after the same actions (same dice).
The long versions (thousands of games) are marked slow.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

import games
import games.batched as gb
from games.backgammon import PASS, START, Backgammon, BackgammonState
from games.base import CHANCE, TERMINAL, IllegalActionError, State
from games.batched import testing
from games.batched.testing import assert_rows_equal, check_batched, fresh
from games.testing import ConformanceError, random_playout

BG = Backgammon()


def play_lockstep(
    env: gb.BatchedGame, states: list[State], rng: np.random.Generator
) -> tuple[list[State], collections.Counter]:
    """`games.batched.testing.play_lockstep`, counting the rules the games exercised."""
    seen: collections.Counter = collections.Counter()

    def decision(state: State, action: int) -> None:
        seen["decisions"] += 1
        seen.update(_events(state, action))

    final = testing.play_lockstep(env, states, rng, on_decision=decision, on_end=lambda s: seen.update(_endings(s)))
    return final, seen


def _events(state: State, action: int) -> list[str]:
    """Names of the rules a decision exercises (for coverage counts)."""
    out = []
    if state.game.name == "checkers":
        after = state.apply(action)
        if state.jumper >= 0:
            out.append("jump continued")
        if after.current_player == state.current_player:
            out.append("multi-jump")
        if bin(after.kings).count("1") > bin(state.kings).count("1"):
            out.append("crowned")
    elif state.game.name == "backgammon":
        if action == PASS:
            out.append("pass")
        else:
            s, d = action // 6 + 1, action % 6 + 1
            out.append("bar entry" if s == 25 else "bear off" if s - d <= 0 else "move")
            if len(state.dice) == 2 and state.dice[0] != state.dice[1] and state.left == 1:
                out.append("one die only")
            if len(state.dice) == 4:
                out.append("doubles")
    return out


def _endings(state: State) -> list[str]:
    if state.game.name == "checkers":
        return [state.end_reason]
    if state.game.name == "backgammon":
        return [f"points {state.points()}"]
    return ["draw" if state.returns() == (0.0, 0.0) else "win"]


# --- random games in lockstep ----------------------------------------------------------------


@pytest.mark.parametrize(("name", "n"), [("tictactoe", 300), ("checkers", 60), ("backgammon", 30)])
def test_random_games_in_lockstep(name: str, n: int) -> None:
    counts = check_batched(name, n_games=n, seed=7)
    assert counts["games"] == n and counts["decisions"] > n


def test_the_check_catches_a_difference() -> None:
    """The lockstep check is not vacuous: a batched row moved off its twin is reported."""
    env, states, rng = fresh("checkers", 4, seed=0)
    env.step(env.random_actions())  # the batched rows move, the scalar twins do not
    with pytest.raises(ConformanceError, match="row 0"):
        testing.assert_rows_equal(env, states)
    env, states, rng = fresh("backgammon", 2, seed=0)
    env.set_dice([[5, 5], [5, 5]])
    states = [s.apply(a) for s, a in zip(states, env.random_actions(), strict=True)]  # twins one move ahead
    with pytest.raises(ConformanceError):
        testing.assert_rows_equal(env, [s if not s.is_chance() else s.apply(s.game.roll_outcome(5, 5)) for s in states])


@pytest.mark.slow
@pytest.mark.parametrize(("name", "n", "seed"), [("tictactoe", 3000, 1), ("checkers", 1000, 2), ("checkers", 1000, 3)])
def test_thousands_of_random_games_in_lockstep(name: str, n: int, seed: int) -> None:
    env, states, rng = fresh(name, n, seed)
    _, seen = play_lockstep(env, states, rng)
    if name == "checkers":  # every rule the scalar tests pin came up
        for event in ("multi-jump", "jump continued", "crowned", "no move", "threefold repetition"):
            assert seen[event] > 0, (event, seen)
    else:
        assert seen["win"] > 0 and seen["draw"] > 0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [4, 5])
def test_thousands_of_backgammon_games_in_lockstep(seed: int) -> None:
    env, states, rng = fresh("backgammon", 500, seed)
    _, seen = play_lockstep(env, states, rng)
    for event in ("pass", "bar entry", "bear off", "one die only", "doubles", "points 1", "points 2"):
        assert seen[event] > 0, (event, seen)


@pytest.mark.slow
def test_checkers_eighty_ply_draws_in_lockstep() -> None:
    """Kings-only endings played at random reach both draw rules (and some captures)."""
    game = games.make("checkers")
    fens = ["B:WK29,K30:BK3,K4", "W:WK25,K32:BK1", "B:WK21,K22,K23:BK10,K11", "B:WK32:BK2"]
    states = [game.from_fen(f) for f in fens for _ in range(100)]
    env = gb.from_states(states, seed=0)
    _, seen = play_lockstep(env, list(states), np.random.default_rng(0))
    assert seen["80 plies without capture or man move"] > 0 and seen["threefold repetition"] > 0, seen


# --- conversions -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["tictactoe", "checkers", "backgammon"])
def test_from_states_and_to_state_round_trip_mid_game(name: str) -> None:
    """States from anywhere in random games (mid-jump, mid-turn, finished) load, convert back and play on."""
    game = games.make(name)
    picked: list[State] = []
    stride = 41 if name == "backgammon" else 7
    for seed in range(6 if name == "backgammon" else 12):
        states, _ = random_playout(game, seed)
        picked.extend(s for j, s in enumerate(states) if j % stride == 3 or s.is_terminal())
    decisions = [s for s in picked if not s.is_chance()]
    env = gb.from_states(decisions, seed=1)
    assert env.n == len(decisions)
    for i, s in enumerate(decisions):
        assert env.to_state(i).key() == s.key()
    play_lockstep(env, list(decisions), np.random.default_rng(2))


def test_backgammon_chance_nodes_are_rolled_on_loading() -> None:
    """A chance node loads as the decision node after the roll set_dice fixed (or a seeded one)."""
    states, _ = random_playout(BG, 3)
    chance = [s for s in states if s.is_chance()][:20]
    env = gb.make("backgammon", len(chance), seed=0)
    dice = np.array([[1 + i % 6, 1 + (i * 5 + 1) % 6] for i in range(len(chance))])
    dice[0] = (3, 1)  # chance[0] is the opening: no double
    env.set_dice(dice)
    env.set_states(chance)
    twins = []
    for s, (a, b) in zip(chance, dice, strict=True):
        twins.append(s.apply(Backgammon.roll_outcome(int(a), int(b), opening=s.turn < 0)))
    assert_rows_equal(env, twins)
    unfixed = gb.make("backgammon", 1, seed=0)
    unfixed.set_states(chance[1:2])
    assert unfixed.current_player[0] == chance[1].turn and unfixed.s.dice.sum() in (2, 4)


# --- targeted positions ----------------------------------------------------------------------


def follow(env: gb.BatchedGame, state: State, moves: list[str]) -> State:
    """Play move texts (whole turns) in row 0 of `env` and in `state`, checking after every decision."""
    for move in moves:
        for a in state.parse_move(move):
            env.step(np.array([a]), check=True)
            state = state.apply(a)
            assert_rows_equal(env, [state], move)
    return state


def test_checkers_multi_jumps_and_crowning() -> None:
    game = games.make("checkers")
    for text, moves in [
        ("B:W10,18,19,32:B6", ["6x15x24"]),  # a man's multi-jump, one branch of two
        ("B:W10,18,19,32:B6", ["6x15x22"]),
        ("B:W8,18,25,26:BK14", ["14x23x30x21"]),  # a king's multi-jump turning corners
        ("B:W26,27:B22", ["22x31", "27-23"]),  # crowning ends the move: no 31x24
        ("B:W26,27:BK22", ["22x31x24"]),  # a king jumps on
        ("W:W18:B22", ["18-15"]),
        ("B:W14:B9,11", ["9x18"]),  # forced capture; White then has no piece and loses
    ]:
        start = game.from_fen(text)
        env = gb.from_states([start])
        assert_rows_equal(env, [start], text)
        end = follow(env, start, moves)
        if end.is_terminal():
            assert env.terminated[0]


def test_checkers_no_move_loses_on_loading() -> None:
    game = games.make("checkers")
    states = [game.from_fen("W:W29:B22,25"), game.from_fen("B:W5:B")]
    env = gb.from_states(states)
    assert_rows_equal(env, states)
    assert env.terminated.all() and (env.current_player == TERMINAL).all()


def test_checkers_threefold_repetition_and_eighty_plies() -> None:
    game = games.make("checkers")
    start = game.from_fen("B:WK29:BK4")
    env = gb.from_states([start])
    end = follow(env, start, ["4-8", "29-25", "8-4", "25-29"] * 2)
    assert end.end_reason == "threefold repetition" and env.terminated[0]
    black = ["2-6", "6-9", "9-13", "13-17", "17-14", "14-10", "10-7", "7-2"]
    white = ["32-28", "28-24", "24-19", "19-23", "23-27", "27-32"]
    start = game.from_fen("B:WK32:BK2")
    env = gb.from_states([start])
    end = follow(env, start, [black[(p // 2) % 8] if p % 2 == 0 else white[(p // 2) % 6] for p in range(80)])
    assert end.end_reason.startswith("80 plies") and env.terminated[0]
    assert env.observation(0)[0, 5, 0, 0] == 1.0


def _board(points: dict[int, int]) -> tuple[int, ...]:
    b = [0] * 26
    for p, n in points.items():
        b[p] = n
    b[0] = 15 - sum(b)
    return tuple(b)


def _at_roll(me: dict[int, int], op: dict[int, int], player: int = 0) -> BackgammonState:
    """The chance node before `player` rolls, boards given per side in its own frame."""
    assert not any(me.get(t) and op.get(25 - t) for t in range(1, 25)), "both sides on one point"
    boards = (_board(me), _board(op)) if player == 0 else (_board(op), _board(me))
    return BackgammonState(BG, boards, CHANCE, player, ())


ROLLS = [(a, b) for a in range(1, 7) for b in range(1, a + 1)]


def check_every_roll(chance_states: list[BackgammonState]) -> collections.Counter:
    """Each chance node with each of the 21 rolls: the batched legality at the roll, then the turn played out."""
    rows = [(s, roll) for s in chance_states for roll in ROLLS]
    env = gb.make("backgammon", len(rows), seed=0)
    env.set_dice(np.array([roll for _, roll in rows]))
    env.set_states([s for s, _ in rows])
    twins = [s.apply(Backgammon.roll_outcome(*roll)) for s, roll in rows]
    assert_rows_equal(env, twins, "at the roll")
    seen: collections.Counter = collections.Counter()
    for _ in range(4):  # the rest of the turn (at most 4 decisions), then on into the next
        live = [i for i, t in enumerate(twins) if not t.is_terminal()]
        actions = env.random_actions()
        env.set_dice(np.full((env.n, 2), 1))
        rewards, terminated = env.step(actions, check=True)
        for i in live:
            seen.update(_events(twins[i], int(actions[i])))
            t = twins[i].apply(int(actions[i]))
            twins[i] = t.apply(Backgammon.roll_outcome(1, 1)) if t.is_chance() else t
            assert tuple(rewards[i]) == twins[i].returns() and terminated[i] == twins[i].is_terminal()
            if twins[i].is_terminal():
                seen.update(_endings(twins[i]))
        assert_rows_equal(env, twins, "in the turn")
    return seen


def test_backgammon_rules_in_targeted_positions() -> None:
    positions = [
        _at_roll(
            {25: 2, 13: 5, 6: 5, 8: 3}, {6: 2, 5: 2, 4: 2, 3: 2, 13: 7}
        ),  # two on the bar, some entry points blocked
        _at_roll({25: 1, 6: 14}, {1: 2, 2: 2, 3: 2, 4: 2, 5: 2, 6: 2, 20: 3}),  # closed board: every roll passes
        _at_roll({24: 1, 13: 1}, {19: 2, 18: 2, 17: 2, 16: 2, 15: 2, 14: 2, 2: 3}),  # larger-die rule territory
        _at_roll({9: 1}, {14: 2, 15: 2, 17: 2, 12: 2, 5: 7}),  # one checker, blocked in several ways
        _at_roll({6: 1, 5: 1, 2: 2}, {22: 1, 2: 14}),  # bearing off: exact, from the highest with a larger die
        _at_roll({4: 1, 1: 1}, {25: 1, 23: 2, 20: 2, 1: 10}),  # the last checkers: a win, a backgammon
        _at_roll({3: 1}, {12: 15}),  # one checker left: a gammon with any roll
        _at_roll({2: 1}, {1: 5}),  # the opponent has borne off ten: a single game
        _at_roll({8: 2, 6: 2, 5: 1}, {18: 2, 22: 2, 1: 11}, player=1),  # coming home, then bearing off
    ]
    seen = check_every_roll(positions)
    for event in ("bar entry", "bear off", "one die only", "doubles", "move", "points 1", "points 2", "points 3"):
        assert seen[event] > 0, (event, seen)


def test_backgammon_larger_die_rule_hand_traced() -> None:
    #  One checker, on the 13-point; the opponent holds the mover's 2-point (its own 23).
    #  6-5: 13/7 or 13/8 alone is playable, but 7/2 and 8/2 land on the block, so no play uses
    #  both dice and the larger one must be used: 13/7 only.  5-1: 13/8/7 or 13/12/7 (both dice).
    chance = _at_roll({13: 1}, {23: 2, 1: 13})
    env = gb.make("backgammon", 2, seed=0)
    env.set_dice([[6, 5], [5, 1]])
    env.set_states([chance, chance])
    mask = env.legal_action_mask()
    assert np.flatnonzero(mask[0]).tolist() == [(13 - 1) * 6 + 6 - 1]
    assert np.flatnonzero(mask[1]).tolist() == [(13 - 1) * 6 + 1 - 1, (13 - 1) * 6 + 5 - 1]
    assert_rows_equal(env, [chance.apply(BG.roll_outcome(6, 5)), chance.apply(BG.roll_outcome(5, 1))])
    env.step(np.array([(13 - 1) * 6 + 5, (13 - 1) * 6 + 4]))  # 13/7; 13/8
    assert env.current_player.tolist() == [1, 0]  # the 6-5 turn is over; the 5-1 goes on with the 1
    assert np.flatnonzero(env.legal_action_mask()[1]).tolist() == [(8 - 1) * 6 + 1 - 1]


def _random_board(rng: np.random.Generator) -> tuple[int, ...]:
    """One side's checkers, biased towards bearing off and the bar (where the rules are subtle)."""
    b = [0] * 26
    spread = int(rng.choice([6, 6, 9, 12, 24]))
    on = int(rng.integers(1, 16))
    for _ in range(on):
        b[25 if rng.random() < 0.08 else int(rng.integers(1, spread + 1))] += 1
    b[0] = 15 - on
    return tuple(b)


def _random_positions(k: int, seed: int) -> list[BackgammonState]:
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < k:
        me, op = _random_board(rng), _random_board(rng)
        if any(me[t] and op[25 - t] for t in range(1, 25)):
            continue
        player = int(rng.integers(0, 2))
        boards = (me, op) if player == 0 else (op, me)
        out.append(BackgammonState(BG, boards, CHANCE, player, ()))
    return out


def test_backgammon_random_positions_with_every_roll() -> None:
    seen = check_every_roll(_random_positions(60, seed=0))
    assert seen["bear off"] > 0 and seen["bar entry"] > 0


@pytest.mark.slow
def test_backgammon_many_random_positions_with_every_roll() -> None:
    seen = check_every_roll(_random_positions(600, seed=1))
    assert seen["bear off"] > 100 and seen["bar entry"] > 100 and seen["one die only"] > 0


def test_backgammon_start_position_rolls() -> None:
    for player in (0, 1):
        check_every_roll([BackgammonState(BG, (START, START), CHANCE, player, ())])


# --- the API ---------------------------------------------------------------------------------


def test_auto_reset_starts_new_games() -> None:
    for name in ("tictactoe", "checkers", "backgammon"):
        env = gb.make(name, 64, seed=3, auto_reset=True)
        finished = 0
        for _ in range(3000):
            _, terminated = env.step(env.random_actions())
            assert not env.terminated.any()
            for i in np.flatnonzero(terminated):
                s = env.to_state(int(i))
                if name == "backgammon":
                    assert sorted(s.boards) == [START, START] and s.current_player in (0, 1)
                else:
                    assert s.key() == games.make(name).initial_state().key()
            finished += int(terminated.sum())
            if finished > 100:
                break
        assert finished > 100


def test_finished_rows_ignore_actions_and_stay_finished() -> None:
    env = gb.make("tictactoe", 2, seed=0)
    for a in (0, 3, 1, 4):
        env.step(np.array([a, a]))
    rewards, terminated = env.step(np.array([2, 8]))
    assert terminated[0] and not terminated[1] and tuple(rewards[0]) == (1.0, -1.0)
    rewards, terminated = env.step(np.array([5, 2]))
    assert tuple(rewards[0]) == (0.0, 0.0) and terminated[0]
    assert env.to_state(0).key() == games.apply_all(games.make("tictactoe").initial_state(), [0, 3, 1, 4, 2]).key()
    assert not env.legal_action_mask()[0].any() and env.current_player[0] == TERMINAL


def test_illegal_actions_raise_when_checked() -> None:
    env = gb.make("checkers", 3, seed=0)
    with pytest.raises(IllegalActionError, match="row 1"):
        env.step(np.array([32, 0, 32]), check=True)
    env = gb.make("backgammon", 2, seed=0)
    with pytest.raises(IllegalActionError):
        env.step(np.array([PASS, PASS]), check=True)


def test_opening_roll_and_set_dice() -> None:
    env = gb.make("backgammon", 3, seed=0)
    env.set_dice([[6, 1], [1, 6], [2, 5]])
    env.reset()
    assert env.current_player.tolist() == [0, 1, 1]
    assert env.to_state(0).key() == BG.initial_state().apply(BG.roll_outcome(6, 1, opening=True)).key()
    with pytest.raises(ValueError, match="double"):
        env.set_dice([[3, 3]], [0])
        env.reset([0])


def test_random_actions_are_uniform_over_the_legal_ones() -> None:
    """Each legal action comes up about equally often (7 at the checkers start; 2-1 at backgammon's start)."""
    env = gb.make("checkers", 20000, seed=0)
    counts = np.bincount(env.random_actions(), minlength=128)
    legal = games.make("checkers").initial_state().legal_actions()
    assert set(np.flatnonzero(counts)) == set(legal)
    assert counts[legal].min() > 0.9 * 20000 / 7 and counts[legal].max() < 1.1 * 20000 / 7
    env = gb.make("backgammon", 20000, seed=0)
    env.set_dice(np.tile([2, 1], (20000, 1)))
    env.reset()
    counts = np.bincount(env.random_actions(), minlength=151)
    legal = BG.initial_state().apply(BG.roll_outcome(2, 1, opening=True)).legal_actions()
    assert set(np.flatnonzero(counts)) == set(legal)
    k = len(legal)
    assert counts[legal].min() > 0.9 * 20000 / k and counts[legal].max() < 1.1 * 20000 / k


def test_make_names_and_errors() -> None:
    assert gb.names() == ["backgammon", "checkers", "tictactoe"]
    with pytest.raises(ValueError, match="batched games"):
        gb.make("chess", 4)
    with pytest.raises(ValueError, match="n >= 1"):
        gb.make("tictactoe", 0)
    env = gb.make("backgammon", 4, seed=0, scoring="winloss")
    assert env.max_payoff == 1.0 and env.bytes_per_position > 0
    assert env.observation().shape == (4, 204) and env.legal_action_mask().shape == (4, 151)
    winloss = gb.from_states([games.make("backgammon", scoring="winloss").initial_state()])
    assert winloss.scoring == "winloss"


def test_same_seed_same_games() -> None:
    for name in ("checkers", "backgammon"):
        runs = []
        for _ in range(2):
            env = gb.make(name, 16, seed=11, auto_reset=True)
            trace = [env.step(env.random_actions())[0].sum() for _ in range(200)]
            runs.append((trace, env.observation().tobytes()))
        assert runs[0][0] == runs[1][0] and runs[0][1] == runs[1][1]
