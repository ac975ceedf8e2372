"""The three extension recipes, done end to end: README.md "Extending" and docs/DESIGN.md "Adding a game",
"Adding an agent", "Adding a learner".

Each test writes a toy extension into a temporary package (tmp_path on sys.path), registers it at run
time through the registry API (`games.registry.register_game`, `selfplay.registry.register_agent`,
`register_trainer`) — the run-time twin of the one line a newcomer adds to the table — and drives it
the way a user would: the toy game passes `games.testing.check_game` and plays in `selfplay arena`; the
toy agent is made from a spec string and plays an arena game; the toy learner trains with
`selfplay train toy --out DIR` and its product plays as an agent. The docs' file lists are read back
and every file they name must exist, so the recipes cannot silently go stale.
"""

from __future__ import annotations

import re
import sqlite3
import sys
import textwrap
from pathlib import Path

import pytest

import games
import games.registry
import selfplay.registry
from games.testing import check_game
from selfplay.agents import AgentSpecError, make_agent
from selfplay.cli import main

ROOT = Path(__file__).resolve().parents[2]
RECIPES = ("Adding a game", "Adding an agent", "Adding a learner")
# The shipped extension each recipe's `<name>` placeholder stands for when its files are checked.
EXAMPLES = {"Adding a game": "tictactoe", "Adding an agent": "alphabeta", "Adding a learner": "tabular"}


@pytest.fixture
def toy_package(tmp_path, monkeypatch):
    """A folder on sys.path for toy modules; the registries and sys.modules are restored afterwards."""
    tables = [games.registry.GAMES, games.registry.BATCHED, games.registry.GYMNASIUM_IDS, selfplay.registry.AGENT_KINDS]
    lists = [selfplay.registry.COMMANDS, selfplay.registry.TRAINERS, selfplay.registry.BENCHMARKS]
    saved_tables = [dict(t) for t in tables]
    saved_lists = [list(x) for x in lists]
    modules = set(sys.modules)
    package = tmp_path / "plugins"
    package.mkdir()
    monkeypatch.syspath_prepend(str(package))

    def write(name: str, source: str) -> None:
        (package / f"{name}.py").write_text(textwrap.dedent(source))

    yield write
    for table, saved in zip(tables, saved_tables, strict=True):
        table.clear()
        table.update(saved)
    for table, saved in zip(lists, saved_lists, strict=True):
        table[:] = saved
    for name in set(sys.modules) - modules:
        if name.startswith("toy_"):
            del sys.modules[name]


# --- the toy game: Nim, take 1 or 2 stones, whoever takes the last stone wins -----------------------

TOY_GAME = '''
    """Nim: `stones` stones, each turn take 1 or 2; whoever takes the last stone wins."""

    import numpy as np

    from games.base import TERMINAL, Game, NotationError, State


    class Nim(Game):
        name = "nim"
        num_actions = 2  # action a takes a + 1 stones
        max_payoff = 1.0
        solvable = True
        player_names = ("first", "second")

        def __init__(self, stones: int = 5):
            self.stones = stones
            self.observation_shape = (stones + 1,)
            self.max_game_length = stones

        @property
        def options(self):
            return {"stones": self.stones}

        def initial_state(self):
            return NimState(self, self.stones, 0)


    class NimState(State):
        def __init__(self, game, stones, mover):
            self.game, self.stones, self.mover = game, stones, mover

        @property
        def current_player(self):
            return TERMINAL if self.stones == 0 else self.mover

        def legal_actions(self):
            return [a for a in (0, 1) if a < self.stones]

        def apply(self, action):
            if action not in self.legal_actions():
                raise self.illegal(action)
            return NimState(self.game, self.stones - action - 1, 1 - self.mover)

        def returns(self):
            if self.stones:
                return (0.0, 0.0)
            return (-1.0, 1.0) if self.mover == 0 else (1.0, -1.0)  # the player who just moved took the last

        def observation(self, player):
            obs = np.zeros(self.game.stones + 1, dtype=np.float32)
            obs[self.stones] = 1.0
            return obs

        def key(self):
            return (self.stones, self.mover)

        def action_to_string(self, action):
            return str(action + 1)

        def parse_move(self, text):
            if text.strip() not in ("1", "2"):
                raise NotationError(f"take 1 or 2 stones, not {text!r}")
            return [int(text) - 1]

        def __str__(self):
            return f"{self.stones} stones left, {self.game.player_names[self.mover]} to take"
'''


