"""The one-sided bear-off database: hand-computed entries, its invariants, its cache, and gnubg's own database."""

import functools
import math
import re
import subprocess
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from games.backgammon import bearoff as bo
from games.backgammon import encode_position_id

BEAROFFDUMP = Path("/usr/games/bearoffdump")
GNUBG_OS = Path("/usr/share/gnubg/gnubg_os0.bd")


@functools.cache
def small() -> tuple[dict, np.ndarray, np.ndarray]:
    """The database up to 6 checkers (built here, not cached): (index, dist, mean)."""
    order, dist, mean = bo.build(6)
    return {p: i for i, p in enumerate(order)}, dist, mean


def dist36(points: tuple[int, ...]) -> list[Fraction]:
    """The entry's probabilities in 36ths, rounded to 1/1000 of a 36th (exact for these one-roll cases)."""
    index, dist, _ = small()
    return [Fraction(round(p * 36 * 1000), 1000) for p in dist[index[points]]]


def test_positions_are_indexed_combinatorially():
    assert bo.count_positions(15) == 54264
    assert len(bo.positions(15)) == 54264 and len(set(bo.positions(15))) == 54264
    assert bo.positions(1) == [(0,) * 6, (0, 0, 0, 0, 0, 1), (0, 0, 0, 0, 1, 0), (0, 0, 0, 1, 0, 0),
                               (0, 0, 1, 0, 0, 0), (0, 1, 0, 0, 0, 0), (1, 0, 0, 0, 0, 0)]  # fmt: skip


def test_empty_position_needs_zero_rolls():
    index, dist, mean = small()
    assert dist[index[(0,) * 6], 0] == 1.0 and mean[index[(0,) * 6]] == 0.0


# One checker on point k, by hand: it is off in one roll unless the roll's pips fall short of k
# (a checker can always move or bear off, so one more roll always finishes it).
#   1, 2, 3: every roll (1-1 moves 4 pips) -> 36/36.
#   4: only 2-1 (2 ways, 3 pips) fails -> 34/36, 2/36.
#   5: 2-1, 3-1 (2 ways each) and 1-1 (4 pips) fail -> 31/36, 5/36.
#   6: 2-1, 3-1, 4-1, 3-2 (2 ways each) and 1-1 fail -> 27/36, 9/36 (gnubg: 75%, 25%).
@pytest.mark.parametrize(
    "point, one_roll", [(1, 36), (2, 36), (3, 36), (4, 34), (5, 31), (6, 27)], ids=lambda v: str(v)
)
def test_one_checker_on_each_point(point, one_roll):
    pos = tuple(1 if k == point else 0 for k in range(1, 7))
    got = dist36(pos)
    assert got[:3] == [0, one_roll, 36 - one_roll] and not any(got[3:])
    _, _, mean = small()
    assert mean[small()[0][pos]] == pytest.approx(1 + (36 - one_roll) / 36)


def test_two_checkers_on_the_one_point_take_one_roll():
    assert dist36((2, 0, 0, 0, 0, 0))[:2] == [0, 36] and not any(dist36((2, 0, 0, 0, 0, 0))[2:])


def test_two_checkers_on_the_six_point():
    # By hand: one roll only with 6-6, 5-5, 4-4, 3-3 (four dice of 3+ take both checkers off);
    # 2-2 moves 8 of the 12 pips and no non-double moves 12 -> 4/36. The rest of the distribution
    # depends on the best play after each small roll and is pinned by gnubg's database below.
    index, dist, mean = small()
    got = dist36((0, 0, 0, 0, 0, 2))
    assert got[:2] == [0, 4]
    i = index[(0, 0, 0, 0, 0, 2)]
    assert mean[i] == pytest.approx(float(dist[i] @ np.arange(dist.shape[1])))


