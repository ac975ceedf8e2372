"""games.backgammon.equity against textbook cube theory and the published Kazaross-XG2 table.

Sources: Rick Janowski, "Take-Points in Money Games" (1993) for the money formulas; the
last-roll rules (double above 50 %, take with 25 %) follow from a dead cube without gammons;
the match figures are the Kazaross-XG2 table's own entries (gnubg ships the XML).
"""

import json
import os
from pathlib import Path

import pytest

import games
from games.backgammon import bearoff, bearoff2
from games.backgammon.equity import (
    DOUBLE_DROP,
    DOUBLE_TAKE,
    NO_DOUBLE,
    BearoffEquities,
    MatchEquityTable,
    MatchScore,
    Probabilities,
    analyse,
    cube_efficiency,
    exact_money_cube,
    finishes_next_roll,
    last_roll,
    match_cube,
    match_points,
    match_take_point,
    money_cube,
    money_equity,
    money_points,
    no_contact,
    position_efficiency,
    race_efficiency,
)

P = Probabilities
MET_XML = Path("/usr/share/gnubg/met/Kazaross-XG2.xml")


def board(points: dict[int, int]) -> tuple[int, ...]:
    """A side's 26 counts (own frame): index 0 borne off, 25 the bar."""
    b = [0] * 26
    for p, n in points.items():
        b[p] = n
    b[0] = 15 - sum(b)
    return tuple(b)


# -- money: Janowski --------------------------------------------------------------------------------


def test_gammonless_points_are_janowskis_published_figures():
    # W = L = 1: dead cube (x = 0) take 25 %, double 50 %, cash 75 %; fully live (x = 1) take 20 %, cash 80 %.
    dead, live = money_points(P(0.6), 0.0), money_points(P(0.6), 1.0)
    assert (dead.take, dead.double, dead.cash) == pytest.approx((0.25, 0.5, 0.75))
    assert (live.take, live.double, live.cash) == pytest.approx((0.20, 0.8, 0.8))
    # x = 2/3, Janowski's middle-game example: take (L - 1/2) / (W + L + x/2) = 0.5 / (7/3) = 3/14.
    assert money_points(P(0.6), 2 / 3).take == pytest.approx(3 / 14)


def test_gammons_move_the_take_point_as_janowski_says():
    # The doubler wins a gammon in 20 % of its wins, so the taker's L = 1.2: the dead take point
    # rises from 25 % to (1.2 - 0.5) / (1 + 1.2) = 31.8 %, the live one to 0.7 / 2.7 = 25.9 %.
    taker = P(0.75, win_gammon=0.15).flipped()
    assert taker.L == pytest.approx(1.2)
    assert money_points(taker, 0.0).take == pytest.approx(0.7 / 2.2)
    assert money_points(taker, 1.0).take == pytest.approx(0.7 / 2.7)


@pytest.mark.parametrize(
    ("p", "decision"),
    [
        (0.45, "no double, beaver"),  # under 50 %: no double; the taker's equity is positive: beaver
        (0.55, "double, take"),  # last roll above 50 %: double; the taker has 45 % > 25 %: take
        (0.74, "double, take"),
        (0.76, "double, drop"),  # the taker has 24 % < 25 %: drop
    ],
)
def test_last_roll_money_decisions(p, decision):
    # A last roll: the cube is dead (x = 0) and there are no gammons.
    assert money_cube(P(p), 1, "centre", 0.0, jacoby=True, beavers=True).decision == decision


def test_last_roll_equities_are_exact():
    # 20 of 36 rolls win: no double = 2p - 1, double/take = 2(2p - 1), double/drop = 1.
    p = 20 / 36
    a = money_cube(P(p), 1, "centre", 0.0)
    assert a.as_dict() == pytest.approx({NO_DOUBLE: 2 * p - 1, DOUBLE_TAKE: 4 * p - 2, DOUBLE_DROP: 1.0})


