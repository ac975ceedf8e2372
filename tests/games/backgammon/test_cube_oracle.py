"""GNU Backgammon as the oracle of the cube decisions issue 44 found wrong: post-Crawford and bear-off.

Each test feeds gnubg's own 0-ply probabilities (where ours would use a network's) to
games.backgammon.equity and compares the decision, and the equities, with gnubg's `cube` answer
(selfplay.baselines.gnubg: cubeful, 0-ply). Skipped without gnubg; the facts these pin are also
in test_equity.py as numbers.
"""

import random

import pytest

import games
from games.backgammon import bearoff, bearoff2
from games.backgammon.equity import Probabilities, analyse, position_efficiency
from games.base import sample_outcome
from selfplay.baselines.gnubg import cube_info, eval_context, gnubg_board, gnubg_cube_words
from tests.gnubg_testing import needs_gnubg

pytestmark = needs_gnubg

CUBEFUL = {**eval_context(0), "cubeful": 1}


def gnubg_answer(gnubg, state) -> tuple[dict, Probabilities]:
    """gnubg's cube analysis and its cubeless 0-ply probabilities for the player on roll."""
    answer = gnubg.cube(gnubg_board(state), cube_info(state), CUBEFUL)
    probs = Probabilities(*gnubg.probabilities(gnubg_board(state), eval_context(0), cube_info(state)))
    return answer, probs


def ours(state, probs: Probabilities):
    """Our analysis of `state` from `probs`, at the engine's cube efficiency."""
    return analyse(state, probs, position_efficiency(state.boards[state.turn], state.boards[1 - state.turn]))


def words(analysis) -> tuple[bool, str]:
    """(double?, reply) in gnubg_cube_words' terms."""
    return analysis.should_double, "beaver" if analysis.beaver else "take" if analysis.should_take else "drop"


def random_positions(n: int, seed: int) -> list[str]:
    """Position IDs of `n` positions with a player about to roll, met in uniformly random cubeless games."""
    game, rng, out = games.make("backgammon"), random.Random(seed), []
    while len(out) < n:
        state = game.initial_state()
        while not state.is_terminal() and len(out) < n:
            if state.is_chance():
                if state.turn >= 0 and rng.random() < 0.1:
                    out.append(state.position_id())
                state = state.apply(sample_outcome(state, rng))
            else:
                state = state.apply(rng.choice(state.legal_actions()))
    return out


def random_home(rng: random.Random, most: int) -> dict[int, int]:
    """A home board of 1..`most` checkers on random points."""
    points: dict[int, int] = {}
    for _ in range(rng.randint(1, most)):
        p = rng.randint(1, 6)
        points[p] = points.get(p, 0) + 1
    return points


@pytest.fixture(scope="module")
def four_checkers():
    """The two-sided database up to 4 checkers a side, built here (2 s) instead of the full one (15 s)."""
    cubeless, nd = bearoff2.build(4)
    return {p: i for i, p in enumerate(bearoff.positions(4))}, cubeless, nd


def test_the_issue_positions_get_gnubgs_decisions(gnubg, four_checkers, monkeypatch):
    # The post-Crawford trailer too good to double, and the two-sided bear-off redouble/pass.
    monkeypatch.setattr(bearoff2, "database", lambda max_checkers=4: four_checkers)
    for spec, text in [
        ({"match": 5}, "w14DwAX3PQAAAA:cAmgAEAAGAAE"),
        ({"cube": "money", "jacoby": False}, "qAAA4AIAAAAAAA:AgEAAAAAAAAE"),
    ]:
        state = games.make("backgammon", **spec).parse_position(text)
        answer, probs = gnubg_answer(gnubg, state)
        assert words(ours(state, probs)) == gnubg_cube_words(answer["action"]), (text, answer)