@pytest.mark.parametrize("checkers", [1, 2, 3, 4, 5, 6])
def test_checkers_on_the_one_point_follow_the_closed_form(checkers):
    # Every die bears off one checker from the 1-point, so no play is a choice: a roll is 2 dice, or
    # 4 with a double (1/6). Done within n rolls iff 2n + 2K >= checkers, K ~ Binomial(n, 1/6).
    def within(n: int) -> Fraction:
        return sum(
            (
                math.comb(n, k) * Fraction(1, 6) ** k * Fraction(5, 6) ** (n - k)
                for k in range(n + 1)
                if 2 * n + 2 * k >= checkers
            ),
            Fraction(0),
        )

    index, dist, _ = small()
    row = dist[index[(checkers, 0, 0, 0, 0, 0)]]
    for n in range(len(row)):
        exact = within(n) - within(n - 1) if n else within(0)
        assert row[n] == pytest.approx(float(exact), abs=1e-12), n


def test_distributions_sum_to_one_and_match_their_means():
    _, dist, mean = small()
    assert np.all(dist >= 0)
    np.testing.assert_allclose(dist.sum(axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(dist @ np.arange(dist.shape[1]), mean, atol=1e-12)


def test_adding_a_checker_never_lowers_the_expected_rolls():
    index, _, mean = small()
    for pos, i in index.items():
        if sum(pos) == 6:
            continue
        for k in range(6):
            more = pos[:k] + (pos[k] + 1,) + pos[k + 1 :]
            assert mean[index[more]] >= mean[i] - 1e-12, (pos, k)


def test_home_plays_are_the_engines_plays():
    # The build's own generator against the engine's plays(): every position up to 5 checkers, 200 seeded larger ones.
    order = bo.positions(15)
    rng = np.random.default_rng(7)
    sample = bo.positions(5) + [order[i] for i in rng.choice(len(order), 200, replace=False)]
    for points in sample:
        for d1, d2, _ in bo.ROLLS:
            assert bo.home_plays(points, d1, d2) == sorted(set(bo.home_afterstates(points, d1, d2))), (points, d1, d2)


def test_build_chooses_as_a_search_over_every_play_would():
    # The build picks each roll's play through the best board after each die; a plain minimum over every
    # listed play (the reference below, ties to the lowest index) must give the same database.
    order = bo.positions(6)
    index = {p: i for i, p in enumerate(order)}
    mean = np.zeros(len(order))
    dist = np.zeros((len(order), 20))  # 6 checkers: at most 36 pips, at most 19 rolls
    dist[0, 0] = 1.0
    for i in sorted(range(len(order)), key=lambda i: sum((k + 1) * n for k, n in enumerate(order[i]))):
        if i == 0:
            continue
        for d1, d2, w in bo.ROLLS:
            chosen = min((mean[index[a]], index[a]) for a in bo.home_plays(order[i], d1, d2))[1]
            dist[i, 1:] += w / 36 * dist[chosen, :-1]
            mean[i] += w / 36 * mean[chosen]
        mean[i] += 1.0
    _, built, built_mean = small()
    np.testing.assert_allclose(built_mean, mean, rtol=0, atol=1e-12)
    assert not dist[:, built.shape[1] :].any()
    np.testing.assert_allclose(built, dist[:, : built.shape[1]], rtol=0, atol=1e-12)


def test_database_is_built_then_read_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SELFPLAY_CACHE_DIR", str(tmp_path))
    bo.database.cache_clear()
    try:
        index, dist, mean = bo.database(3)
        path = bo.cache_path(3)
        assert path == tmp_path / "bearoff-os3.npz" and path.exists()
        assert not list(tmp_path.glob("*.tmp"))
        bo.database.cache_clear()
        _, dist2, mean2 = bo.database(3)
        np.testing.assert_array_equal(dist, dist2)
        np.testing.assert_array_equal(mean, mean2)
        assert dist[index[(0, 0, 0, 0, 0, 1)], 1] == pytest.approx(0.75)
    finally:
        bo.database.cache_clear()


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("SELFPLAY_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert bo.cache_dir() == tmp_path / "selfplay"
    monkeypatch.setenv("SELFPLAY_CACHE_DIR", str(tmp_path / "x"))
    assert bo.cache_dir() == tmp_path / "x"


def test_corrupt_cache_file_is_one_clear_error(tmp_path):
    path = tmp_path / "bearoff-os3.npz"
    path.write_bytes(b"not a database")
    with pytest.raises(bo.BearoffError, match=r"is not a selfplay bear-off database \(delete it and it is rebuilt\)"):
        bo.load(path, 3)
    _, dist, mean = bo.build(3)
    bo.save(path, 3, dist, mean * 2)
    with pytest.raises(bo.BearoffError, match="do not match their means"):
        bo.load(path, 3)
    bo.save(path, 3, dist, mean)
    with pytest.raises(bo.BearoffError, match="expected 1 for 4"):
        bo.load(path, 4)


@pytest.mark.parametrize(
    "points, message",
    [
        ((1, 2, 3), "6 counts"),
        ((0, 0, 0, 0, 0, -1), "ints >= 0"),
        ((5, 5, 5, 1, 0, 0), "at most 15"),
        ({7: 1}, "points are 1..6"),
    ],
)
def test_bad_positions_are_refused_in_one_line(points, message):
    with pytest.raises(bo.BearoffError, match=message):
        bo.as_points(points)


def test_as_points_reads_dicts():
    assert bo.as_points({6: 2, 1: 1}) == (1, 0, 0, 0, 0, 2)


def gnubg_entry(points: tuple[int, ...]) -> tuple[dict[int, float], float]:
    """gnubg's own one-sided database entry via `bearoffdump`: ({rolls: probability in %}, mean rolls)."""
    board = (0, *points, *([0] * 19))
    pid = encode_position_id(board, board)
    out = subprocess.run(
        [str(BEAROFFDUMP), str(GNUBG_OS), "-p", pid], capture_output=True, text=True, check=True, timeout=30
    ).stdout
    table = out.split("Bearing off")[1].split("Average rolls")[0]
    probs = {int(m.group(1)): float(m.group(2)) for m in re.finditer(r"^\s*(\d+)\t\s*([\d.]+)\t", table, re.M)}
    mean = float(re.search(r"^Mean\t\s*([\d.]+)", out, re.M).group(1))
    return probs, mean


def assert_matches_gnubg(points: tuple[int, ...], row: np.ndarray, mean: float) -> None:
    """Our entry (probabilities [N], mean) equals gnubg's, which stores each probability in 1/65535ths."""
    probs, gnubg_mean = gnubg_entry(points)
    assert mean == pytest.approx(gnubg_mean, abs=1e-3), points
    for n, p in enumerate(row):
        # gnubg stores 1/65535ths and is off by up to a few of them (15 on the 1-point: 45.766 % for
        # 7 rolls where the closed form gives 45.769 %); rows it omits hold under a unit.
        assert p * 100 == pytest.approx(probs.get(n, 0.0), abs=1e-2), (points, n)
    assert set(probs) <= set(range(len(row))), points


needs_gnubg = pytest.mark.skipif(
    not (BEAROFFDUMP.exists() and GNUBG_OS.exists()), reason="gnubg's bearoffdump is not installed"
)


@needs_gnubg
@pytest.mark.parametrize(
    "points",
    [
        (0, 0, 0, 0, 0, 1),
        (0, 0, 0, 0, 0, 2),
        (0, 0, 1, 0, 0, 2),
        (1, 1, 1, 1, 1, 1),
        (0, 0, 0, 3, 0, 3),
        (2, 0, 2, 0, 0, 2),
    ],
)
def test_entries_match_gnubg_os_database(points):
    index, dist, mean = small()
    assert_matches_gnubg(points, dist[index[points]], mean[index[points]])


@needs_gnubg
@pytest.mark.slow
def test_full_database_matches_gnubg(tmp_path, monkeypatch):
    # The full build (about 6 s) into a fresh cache, then 15 on the 6-point and 150 seeded positions.
    monkeypatch.setenv("SELFPLAY_CACHE_DIR", str(tmp_path))
    bo.database.cache_clear()
    try:
        order = bo.positions(15)
        rng = np.random.default_rng(18)
        sample = [(0, 0, 0, 0, 0, 15), (15, 0, 0, 0, 0, 0)] + [order[i] for i in rng.choice(len(order), 150)]
        for points in sample:
            assert_matches_gnubg(points, bo.bearoff_distribution(points), bo.expected_rolls(points))
        assert bo.cache_path(15).exists()
    finally:
        bo.database.cache_clear()


def board(points: dict[int, int]) -> tuple[int, ...]:
    """A side's 26 counts (0 = off, 1-24, 25 = bar) from {point: checkers}; the rest borne off."""
    return (15 - sum(points.values()), *(points.get(i, 0) for i in range(1, 26)))


@pytest.fixture
def small_db(tmp_path, monkeypatch):
    """Races read the 6-checker database, built into a temporary cache."""
    monkeypatch.setenv("SELFPLAY_CACHE_DIR", str(tmp_path))
    real = bo.race_win_probability
    monkeypatch.setattr(bo, "race_win_probability", lambda a, b: real(a, b, max_checkers=6))
    return bo.race_win_probability


def test_race_win_probabilities_by_hand(small_db):
    # on roll: a checker on its 6-point (off in one roll 27/36, else two); other: one on its 1-point
    assert small_db(board({6: 1}), board({1: 1})) == pytest.approx(27 / 36)
    # a checker on the 1-point is off with any roll: the side on roll always wins
    assert small_db(board({1: 1}), board({1: 1})) == pytest.approx(1.0)
    # 6-point (27/36 in one roll) against 5-point (31/36): on roll wins now, or both need two and it goes first
    assert small_db(board({6: 1}), board({5: 1})) == pytest.approx(27 / 36 + 9 / 36 * 5 / 36)
    # two on the 6-point (one roll only with 6-6 5-5 4-4 3-3) against one on the 1-point: 4/36
    assert small_db(board({6: 2}), board({1: 1})) == pytest.approx(4 / 36)


def test_the_game_reads_exact_race_values_where_the_database_applies(small_db):
    import games

    bg = games.make("backgammon")
    #  X (on roll): one checker on its 6-point     O: one on its 5-point; both have borne off 14
    state = bg.from_points({6: 1}, {5: 1})  # X (player 0) on roll, before the roll
    p = 27 / 36 + 9 / 36 * 5 / 36
    assert bg.exact_value(state, 0) == pytest.approx(2 * p - 1)
    assert bg.exact_value(state, 1) == pytest.approx(1 - 2 * p)
    o_on_roll = bg.from_points({5: 1}, {6: 1}, player=1)
    assert bg.exact_value(o_on_roll, 1) == pytest.approx(2 * (31 / 36 + 5 / 36 * 9 / 36) - 1)  # O on roll, 5-point
    # not in the database: a checker outside home, nothing borne off (gammons), or the dice already rolled
    assert bg.exact_value(bg.from_points({7: 1}, {5: 1}), 0) is None
    assert bg.exact_value(bg.from_points({6: 1}, {1: 15}), 0) is None
    assert bg.exact_value(bg.from_points({6: 1}, {5: 1}, dice=(2, 1)), 0) is None


def test_a_missing_database_is_built_by_one_process_while_the_others_wait(tmp_path):
    import threading
    import time

    from games.backgammon.bearoff import building

    path = tmp_path / "db.npz"
    order = []

    def first():
        with building(path) as missing:
            assert missing
            time.sleep(0.3)  # building: the other one waits on the lock
            path.write_bytes(b"built")
            order.append("built")

    t = threading.Thread(target=first)
    t.start()
    time.sleep(0.05)
    with building(path) as missing:
        order.append("second")
        assert not missing  # it waited for the first and finds the file: nothing to build
    t.join()
    assert order == ["built", "second"]
