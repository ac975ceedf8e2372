"""The selfplay layer's extension points, in one place: agent kinds, commands, learners and benchmarks.

Every entry is a string, imported only when used, so `selfplay games` (or listing agent kinds)
loads no learner and no torch:

- `AGENT_KINDS`: spec kind -> "module:Class", a `games.agent.Agent` subclass with `from_spec`
  (`selfplay.agents.make_agent` builds it from a spec string such as `mcts:sims=400`).
- `COMMANDS`: the modules of `selfplay COMMAND`, in --help order.
- `TRAINERS`: the modules of `selfplay train NAME`.
- `BENCHMARKS`: the modules of `selfplay bench NAME`.

A command, trainer or benchmark module has `register(subparsers)`, which adds its parser(s) and
sets `func` (called with the parsed args, returns an exit status). A command module named after its
command (`selfplay.commands.arena`) is the only one `selfplay arena ...` imports (a fast start; any other
name still works, with every module imported). Add an extension with one line here, or at run time (tests, plug-ins) with `register_agent`, `register_command`,
`register_trainer` or `register_benchmark`; a run-time entry lives in this process only (arena
worker processes started by spawn do not see it). The games' own tables are in games/registry.py.
README.md and docs/DESIGN.md ("Adding a game", "Adding an agent", "Adding a learner") list every
file an extension touches.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from games.registry import check_name, check_target

if TYPE_CHECKING:
    from games.agent import Agent

# One line per kind: kind -> "module:Class" (imported when the agent is made), or the class itself.
AGENT_KINDS: dict[str, str | type[Agent]] = {
    "random": "games.agent:RandomAgent",
    "minimax": "mcts.minimax:MinimaxAgent",
    "alphabeta": "selfplay.baselines.alphabeta:AlphaBetaAgent",
    "mcts": "selfplay.baselines.mcts:MCTSAgent",
    "tabular": "training.tabular.agent:TabularAgent",
    "pubeval": "selfplay.baselines.pubeval:PubevalAgent",
    "gnubg": "selfplay.baselines.gnubg:GnubgAgent",
    "td": "training.td.agent:TDAgent",
    "az": "training.alphazero.agent:AZAgent",
    "dqn": "training.dqn.agent:DQNAgent",
    "reinforce": "training.pg.agent:ReinforceAgent",
    "ppo": "training.pg.agent:PPOAgent",
    "muzero": "training.muzero.agent:MuZeroAgent",
}

# One line per sub-command module of `selfplay`, in --help order.
COMMANDS: list[str] = [
    "selfplay.commands.games",
    "selfplay.commands.arena",
    "selfplay.commands.ratings",
    "selfplay.commands.play",
    "selfplay.commands.bench",
    "selfplay.commands.solve",
    "selfplay.commands.train",
    "selfplay.commands.plot",
    "selfplay.commands.analyze",
    "selfplay.commands.rollout",
    "selfplay.commands.serve",
]

# One line per trainer module of `selfplay train` (a module may add several: td adds td and td-distill;
# deeprl adds dqn, reinforce and ppo).
TRAINERS: list[str] = [
    "selfplay.trainers.tabular",
    "selfplay.trainers.alphazero",
    "selfplay.trainers.td",
    "selfplay.trainers.deeprl",
    "selfplay.trainers.muzero",
]

# One line per benchmark module of `selfplay bench` (the same code as benchmarks/).
BENCHMARKS: list[str] = [
    "selfplay.bench.engines",
    "selfplay.bench.mcts",
    "selfplay.bench.arena",
    "selfplay.bench.checkers",
    "selfplay.bench.backgammon",
    "selfplay.bench.families",
    "selfplay.bench.move_error",
    "selfplay.bench.gnubg_hint",
    "selfplay.bench.error_rate",
    "selfplay.bench.web",
]


def register_agent(kind: str, target: str | type[Agent]) -> None:
    """Add (or replace) the agent kind `kind`: a "module:Class" string or the Agent class itself."""
    if isinstance(target, str):
        check_target(kind, target)
    else:
        check_name(kind)
    AGENT_KINDS[kind] = target


def _add_module(table: list[str], module: str) -> None:
    check_name(module)
    if module not in table:
        table.append(module)


def register_command(module: str) -> None:
    """Add the module of a `selfplay` sub-command (it has `register(subparsers)`), after the others."""
    _add_module(COMMANDS, module)


def register_trainer(module: str) -> None:
    """Add the module of a `selfplay train` learner (it has `register(subparsers)`), after the others."""
    _add_module(TRAINERS, module)


def register_benchmark(module: str) -> None:
    """Add the module of a `selfplay bench` benchmark (it has `register(subparsers)`), after the others."""
    _add_module(BENCHMARKS, module)


__all__ = [
    "AGENT_KINDS",
    "BENCHMARKS",
    "COMMANDS",
    "TRAINERS",
    "register_agent",
    "register_benchmark",
    "register_command",
    "register_trainer",
]
