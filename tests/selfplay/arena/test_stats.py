"""Head-to-head statistics, Bradley-Terry ratings and the SPRT against hand-computed values."""

import math
import random
import statistics

import numpy as np
import pytest

from selfplay.arena.ratings import K, fit_bradley_terry
from selfplay.arena.sprt import PAIR_SCORES, SPRT, llr, mle_with_mean
from selfplay.arena.stats import HeadToHead, clustered_mean, elo_from_score, score_from_elo


def test_head_to_head_worked_example_60_20_20():
    # s = 70/100 = 0.7; Elo = -400 log10(1/0.7 - 1) = 147.19
    # var = (60·0.3² + 20·0.2² + 20·0.7²)/100 = 0.16, se = 0.04, s ± 1.96 se = 0.7784 / 0.6216
    # Elo(0.7784) = 218.25, Elo(0.6216) = 86.22 -> margin (218.25 - 86.22)/2 = 66.01
    # LOS = ½(1 + erf(40 / √160)) = ½(1 + erf(3.1623)) = 0.9999961
    h = HeadToHead(60, 20, 20)
    assert h.score == 0.7 and h.variance == pytest.approx(0.16)
    assert h.elo == pytest.approx(147.19, abs=0.01)
    assert h.margin == pytest.approx(66.01, abs=0.02)
    assert h.los == pytest.approx(0.9999961, abs=1e-7)


def test_head_to_head_even_match_30_40_30():
    # s = 0.5, var = (30·0.25 + 30·0.25)/100 = 0.15, se = 0.03873, bounds 0.57591 / 0.42409
    # Elo(0.57591) = 400 log10(0.57591/0.42409) = 53.15 -> margin 53.15, LOS = 0.5
    h = HeadToHead(30, 40, 30)
    assert h.elo == pytest.approx(0.0, abs=1e-9)
    assert h.margin == pytest.approx(53.15, abs=0.02)
    assert h.los == 0.5


def test_elo_and_score_are_inverse():
    for elo in (-300.0, -10.0, 0.0, 55.5, 400.0):
        assert elo_from_score(score_from_elo(elo)) == pytest.approx(elo)
    assert score_from_elo(400) == pytest.approx(10 / 11)


def games_between(a, b, wins, draws, losses, alternate=True):
    out = []
    for k, s in enumerate([1.0] * wins + [0.5] * draws + [0.0] * losses):
        out.append((a, b, s) if not alternate or k % 2 == 0 else (b, a, 1 - s))
    return out


def test_two_agents_rating_is_the_logit_of_the_score_with_one_virtual_draw():
    # A scores 30/40 against B; with one virtual draw the MLE score is 30.5/41:
    # Elo = 400 log10(30.5 / 10.5) = 185.26 (the σ = 3000 prior moves it by < 0.1)
    elo, cov, order, _ = fit_bradley_terry(games_between("A", "B", 25, 10, 5), anchor="B")
    assert elo["B"] == 0.0
    assert elo["A"] == pytest.approx(400 * math.log10(30.5 / 10.5), abs=0.1)
    # variance of the logit at the optimum: 1 / (n p (1 - p)) with n = 41, p = 30.5/41
    p = 30.5 / 41
    sd = 1 / (K * math.sqrt(41 * p * (1 - p)))
    assert math.sqrt(cov[order.index("A"), order.index("A")]) == pytest.approx(sd, rel=1e-3)


def test_without_prior_draws_the_fit_is_the_plain_mle():
    elo, _, _, _ = fit_bradley_terry(games_between("A", "B", 25, 10, 5), anchor="B", prior_draws=0)
    assert elo["A"] == pytest.approx(400 * math.log10(30 / 10), abs=0.1)


def test_a_clean_sweep_stays_finite():
    elo, cov, _, _ = fit_bradley_terry(games_between("A", "B", 20, 0, 0), anchor="B")
    assert 0 < elo["A"] < 1000 and np.isfinite(cov).all()
    # 400 log10(20.5 / 0.5) = 645.1; at this distance the σ = 3000 Elo prior pulls a few Elo
    assert elo["A"] == pytest.approx(400 * math.log10(20.5 / 0.5), abs=10)


def test_three_agents_are_ordered_and_anchored():
    games = (
        games_between("strong", "mid", 30, 5, 5)
        + games_between("mid", "weak", 30, 5, 5)
        + games_between("strong", "weak", 38, 1, 1)
    )
    elo, _, _, _ = fit_bradley_terry(games, anchor="weak")
    assert elo["weak"] == 0 and elo["strong"] > elo["mid"] > 100


def test_first_move_advantage_is_fitted():
    # equal agents; the first player scores 75 %: advantage = 400 log10(3) ≈ 191 Elo
    games = []
    for k in range(400):
        a0, a1 = ("X", "Y") if k % 2 == 0 else ("Y", "X")
        games.append((a0, a1, 1.0 if k % 8 < 6 else 0.0))  # each seat colour wins 3 of 4
    elo, _, _, adv = fit_bradley_terry(games, anchor="Y", first_move_advantage=True)
    assert adv == pytest.approx(400 * math.log10(3), abs=10)
    assert abs(elo["X"]) < 15


