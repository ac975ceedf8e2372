"""pubeval against scores computed by hand from Tesauro's published weights (selfplay/baselines/data/pubeval_weights.tsv)."""

import pytest

import games
from games.backgammon import START, START_POSITION_ID
from selfplay.agents import AgentSpecError, make_agent
from selfplay.baselines.pubeval import (
    CONTACT_WEIGHTS,
    RACE_WEIGHTS,
    WIN_SCORE,
    best_play,
    is_race,
    pubeval_inputs,
    pubeval_score,
)

G = games.make("backgammon")


def test_weights_ship_as_package_data():
    assert RACE_WEIGHTS.shape == (122,) and CONTACT_WEIGHTS.shape == (122,)
    assert RACE_WEIGHTS[1] == -0.1716 and CONTACT_WEIGHTS[0] == 0.25696 and RACE_WEIGHTS[121] == 3.4204


def test_start_position_contact_score_by_hand():
    # Own 24: 2 -> j=1 unit 2; 13: 5 -> j=12 units 57, 59 (=1); 8: 3 -> j=17 units 82, 83; 6: 5 -> j=19
    # units 92, 94 (=1). The opponent has no blots, nothing on the bar; nothing off.
    x = pubeval_inputs(START, START)
    assert sorted(i for i in range(122) if x[i]) == [2, 57, 59, 82, 83, 92, 94]
    expected = -1.66135 + 1.78389 + 0.36797 + 1.8312 + 0.58722 + 3.35809 + 0.57353
    assert pubeval_score(START, START, race=False) == pytest.approx(expected)
    assert not is_race(START, START)


def test_race_position_score_by_hand():
    # /38AAAAKAAAAAA: own blots on 3 (j=22, unit 106) and 2 (j=23, unit 111), 13 off; the opponent's
    # 15 on its 1-point (our 24) are not blots.
    state = G.from_position_id("/38AAAAKAAAAAA")
    own, opp = state.boards
    assert is_race(own, opp)
    expected = -0.09795 + -1.00316 + 13 / 15 * 3.4204
    assert pubeval_score(own, opp, race=True) == pytest.approx(expected)


def test_opponent_blot_and_bar_units():
    # Own 6: 2 (j=19 unit 92); an opposing blot on its 20-point = our 5 (j=20, unit 95); one on the bar (unit 120).
    own = G.from_points({6: 2}, {20: 1, 25: 1, 1: 13}).boards[0]
    opp = G.from_points({6: 2}, {20: 1, 25: 1, 1: 13}).boards[1]
    x = pubeval_inputs(own, opp)
    assert x[92] == 1 and x[95] == 1 and x[120] == 0.5 and x[121] == 13 / 15
    expected = 3.35809 + CONTACT_WEIGHTS[95] + 0.5 * 5.62596 + 13 / 15 * -2.758
    assert pubeval_score(own, opp, race=False) == pytest.approx(expected)


def test_pubeval_plays_the_higher_scoring_afterstate():
    # Race, 2-1, own checkers on 3 and 2 (13 off). Two afterstates:
    #   3/1 2/1     -> two on the 1-point (unit 117), 13 off: -7.26713 + 13/15 * 3.4204 = -4.30
    #   3/2 2/off   -> a blot on 2 (unit 111), 14 off:        -1.00316 + 14/15 * 3.4204 = +2.19
    state = G.from_position_id("/38AAAAKAAAAAA", dice=(2, 1))
    actions, scores = best_play(state)
    assert sorted(scores) == pytest.approx(sorted([-7.26713 + 13 / 15 * 3.4204, -1.00316 + 14 / 15 * 3.4204]))
    after = games.apply_all(state, actions)
    assert after.boards[0][0] == 14 and after.boards[0][2] == 1


def test_bearing_off_the_last_checker_scores_best():
    state = G.from_points({1: 1, 2: 1}, {1: 15}, dice=(2, 1))
    actions, scores = best_play(state)
    assert max(scores) == WIN_SCORE and games.apply_all(state, actions).is_terminal()


def test_pubeval_agent_plays_whole_turns_and_rejects_other_games():
    agent = make_agent("pubeval", G, seed=0)
    state = G.from_position_id(START_POSITION_ID, dice=(3, 1))
    first = agent.act(state)
    state = state.apply(first)
    second = agent.act(state)
    assert state.apply(second).is_chance()
    assert sorted([first, second]) == sorted(best_play(G.from_position_id(START_POSITION_ID, dice=(3, 1)))[0])
    with pytest.raises(AgentSpecError, match="backgammon"):
        make_agent("pubeval", games.make("tictactoe"))
    with pytest.raises(AgentSpecError, match="no option"):
        make_agent("pubeval:depth=2", G)
