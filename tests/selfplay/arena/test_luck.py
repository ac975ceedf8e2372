"""Issue 44: luck-adjusted results (selfplay/arena/luck.py): exact luck by hand, a perfect evaluator's zero variance,
the cache (schema v5), the `ratings --pairs --luck` table and its flags."""

from __future__ import annotations

import functools
import json
import random
import sqlite3
from pathlib import Path

import numpy as np
import pytest

import games
from games.agent import Agent
from games.base import Afterstates, State
from games.spec import GameSpec
from mcts.rollout import roll_lucks, terminal_vector, value_width
from selfplay.agents import make_agent
from selfplay.analysis.core import roll_luck
from selfplay.arena import luck as luck_module
from selfplay.arena.evaluate import ArenaEvaluator
from selfplay.arena.luck import (
    GameLuck,
    evaluator_key,
    game_luck,
    game_rolls,
    luck_head_to_head,
    make_evaluator,
    rolls_luck,
    stored_lucks,
)
from selfplay.arena.sprt import MeanSPRT
from selfplay.arena.store import APPLICATION, MIGRATIONS, SCHEMA_VERSION, Store
from selfplay.cli import main
from selfplay.trainers import alphazero as az_trainer
from selfplay.trainers import deeprl as deeprl_trainer
from training.alphazero.config import load_config
from training.deeprl import match_metrics
from training.dqn.config import DQNConfig
from training.evaluation import EvalReport, EvalRequest, MatchSummary, Opponent

BG = games.make("backgammon")


class Valued(Agent):
    """An evaluator from a value function of (afterstate, its maker): equity only, or with the win chances."""

    def __init__(self, value):
        self.value = value

    def act(self, state: State) -> int:
        """The play of highest value for the mover."""
        mover = state.current_player
        return max(state.distinct_turns(), key=lambda t: self.value(t.afterstate, mover)).actions[0]

    def afterstate_values(self, batch: Afterstates, players: np.ndarray) -> np.ndarray:
        """[M, 7]: the value and the win/loss chances it implies (no gammons are left in a bear-off)."""
        out = np.zeros((len(batch), value_width(BG)))
        for j in range(len(batch)):
            s, p = batch.state(j), int(players[j])
            if s.is_terminal():
                out[j] = terminal_vector(s, p, out.shape[1])
                continue
            v = self.value(s, p)
            out[j, 0], out[j, 1], out[j, 4] = v, (1 + v) / 2, (1 - v) / 2
        return out


def database_value(state: State, player: int) -> float:
    """`player`'s value by the one-sided bear-off database (games.backgammon: exact where one roll decides)."""
    v = state.game.exact_value(state, player)
    assert v is not None, "a position outside the bear-off database"
    return v


@functools.cache
def _expectimax(state: State) -> float:
    if state.is_terminal():
        return state.returns()[0]
    if state.is_chance():
        return sum(p * _expectimax(state.apply(o)) for o, p in state.chance_outcomes())
    sign = 1.0 if state.current_player == 0 else -1.0
    return sign * max(sign * _expectimax(t.afterstate) for t in state.distinct_turns())


def perfect_value(state: State, player: int) -> float:
    """`player`'s exact expected payoff with perfect play, by exhaustive expectimax (the ground truth)."""
    v = _expectimax(state)
    return v if player == 0 else -v


def test_luck_of_one_roll_by_hand_with_the_bearoff_database():
    """X on roll with one checker on its 6 point, O one on its 1 point: X wins iff its pips reach 6 (27 of 36 rolls),
    equity +1/2; a winning roll's luck is 1 - 1/2, a losing one's -1 - 1/2. With two checkers on the 6 point only a
    double of 3s or more bears both off (4 of 36): equity -7/9, a big double's luck 16/9, any other roll's -2/9."""
    evaluator = Valued(database_value)
    one = BG.from_points({6: 1}, {1: 1})
    two = BG.from_points({6: 2}, {1: 1})
    for start, hand in (
        (one, lambda d1, d2: 0.5 if (d1 + d2 if d1 != d2 else 4 * d1) >= 6 else -1.5),
        (two, lambda d1, d2: 16 / 9 if d1 == d2 and d1 >= 3 else -2 / 9),
    ):
        mean = 0.0
        for outcome, p in start.chance_outcomes():
            after = start.apply(outcome)
            rolls = game_rolls(BG, [outcome], start=start)
            assert len(rolls) == 1 and rolls[0].roller == 0
            got = float(rolls_luck(evaluator, rolls)[0])
            assert got == pytest.approx(hand(*after.dice[:2]), abs=1e-12)
            assert float(roll_lucks(evaluator, [start], [outcome])[0, 0]) == pytest.approx(got, abs=1e-12)
            mean += p * got
        assert mean == pytest.approx(0.0, abs=1e-12)  # luck has mean zero over the roll


