"""The doubling cube, money play and match play: the flow of cube decisions, results, match chaining.

Positions are given by point counts, each side in its own frame (X = player 0 moves 24 -> 1).
"""

import numpy as np
import pytest

import games
from games import IllegalActionError, NotationError
from games.backgammon import BEAVER, DOUBLE, DROP, PASS, ROLL, TAKE, action_id, split_games
from games.backgammon.cube import CUBE_LIMIT, CubeState, GameResult
from games.testing import check_game, random_playout

MONEY = games.make("backgammon", cube="money")
MATCH7 = games.make("backgammon", match=7)
# X's last checker on its 1-point, O's checkers far from home (all 15 on O's 24/13 points: a gammon).
LAST = {1: 1}
O_FAR = {18: 2, 13: 13}
O_HOME = {1: 1}  # O too has one checker left


def play_opening(state, roll=(3, 1)):
    """The opening roll (player 0's die first) and the play that follows, by the first legal moves."""
    state = state.apply(state.game.roll_outcome(*roll, opening=True))
    mover = state.current_player
    while state.current_player == mover:
        state = state.apply(state.legal_actions()[0])
    return state


# -- options and facts --------------------------------------------------------------------------


def test_cubeless_backgammon_is_unchanged_and_declares_no_cube():
    g = games.make("backgammon")
    assert type(g).__name__ == "Backgammon" and g.options == {"scoring": "gammons"}
    assert (g.num_actions, g.observation_shape, g.max_payoff) == (151, (204,), 3.0)
    s = play_opening(g.initial_state())
    assert g.cube is None and s.cube is None
    assert not hasattr(s, "cube_value") and not hasattr(g, "match_length")  # no cube facts to sniff
    assert s.is_chance()  # the cubeless game has no cube decision before a roll
    assert games.make(g.name, **g.options).options == g.options


def test_money_and_match_options_are_recorded_and_rebuild_the_game():
    assert MONEY.options == {"scoring": "gammons", "cube": "money", "jacoby": True, "beavers": True}
    assert (MONEY.num_actions, MONEY.observation_shape, MONEY.match_length) == (156, (211,), 0)
    assert MONEY.cube.kind == "money" and MATCH7.cube.kind == "match"
    assert MONEY.max_payoff == 3 * CUBE_LIMIT
    assert MATCH7.options == {"scoring": "gammons", "match": 7}
    assert (MATCH7.max_payoff, MATCH7.match_length, MATCH7.jacoby, MATCH7.beavers) == (1.0, 7, False, False)
    for g in (MONEY, MATCH7, games.make("backgammon", cube="money", jacoby=False, beavers="no")):
        again = games.make(g.name, **g.options)
        assert again.options == g.options and type(again) is type(g)
    assert games.make("backgammon", match="5").match_length == 5  # CLI strings are read


@pytest.mark.parametrize(
    "options, words",
    [
        ({"match": 0}, "match length 1..32767"),
        ({"match": -3}, "match length 1..32767"),
        ({"match": "seven"}, "match length 1..32767"),
        ({"cube": "x"}, "cube must be 'money'"),
        ({"cube": "money", "match": 7}, "not both"),
        ({"match": 7, "jacoby": True}, "for money play"),
        ({"jacoby": True}, "add cube='money'"),
        ({"beavers": False}, "add cube='money'"),
        ({"cube": "money", "jacoby": "maybe"}, "jacoby must be true or false"),
        ({"cube": "money", "scoring": "points"}, "scoring must be"),
    ],
)
def test_bad_cube_options_are_one_line_errors_naming_what_is_accepted(options, words):
    with pytest.raises(ValueError, match=words) as e:
        games.make("backgammon", **options)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("options", [{"cube": "money"}, {"cube": "money", "beavers": False}, {"match": 3}])
def test_cube_games_pass_the_conformance_suite(options):
    report = check_game(games.make("backgammon", **options), n_games=6, seed=2)
    assert report["decisions"] > 0


# -- the flow of cube decisions -----------------------------------------------------------------


