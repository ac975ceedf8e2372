"""Analyse a `GameRecord` with agents made from specs (the default per game), with a progress bar."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import IO

from games import Game
from games.agent import Agent
from games.spec import GameSpec
from selfplay.agents import AgentSpecError, make_agent
from selfplay.analysis import default_agent_specs
from selfplay.analysis.core import Analysis, analyse, count_turns, uses_equity
from selfplay.analysis.records import GameRecord


def make_analysis_agent(game: Game, spec: str | None, luck: bool = False, seed: int = 0) -> Agent:
    """The agent of `spec` for `game`, or the first default for the game that can be made (gnubg only where installed)."""

    if spec is not None:
        return make_agent(spec, game, seed=seed)

    errors = []
    for candidate in default_agent_specs(game.name, luck=luck):
        try:
            return make_agent(candidate, game, seed=seed)
        except (AgentSpecError, ValueError, OSError, RuntimeError, ImportError) as e:
            errors.append(f"{candidate}: {e}")
    raise ValueError(
        f"no default analysis agent for {GameSpec.of(game)} could be made ({'; '.join(errors) or 'none known'})"
    )


def analyse_record(
    record: GameRecord,
    agent_spec: str | None = None,
    luck_spec: str | None = None,
    progress: bool | Callable[[int], None] = True,
    stream: IO[str] | None = None,
    seed: int = 0,
) -> Analysis:
    """Analyse one game; agents are made here and closed afterwards.

    `progress`: True draws a progress bar on `stream` (default stderr); a function is called with 1 after each
    turn instead (`selfplay serve`'s analysis job counts its turns so), out of `count_turns(record.start, record.actions)`.
    """
    game = record.game
    agent = make_analysis_agent(game, agent_spec, seed=seed)
    luck_agent = None
    try:
        if uses_equity(game) and game.has_chance:
            luck_agent = agent if luck_spec == "same" else make_analysis_agent(game, luck_spec, True, seed)
        total = count_turns(record.start, record.actions)
        bar = None
        update = progress if callable(progress) else None
        if progress is True and total:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=f"analysing {record.label}", unit="move", leave=False,
                       file=stream or sys.stderr)  # fmt: skip
        try:
            result = analyse(
                game,
                record.start,
                record.actions,
                agent,
                agent_name=agent.spec or agent.name,
                luck_agent=luck_agent,
                names=record.names,
                progress=bar.update if bar is not None else update,
            )
        finally:
            if bar is not None:
                bar.close()
    finally:
        agent.close()
        if luck_agent is not None and luck_agent is not agent:
            luck_agent.close()
    result.source = record.label
    if not result.result:  # a game the moves do not finish: the record's result (a resignation), if it has one
        given = record.tags.get("Result", "").strip()
        if given and given != "*":
            how = record.tags.get("Termination", "").strip()
            result.result = f"{given} ({how})" if how else given
    return result