def test_mle_with_mean_meets_the_constraint_and_is_optimal():
    p_hat = np.array([0.1, 0.2, 0.4, 0.2, 0.1])
    q = mle_with_mean(p_hat, PAIR_SCORES, 0.55)
    assert q.sum() == pytest.approx(1) and q @ np.array(PAIR_SCORES) == pytest.approx(0.55)
    best = p_hat @ np.log(q)
    rng = np.random.default_rng(0)
    for _ in range(200):  # any other distribution with that mean has lower likelihood
        d = rng.normal(size=5) * 0.01
        d -= d.mean()  # keep the sum
        a = np.array(PAIR_SCORES) - np.array(PAIR_SCORES).mean()
        d -= (d @ a) / (a @ a) * a  # keep the mean
        if (q + d > 0).all():
            assert p_hat @ np.log(q + d) <= best + 1e-12


def test_trinomial_llr_matches_a_brute_force_maximisation():
    counts, scores = [30, 50, 40], (0.0, 0.5, 1.0)
    n = np.array(counts) + 1e-3
    p_hat = n / n.sum()

    def constrained_max(mean):
        # p = (p0, p1, p2) with p1 + 2 p2 = 2 mean and p0 + p1 + p2 = 1: one free parameter p2
        p2 = np.linspace(1e-9, 1, 2_000_001)
        p1 = 2 * mean - 2 * p2
        p0 = 1 - p1 - p2
        ok = (p0 > 0) & (p1 > 0)
        ll = p_hat[0] * np.log(p0[ok]) + p_hat[1] * np.log(p1[ok]) + p_hat[2] * np.log(p2[ok])
        return ll.max()

    direct = n.sum() * (constrained_max(score_from_elo(30)) - constrained_max(score_from_elo(0)))
    assert llr(counts, 0, 30, scores=scores) == pytest.approx(direct, abs=1e-6)


def simulate_sprt(true_elo, rng, elo0=0.0, elo1=100.0, draw=0.3):
    """One SPRT run on pairs of independent games with win/draw/loss giving `true_elo`."""
    s = score_from_elo(true_elo)
    win = s - draw / 2
    test = SPRT(elo0, elo1, 0.05, 0.05)
    while True:
        pair = 0.0
        for _ in range(2):
            r = rng.random()
            pair += 1.0 if r < win else 0.5 if r < win + draw else 0.0
        test.add_pair(pair)
        verdict = test.verdict()
        if verdict:
            return verdict


def test_sprt_accepts_h0_and_h1_at_the_expected_rates():
    rng = random.Random(12345)
    runs = 200
    false_h1 = sum(simulate_sprt(0.0, rng) == "H1" for _ in range(runs)) / runs
    true_h1 = sum(simulate_sprt(100.0, rng) == "H1" for _ in range(runs)) / runs
    assert false_h1 <= 0.09  # alpha = 0.05 (overshoot makes the real rate lower)
    assert true_h1 >= 0.91  # 1 - beta = 0.95


def test_sprt_bounds_and_bad_input():
    t = SPRT(0, 10, 0.05, 0.05)
    assert t.lower == pytest.approx(math.log(0.05 / 0.95)) and t.upper == pytest.approx(math.log(0.95 / 0.05))
    with pytest.raises(ValueError, match="elo1 must be greater"):
        SPRT(10, 0)
    with pytest.raises(ValueError, match="a pair scores"):
        t.add_pair(0.7)


def test_clustered_mean_takes_its_error_over_the_clusters_sums():
    # values 1, 2 | 3 | 10 in clusters a, b, c: mean 4; cluster sums minus n_g·mean: 3 − 8, 3 − 4, 10 − 4
    # se² = 3/2 · (25 + 1 + 36) / 4² = 5.8125
    mean, se = clustered_mean([1.0, 2.0, 3.0, 10.0], ["a", "a", "b", "c"])
    assert mean == pytest.approx(4.0) and se == pytest.approx(math.sqrt(5.8125))
    # one value per cluster: the usual s / √n
    xs = [1.0, 2.0, 3.0, 10.0]
    assert clustered_mean(xs, range(4))[1] == pytest.approx(statistics.stdev(xs) / 2)
    # positions of one game moving together: the error is larger than the independent one
    assert clustered_mean([0.0, 0.0, 1.0, 1.0], [0, 0, 1, 1])[1] > clustered_mean([0.0, 0.0, 1.0, 1.0], range(4))[1]
    assert math.isnan(clustered_mean([1.0, 2.0], ["g", "g"])[1])
    with pytest.raises(ValueError, match="3 values but 2 cluster keys"):
        clustered_mean([1.0, 2.0, 3.0], [0, 1])