def test_adding_a_game(toy_package, tmp_path, capsys):
    toy_package("toy_nim", TOY_GAME)
    games.registry.register_game("nim", "toy_nim:Nim")  # = one line in GAMES, games/registry.py
    assert "nim" in games.names()
    report = check_game(games.make("nim"), n_games=20, seed=0)
    assert report["games"] == 20 and report["decisions"] > 20
    check_game(games.make("nim", stones=7), n_games=5, seed=1)
    assert main(["games"]) == 0 and "nim" in capsys.readouterr().out
    db = tmp_path / "arena.sqlite"
    argv = ["arena", "--game", "nim,stones=7", "--agents", "minimax", "random", "--games", "4", "--db", str(db)]
    assert main([*argv, "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "1 pairings x 4 games" in out and "minimax" in out
    with sqlite3.connect(db) as con:
        rows = con.execute("SELECT game, agent0, payoff0, payoff1 FROM games").fetchall()
    assert len(rows) == 4 and {g for g, *_ in rows} == {"nim,stones=7"}  # the canonical spec
    # 7 stones: the first player wins (take 1, then 3 minus the reply), so minimax wins every game it starts
    assert [p0 for _, first, p0, _ in rows if first == "minimax"] == [1.0, 1.0]


def test_a_registered_name_must_be_one_word_and_a_target_module_colon_attribute():
    with pytest.raises(ValueError, match="one word"):
        games.registry.register_game("my game", "toy_nim:Nim")
    with pytest.raises(ValueError, match="module:attribute"):
        games.registry.register_game("nim", "toy_nim.Nim")
    with pytest.raises(ValueError, match="one word"):
        selfplay.registry.register_agent("a:b", "toy:Agent")
    assert "nim" not in games.names()


# --- the toy agent: takes the most it may (or a fixed amount) ----------------------------------------

TOY_AGENT = '''
    """`greedy[:take=N]`: the legal action with the highest id (or the N-th highest), on any game."""

    from games.agent import Agent, check_options


    class GreedyAgent(Agent):
        kind = "greedy"

        def __init__(self, rank: int = 1):
            self.rank = rank

        @classmethod
        def from_spec(cls, game, seed, arg, options):
            values = check_options("greedy", arg, options, {"rank": int})
            return cls(values.get("rank", 1))

        def act(self, state):
            legal = state.legal_actions()
            return legal[-min(self.rank, len(legal))]
'''


def test_adding_an_agent(toy_package, tmp_path, capsys):
    toy_package("toy_greedy", TOY_AGENT)
    selfplay.registry.register_agent("greedy", "toy_greedy:GreedyAgent")  # = one line in AGENT_KINDS
    game = games.make("tictactoe")
    agent = make_agent("greedy:rank=2", game, seed=0)
    assert agent.spec == "greedy:rank=2" and agent.act(game.initial_state()) == 7
    with pytest.raises(AgentSpecError, match="has no option 'depth'"):
        make_agent("greedy:depth=2", game)
    db = tmp_path / "arena.sqlite"
    argv = ["arena", "--game", "tictactoe", "--agents", "greedy", "minimax", "--games", "2", "--db", str(db)]
    assert main([*argv, "--no-progress"]) == 0
    assert "greedy" in capsys.readouterr().out
    with sqlite3.connect(db) as con:
        (n,) = con.execute("SELECT COUNT(*) FROM games").fetchone()
    assert n == 2


# --- the toy learner: a bandit over first actions, its product a JSON file played by the `toy` agent ---

TOY_LEARNER = '''
    """The toy learner (training layer): the mean return of each action for its mover, over random games;
    and the `toy:PATH` agent that plays the legal action of the highest mean."""

    import json
    import random

    import games
    from games.agent import Agent, AgentSpecError, check_options


    def learn(game, n_games, seed):
        rng = random.Random(seed)
        total = [0.0] * game.num_actions
        count = [0] * game.num_actions
        for _ in range(n_games):
            state, moves = game.initial_state(), []
            while not state.is_terminal():
                action = rng.choice(state.legal_actions())
                moves.append((state.current_player, action))
                state = state.apply(action)
            returns = state.returns()
            for player, action in moves:
                total[action] += returns[player]
                count[action] += 1
        return [t / c if c else 0.0 for t, c in zip(total, count)]


    class ToyAgent(Agent):
        kind = "toy"

        def __init__(self, values):
            self.values = values

        @classmethod
        def from_spec(cls, game, seed, arg, options):
            check_options("toy", arg, options, {}, needs_arg=True)
            product = json.loads(open(arg).read())
            if product["game"] != game.name:
                raise AgentSpecError(f"agent 'toy': {arg} was trained on {product['game']}, not {game.name}")
            agent = cls(product["values"])
            agent.checkpoint_path = arg
            return agent

        def act(self, state):
            return max(state.legal_actions(), key=lambda a: self.values[a])
'''

TOY_TRAINER = '''
    """`selfplay train toy`: the command line of the toy learner (selfplay layer)."""

    import json
    from pathlib import Path

    import games
    from toy_learner import learn


    def register(sub):
        p = sub.add_parser("toy", help="a toy learner: mean return per action over random games")
        p.add_argument("--game", default="tictactoe")
        p.add_argument("--games", type=int, default=200)
        p.add_argument("--seed", type=int, default=0)
        p.add_argument("--out", required=True, help="run folder")
        p.set_defaults(func=run)


    def run(args):
        game = games.make(args.game)
        out = Path(args.out)
        if (out / "values.json").exists():
            raise ValueError(f"{out} already holds a run")
        out.mkdir(parents=True, exist_ok=True)
        values = learn(game, args.games, args.seed)
        (out / "values.json").write_text(json.dumps({"game": game.name, "values": values}))
        print(f"toy: {args.games} games -> toy:{out / 'values.json'}")
        return 0
'''


def test_adding_a_learner(toy_package, tmp_path, capsys):
    toy_package("toy_learner", TOY_LEARNER)
    toy_package("toy_trainer", TOY_TRAINER)
    selfplay.registry.register_trainer("toy_trainer")  # = one line in TRAINERS
    selfplay.registry.register_agent("toy", "toy_learner:ToyAgent")  # = one line in AGENT_KINDS
    out = tmp_path / "runs" / "toy"
    assert main(["train", "toy", "--game", "tictactoe", "--games", "300", "--out", str(out)]) == 0
    product = out / "values.json"
    assert f"toy:{product}" in capsys.readouterr().out
    assert main(["train", "toy", "--out", str(out)]) == 2  # a one-line error, as for every learner
    assert "already holds a run" in capsys.readouterr().err
    game = games.make("tictactoe")
    agent = make_agent(f"toy:{product}", game, seed=0)
    assert agent.act(game.initial_state()) == 4  # the centre: the best first move of random games
    assert agent.identity.startswith(f"toy:{product}#")  # the product's hash names the agent
    with pytest.raises(AgentSpecError, match="trained on tictactoe"):
        make_agent(f"toy:{product}", games.make("checkers"))
    db = tmp_path / "arena.sqlite"
    argv = ["arena", "--game", "tictactoe", "--agents", f"toy:{product}", "random", "--games", "4"]
    assert main([*argv, "--db", str(db), "--no-progress"]) == 0
    assert "toy:" in capsys.readouterr().out


# --- the docs name every file of each recipe, and those files exist ----------------------------------


def recipe_files(path: Path, title: str) -> list[str]:
    """The files a recipe lists: the first `code span` of each list item under the heading `title`."""
    text = path.read_text(encoding="utf-8")
    match = re.search(rf"^(#+) {re.escape(title)}\s*$", text, flags=re.MULTILINE)
    assert match, f"{path.name} has no section {title!r}"
    level = len(match.group(1))
    body = text[match.end() :]
    end = re.search(rf"^#{{1,{level}}} ", body, flags=re.MULTILINE)
    body = body[: end.start()] if end else body
    return re.findall(r"^\s*(?:[-*]|\d+\.) `([^`]+)`", body, flags=re.MULTILINE)


@pytest.mark.parametrize("doc", ["README.md", "docs/DESIGN.md"])
@pytest.mark.parametrize("title", RECIPES)
def test_each_recipe_lists_files_that_exist(doc, title):
    files = recipe_files(ROOT / doc, title)
    assert len(files) >= 2, f"{doc}, {title!r}: no file list"
    for name in files:
        path = ROOT / name.replace("<name>", EXAMPLES[title])
        assert path.exists(), f"{doc}, {title!r} names {name}: {path.relative_to(ROOT)} does not exist"


@pytest.mark.parametrize("title", RECIPES)
def test_the_readme_and_the_design_list_the_same_files(title):
    assert recipe_files(ROOT / "README.md", title) == recipe_files(ROOT / "docs/DESIGN.md", title)


def test_the_registry_tables_the_recipes_name_are_where_they_say():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for table, module in (("GAMES", games.registry), ("AGENT_KINDS", selfplay.registry)):
        assert f"`{table}`" in readme and hasattr(module, table)
    assert "`TRAINERS`" in readme and "selfplay.trainers.tabular" in selfplay.registry.TRAINERS
    assert "tabular" in selfplay.registry.AGENT_KINDS