def _play(agent: Agent, start: State, seed: int) -> list[int]:
    """A game from `start`, the agent on both sides, the dice from `seed`: its steps."""
    rng, state, actions = random.Random(seed), start, []
    while not state.is_terminal():
        if state.is_chance():
            outcomes = state.chance_outcomes()
            a = rng.choices([o for o, _ in outcomes], [p for _, p in outcomes])[0]
        else:
            a = agent.act(state)
        actions.append(a)
        state = state.apply(a)
    return actions


def test_a_perfect_evaluator_makes_the_adjusted_result_its_starting_equity():
    """Bear-offs of a few rolls each, played and valued by exact expectimax: the raw results differ from game to game,
    the luck-adjusted result is the starting equity in every game (no variance left)."""
    evaluator = Valued(perfect_value)
    for start in (BG.from_points({2: 1, 4: 1, 5: 1}, {1: 1, 3: 1, 4: 1}), BG.from_points({3: 2, 5: 1}, {2: 2, 6: 1})):
        v0 = perfect_value(start, 0)
        raws = set()
        for seed in range(12):
            actions = _play(evaluator, start, seed)
            end = start
            for a in actions:
                end = end.apply(a)
            raw = end.returns()[0]
            raws.add(raw)
            luck = game_luck(evaluator, BG, actions, start=start)
            assert luck.rolls == sum(1 for s in _states(start, actions) if s.is_chance())
            assert luck.adjusted(0, raw) == pytest.approx(v0, abs=1e-9)
            assert luck.adjusted(1, -raw) == pytest.approx(-v0, abs=1e-9)
        assert raws == {1.0, -1.0}  # the raw result varies; the adjusted one does not


def _states(start: State, actions: list[int]) -> list[State]:
    out = [start]
    for a in actions:
        out.append(out[-1].apply(a))
    return out[:-1]


@pytest.fixture(scope="module")
def td() -> Agent:
    return make_evaluator("td:builtin,ply=0", BG)


@pytest.fixture(scope="module")
def arena_db(tmp_path_factory) -> str:
    """A small arena database of backgammon games: pubeval against td at 0-ply, colour-swapped pairs."""
    db = str(tmp_path_factory.mktemp("luck") / "bg.sqlite")
    argv = ["arena", "--game", "backgammon", "--agents", "pubeval", "td:builtin,ply=0", "--games", "6", "--seed", "3"]
    assert main([*argv, "--db", db, "--no-progress"]) == 0
    return db


def test_batched_luck_is_the_analysis_luck_of_each_roll(td, arena_db):
    """The batched luck (one roll_batch, one network call) equals the analysis' one-roll-at-a-time definition."""
    with Store(arena_db, readonly=True) as store:
        g = store.games()[0]
    rolls = game_rolls(BG, g.actions)
    batched = rolls_luck(td, rolls)
    slow, state = [], BG.initial_state()
    for a in g.actions:
        if state.is_chance() and len(slow) < 12:
            slow.append(roll_luck(td, state, a))
        state = state.apply(a)
    for roll, x, (roller, y) in zip(rolls, batched, slow, strict=False):
        assert roll.roller == roller
        assert x == pytest.approx(y, abs=1e-5)


def test_the_luck_is_cached_once_per_game_and_evaluator(td, arena_db, monkeypatch, capsys):
    with Store(arena_db, readonly=True) as store:
        stored = store.games()
    valued = []
    real = luck_module.games_luck

    def counting(agent, played, progress=None):
        valued.extend(played)
        return real(agent, played, progress)

    monkeypatch.setattr(luck_module, "games_luck", counting)
    first = stored_lucks(td, stored, arena_db)
    assert len(valued) == len(stored) == 6
    again = stored_lucks(td, stored, arena_db)
    assert len(valued) == 6  # the second call reads the cache: nothing valued again
    assert again == first
    with Store(arena_db, readonly=True) as store:
        assert store.version == SCHEMA_VERSION == 5
        assert set(store.lucks(evaluator_key(td), [g.id for g in stored])) == {g.id for g in stored}
    # the table: raw and adjusted ppg, the same pairs; the adjusted mean is the raw less the mean net luck
    line = luck_head_to_head(stored, first)[tuple(sorted(stored[0].agents))]
    assert line.games == 6 and line.unit == "ppg"
    assert line.adjusted[0] == pytest.approx(line.raw[0] - line.luck[0])
    assert main(["ratings", "--db", arena_db, "--pairs", "--luck"]) == 0
    out = capsys.readouterr().out
    assert "luck-adjusted" in out and "raw," in out and "s.e. ÷" in out
    assert len(valued) == 6  # the command read the cache too