def test_no_cube_action_before_the_opening_roll_then_the_next_player_may_double():
    s = MONEY.initial_state()
    assert s.is_chance() and s.cube_decision is None
    after = play_opening(s)  # X wins the opening 3-1 and plays; O is about to roll
    assert after.current_player == 1 and after.cube_decision == "double"
    assert after.legal_actions() == [ROLL, DOUBLE]
    assert [after.action_to_string(a) for a in after.legal_actions()] == ["roll", "double"]
    rolled = after.apply(ROLL)
    assert rolled.is_chance() and rolled.turn == 1 and rolled.cube_value == 1


def test_double_take_passes_the_cube_and_the_doubler_rolls():
    s = play_opening(MONEY.initial_state()).apply(DOUBLE)  # O doubles
    assert s.cube_decision == "take" and s.double_offered and s.current_player == 0 and s.turn == 1
    assert s.legal_actions() == [TAKE, DROP, BEAVER]
    taken = s.apply(TAKE)
    assert taken.is_chance() and taken.turn == 1  # O, the doubler, rolls
    assert (taken.cube_value, taken.cube_owner, taken.double_offered) == (2, 0, False)
    # O's play; then X, who owns the cube, may redouble before rolling.
    o_turn = taken.apply(MONEY.roll_outcome(6, 5))
    x_next = apply_turn(o_turn)
    assert x_next.current_player == 0 and x_next.cube_decision == "double"
    # X rolls; then O (the cube is X's) goes straight to the dice.
    o_next = apply_turn(x_next.apply(ROLL).apply(MONEY.roll_outcome(2, 1)))
    assert o_next.is_chance() and o_next.turn == 1 and o_next.cube_decision is None
    with pytest.raises(IllegalActionError, match="the cube is X's"):
        o_next.parse_move("double")


def apply_turn(state):
    """The first legal play of the player to move."""
    mover = state.current_player
    while state.current_player == mover:
        state = state.apply(state.legal_actions()[0])
    return state


def test_a_dropped_double_ends_the_money_game_for_the_cube_value_before_the_double():
    #  X on roll holds the cube at 2 and redoubles to 4; O drops: X wins 2 points.
    s = MONEY.from_points(LAST, O_FAR, player=0, cube_value=2, cube_owner=0)
    assert s.cube_decision == "double"
    end = s.apply(DOUBLE).apply(DROP)
    assert end.is_terminal() and end.returns() == (2.0, -2.0)
    assert end.game_result == GameResult(winner=0, points=2, kind="drop", cube_value=2)
    assert end.result_text() == "X wins (O dropped the double, 2 points)"


def test_beaver_takes_and_redoubles_at_once_and_the_beaver_keeps_the_cube():
    s = MONEY.from_points(LAST, O_FAR, player=1).apply(DOUBLE)  # O doubles at 1; X beavers
    assert s.legal_actions() == [TAKE, DROP, BEAVER]
    b = s.apply(BEAVER)
    assert b.is_chance() and b.turn == 1 and (b.cube_value, b.cube_owner) == (4, 0)
    assert games.make("backgammon", cube="money", beavers=False).from_points(LAST, O_FAR, player=1).apply(
        DOUBLE
    ).legal_actions() == [TAKE, DROP]
    assert MATCH7.from_points(LAST, O_FAR, player=1).apply(DOUBLE).legal_actions() == [TAKE, DROP]
    with pytest.raises(IllegalActionError, match="no beavers in match play"):
        MATCH7.from_points(LAST, O_FAR, player=1).apply(DOUBLE).parse_move("beaver")


