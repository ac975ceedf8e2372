"""Agents from spec strings: random and minimax, and the spec errors users see."""

import inspect
from pathlib import Path

import pytest

import games
from games.agent import Agent, Evaluation, TurnAgent
from selfplay.agents import AgentSpec, AgentSpecError, MinimaxAgent, RandomAgent, make_agent
from selfplay.arena.match import play_game
from training.td import agent as td_agent
from training.td import checkpoint as td_checkpoint
from training.td import options as td_options
from training.td.checkpoint import BUILTIN, checkpoint_file

GAME = games.make("tictactoe")


def test_minimax_values_the_empty_board_as_a_draw_and_sees_a_win_in_one():
    m = MinimaxAgent(seed=0)
    assert m.value(GAME.initial_state()) == 0.0
    # 3 | X | X | . |
    # 2 | O | O | . |
    # 1 | . | . | . |   X to move: c3 wins at once
    s = GAME.initial_state()
    for a in [0, 3, 1, 4]:
        s = s.apply(a)
    assert m.best_actions(s) == [2]
    assert m.evaluate(s).value == 1.0


def test_minimax_blocks_when_it_cannot_win():
    # 3 | X | X | . |
    # 2 | . | O | . |
    # 1 | . | . | . |   O to move must take c3
    s = GAME.initial_state()
    for a in [0, 4, 1]:
        s = s.apply(a)
    assert MinimaxAgent(seed=0).best_actions(s) == [2]


@pytest.mark.parametrize("minimax_player", [0, 1])
def test_minimax_never_loses_against_any_sequence_of_opponent_moves(minimax_player):
    """Exhaustive: the opponent tries every move, minimax every one of its optimal moves."""
    m = MinimaxAgent(seed=0)
    leaves = 0
    stack = [GAME.initial_state()]
    while stack:
        s = stack.pop()
        if s.is_terminal():
            assert s.returns()[minimax_player] >= 0, str(s)
            leaves += 1
            continue
        moves = m.best_actions(s) if s.current_player == minimax_player else s.legal_actions()
        stack.extend(s.apply(a) for a in moves)
    assert leaves > 100


@pytest.mark.parametrize("minimax_player", [0, 1])
def test_minimax_never_loses_to_random_from_every_first_move(minimax_player):
    m, r = MinimaxAgent(seed=1), RandomAgent(seed=2)
    seats = (m, r) if minimax_player == 0 else (r, m)
    for first in range(9):
        for seed in range(10):
            opening = [first] if minimax_player == 1 else None  # the random side's first move
            record = play_game(GAME, seats, seed=seed, opening=opening)
            assert record.payoffs[minimax_player] >= 0, record.moves


def test_minimax_against_itself_is_always_a_draw_from_every_first_move():
    a, b = MinimaxAgent(seed=3), MinimaxAgent(seed=4)
    for first in range(9):
        for seed in range(5):
            assert play_game(GAME, (a, b), seed=seed, opening=[first]).result == "1/2-1/2"


def test_minimax_tie_break_is_seeded():
    s = GAME.initial_state()
    assert MinimaxAgent(seed=5).act(s) == MinimaxAgent(seed=5).act(s)
    assert len({MinimaxAgent(seed=k).act(s) for k in range(30)}) > 1  # all 9 first moves draw


def test_random_agent_is_seeded_and_legal():
    s = GAME.initial_state().apply(4)
    picks = [RandomAgent(seed=7).act(s) for _ in range(3)]
    assert len(set(picks)) == 1 and picks[0] in s.legal_actions()
    assert RandomAgent(0).policy(s) == {a: 1 / 8 for a in s.legal_actions()}


def test_make_agent_sets_the_spec():
    assert make_agent("minimax", GAME, seed=0).spec == "minimax"
    assert isinstance(make_agent("random", GAME), RandomAgent)


def test_an_agent_spec_splits_kind_argument_and_options():
    az = AgentSpec.parse("az:runs/ttt/best.pt,sims=100")
    assert (az.kind, az.arg, az.options) == ("az", "runs/ttt/best.pt", {"sims": "100"})
    mcts = AgentSpec.parse("mcts:sims=400,c=1.4")
    assert (mcts.kind, mcts.arg, mcts.options) == ("mcts", None, {"sims": "400", "c": "1.4"})
    assert AgentSpec.parse("random") == AgentSpec("random") and AgentSpec.parse("random").options == {}


@pytest.mark.parametrize(
    "text",
    ["random", "td:builtin,ply=2", "az:runs/ttt/best.pt,sims=100", "mcts:sims=400,c=1.4", "tabular:sims=1,PATH"],
)
def test_an_agent_spec_round_trips_through_its_text(text):
    spec = AgentSpec.parse(text)
    assert str(spec) == text and AgentSpec.parse(str(spec)) == spec
    built = AgentSpec(spec.kind, spec.arg, spec.items)  # from its parts: kind[:ARG][,key=value...]
    assert AgentSpec.parse(str(built)) == built
    assert (built.kind, built.arg, built.options) == (spec.kind, spec.arg, spec.options)


def test_an_agent_spec_keeps_its_spelling_which_is_the_agents_stored_name():
    assert str(AgentSpec.parse("  td:builtin,ply=2 ")) == "td:builtin,ply=2"
    one, other = AgentSpec.parse("mcts:sims=400,c=1.4"), AgentSpec.parse("mcts:c=1.4,sims=400")
    assert one.options == other.options and one != other  # two names in the arena, as before
    assert str(AgentSpec("td", "builtin", (("ply", "2"),))) == "td:builtin,ply=2"
    assert f"{one:<24}|" == f"{'mcts:sims=400,c=1.4':<24}|"
    assert make_agent(AgentSpec.parse("minimax"), GAME).spec == make_agent(" minimax", GAME).spec == "minimax"


