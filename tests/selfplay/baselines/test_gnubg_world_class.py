"""gnubg as played: the world-class level and cubeful option, and the check against gnubg's own `hint`."""

import pytest

import games
from games.backgammon import START_POSITION_ID
from games.backgammon.matchid import MatchIdFields, encode_match_id
from selfplay.agents import AgentSpecError, canonical_spec, make_agent
from selfplay.baselines.gnubg import LEVELS, MOVE_FILTERS, hint_commands, parse_hint
from selfplay.bench.gnubg_hint import check_world_class, sample_decisions
from tests.gnubg_testing import needs_gnubg

G = games.make("backgammon")
MONEY = games.make("backgammon", cube="money")
MATCH = games.make("backgammon", match=7)


class FakeGnubg:
    """Records the best-move requests an agent makes; answers 8/5 6/5 (the opening 3-1)."""

    closed = False

    def __init__(self) -> None:
        self.calls: list[tuple] = []

    def best_move(self, board, dice, ec, ci=None, movefilter=None):
        self.calls.append((ec, ci, movefilter))
        return [8, 5, 6, 5]


def test_world_class_is_gnubg_2ply_cubeful_with_the_normal_filter():
    agent = make_agent("gnubg:level=world-class", G)
    assert agent.spec == "gnubg:level=world-class"
    assert agent.ec == {"cubeful": 0, "plies": 2, "deterministic": 1, "prune": 1, "noise": 0.0}
    assert agent.cubeful and agent.movefilter == "normal"
    assert (LEVELS["supremo"].ply, LEVELS["supremo"].movefilter) == (2, "large")
    assert (LEVELS["grandmaster"].ply, LEVELS["grandmaster"].movefilter) == (3, "large")
    assert MOVE_FILTERS["normal"][:3] == ((1, 0, 0, 8, 0.16), (2, 0, 0, 8, 0.16), (2, 1, -1, 0, 0.0))


@pytest.mark.parametrize(
    "typed, canonical",
    [
        ("gnubg:ply=2", "gnubg:ply=2"),
        ("gnubg:ply=2,cubeful=true", "gnubg:ply=2"),  # the default: how gnubg:ply=N always played the cube game
        ("gnubg:cubeful=on,ply=0", "gnubg:ply=0"),
        ("gnubg:ply=1,cubeful=no", "gnubg:cubeful=false,ply=1"),
        ("gnubg:level=world-class,cubeful=true", "gnubg:level=world-class"),
        ("gnubg:level=expert", "gnubg:level=expert"),
    ],
)
def test_cubeful_option_leaves_stored_names_as_they_were(typed, canonical):
    assert str(canonical_spec(typed)) == canonical


def test_unknown_levels_and_bad_options_are_one_line_errors():
    with pytest.raises(AgentSpecError) as e:
        make_agent("gnubg:level=worldclass", G)
    text = str(e.value)
    assert "\n" not in text and "levels: beginner, casual, intermediate, advanced, expert, world-class" in text
    assert "supremo, grandmaster" in text
    with pytest.raises(AgentSpecError, match="cubeful='maybe'"):
        make_agent("gnubg:ply=2,cubeful=maybe", G)
    with pytest.raises(AgentSpecError, match="level=grandmaster plays 3"):
        make_agent("gnubg:ply=3", G)


@pytest.mark.parametrize(
    "game, spec, cubeful",
    [
        (MONEY, "gnubg:level=world-class", 1),
        (MATCH, "gnubg:level=world-class", 1),
        (MONEY, "gnubg:ply=2,cubeful=false", 0),
        (G, "gnubg:level=world-class", 0),  # no cube in the game: nothing to be cubeful about
    ],
)
def test_checker_play_is_cubeful_at_the_score_where_the_game_has_a_cube(game, spec, cubeful):
    fake = FakeGnubg()
    agent = make_agent(spec, game)
    agent._gnubg = fake
    state = G.from_position_id(START_POSITION_ID, dice=(3, 1))
    if game is not G:  # the opening 3-1 in money play, or at 2-4 in a 7-point match
        n, score = game.match_length, ((2, 4) if game.match_length else (0, 0))
        fields = MatchIdFields(1, None, 0, False, 1, 0, False, 0, (3, 1), n, score, not n)
        state = game.from_ids(START_POSITION_ID, encode_match_id(fields))
    assert state.format_play(agent.choose_turn(state)) == "8/5 6/5"
    ec, ci, movefilter = fake.calls[0]
    assert (ec["plies"], ec["cubeful"], movefilter) == (2, cubeful, "normal")
    assert (ci is None) == (game is G)
    if game is MATCH:
        assert ci["matchto"] == 7 and ci["score"] == [2, 4]


def testhint_commands_set_up_a_take_by_doubling():
    state = games.make("backgammon", match=5).from_ids("0OvEAQOM54MHAA", "cBGgABAACAAE")  # X to take or drop
    assert state.cube.decision == "take"
    assert hint_commands(state) == ["set gnubgid 0OvEAQOM54MHAA:cAmgABAACAAE", "double", "hint"]
    money = MONEY.from_ids("4HPwATDgc/ABMA", "cAkAAAAAAAAA")
    assert hint_commands(money)[:2] == ["set jacoby on", "set beavers 1"]


def testparse_hint_reads_the_top_play_and_the_cube_action():
    block = """4HPwATDgc/ABMA:QYkqASAAIAAA
    1. Cubeful 2-ply    24/22 13/8                   Eq.: -0.300
       0.501 0.135 0.006 - 0.499 0.132 0.004
        2-ply cubeful prune [world class]
    2. Cubeful 2-ply    13/11 13/8                   Eq.: -0.323 (-0.023)
"""
    hint = parse_hint(block)
    assert (hint.move, hint.label, hint.cube) == ("24/22 13/8", "world class", "")
    cube = parse_hint("x\nCubeful equities:\n1. No double  +0.252\nProper cube action: No double, take (20.7%)\n")
    assert cube.cube == "No double, take"


@needs_gnubg
def test_our_normal_filter_is_gnubgs_own(gnubg):
    got = gnubg.move_filter()
    want = MOVE_FILTERS["normal"]
    assert [r[:4] for r in got] == [r[:4] for r in want]
    assert [round(r[4], 4) for r in got] == [r[4] for r in want]


@needs_gnubg
def test_world_class_agrees_with_the_hint_on_a_few_decisions():
    turns, cubes = sample_decisions(MONEY, seed=2, plays=3, cubes=2, keep=1.0)
    got = check_world_class(MONEY, turns + cubes)
    assert got.differences == () and (got.plays_same, got.cubes_same) == (3, 2)


@needs_gnubg
@pytest.mark.slow
@pytest.mark.parametrize("game", [MONEY, MATCH], ids=["money", "match"])
def test_world_class_agrees_with_gnubgs_own_hint(game):
    # 100 plays and 20 cube decisions (5 of them take-or-drop) a game kind: 240 positions in all, ~1.5 min
    turns, cubes = sample_decisions(game, seed=1, plays=100, cubes=15, takes=5)
    assert len(turns) == 100 and len(cubes) == 20
    assert sum(s.cube.decision == "take" for s in cubes) == 5
    got = check_world_class(game, turns + cubes)
    assert got.differences == ()
    assert (got.plays_same, got.cubes_same) == (100, 20)
    assert set(got.labels) <= {"world class", "expert"}  # expert (0-ply): the filter left one candidate
    assert got.labels.get("world class", 0) > 80
