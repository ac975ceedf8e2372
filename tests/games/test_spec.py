"""`--game NAME,key=value,...`: the one game-spec parser (games/spec.py) and every command that takes --game."""

import pytest

import games
from games.spec import GameSpecError, canonical, game_spec, make_game, options_text, parse_game_spec
from selfplay.cli import main


def test_options_are_converted_to_the_declared_types():
    assert parse_game_spec("backgammon") == ("backgammon", {})
    assert parse_game_spec(" backgammon , scoring = winloss ") == ("backgammon", {"scoring": "winloss"})
    assert make_game("backgammon,cube=money,jacoby=false,beavers=no").options == {
        "scoring": "gammons", "cube": "money", "jacoby": False, "beavers": False}  # fmt: skip
    assert make_game("backgammon,match=7").match_length == 7


def test_the_canonical_spec_names_each_option_that_differs_from_the_default_game():
    assert game_spec(games.make("backgammon")) == "backgammon"
    assert canonical("backgammon,scoring=gammons") == "backgammon"  # a default spelled out is the same game
    assert canonical("backgammon,match=7") == "backgammon,match=7"
    # money play records its resolved Jacoby/beaver rules, so sessions under other rules never mix
    assert canonical("backgammon,cube=money") == "backgammon,cube=money,jacoby=true,beavers=true"
    for text in ("backgammon,cube=money,beavers=false", "backgammon,match=3", "tictactoe"):
        g = make_game(text)
        assert make_game(game_spec(g)).options == g.options


@pytest.mark.parametrize(
    "text, words",
    [
        ("chess", "unknown game 'chess'; known games: backgammon, checkers, tictactoe"),
        ("backgammon,cubes=money", "game 'backgammon' has no option 'cubes'; options: scoring=<str>"),
        ("backgammon,match", "'match' is not key=value"),
        ("backgammon,match=seven", "match must be a match length"),
        ("backgammon,match=7,cube=money", "not both"),
        ("backgammon,match=7,match=5", "gives option 'match' twice"),
        ("tictactoe,size=4", "game 'tictactoe' has no option 'size'; options: none"),
        ("", "empty game spec"),
    ],
)
def test_a_bad_spec_is_one_line_naming_the_accepted_options(text, words):
    with pytest.raises(GameSpecError) as e:
        make_game(text)
    assert words in str(e.value) and "\n" not in str(e.value)


def test_the_options_text_lists_each_option_with_its_default():
    text = options_text("backgammon")
    assert "scoring=<str> (default gammons)" in text and "match=" in text and "jacoby=" in text


@pytest.mark.parametrize(
    "argv",
    [
        ["arena", "--game", "backgammon,cubes=1", "--agents", "random", "pubeval"],
        ["arena", "sprt", "random", "pubeval", "--game", "backgammon,cubes=1"],
        ["play", "--game", "backgammon,cubes=1"],
        ["ratings", "--game", "backgammon,cubes=1"],
        ["solve", "--game", "tictactoe,cubes=1"],
        ["analyze", "x.txt", "--game", "backgammon,cubes=1"],
        ["train", "td", "--game", "backgammon,cubes=1"],
        ["train", "tabular", "--game", "tictactoe,cubes=1"],
        ["bench", "engines", "--game", "backgammon,cubes=1"],
        ["arena", "export", "--mat", "x.mat", "--game", "backgammon,cubes=1"],
    ],
)
def test_every_command_with_game_reads_the_spec_syntax(argv, capsys):
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "game 'backgammon' has no option 'cubes'" in err or "game 'tictactoe' has no option 'cubes'" in err
    assert "options:" in err


def test_learners_whose_config_names_the_game_alone_refuse_options(capsys):
    with pytest.raises(SystemExit):
        main(["train", "alphazero", "--game", "backgammon,match=7", "--out", "x"])
    assert "train alphazero takes a game name only" in capsys.readouterr().err