def test_post_crawford_trailer_decisions_equal_gnubgs(gnubg):
    # 2- to 5-away trailers against a 1-away leader after the Crawford game, on 100 random boards:
    # the automatic double whatever the equities disagreed with gnubg on 31 of 200 such boards.
    match5 = games.make("backgammon", match=5)
    checked = 0
    for i, pid in enumerate(random_positions(100, seed=7)):
        away = 2 + i % 4
        state = match5.from_position_id(pid, score=(5 - away, 4))
        if state.cube is None or state.cube.decision != "double" or state.turn != 0:
            continue
        answer, probs = gnubg_answer(gnubg, state)
        mine = ours(state, probs)
        assert mine.should_double == gnubg_cube_words(answer["action"])[0], (pid, away, answer, mine)
        checked += 1
    assert checked >= 80


def check_two_sided(gnubg, n: int, most: int, seed: int) -> None:
    """`n` random two-sided bear-offs (<= `most` checkers a side), money and match: gnubg's decisions and equities."""
    rng = random.Random(seed)
    for _ in range(n):
        own, opp = random_home(rng, most), random_home(rng, most)
        cube, owner = rng.choice([(1, None), (2, 0)])
        if rng.random() < 0.5:
            game, score = games.make("backgammon", cube="money", beavers=rng.random() < 0.5), (0, 0)
        else:
            game, score = games.make("backgammon", match=7), rng.choice([(0, 0), (3, 1), (4, 2), (2, 4), (5, 5)])
        state = game.from_points(own, opp, cube_value=cube, cube_owner=owner, score=score)
        if state.cube is None or state.cube.decision != "double":
            continue  # a dead cube at this score
        answer, probs = gnubg_answer(gnubg, state)
        mine = ours(state, probs)
        assert words(mine) == gnubg_cube_words(answer["action"]), (own, opp, score, cube, owner, answer, mine)
        if "mwc" in answer:
            theirs = answer["mwc"][1:]
            got = (mine.no_double, mine.take, mine.drop)
        else:  # gnubg's money equities are per cube and its take is before any beaver
            theirs = answer["cube"][1:]
            got = (mine.no_double / cube, mine.take / cube / (2 if mine.beaver else 1), mine.drop / cube)
        assert got == pytest.approx(theirs, abs=5e-4), (own, opp, score, cube, owner, answer, mine)


def test_small_two_sided_bearoff_decisions_equal_gnubgs(gnubg, four_checkers, monkeypatch):
    # Janowski at the race efficiency missed gnubg's exact values by up to 0.47 points in money play.
    monkeypatch.setattr(bearoff2, "database", lambda max_checkers=4: four_checkers)
    check_two_sided(gnubg, n=60, most=4, seed=44)


@pytest.mark.slow
def test_two_sided_bearoff_decisions_equal_gnubgs_up_to_six_checkers(gnubg):
    # The full database (built in about 15 s on first use and cached), against gnubg's gnubg_ts0.bd range.
    check_two_sided(gnubg, n=300, most=6, seed=46)


def test_one_sided_bearoff_janowski_equals_gnubgs(gnubg):
    # Both sides home with more than 6 checkers: Janowski at gnubg's rOSCubeX 0.6, money and match.
    rng, checked = random.Random(60), 0
    for k in range(20):
        own, opp = random_home(rng, 15), random_home(rng, 15)
        if max(sum(own.values()), sum(opp.values())) <= bearoff2.MAX_CHECKERS:
            continue
        game = games.make("backgammon", cube="money") if k % 2 else games.make("backgammon", match=7)
        state = game.from_points(own, opp, score=(0, 0) if k % 2 else (2, 3))
        answer, probs = gnubg_answer(gnubg, state)
        mine = ours(state, probs)
        theirs = answer["mwc"][1:] if "mwc" in answer else answer["cube"][1:]
        factor = 2 if mine.beaver else 1
        got = (mine.no_double, mine.take / factor, mine.drop)
        assert got == pytest.approx(theirs, abs=2e-4), (own, opp, answer, mine)
        assert words(mine) == gnubg_cube_words(answer["action"]), (own, opp, answer, mine)
        checked += 1
    assert checked >= 10
