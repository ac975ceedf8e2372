"""The agent registry: spec strings name agents, `make_agent("minimax", game, seed=0)` builds them.

A spec is `kind` or `kind:ARG,key=value,...` — an optional positional argument (a path, say)
and options. The same strings work everywhere (arena, play, CLI); `AgentSpec.parse` reads one once,
where it comes in, and `make_agent` takes the `AgentSpec` (or the text, parsed there). Each kind is registered in
`AGENT_KINDS` (selfplay/registry.py) as "module:Class", a `games.agent.Agent` subclass with
`from_spec`; its module is imported only when such an agent is made, so listing kinds loads no learner. The registry
refuses a spec for a game the agent does not play (`Agent.unsupported`) before building it.
The agent contract itself lives in `games/agent.py`, below every layer that implements it.
"""

from __future__ import annotations

import hashlib
import importlib
from dataclasses import dataclass
from pathlib import Path

from games import Game
from games.agent import Agent, AgentSpecError, Evaluation, RandomAgent, TurnAgent, check_options
from mcts.minimax import GameTooLargeError, MinimaxAgent
from selfplay.registry import AGENT_KINDS  # the table of agent kinds: one line per kind (selfplay/registry.py)

__all__ = [
    "AGENT_KINDS",
    "Agent",
    "AgentSpec",
    "AgentSpecError",
    "Evaluation",
    "GameTooLargeError",
    "MinimaxAgent",
    "RandomAgent",
    "TurnAgent",
    "agent_class",
    "agent_name",
    "canonical_identity",
    "canonical_spec",
    "check_options",
    "make_agent",
    "spec_identity",
]


@dataclass(frozen=True)
class AgentSpec:
    """An agent spec: its kind, positional argument (a path, say) and options, as text, read once by `parse`.

    `str(spec)` is the text it was parsed from, stripped, parsed back to an equal spec. A spec built from
    its parts writes itself `kind[:ARG][,key=value...]`. The options stay text: each kind converts and checks
    its own (`check_options`) when it is made. An option given twice is an error. `canonical_spec(spec)`
    is the one spelling of the agent (its name in the arena), whatever order and number format were typed.
    """

    kind: str
    arg: str | None = None
    items: tuple[tuple[str, str], ...] = ()  # (key, value) options in the order given
    text: str = ""  # the spec as written (filled in from the parts when empty)

    def __post_init__(self) -> None:
        if not self.text:
            parts = ([self.arg] if self.arg is not None else []) + [f"{k}={v}" for k, v in self.items]
            object.__setattr__(self, "text", self.kind + (":" + ",".join(parts) if parts else ""))

    @classmethod
    def parse(cls, text: str, repeats: bool = False) -> AgentSpec:
        """Split 'kind:ARG,key=value' into kind, ARG (or None) and options; AgentSpecError on empty parts.

        An option given twice is an error (`repeats`: the last one counts, as stored names of old arenas have it).
        """
        if not isinstance(text, str) or not text.strip():
            raise AgentSpecError(f"empty agent spec; known kinds: {', '.join(sorted(AGENT_KINDS))}")
        kind, colon, rest = text.strip().partition(":")
        arg: str | None = None
        options: dict[str, str] = {}
        if colon and not rest.strip():
            raise AgentSpecError(f"agent spec {text!r} ends in ':'; give ARG or key=value after it, or drop the ':'")
        for item in (part.strip() for part in rest.split(",")) if rest else ():
            if not item:
                raise AgentSpecError(f"agent spec {text!r} has an empty option (two commas, or a trailing comma)")
            if "=" in item:
                key, _, value = item.partition("=")
                if not key.strip() or not value.strip():
                    raise AgentSpecError(f"agent spec {text!r}: option {item!r} needs key=value")
                if key.strip() in options and not repeats:
                    raise AgentSpecError(
                        f"agent spec {text!r} gives option {key.strip()!r} twice; give each option once"
                    )
                options.pop(key.strip(), None)
                options[key.strip()] = value.strip()
            elif arg is None:
                arg = item
            else:
                raise AgentSpecError(f"agent spec {text!r} has two positional arguments ({arg!r}, {item!r})")
        return cls(kind, arg, tuple(options.items()), text.strip())

    @property
    def options(self) -> dict[str, str]:
        """{key: value} of the options, as text."""
        return dict(self.items)

    def __str__(self) -> str:
        return self.text

    def __format__(self, format_spec: str) -> str:
        return format(self.text, format_spec)


