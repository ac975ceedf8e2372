"""The td agent's options, defined once: a spec's (`td:PATH,ply=2,top=8,...`) and a checkpoint's play defaults.

`SPEC_OPTIONS` is the schema (option -> type). `spec_options(arg, options)` converts a spec's text
options to those types; `parse_play_defaults(text)` converts and checks the defaults a checkpoint
carries (`"ply=2,exact=true"`, written by `export_network`); `agent_options(**setting)` checks the
ranges of a setting — the checkpoint's defaults with the spec's options over them — and gives
TDAgent's keyword arguments. Every error is one AgentSpecError line naming what is accepted.
training/td/agent.py (the agent) and training/td/checkpoint.py (export, ensembles) both import
this module, which imports neither of them.
"""

from __future__ import annotations

from typing import Any

from games import Game
from games.agent import AgentSpecError, boolean, check_options, play_default_options
from training.td.search import MoveFilter

CUBE_POLICIES = ("janowski", "none")
PLAY_VALUES = ("cubeless", "cubeful")  # how a candidate play is valued (training/td/cubeful.py)
SPEC_OPTIONS = {
    "ply": int, "top": int, "within": float, "top1": int, "within1": float, "cube": str, "exact": boolean,
    "plays": str,
}  # fmt: skip
TWO_PLY_FILTER = MoveFilter(top=8, within=0.16, top1=2, within1=0.04)  # gnubg's "Normal" filter for its 2-ply


def spec_options(arg: str | None, options: dict[str, str]) -> dict[str, Any]:
    """A `td:PATH,key=value` spec's options converted to their types; AgentSpecError (one line) if not td options."""
    return check_options("td", arg, options, SPEC_OPTIONS, needs_arg=True)


def agent_options(
    ply: int = 0, cube: str = "janowski", exact: bool = False, plays: str = "cubeless", **filter_options: float
) -> dict:
    """Checked (ply, cube, exact, plays, MoveFilter) keyword arguments of TDAgent; AgentSpecError names a bad one."""
    if ply not in (0, 1, 2):
        raise AgentSpecError(f"agent 'td': ply must be 0, 1 or 2, got ply={ply}")
    if cube not in CUBE_POLICIES:
        raise AgentSpecError(f"agent 'td': cube must be one of {', '.join(CUBE_POLICIES)}, got {cube!r}")
    if plays not in PLAY_VALUES:
        raise AgentSpecError(f"agent 'td': plays must be one of {', '.join(PLAY_VALUES)}, got {plays!r}")
    base = TWO_PLY_FILTER if ply == 2 else MoveFilter()
    values = {**base.__dict__, **filter_options}
    if values["top"] < 0 or values["top1"] < 1 or values["within"] < 0 or values["within1"] < 0:
        raise AgentSpecError(f"agent 'td': top must be >= 0, top1 >= 1, within and within1 >= 0, got {filter_options}")
    return {"ply": ply, "cube": cube, "exact": bool(exact), "plays": plays, "move_filter": MoveFilter(**values)}


def parse_play_defaults(text: str, game: Game | None = None) -> dict[str, object]:
    """`"ply=2,exact=true"` -> {"ply": 2, "exact": True}, checked as td agent options; AgentSpecError if not.

    The options do not depend on the game; `game` is accepted for callers that pass it.
    """
    opts = play_default_options("td", text, SPEC_OPTIONS)
    agent_options(**opts)
    return opts


__all__ = [
    "CUBE_POLICIES",
    "PLAY_VALUES",
    "SPEC_OPTIONS",
    "TWO_PLY_FILTER",
    "agent_options",
    "parse_play_defaults",
    "spec_options",
]