def test_too_good_to_double_when_the_gammon_is_worth_more_than_the_point():
    # 90 % wins, two thirds of them gammons, no losing gammons: cubeless equity 1.4 > 1 (owned cube).
    gammonish = P(0.9, win_gammon=0.6)
    assert gammonish.equity() == pytest.approx(1.4)
    a = money_cube(gammonish, 2, "me", cube_efficiency(race=False))
    assert a.too_good and not a.should_double and a.decision == "too good to double, drop"
    assert money_points(gammonish, 0.68).too_good < 0.9
    # The same chances without the gammons: a double and a drop.
    assert money_cube(P(0.9), 2, "me", 0.68).decision == "double, drop"


def test_jacoby_makes_gammons_worthless_before_the_first_double():
    gammonish = P(0.9, win_gammon=0.6)
    centred = money_cube(gammonish, 1, "centre", 0.68, jacoby=True)
    assert centred.decision == "double, drop"  # playing on wins at most 1 with the cube centred
    assert money_equity(gammonish, "centre", 0.0, jacoby=True) == pytest.approx(0.8)  # 2p - 1


def test_live_cube_equity_is_janowskis_piecewise_line():
    # Owned cube, fully live: E = p(W + L + 1/2) - L below the cash point (Janowski, eq. for the owner).
    p = P(0.5, win_gammon=0.1, lose_gammon=0.05)
    w, l = p.W, p.L  # noqa: E741
    assert money_equity(p, "me", 1.0) == pytest.approx(0.5 * (w + l + 0.5) - l)
    assert money_equity(p, "opponent", 1.0) == pytest.approx(0.5 * (w + l + 0.5) - l - 0.5)
    assert money_equity(p, "me", 0.0) == pytest.approx(p.equity())


def test_race_efficiency_is_gnubgs():
    assert race_efficiency(30) == 0.6 and race_efficiency(200) == 0.7
    assert race_efficiency(100) == pytest.approx(0.675)
    assert cube_efficiency(race=False) == 0.68


def test_last_roll_detection():
    # The opponent has one checker on its 3-point: any roll (even 2-1) bears it off.
    assert finishes_next_roll(board({3: 1})) and finishes_next_roll(board({2: 1, 1: 1}))
    # On its 4-point a 2-1 fails; two checkers on the 2-point need a 2 and a 2 (3-1 fails).
    assert not finishes_next_roll(board({4: 1})) and not finishes_next_roll(board({2: 2}))
    own = board({6: 1, 5: 1})
    assert no_contact(own, board({1: 1})) and last_roll(own, board({1: 1}))
    assert not last_roll(board({24: 1}), board({1: 1}))  # the roller can still hit: contact


# -- match play: the table and take points ----------------------------------------------------------


def test_met_entries_are_the_published_kazaross_xg2_table():
    met = MatchEquityTable.load()
    assert met.name == "Kazaross XG2 25 point MET" and met.length == 25
    assert met.mwc(1, 2) == 0.67736  # the Crawford game, 1-away against 2-away
    assert met.mwc(2, 1) == pytest.approx(1 - 0.67736, abs=1e-5)
    assert met.mwc(7, 7) == 0.5 and met.mwc(2, 4) == 0.6687
    assert met.mwc(2, 1, post_crawford=True) == 0.48803  # post-Crawford trailer at 2-away
    assert met.mwc(0, 3) == 1.0 and met.mwc(3, -1) == 0.0


@pytest.mark.skipif(not MET_XML.exists(), reason="gnubg's copy of the table is not installed")
def test_met_file_matches_gnubgs_xml():
    import tools.cube_met_convert as convert  # noqa: PLC0415

    ours = json.loads(Path("games/backgammon/data/met-kazaross-xg2.json").read_text())
    theirs = convert.convert(MET_XML)
    assert ours["pre"] == theirs["pre"] and ours["post"] == theirs["post"]


def test_table_is_consistent():
    met = MatchEquityTable.load()
    for i in range(1, 26):
        for j in range(1, 26):
            if i != 1 and j != 1:
                assert met.mwc(i, j) + met.mwc(j, i) == pytest.approx(1.0, abs=2e-5)
            if i < 25:
                assert met.mwc(i, j) >= met.mwc(i + 1, j)  # nearer the goal is never worse


