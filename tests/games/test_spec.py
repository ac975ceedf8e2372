"""`--game NAME,key=value,...`: the one game-spec parser (games/spec.py) and every command that takes --game."""

import pickle

import pytest

import games
from games.spec import GameSpec, GameSpecError, make_game, options_text, parse_game_spec
from selfplay.cli import main
from selfplay.commands.gamearg import game_type, name_only_game_type


def test_options_are_converted_to_the_declared_types():
    assert parse_game_spec("backgammon") == ("backgammon", {})
    assert parse_game_spec(" backgammon , scoring = winloss ") == ("backgammon", {"scoring": "winloss"})
    assert make_game("backgammon,cube=money,jacoby=false,beavers=no").options == {
        "scoring": "gammons", "cube": "money", "jacoby": False, "beavers": False}  # fmt: skip
    assert make_game("backgammon,match=7").match_length == 7


def canonical(text):
    return str(GameSpec.parse(text))


def test_the_canonical_spec_names_each_option_that_differs_from_the_default_game():
    assert str(GameSpec.of(games.make("backgammon"))) == "backgammon"
    assert canonical("backgammon,scoring=gammons") == "backgammon"  # a default spelled out is the same game
    assert canonical("backgammon,match=7") == "backgammon,match=7"
    # money play records its resolved Jacoby/beaver rules, so sessions under other rules never mix
    assert canonical("backgammon,cube=money") == "backgammon,cube=money,jacoby=true,beavers=true"
    for text in ("backgammon,cube=money,beavers=false", "backgammon,match=3", "tictactoe"):
        g = make_game(text)
        assert GameSpec.of(g).make().options == g.options


SPELLINGS = [
    ("backgammon", " backgammon , scoring = gammons "),
    ("backgammon,cube=money", "backgammon,beavers=yes,cube=money,jacoby=on"),
    ("backgammon,match=7,scoring=winloss", "backgammon,scoring=winloss,match=7"),
    ("backgammon,features=hand", "backgammon,features=hand,scoring=gammons"),
    ("checkers", "checkers"),
    ("tictactoe", " tictactoe"),
]


@pytest.mark.parametrize("one, other", SPELLINGS)
def test_a_game_spec_round_trips_and_two_spellings_of_one_game_are_one_spec(one, other):
    a, b = GameSpec.parse(one), GameSpec.parse(other)
    assert a == b and hash(a) == hash(b) and str(a) == str(b)  # one identity whatever the spelling
    assert GameSpec.parse(str(a)) == a  # parse -> str -> parse
    assert GameSpec.of(a.make()) == a  # the game it makes has this spec
    assert a.make().options == make_game(one).options and type(a.make()) is type(make_game(one))
    assert f"{a:<40}" == f"{str(a):<40}"  # formats as its text


def test_a_game_spec_holds_resolved_values_and_lays_options_over():
    spec = GameSpec.parse("backgammon,cube=money,jacoby=false")
    assert spec.name == "backgammon"
    assert spec.options == {"cube": "money", "jacoby": False, "beavers": True}
    assert str(spec) == "backgammon,cube=money,jacoby=false,beavers=true"
    seven = GameSpec.parse("backgammon").with_options(match=7)
    assert seven == GameSpec.parse("backgammon,match=7") and seven.options == {"match": 7}
    assert seven.make().options["match"] == 7
    assert pickle.loads(pickle.dumps(seven)) == seven  # the arena sends it to worker processes
    assert GameSpec.parse("backgammon,scoring=winloss") != GameSpec.parse("backgammon")
    with pytest.raises(GameSpecError, match="not both"):
        spec.with_options(match=7)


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
    with pytest.raises(GameSpecError) as parsed:
        GameSpec.parse(text)
    assert str(parsed.value) == str(e.value)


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


def test_the_game_argument_is_parsed_once_into_a_game_spec():
    assert game_type("backgammon,scoring=gammons") == GameSpec.parse("backgammon") == GameSpec("backgammon")
    assert name_only_game_type("td")("tictactoe") == "tictactoe"  # the name, as the learner's config records it


def test_learners_whose_config_names_the_game_alone_refuse_options(capsys, tmp_path):
    with pytest.raises(SystemExit):
        main(["train", "dqn", "--game", "backgammon,features=hand", "--out", str(tmp_path / "x")])
    assert "train dqn takes a game name only" in capsys.readouterr().err
    # the search learners record the game as a spec: options are taken, a cube game refused in one line
    assert main(["train", "alphazero", "--game", "backgammon,match=7", "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert "game 'backgammon,match=7': AlphaZero learns cubeless games" in err and err.count("\n") == 1
    assert not (tmp_path / "y").exists()
