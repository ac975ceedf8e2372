"""The exact two-sided bear-off database (games/backgammon/bearoff2.py) against hand-traced cube play.

Boards are drawn from the side on roll (X) with its home board below, as gnubg draws them; gnubg's
own figures for the issue-44 position are pinned in test_equity.py and checked live in
test_cube_oracle.py.
"""

import numpy as np
import pytest

from games.backgammon import bearoff
from games.backgammon import bearoff2 as b2

CENTRE, OWNED, OPPONENT = b2.CENTRE, b2.OWNED, b2.OPPONENT


def home(points: dict[int, int]) -> tuple[int, ...]:
    """A home board (checkers on points 1..6) from {point: checkers}."""
    return tuple(points.get(p, 0) for p in range(1, 7))


@pytest.fixture(scope="module")
def small() -> tuple[dict[tuple[int, ...], int], np.ndarray, np.ndarray]:
    """The database up to 2 checkers a side: (index, cubeless, nd)."""
    cubeless, nd = b2.build(2)
    return {p: i for i, p in enumerate(bearoff.positions(2))}, cubeless, nd


def entry(db, own: dict[int, int], opp: dict[int, int]) -> tuple[float, float, float, float]:
    """(cubeless, centred, owned, opponent-owned) of X (`own`) on roll against O (`opp`)."""
    index, cubeless, nd = db
    i, j = index[home(own)], index[home(opp)]
    return cubeless[i, j], nd[CENTRE, i, j], nd[OWNED, i, j], nd[OPPONENT, i, j]


def test_last_roll_double_is_a_take_at_exactly_25_percent(small):
    """X on its 6-point, O on its 1-point: X's last roll.

    +13-14-15-16-17-18------19-20-21-22-23-24-+
    |                  |   |                O |
    |                  |   | X                |
    +12-11-10--9--8--7-------6--5--4--3--2--1-+

    X misses only with 11, 21, 31, 41, 32 (9 of 36: under 6 pips), so P(win) = 3/4 and every cube
    state is worth 3/4 - 1/4 = 1/2: no later cube turn is left to use. A double/take is worth
    2 x 1/2 = 1, the drop's point: O's take point is 25 %, exactly its chance.
    """
    cubeless, centre, owned, opponent = entry(small, {6: 1}, {1: 1})
    assert (cubeless, centre, owned, opponent) == pytest.approx((0.5, 0.5, 0.5, 0.5), abs=1e-12)
    assert 2 * opponent == pytest.approx(1.0)


def test_the_opponents_access_to_the_cube_costs_the_roller_its_recube_vig(small):
    """X and O each with one checker on the 6-point, X on roll.

    +13-14-15-16-17-18------19-20-21-22-23-24-+
    |                  |   | O                |
    |                  |   | X                |
    +12-11-10--9--8--7-------6--5--4--3--2--1-+

    X bears off with 27 of 36 rolls; a miss leaves it on the 1..3-point, sure to finish next
    time. After a miss O has its last roll at 3/4: with the cube (centred or O's) O doubles and
    X is indifferent between take (2 x -1/2) and drop (-1), so O collects a full point; without
    it O's equity is only 3/4 - 1/4 = 1/2. Cubeless: X wins 3/4 + 1/4 x 1/4 = 13/16 (0.625);
    owning the cube: 3/4 - 1/4 x 1/2 = 0.625; centred or O's: 3/4 - 1/4 x 1 = 0.5.
    """
    cubeless, centre, owned, opponent = entry(small, {6: 1}, {6: 1})
    assert cubeless == pytest.approx(0.625)
    assert owned == pytest.approx(0.625)
    assert centre == pytest.approx(0.5) and opponent == pytest.approx(0.5)


def test_a_sure_win_is_worth_exactly_one_point(small):
    # Two checkers on the 1-point come off with every roll: whole-number roll weights keep it 1.0,
    # not 1 + 2e-16, so a double's drop (1.0) ties the no double exactly.
    assert entry(small, {1: 2}, {6: 2}) == (1.0, 1.0, 1.0, 1.0)


def test_smaller_databases_are_the_corner_of_larger_ones(small):
    # A side never gains checkers, so positions with <= 1 checker a side solve the same either way.
    index, cubeless, nd = small
    c1, nd1 = b2.build(1)
    rows = [index[p] for p in bearoff.positions(1)]
    assert np.array_equal(cubeless[np.ix_(rows, rows)], c1)
    assert np.array_equal(nd[:, rows][:, :, rows], nd1)


def test_cube_access_is_never_worth_less_and_values_stay_within_one_cube():
    # Owning the cube beats sharing it, which beats the opponent owning it (each adds options for
    # the roller only); with optimal takes and drops no side ever wins or loses more than the cube.
    cubeless, nd = b2.build(3)
    live = np.ones(cubeless.shape, dtype=bool)
    live[0, :] = live[:, 0] = False  # the empty side: the game is over
    centre, owned, opponent = nd[CENTRE][live], nd[OWNED][live], nd[OPPONENT][live]
    assert np.all(owned >= centre - 1e-12) and np.all(centre >= opponent - 1e-12)
    assert np.all(np.abs(nd[:, live]) <= 1.0 + 1e-12) and np.all(np.abs(cubeless[live]) <= 1.0 + 1e-12)


def test_in_database_needs_both_sides_home_with_one_to_six_checkers():
    def board(points: dict[int, int]) -> tuple[int, ...]:
        return (15 - sum(points.values()), *(points.get(i, 0) for i in range(1, 26)))

    assert b2.in_database(board({6: 6}), board({1: 1}))
    assert not b2.in_database(board({6: 7}), board({1: 1}))  # 7 checkers: the one-sided class
    assert not b2.in_database(board({7: 1}), board({1: 1}))  # a checker outside the home board
    assert not b2.in_database(board({}), board({1: 1}))  # a side already off: the game is over


def test_database_is_built_then_read_from_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SELFPLAY_CACHE_DIR", str(tmp_path))
    b2.database.cache_clear()
    try:
        index, cubeless, nd = b2.database(2)
        assert b2.cache_path(2).exists()
        b2.database.cache_clear()
        _, cubeless2, nd2 = b2.database(2)  # read back: float32 on disk
        assert np.allclose(cubeless, cubeless2, atol=1e-6) and np.allclose(nd, nd2, atol=1e-6)
        assert b2.equities(home({6: 1}), home({6: 1}), 2) == pytest.approx((0.625, 0.5, 0.625, 0.5), abs=1e-6)
    finally:
        b2.database.cache_clear()


def test_corrupt_cache_file_is_one_clear_error(tmp_path):
    path = tmp_path / "bearoff-ts2.npz"
    path.write_bytes(b"not a database")
    with pytest.raises(bearoff.BearoffError, match="not a selfplay two-sided bear-off database"):
        b2.load(path, 2)