def test_two_away_two_away_take_point():
    # 2-away/2-away: the taker plays the match at DMP after taking; a drop leaves it 2-away
    # against 1-away in the Crawford game: take point = 1 - 0.67736 = 32.3 % (gammons irrelevant).
    met = MatchEquityTable.load()
    assert match_take_point(P(0.5), MatchScore(2, 2), 1, met) == pytest.approx(0.32264)
    assert match_take_point(P(0.5), MatchScore(2, 2), 1, met, live=True) == pytest.approx(0.32264)
    # The doubler's cash point is the other side of the same window: 1 - 32.3 %.
    assert match_points(P(0.5), MatchScore(2, 2), 1, met).cash == pytest.approx(1 - 0.32264)


def test_post_crawford_free_drop_needs_half():
    # The 1-away leader doubled post-Crawford at 2-away: a drop makes it 1-away/1-away (50 %),
    # a take plays one game for the match: the take point is exactly 50 % (the "free drop").
    met = MatchEquityTable.load()
    assert match_take_point(P(0.5), MatchScore(1, 2, post_crawford=True), 1, met) == pytest.approx(0.5)


def test_post_crawford_trailer_doubles_at_once_and_leader_keeps_no_cube():
    met = MatchEquityTable.load()
    trailer = match_cube(P(0.5), MatchScore(3, 1, post_crawford=True), 1, "centre", 0.68, met)
    assert trailer.should_double and trailer.auto_double
    leader = match_cube(P(0.9), MatchScore(1, 3, post_crawford=True), 1, "centre", 0.68, met)
    assert not leader.may_double and not leader.should_double  # winning 1 point already wins the match


def test_crawford_game_has_no_cube_value():
    met = MatchEquityTable.load()
    a = match_cube(P(0.8), MatchScore(2, 1, crawford=True), 1, "centre", 0.68, met)
    assert not a.should_double
    # The 2-away trailer plays the Crawford game out: a single win leads to 1-away/1-away (50 %),
    # a loss loses the match: MWC = 0.8 x 0.5, whatever the cube efficiency.
    assert a.no_double == pytest.approx(0.8 * met.mwc(1, 1, post_crawford=True)) == pytest.approx(0.4)


def test_match_money_like_at_long_scores():
    # At 25-away/25-away a gammonless cube decision is nearly the money one (Janowski take point ~21 %).
    met = MatchEquityTable.load()
    score = MatchScore(25, 25)
    assert match_cube(P(0.70), score, 1, "centre", 0.68, met).decision == "double, take"
    assert match_cube(P(0.60), score, 1, "centre", 0.68, met).decision == "no double, take"
    assert match_cube(P(0.85), score, 1, "centre", 0.68, met).decision == "double, drop"


def test_inconsistent_probabilities_are_refused():
    with pytest.raises(ValueError, match="inconsistent"):
        P(0.5, win_gammon=0.6)
    assert os.path.basename(__file__)  # the module is importable without gnubg


# -- issue 44: gnubg's decisions in the positions an audit found wrong ---------------------------
# The gnubg figures below were read from GNU Backgammon 1.07 (/usr/games/gnubg) by
# selfplay.baselines.gnubg.Gnubg (its `probs` and `cube` requests, 0-ply, cubeful) and checked by hand
# against `gnubg -t` with `set matchid ...`, `set board ...` and `hint` (2-ply gives the same numbers:
# bear-off equities are exact, and the other positions are settled before any search).
# tests/games/backgammon/test_cube_oracle.py asks gnubg again wherever it is installed.


def test_post_crawford_trailer_is_too_good_to_double_with_the_gammon_that_wins_the_match():
    """5-point match, O 2-away against X 1-away after the Crawford game, O on roll (w14DwAX3PQAAAA:cAmgAEAAGAAE).

    +13-14-15-16-17-18------19-20-21-22-23-24-+   X 140 pips, none off: its
    |             X  X |   | X  X           X |   back checkers are out of
    |             X    |   | X  X           X |   contact but far from home
    |                  |   | X                |
    |                  |   |             O    |   O 25 pips, 3 off
    |                  |   |    X     O  O  O |
    |                  |   |    X  X  O  O  O |
    +12-11-10--9--8--7-------6--5--4--3--2--1-+

    gnubg's 0-ply: O wins 100 %, a gammon 99.63 %; "Too good to double, pass": no double 0.99813
    MWC, double/take 1.0, double/pass 0.5. A drop only brings O to 1-away/1-away (50 %), while
    playing on wins the match with the gammon: the automatic post-Crawford double would throw away
    half the match.
    """
    match5 = games.make("backgammon", match=5)
    state = match5.parse_position("w14DwAX3PQAAAA:cAmgAEAAGAAE")
    probs = P(1.0, 0.9962692856788635, 0.0010366833303123713)  # gnubg 0-ply
    a = analyse(state, probs, position_efficiency(state.boards[state.turn], state.boards[1 - state.turn]))
    assert a.auto_double and not a.should_double and a.decision == "too good to double, drop"
    assert (a.no_double, a.take, a.drop) == pytest.approx((0.99813, 1.0, 0.5), abs=1e-4)