def test_an_old_database_gets_the_luck_table_on_open(tmp_path, arena_db):
    """A v4 file: read-only it is read as it is (no cache); opened for writing it is migrated to v5, games intact."""
    old = tmp_path / "v4.sqlite"
    conn = sqlite3.connect(old)
    for v in range(1, 5):
        for step in MIGRATIONS[v]:
            step(conn) if callable(step) else conn.execute(step)
    conn.execute("INSERT INTO meta VALUES ('application', ?)", (APPLICATION,))
    conn.execute("INSERT INTO meta VALUES ('schema_version', '4')")
    with Store(arena_db, readonly=True) as store:
        g = store.games()[0]
    conn.execute(
        "INSERT INTO games (game, run, pairing, game_index, pair, agent0, agent1, seed, opening, moves, actions, players,"
        " move_seconds, payoff0, payoff1, result, started, finished) VALUES"
        " (?, 'r', 0, 0, 0, ?, ?, ?, '[]', ?, ?, ?, '[]', ?, ?, ?, ?, ?)",
        (g.game, *g.agents, g.seed, json.dumps(g.moves), json.dumps(g.actions), json.dumps(g.players), *g.payoffs,
         g.result, g.started, g.finished),
    )  # fmt: skip
    conn.commit()
    conn.close()
    with Store(old, readonly=True) as store:
        assert store.version == 4 and store.lucks("x", [1]) == {} and len(store.games()) == 1
    with Store(old) as store:
        assert store.version == 5
        store.record_lucks("x", [(1, 0.25, -0.5, 40)])
        assert store.lucks("x", [1]) == {1: (0.25, -0.5, 40)} and store.lucks("y", [1]) == {}
        assert store.games()[0].actions == g.actions


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--luck"], "--luck needs --pairs"),
        (["--pairs", "--luck-agent", "pubeval"], "--luck-agent needs --luck"),
        (["--pairs", "--luck", "--game", "tictactoe"], "--luck is for backgammon"),
        (["--pairs", "--luck", "--luck-agent", "nosuch:x"], "unknown agent 'nosuch'"),
        (["--pairs", "--luck", "--luck-agent", "random"], "cannot value the rolls"),
    ],
)
def test_bad_luck_flags_are_one_line_errors(arena_db, capsys, extra, message):
    assert main(["ratings", "--db", arena_db, *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_money_and_match_rolls_are_valued_at_the_stake():
    """Money play: cube x equity, without gammons while the Jacoby rule keeps them out; a match: MWC at the score."""
    money = games.make("backgammon", cube="money")
    agent = make_agent("td:builtin,ply=0", money, seed=0)  # plays its own cube decisions
    actions = _play(agent, money.initial_state(), 4)
    rolls = game_rolls(money, actions)
    assert rolls and {r.kind for r in rolls} <= {"wins", "equity"}
    assert all(r.kind == ("wins" if r.cube == 1 else "equity") for r in rolls)
    match = games.make("backgammon", match=3)
    m_actions = _play(make_agent("td:builtin,ply=0", match, seed=0), match.initial_state(), 5)
    m_rolls = game_rolls(match, m_actions)
    assert {r.kind for r in m_rolls} == {"mwc"}
    td = make_evaluator("td:builtin,ply=0", match)
    luck = rolls_luck(td, m_rolls[:30])
    assert np.all(np.abs(luck) <= 1.0) and np.any(luck != 0)  # MWC luck lies within a match's whole range
    assert isinstance(game_luck(td, money, actions), GameLuck)


def test_mean_luck_is_near_zero_over_games(td, arena_db):
    """Loose: td's luck of every roll of the stored games (several hundred) has mean zero within 4 standard errors,
    and so has each game's net luck for player 0; every seat's luck is the sum of its own rolls'."""
    with Store(arena_db, readonly=True) as store:
        stored = store.games()
    per_roll, net = [], []
    for g in stored:
        rolls = game_rolls(BG, g.actions)
        x = rolls_luck(td, rolls)
        per_roll.extend(x.tolist())
        seats = np.array([r.seat for r in rolls])
        game = game_luck(td, BG, g.actions)
        assert game.luck == pytest.approx((x[seats == 0].sum(), x[seats == 1].sum()))
        net.append(game.luck[0] - game.luck[1])
    per_roll, net = np.array(per_roll), np.array(net)
    assert len(per_roll) > 200
    assert abs(per_roll.mean()) < 4 * per_roll.std(ddof=1) / np.sqrt(len(per_roll))
    assert abs(net.mean()) < 4 * net.std(ddof=1) / np.sqrt(len(net))


def test_the_learners_evaluation_reports_the_luck_adjusted_ppg(tmp_path):
    """ArenaEvaluator(luck=SPEC): each backgammon match's summary carries the luck-adjusted ppg ± s.e. (metrics.jsonl's
    `_ppg_luck`, `_ppg_luck_se`) beside the raw ppg's s.e.; not offered for another game."""
    evaluator = ArenaEvaluator(GameSpec.parse("backgammon"), lambda path: "td:builtin,ply=0", db=tmp_path / "e.sqlite",
                               checkpoints=tmp_path, progress=False, luck="td:builtin,ply=0")  # fmt: skip
    request = EvalRequest(1, Path("unused.pt"), (Opponent("pubeval", 4, spec="pubeval"),), (0,), "t")
    m = evaluator(request).matches["pubeval"]
    assert m.games == 4 and m.luck_ppg is not None and m.ppg_se is not None
    assert np.isfinite(m.luck_ppg[0]) and {"ppg_luck", "ppg_luck_se", "ppg_se"} <= set(m.as_dict())
    with Store(tmp_path / "e.sqlite", readonly=True) as store:
        assert (
            len(store.lucks(evaluator_key(make_evaluator("td:builtin,ply=0", BG)), [g.id for g in store.games()])) == 4
        )
    with pytest.raises(ValueError, match="for backgammon"):
        ArenaEvaluator(GameSpec.parse("tictactoe"), str, db=tmp_path / "t.sqlite", checkpoints=tmp_path, luck="x")


def test_every_learner_passes_its_eval_luck_to_the_evaluator(tmp_path):
    """td's eval_luck, AlphaZero's eval.luck and the deep-RL learners' eval_luck reach the arena evaluator, and the
    deep-RL metrics row carries the luck-adjusted ppg beside the raw one."""
    az = load_config(None, ["game=backgammon", "eval.luck=td:builtin,ply=0"])
    assert az_trainer.make_evaluator(az, tmp_path / "az", progress=False).luck == "td:builtin,ply=0"
    dqn = DQNConfig(game="backgammon", eval_luck="td:builtin,ply=0")
    assert deeprl_trainer.make_evaluator("dqn", dqn, tmp_path / "dqn", None, progress=False).luck == "td:builtin,ply=0"
    with pytest.raises(ValueError, match="for backgammon"):
        az_trainer.make_evaluator(load_config(None, ["eval.luck=td:builtin"]), tmp_path / "ttt", progress=False)
    summary = MatchSummary("pubeval", 3, 0, 1, 2.0, luck_ppg=(0.4, 0.1), ppg_se=0.3)
    row = match_metrics(["pubeval"], EvalReport({"pubeval": summary}))
    assert (row["pubeval_ppg"], row["pubeval_ppg_se"], row["pubeval_ppg_luck"], row["pubeval_ppg_luck_se"]) == (
        0.5, 0.3, 0.4, 0.1,
    )  # fmt: skip


def test_the_luck_adjusted_sprt():
    """MeanSPRT: no verdict before min_pairs; a clear mean accepts H1, a zero mean H0; the LLR is the normal one."""
    rng = random.Random(1)
    for mean, want in ((0.3, "H1"), (-0.1, "H0")):
        test = MeanSPRT(0.0, 0.1, min_pairs=20)
        while test.verdict() is None:
            test.add_pair(rng.gauss(mean, 0.5))
            assert len(test.values) >= 20 or test.verdict() is None
        assert test.verdict() == want
    test = MeanSPRT(0.0, 0.2)
    for x in (0.1, 0.3, 0.5):
        test.add_pair(x)
    assert test.llr == pytest.approx(3 * 0.2 * (0.3 - 0.1) / 0.04)
    with pytest.raises(ValueError, match="ppg1"):
        MeanSPRT(0.1, 0.0)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--game", "backgammon", "--ppg1", "0.2"], "need --luck"),
        (["--game", "tictactoe", "--luck"], "--luck is for backgammon"),
    ],
)
def test_bad_sprt_luck_flags_are_one_line_errors(tmp_path, capsys, extra, message):
    argv = ["arena", "sprt", "pubeval", "random", *extra, "--db", str(tmp_path / "s.sqlite"), "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_an_sprt_on_the_luck_adjusted_ppg_runs(tmp_path, capsys):
    argv = ["arena", "sprt", "td:builtin,ply=0", "pubeval", "--game", "backgammon", "--luck", "--max-pairs", "2"]
    assert main([*argv, "--db", str(tmp_path / "s.sqlite"), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "luck-adjusted ppg (luck by td:builtin,ply=0)" in out and "pairs 2, luck-adjusted ppg" in out
    assert "undecided after 2 pairs" in out
