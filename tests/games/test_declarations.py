"""What every game declares: its options (which rebuild it) and its optional hooks and capabilities."""

import pytest

import games
import games.batched as gb
from games.base import Game

# Every registered game with every value of each of its options (the defaults first).
VARIANTS = [("tictactoe", {}), ("checkers", {}), ("backgammon", {}), ("backgammon", {"scoring": "winloss"})]


def test_every_registered_game_is_listed():
    assert sorted({name for name, _ in VARIANTS}) == games.names()


@pytest.mark.parametrize(("name", "options"), VARIANTS)
def test_make_with_the_declared_options_rebuilds_the_same_game(name, options):
    game = games.make(name, **options)
    assert isinstance(game.options, dict) and options.items() <= game.options.items()
    again = games.make(game.name, **game.options)
    assert type(again) is type(game) and again.options == game.options
    assert again.facts() == game.facts() and repr(again) == repr(game)
    assert again.initial_state().key() == game.initial_state().key()


def test_backgammon_always_declares_its_scoring():
    assert games.make("backgammon").options == {"scoring": "gammons"}
    assert games.make("backgammon", scoring="winloss").options == {"scoring": "winloss"}
    assert games.make("checkers").options == {} and games.make("tictactoe").options == {}


def test_batched_from_states_keeps_the_options():
    game = games.make("backgammon", scoring="winloss")
    state = game.initial_state()
    state = state.apply(state.chance_outcomes()[0][0])
    assert gb.from_states([state]).scoring == "winloss"


def test_optional_hooks_and_capabilities_are_declared():
    for name in games.names():
        game = games.make(name)
        assert isinstance(game.has_move_priority, bool) and isinstance(game.solvable, bool)
        state = game.initial_state()
        while state.is_chance():
            state = state.apply(state.chance_outcomes()[0][0])
        if not game.has_move_priority:
            assert all(game.move_priority(state, a) == 0 for a in state.legal_actions())
    assert games.make("checkers").has_move_priority
    assert [name for name in games.names() if games.make(name).solvable] == ["tictactoe"]
    assert Game.solvable is False and Game.has_move_priority is False