def test_post_crawford_trailer_still_doubles_at_once_when_not_too_good():
    # The opening position, X 3-away against O 1-away post-Crawford: gnubg 0-ply probabilities
    # (0.5215, 0.1539, 0.0076, 0.1298, 0.0075) and "Double, take" (no double 0.31289 MWC,
    # double/take 0.33772, double/pass 0.48803).
    met = MatchEquityTable.load()
    probs = P(0.521513819694519, 0.1539212316274643, 0.007563344202935696, 0.12984727323055267, 0.007545731496065855)
    opening = match_cube(probs, MatchScore(3, 1, post_crawford=True), 1, "centre", 0.68, met)
    assert opening.should_double and opening.decision == "double, take"
    assert (opening.no_double, opening.take, opening.drop) == pytest.approx((0.31289, 0.33772, 0.48803), abs=2e-3)
    # Without gammons a win at the cube's value is never worth more than the drop's point, so however
    # strong the 2-away trailer is, the double stays right (here the leader drops: 0.5 MWC, no double 0.45).
    strong = match_cube(P(0.9), MatchScore(2, 1, post_crawford=True), 1, "centre", 0.68, met)
    assert strong.should_double and strong.decision == "double, drop"
    # Gammons to win, but a leader who takes: the double stands (4-away: double/take 0.273 MWC, no double 0.233).
    gammonish = match_cube(P(0.35, 0.2), MatchScore(4, 1, post_crawford=True), 1, "centre", 0.68, met)
    assert gammonish.auto_double and gammonish.should_double and gammonish.decision == "double, take"


def test_bearing_off_uses_gnubgs_one_sided_cube_efficiency():
    """Money, both sides bearing off with 15 checkers, X on roll (bXcPAADb7g4AAA:MAEAAAAAAAAA).

    +13-14-15-16-17-18------19-20-21-22-23-24-+
    |                  |   | O  O  O  O  O  O |   O: 4 3 3 2 2 1 on its 6..1-points (60 pips)
    |                  |   | X  X  X  X  X  X |   X: 3 3 3 2 2 2 on its 6..1-points (57 pips)
    +12-11-10--9--8--7-------6--5--4--3--2--1-+

    gnubg (eval.c: CLASS_BEAROFF1 takes rOSCubeX = 0.6, not the race formula's 0.55 + 0.00125 x 57
    = 0.621): P(win) 0.72660; "Double, take" with no double 0.63447 and double/take 0.74235.
    """
    own, opp = board({6: 3, 5: 3, 4: 3, 3: 2, 2: 2, 1: 2}), board({6: 4, 5: 3, 4: 3, 3: 2, 2: 2, 1: 1})
    x = position_efficiency(own, opp)
    assert x == 0.6 and race_efficiency(57) == pytest.approx(0.62125)
    a = money_cube(P(0.7265980839729309), 1, "centre", x, jacoby=True, beavers=True)
    assert a.decision == "double, take"
    assert (a.no_double, a.take) == pytest.approx((0.6344746, 0.7423512), abs=1e-6)
    # A race with a checker still outside keeps the race formula (58 pips: 0.6225).
    assert position_efficiency(board({7: 1, 6: 2, 5: 3, 4: 3, 3: 2, 2: 2, 1: 2}), opp) == pytest.approx(0.6225)


@pytest.fixture(scope="module")
def four_checkers() -> tuple[dict[tuple[int, ...], int], object, object]:
    """The two-sided database up to 4 checkers a side (a closed corner of the full one: 2 s instead of 15)."""
    cubeless, nd = bearoff2.build(4)
    return {p: i for i, p in enumerate(bearoff.positions(4))}, cubeless, nd