@pytest.mark.parametrize(
    "spec, message",
    [
        ("nosuch", "unknown agent 'nosuch'; known kinds: .*minimax.*random"),
        ("", "empty agent spec"),
        ("random:depth=3", "agent 'random' has no option 'depth'; options: none"),
        ("minimax:foo", "takes no positional argument"),
        ("random:a,b", "two positional arguments"),
    ],
)
def test_bad_specs_are_one_line_errors(spec, message):
    with pytest.raises(AgentSpecError, match=message) as info:
        make_agent(spec, GAME)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "spec, game, says",
    [
        ("minimax", "checkers", "agent 'minimax' cannot solve checkers"),
        ("minimax", "backgammon", "agent 'minimax' cannot solve backgammon"),
        ("pubeval", "tictactoe", "agent 'pubeval' plays backgammon only, not 'tictactoe'"),
        ("gnubg:ply=0", "checkers", "agent 'gnubg' plays backgammon only, not 'checkers'"),
    ],
)
def test_the_registry_refuses_an_agent_for_a_game_it_does_not_play(spec, game, says):
    """Refused before the agent is built, with one line naming the agent and the game."""
    with pytest.raises(AgentSpecError) as e:
        make_agent(spec, games.make(game))
    assert str(e.value).startswith(says) and "\n" not in str(e.value)


@pytest.mark.parametrize("spec", ["mcts:sims=10,,c=1", "mcts:sims=10,", "random:", "mcts:=3", "mcts:sims="])
def test_an_empty_option_is_an_error(spec):
    with pytest.raises(AgentSpecError, match="empty option|ends in ':'|needs key=value") as e:
        AgentSpec.parse(spec)
    assert "\n" not in str(e.value)


def test_every_registered_kind_is_an_agent_class_declaring_its_kind():
    from selfplay.agents import AGENT_KINDS, agent_class

    for kind in AGENT_KINDS:
        cls = agent_class(kind)
        assert issubclass(cls, Agent) and cls.kind == kind


def test_minimax_evaluation_is_typed_and_ranked():
    # 3 | X | X | . |
    # 2 | O | O | . |
    # 1 | . | . | . |   X to move: c3 (id 2) wins; every other move lets O win at c2
    s = GAME.initial_state()
    for a in [0, 3, 1, 4]:
        s = s.apply(a)
    info = MinimaxAgent(0).evaluate(s)
    assert isinstance(info, Evaluation) and info.unit == "value"
    assert info.top[0] == (2, 1.0) and info.value == 1.0
    assert [v for _, v in info.top] == sorted((v for _, v in info.top), reverse=True)


class LastPlay(TurnAgent):
    """Chooses the last complete play of the roll, counting its choices."""

    def __init__(self):
        self.choices = 0

    def choose_turn(self, state):
        self.choices += 1
        return games.turns(state)[-1].actions


def test_turn_agent_plays_its_chosen_turn_then_replans_off_the_path():
    bg = games.make("backgammon")
    start = bg.initial_state().apply(bg.roll_outcome(6, 5, opening=True))  # X opens with 6-5
    agent = LastPlay()
    turn = games.turns(start)[-1].actions
    assert len(turn) == 2
    state, played = start, []
    while state.current_player == start.current_player:
        a = agent.act(state)
        played.append(a)
        state = state.apply(a)
    assert tuple(played) == turn and agent.choices == 1  # one choice, played out move by move
    other = next(t for t in games.turns(start) if t.actions[0] != turn[0])
    off_path = start.apply(other.actions[0])  # someone else began this turn differently
    assert agent.act(off_path) == games.turns(off_path)[-1].actions[0] and agent.choices == 2


def test_the_td_option_schema_is_defined_once_for_the_agent_and_its_checkpoints():
    assert td_agent.SPEC_OPTIONS is td_options.SPEC_OPTIONS
    assert td_agent.parse_play_defaults is td_checkpoint.parse_play_defaults is td_options.parse_play_defaults
    assert td_agent.agent_options is td_options.agent_options
    # no cycle: the checkpoint module reads the schema from training.td.options, never from the agent
    assert "training.td.agent" not in inspect.getsource(td_checkpoint)
    source = inspect.getsource(td_options)
    assert "training.td.agent" not in source and "training.td.checkpoint" not in source
    assert td_options.parse_play_defaults("ply=2,exact=true") == {"ply": 2, "exact": True}
    with pytest.raises(AgentSpecError, match="agent 'td' has no option 'depth'"):
        td_options.parse_play_defaults("depth=2")
    with pytest.raises(AgentSpecError, match="ply must be 0, 1 or 2"):
        td_options.parse_play_defaults("ply=3")


def test_builtin_names_the_shipped_network_in_one_place():
    assert checkpoint_file("builtin") == BUILTIN and checkpoint_file("builtin", games.make("backgammon")) == BUILTIN
    assert checkpoint_file("runs/x.pt") == Path("runs/x.pt")
    with pytest.raises(AgentSpecError, match="td:builtin is a backgammon network; train one for checkers") as e:
        make_agent("td:builtin,ply=2", games.make("checkers"))
    assert "\n" not in str(e.value)
    if BUILTIN.is_file():
        td = make_agent("td:builtin,ply=2", games.make("backgammon"))
        assert td.checkpoint_path == BUILTIN and td.ply == 2 and td.identity.startswith("td:builtin,ply=2#")