def test_the_cube_stops_at_its_limit():
    s = MONEY.from_points(LAST, O_FAR, player=0, cube_value=CUBE_LIMIT // 2, cube_owner=0)
    assert s.legal_actions() == [ROLL, DOUBLE]
    assert s.apply(DOUBLE).legal_actions() == [TAKE, DROP]  # a beaver would pass the limit
    top = MONEY.from_points(LAST, O_FAR, player=0, cube_value=CUBE_LIMIT, cube_owner=0)
    assert top.is_chance() and top.why_no_double(0) == f"the cube is at its limit ({CUBE_LIMIT})"


# -- results: cube x 1/2/3, the Jacoby rule ------------------------------------------------------


def bear_off_last(game, opp, **cube):
    """X bears off its last checker (1-point, roll 2-1): the end of the game."""
    s = game.from_points(LAST, opp, dice=(2, 1), player=0, **cube)
    return s.apply(action_id(1, 2))


@pytest.mark.parametrize(
    "options, cube, opp, points",
    [
        ({"cube": "money"}, {}, O_HOME, 1),
        ({"cube": "money"}, {}, O_FAR, 1),  # a gammon, but the Jacoby rule: cube not turned
        ({"cube": "money"}, {"cube_value": 2, "cube_owner": 1}, O_FAR, 4),  # gammon with the cube at 2
        ({"cube": "money", "jacoby": False}, {}, O_FAR, 2),
        ({"cube": "money", "jacoby": False}, {}, {23: 1, 1: 14}, 3),  # backgammon: a checker in X's home
        ({"cube": "money"}, {"cube_value": 4, "cube_owner": 0}, {23: 1, 1: 14}, 12),
        ({"cube": "money", "scoring": "winloss"}, {"cube_value": 4, "cube_owner": 0}, O_FAR, 4),
    ],
)
def test_a_money_game_is_worth_the_cube_times_single_gammon_backgammon(options, cube, opp, points):
    end = bear_off_last(games.make("backgammon", **options), opp, **cube)
    assert end.is_terminal() and end.returns() == (points, -points) and end.game_result.points == points


# -- match play -------------------------------------------------------------------------------------


def test_a_match_game_won_leads_to_the_next_games_opening_with_the_score():
    nxt = bear_off_last(MATCH7, O_FAR, cube_value=2, cube_owner=1, score=(1, 3))  # gammon at 2: 4 points
    assert not nxt.is_terminal() and nxt.is_chance() and nxt.turn == -1
    assert nxt.score == (5, 3) and nxt.game_number == 1 and nxt.returns() == (0.0, 0.0)
    assert (nxt.cube_value, nxt.cube_owner, nxt.crawford) == (1, None, False)
    assert nxt.game_result == GameResult(winner=0, points=4, kind="gammon", cube_value=2)
    assert nxt.boards == MATCH7.initial_state().boards
    assert play_opening(nxt).game_result is None  # the result is told once, at the game-over point


def test_the_crawford_game_follows_the_first_game_that_brings_a_player_to_match_point():
    crawford = bear_off_last(MATCH7, O_HOME, score=(5, 2))  # X reaches 6 = N - 1
    assert crawford.score == (6, 2) and crawford.crawford
    s = play_opening(crawford)
    assert s.is_chance() and s.cube_decision is None  # nobody doubles in the Crawford game
    with pytest.raises(IllegalActionError, match="Crawford"):
        s.parse_move("double")
    # O wins the Crawford game: the next game is post-Crawford, and doubling is back.
    o_wins = MATCH7.from_points(LAST, O_HOME, dice=(2, 1), player=1, score=(6, 2), crawford=True)
    post = o_wins.apply(action_id(1, 2))
    assert post.score == (6, 3) and not post.crawford
    assert play_opening(post).cube_decision == "double"
    # At 5-6 (post-Crawford) a win to 6-6 does not make another Crawford game.
    tied = bear_off_last(MATCH7, O_HOME, score=(5, 6))
    assert tied.score == (6, 6) and not tied.crawford


def test_the_match_ends_when_a_player_reaches_n_and_returns_are_match_wins():
    end = bear_off_last(MATCH7, O_FAR, cube_value=2, cube_owner=1, score=(4, 6))  # 4 points: 8-6
    assert end.is_terminal() and end.returns() == (1.0, -1.0) and end.score == (8, 6)
    assert end.result_text() == "X wins (gammon, cube 2, 4 points); X wins the match 8-6"
    drop = MATCH7.from_points(LAST, O_FAR, player=1, score=(2, 5)).apply(DOUBLE).apply(DROP)
    assert not drop.is_terminal() and drop.score == (2, 6) and drop.crawford  # O to match point
    dmp = MATCH7.from_points(LAST, O_FAR, player=1, score=(6, 6)).apply(DOUBLE).apply(DROP)
    assert dmp.is_terminal() and dmp.returns() == (-1.0, 1.0)


def test_split_games_cuts_a_match_into_its_games():
    g = games.make("backgammon", match=3)
    # random play doubles half the time: the first seed whose match takes several games
    states, actions = next(p for p in (random_playout(g, seed) for seed in range(50)) if p[0][-1].game_number > 1)
    pieces = split_games(g.initial_state(), actions)
    assert sum(len(steps) for _, steps in pieces) == len(actions)
    assert [start.game_number for start, _ in pieces] == list(range(len(pieces)))
    assert all(start.is_chance() and start.turn == -1 for start, _ in pieces)
    assert len(pieces) == states[-1].game_number + 1 and len(pieces) > 1
    state = g.initial_state()
    for start, steps in pieces:
        assert start.key() == state.key()
        for a in steps:
            state = state.apply(a)
    assert state.is_terminal()
    money_states, money_actions = random_playout(MONEY, seed=5)
    assert len(split_games(MONEY.initial_state(), money_actions)) == 1


# -- notation -------------------------------------------------------------------------------------


def test_cube_words_parse_with_gnubgs_synonyms():
    on_roll = MONEY.from_points(LAST, O_FAR, player=0)
    assert on_roll.parse_move("Roll") == [ROLL] and on_roll.parse_move(" DOUBLE ") == [DOUBLE]
    offered = on_roll.apply(DOUBLE)
    for word, action in [("take", TAKE), ("accept", TAKE), ("drop", DROP), ("pass", DROP), ("reject", DROP)]:
        assert offered.parse_move(word) == [action]
    assert offered.parse_move("beaver") == [BEAVER] and offered.parse_move("redouble") == [BEAVER]


@pytest.mark.parametrize(
    "where, text, words",
    [
        ("on roll", "24/18 13/11", "you are on roll: type 'roll' or 'double'"),
        ("on roll", "take", "you are on roll: type 'roll' or 'double'"),
        ("offered", "roll", "X doubles to 2: type 'take', 'drop' or 'beaver'"),
        ("offered", "1/off", "X doubles to 2: type 'take', 'drop' or 'beaver'"),
        ("dice", "double", "a double comes before the roll"),
        ("dice", "take", "no double has been offered"),
    ],
)
def test_the_wrong_kind_of_move_is_refused_in_one_line_saying_what_is_expected(where, text, words):
    on_roll = MONEY.from_points(LAST, O_FAR, player=0)
    state = {"on roll": on_roll, "offered": on_roll.apply(DOUBLE)}.get(where)
    if state is None:
        state = MONEY.from_points(LAST, O_FAR, dice=(2, 1), player=0)
    with pytest.raises(IllegalActionError, match=words) as e:
        state.parse_move(text)
    assert "\n" not in str(e.value)
    with pytest.raises(NotationError):
        on_roll.parse_move("")


def test_a_pass_is_still_a_pass_when_the_dice_cannot_be_played():
    # O holds X's entry points 1..6 (X's 19-24 seen from X... O's home board) and X is on the bar.
    s = MONEY.from_points({25: 1, 6: 14}, {1: 2, 2: 2, 3: 2, 4: 2, 5: 2, 6: 2, 13: 3}, dice=(6, 5), player=0)
    assert s.legal_actions() == [PASS] and s.parse_move("pass") == [PASS]
    assert s.apply(PASS).cube_decision == "double"  # O may double before rolling


# -- observation --------------------------------------------------------------------------------


def test_the_cube_block_of_the_observation():
    s = MATCH7.from_points(LAST, O_FAR, player=1, cube_value=4, cube_owner=1, score=(3, 5)).apply(DOUBLE)
    assert isinstance(s, CubeState)
    x, o = s.observation(0), s.observation(1)
    assert x.shape == (211,) and x.dtype == np.float32
    # log2(4)/12, X does not own the cube, O does, a double offered, X 4 away, O 2 away, not Crawford
    assert x[204:].tolist() == pytest.approx([2 / 12, 0, 1, 1, 4 / 25, 2 / 25, 0])
    assert o[204:].tolist() == pytest.approx([2 / 12, 1, 0, 1, 2 / 25, 4 / 25, 0])
    assert np.array_equal(x[:204], games.make("backgammon").from_points(LAST, O_FAR, player=1).observation(0))
    money = MONEY.from_points(LAST, O_FAR, player=0)
    assert money.observation(0)[204:].tolist() == [0.0] * 7
    assert np.array_equal(MATCH7.observations([s, money], 1), np.stack([s.observation(1), money.observation(1)]))


def test_render_shows_the_cube_the_score_and_the_decision():
    s = MATCH7.from_points(LAST, O_FAR, player=1, cube_value=2, cube_owner=1, score=(3, 5))
    text = s.render()
    assert " cube 2, O's   match to 7: X 3, O 5" in text
    assert "O (player 1) on roll: 'roll' or 'double'" in text
    offered = s.apply(DOUBLE).render()
    assert "X (player 0): O doubles to 4, 'take' or 'drop'" in offered
    crawford = MATCH7.from_points(LAST, O_FAR, player=1, score=(6, 5), crawford=True).render()
    assert "match to 7: X 6, O 5, Crawford game" in crawford
    assert "cube 1, centred" in MONEY.initial_state().render()


# -- records ------------------------------------------------------------------------------------------


def multi_game_match(g, min_games=3):
    """The first seeded random match of `g` with at least `min_games` games (random play doubles often)."""
    for seed in range(200):
        states, actions = random_playout(g, seed)
        if states[-1].game_number + 1 >= min_games:
            return states, actions
    raise AssertionError("no long match found")


def test_a_match_record_lists_cube_actions_and_games_and_reads_back():
    g = games.make("backgammon", match=5)
    states, actions = multi_game_match(g)
    text = g.record_text(actions, tags={"Event": "test"})
    lines = text.splitlines()
    assert lines[0] == "; selfplay backgammon record (5-point match)" and lines[1] == "; Event: test"
    assert lines[3] == "; game 1: X 0, O 0"
    games_played = states[-1].game_number + 1
    assert sum(line.startswith("; game ") for line in lines) == games_played
    assert sum(line.startswith("; result: ") for line in lines) == games_played
    cube_lines = [line for line in lines if line.split()[1:2] in (["X:"], ["O:"])]
    words = [line.split()[2] for line in cube_lines]
    assert words == [CUBE_WORDS_BY_ID[a] for a in actions if a in (DOUBLE, TAKE, DROP, BEAVER)]
    assert "roll" not in words  # no double is not written: the play line after it says the player rolled
    ((start, back, tags),) = g.parse_records(text)
    assert tags == {"Event": "test"} and start.key() == g.initial_state().key()
    again = games.apply_all(start, back)
    assert again.key() == states[-1].key() and again.is_terminal()
    assert [a for a in back if a >= ROLL] == [a for a in actions if a >= ROLL]


CUBE_WORDS_BY_ID = {DOUBLE: "double", TAKE: "take", DROP: "drop", BEAVER: "beaver"}


def test_a_money_record_reads_back_and_a_record_of_other_options_is_refused():
    states, actions = random_playout(MONEY, seed=3)
    text = MONEY.record_text(actions)
    assert text.startswith("; selfplay backgammon record (money, Jacoby on, beavers on)\n")
    ((start, back, _),) = MONEY.parse_records(text)
    assert games.apply_all(start, back).key() == states[-1].key()
    with pytest.raises(NotationError, match=r"record is for \(money, Jacoby on, beavers on\), this game is \(7-point"):
        MATCH7.parse_records(text)
    with pytest.raises(NotationError, match="this game is cubeless"):
        games.make("backgammon").parse_records(text)


def test_a_record_starting_mid_match_carries_gnubgs_combined_id():
    s = MATCH7.from_points(LAST, O_FAR, player=1, cube_value=2, cube_owner=1, score=(3, 5))
    actions = [DOUBLE, TAKE, MATCH7.roll_outcome(6, 5)]
    text = MATCH7.record_text(actions, start=s)
    assert f"; start: {s.gnubg_id()}" in text
    ((start, back, _),) = MATCH7.parse_records(text)
    assert start.key() == s.key() and back == actions[:2]  # the roll has no play line yet: it is not kept


@pytest.mark.parametrize(
    "change, words",
    [
        (("  2. O: double", "  2. X: double"), "X cannot double here"),
        (("O: double   ", "O: beaver   "), "cannot read 'beaver'"),
        (("; game 1: X 0, O 0", "; game 1: X 0, O 1"), "the replay is at game 1"),
    ],
)
def test_a_bad_cube_record_is_a_one_line_error_naming_its_line(change, words):
    states, actions = random_playout(MATCH7, seed=0)
    text = MATCH7.record_text(actions)
    assert change[0] in text
    bad = text.replace(change[0], change[1], 1)
    with pytest.raises(ValueError, match=words) as e:
        MATCH7.parse_records(bad)
    assert str(e.value).startswith("line ") and "\n" not in str(e.value)


def test_the_batched_twin_refuses_a_cube_game_in_one_line():
    import games.batched as gb

    with pytest.raises(ValueError, match="batched backgammon engine is cubeless"):
        gb.from_states([MONEY.initial_state()])


def test_render_after_a_game_of_a_match_shows_the_result_and_the_new_game():
    nxt = bear_off_last(MATCH7, O_FAR, score=(1, 3))
    text = nxt.render(last=[action_id(1, 2)])
    assert "X wins (gammon, 2 points); game 2: opening roll" in text and "last:" not in text
    assert "match to 7: X 3, O 3" in text


def test_afterstate_features_of_a_play_before_the_opponents_cube_decision():
    s = MONEY.from_points({6: 2, 5: 2}, O_FAR, dice=(3, 1), player=0)
    (turn, *_) = s.plays()
    after = turn.afterstate
    assert after.cube_decision == "double" and after.current_player == 1
    assert np.array_equal(after.afterstate_features(), after.features(0))


def test_cube_games_and_states_pickle():
    import pickle

    for g in (MONEY, MATCH7):
        s = play_opening(g.initial_state())
        again = pickle.loads(pickle.dumps(s))
        assert again.key() == s.key() and again.game.options == g.options and type(again.game) is type(g)


@pytest.mark.parametrize("options", [{"cube": "money"}, {"match": 3}])
def test_cube_games_pass_pettingzoos_and_gymnasiums_own_checks(options):
    from gymnasium.utils.env_checker import check_env
    from pettingzoo.test import api_test

    from games.gymnasium import env as gym_env
    from games.pettingzoo import env as pz_env

    api_test(pz_env("backgammon", **options), num_cycles=300, verbose_progress=False)
    check_env(gym_env("backgammon", seed=0, **options), skip_render_check=True)


def test_a_position_id_read_in_money_play_starts_at_the_rollers_cube_decision():
    # 'PID O': O on roll, no dice, the cube centred. O may double, so the state is O's roll-or-double decision, as
    # after any turn; it was once a state with roll/double legal but no cube decision declared (agents broke on it).
    money = games.make("backgammon", cube="money")
    state = money.parse_position("sGfwATDgc/ABMA O")
    assert state.current_player == 1 and state.cube.decision == "double"
    assert [state.action_to_string(a) for a in state.legal_actions()] == ["roll", "double"]
    assert state.apply(state.legal_actions()[0]).is_chance()  # roll: the dice come next
    # with the dice given there is nothing to decide on the cube: O plays the roll
    rolled = money.parse_position("sGfwATDgc/ABMA O 31")
    assert rolled.current_player == 1 and rolled.cube.decision is None and not rolled.is_chance()