@pytest.fixture
def exact_bearoff(four_checkers, monkeypatch):
    """`analyse` reads the 4-checker database (every position these tests use has at most 4 checkers a side)."""
    monkeypatch.setattr(bearoff2, "database", lambda max_checkers=4: four_checkers)


def test_two_sided_bearoff_redouble_is_a_pass_as_gnubg_says(exact_bearoff):
    """Money, X owns the cube at 4, no Jacoby rule, X on roll (qAAA4AIAAAAAAA:AgEAAAAAAAAE).

    +13-14-15-16-17-18------19-20-21-22-23-24-+
    |                  |   | O  O  O          |   O: its 6-, 5- and 4-points (15 pips)
    |                  |   |                  |
    |                  |   |          X  X    |   X: three on its 2-point, one on its 3-point (9 pips)
    |                  |   |             X    |
    |                  |   |             X    |
    +12-11-10--9--8--7-------6--5--4--3--2--1-+

    gnubg reads its two-sided database ("Evaluator: Bearoff2"): cubeless P(win) 0.773, equity
    +0.546; no double +0.730, double/take +1.036, double/pass +1.000 per cube: "Redouble, pass".
    Janowski at the race efficiency 0.6 on the same P(win) had O take (double/take 0.955 < 1).
    """
    money = games.make("backgammon", cube="money", jacoby=False)
    state = money.parse_position("qAAA4AIAAAAAAA:AgEAAAAAAAAE")
    assert state.cube_value == 4 and state.cube_owner == state.turn == 0
    probs = P(0.7728694677352905)  # gnubg's cubeless P(win): ignored where the exact values apply
    janowski = analyse(state, probs, 0.6, exact=False)
    assert janowski.decision == "double, take" and janowski.take / 4 == pytest.approx(0.9552, abs=1e-4)
    a = analyse(state, probs, 0.6)
    assert a.decision == "double, drop" and not a.should_take
    assert (a.no_double / 4, a.take / 4, a.drop / 4) == pytest.approx((0.72967, 1.03563, 1.0), abs=2e-4)


def test_two_sided_bearoff_in_a_match_takes_gnubgs_efficiency_from_the_exact_money_values(exact_bearoff):
    # The same board at 7-point match score 3-1 (X 4-away, O 6-away), cube centred
    # (qAAA4AIAAAAAAA:MAHgADAACAAE): gnubg "Double, pass", no double 0.69414 MWC, double/take 0.72576,
    # double/pass 0.71123; with X owning a 2-cube at 4-2 (AQHgAEAAEAAE): "Redouble, take",
    # 0.78779 / 0.81556 / 0.84179.
    match7 = games.make("backgammon", match=7)
    state = match7.parse_position("qAAA4AIAAAAAAA:MAHgADAACAAE")
    a = analyse(state, P(0.5), 0.68)  # the given probabilities and efficiency are replaced
    assert a.decision == "double, drop"
    assert (a.no_double, a.take, a.drop) == pytest.approx((0.69414, 0.72576, 0.71123), abs=1e-4)
    state = match7.parse_position("qAAA4AIAAAAAAA:AQHgAEAAEAAE")
    a = analyse(state, P(0.5), 0.68)
    assert a.decision == "double, take"
    assert (a.no_double, a.take, a.drop) == pytest.approx((0.78779, 0.81556, 0.84179), abs=1e-4)


def test_exact_money_cube_reads_the_cube_states_and_beavers():
    # X and O each on their 6-point (test_bearoff2.py traces it): centred 0.5, owned 0.625, O's 0.5.
    eq = BearoffEquities(cubeless=0.625, centre=0.5, owned=0.625, opponent=0.5)
    assert exact_money_cube(eq, 1, "centre").decision == "double, take"  # take 2 x 0.5 = 1: indifferent
    assert exact_money_cube(eq, 2, "me").no_double == pytest.approx(1.25)
    behind = BearoffEquities(cubeless=-0.3, centre=-0.35, owned=-0.3, opponent=-0.4)
    a = exact_money_cube(behind, 1, "centre", beavers=True)
    assert a.beaver and a.take == pytest.approx(4 * -0.4) and not a.should_double