def agent_class(kind: str) -> type[Agent]:
    """The Agent class registered under `kind`; AgentSpecError listing the known kinds."""
    target = AGENT_KINDS.get(kind)
    if target is None:
        raise AgentSpecError(f"unknown agent {kind!r}; known kinds: {', '.join(sorted(AGENT_KINDS))}")
    if not isinstance(target, str):
        return target
    module_name, class_name = target.split(":")
    return getattr(importlib.import_module(module_name), class_name)


def make_agent(spec: AgentSpec | str, game: Game, seed: int | None = None) -> Agent:
    """The agent named by `spec` (text is parsed here, once) for `game`, seeded; AgentSpecError for unknown or bad
    specs or the wrong game."""
    if not isinstance(spec, AgentSpec):
        spec = AgentSpec.parse(spec)
    cls = agent_class(spec.kind)
    reason = cls.unsupported(game)
    if reason is not None:
        raise AgentSpecError(f"agent {spec.kind!r} {reason}")
    agent = cls.from_spec(game, seed, spec.arg, spec.options)
    agent.spec = str(canonical_spec(spec))
    checkpoint = agent.checkpoint_path or spec.arg  # the file it loaded (an agent may resolve its argument to one)
    agent.identity = spec_identity(agent.spec, None if checkpoint is None else str(checkpoint))
    return agent


def _option_text(value: object) -> str:
    """An option's value written one way: ints plainly, floats shortest (1.40 -> 1.4), booleans true/false."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def canonical_spec(spec: AgentSpec | str) -> AgentSpec:
    """The one spelling of an agent: `kind[:ARG][,key=value...]` with the keys sorted, each value converted by the
    kind's declared type (`Agent.option_types`) and written one way (`mcts:sims=010,c=1.40` -> `mcts:c=1.4,sims=10`),
    and an option equal to the kind's declared default (`Agent.option_defaults`) left out (`mcts:sims=400` -> `mcts`).

    The agent it names plays exactly as the spec it was written from. A kind that declares no option types keeps
    its values as typed (sorted); a spec with an unknown kind or a bad option comes back as parsed, with its
    options sorted, for `make_agent` to refuse with its own error. AgentSpecError where the text does not parse.
    """
    if not isinstance(spec, AgentSpec):
        spec = AgentSpec.parse(spec)
    items = dict(spec.items)
    try:
        cls = agent_class(spec.kind)
    except (AgentSpecError, ImportError):
        cls = None
    types = None if cls is None else cls.option_types
    if types is not None:
        try:
            converted = check_options(spec.kind, spec.arg, items, types, needs_arg=spec.arg is not None)
        except AgentSpecError:
            converted = None
        if converted is not None:
            defaults = cls.option_defaults  # type: ignore[union-attr]
            items = {k: _option_text(v) for k, v in converted.items() if not (k in defaults and defaults[k] == v)}
    return AgentSpec(spec.kind, spec.arg, tuple(sorted(items.items())))


def canonical_identity(name: str) -> str:
    """A stored agent name (a spec, '#' and a checkpoint hash where it loads a file) in canonical form.

    How old arena databases are migrated: two spellings of one agent become one name. A name that is no
    spec (a class name, a kind this process lacks) is kept as it is; a repeated option counts once, the last.
    """
    spec, hash_mark, digest = name.rpartition("#")
    if not (hash_mark and len(digest) == 8 and all(c in "0123456789abcdef" for c in digest)):
        spec, digest = name, ""
    try:
        text = str(canonical_spec(AgentSpec.parse(spec, repeats=True)))
    except AgentSpecError:
        return name
    return text + (f"#{digest}" if digest else "")


def spec_identity(spec: str, arg: str | None) -> str:
    """The spec, plus '#' and a short hash of the file it loads, so an overwritten checkpoint is a new agent."""
    if arg is not None and Path(arg).is_file():
        digest = hashlib.sha256(Path(arg).read_bytes()).hexdigest()[:8]
        return f"{spec}#{digest}"
    return spec


def agent_name(agent: Agent) -> str:
    """The agent's identity (spec + checkpoint hash), its spec, or its class name."""
    return agent.name
