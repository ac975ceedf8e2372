"""games.backgammon.equity against textbook cube theory and the published Kazaross-XG2 table.

Sources: Rick Janowski, "Take-Points in Money Games" (1993) for the money formulas; the
last-roll rules (double above 50 %, take with 25 %) follow from a dead cube without gammons;
the match figures are the Kazaross-XG2 table's own entries (gnubg ships the XML).
"""

import json
import os
from pathlib import Path

import pytest

from games.backgammon.equity import (
    DOUBLE_DROP,
    DOUBLE_TAKE,
    NO_DOUBLE,
    MatchEquityTable,
    MatchScore,
    Probabilities,
    cube_efficiency,
    finishes_next_roll,
    last_roll,
    match_cube,
    match_points,
    match_take_point,
    money_cube,
    money_equity,
    money_points,
    no_contact,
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
