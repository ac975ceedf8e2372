"""Config plumbing shared by the learners: field docs, strict dict loading, TOML text, overrides.

Every `selfplay train LEARNER` resolves its config the same way (`resolve`), each layer
overriding the one before:

    defaults < saved config (with --resume) < --config FILE < --field flags < --set KEY=VALUE

`--set` takes dotted keys for nested sections (`mcts.sims=64`) and TOML values
(`--set 'eval_opponents=["minimax", "random"]'`; bare words are strings). `add_flags` generates
one `--field-name` flag per top-level scalar field of a config dataclass, with its docstring.
"""

from __future__ import annotations

import argparse
import ast
import copy
import inspect
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import MISSING, asdict, fields, is_dataclass
from pathlib import Path
from typing import Any

from games.agent import Number
from games.spec import GameSpec

PRECEDENCE = "defaults < saved config (--resume) < --config FILE < --field flags < --set KEY=VALUE"


def field_docs(cls: type) -> dict[str, str]:
    """{field: its docstring} for a config dataclass (the string under each field; --help texts)."""
    body = ast.parse(inspect.getsource(cls)).body[0].body  # type: ignore[attr-defined]
    docs = {}
    for node, doc in zip(body, body[1:], strict=False):
        if isinstance(node, ast.AnnAssign) and isinstance(doc, ast.Expr) and isinstance(doc.value, ast.Constant):
            docs[node.target.id] = str(doc.value.value)  # type: ignore[union-attr]
    return docs


def check_keys(cls: type, values: dict[str, Any], what: str) -> None:
    """ValueError naming the unknown keys and the known ones, when `values` has keys `cls` lacks."""
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown {what} keys {unknown}; known: {', '.join(sorted(known))}")


def toml_value(v: Any) -> str:
    """One value as TOML (booleans, strings, numbers and lists of them)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return repr(v)


def to_toml(values: dict[str, Any]) -> str:
    """A dict as TOML text: its plain keys first, then one table per dict-valued key."""
    top, tables = [], []
    for key, value in values.items():
        if isinstance(value, dict):
            tables.append(f"\n[{key}]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in value.items()))
        else:
            top.append(f"{key} = {toml_value(value)}\n")
    return "".join(top) + "".join(tables)


def parse_value(text: str) -> Any:
    """A TOML value (`64`, `0.5`, `true`, `["random"]`, `"x"`), or the bare text as a string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def load_toml(path: str | Path) -> dict[str, Any]:
    """A TOML file as a dict; ValueError (one line) when it is not valid TOML."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML: {e}") from None


def merge(base: dict[str, Any], more: dict[str, Any]) -> dict[str, Any]:
    """`base` with `more` laid over it, section by section (a copy; lists are replaced whole)."""
    out = copy.deepcopy(base)
    for key, value in more.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def apply_set(values: dict[str, Any], item: str) -> None:
    """Apply one `key=value` or `section.key=value` override to `values` in place (value read as TOML)."""
    path, eq, text = item.partition("=")
    if not eq or not path.strip():
        raise ValueError(f"--set takes key=value or section.key=value, got {item!r}")
    keys = path.strip().split(".")
    node = values
    for k in keys[:-1]:
        if not isinstance(node.get(k), dict):
            sections = ", ".join(name for name, v in node.items() if isinstance(v, dict)) or "none"
            raise ValueError(f"--set {item!r}: {k!r} is not a config section; sections: {sections}")
        node = node[k]
    node[keys[-1]] = parse_value(text.strip())


def resolve(cls: type, layers: Sequence[dict[str, Any]], flags: dict[str, Any], sets: Sequence[str]) -> dict[str, Any]:
    """The config values of `cls`: its defaults, then each layer (saved, file), then flags, then `--set`s."""
    values = asdict(cls())
    for layer in layers:
        values = merge(values, layer)
    values = merge(values, flags)
    for item in sets:
        apply_set(values, item)
    return values


def parse_bool(text: str) -> bool:
    """'1', 'true', 'yes' (any case) are true; anything else false."""
    return text.lower() in ("1", "true", "yes")


def widths(text: str) -> list[int]:
    """The argparse type of --hidden: comma-separated positive layer widths ("128,128" -> [128, 128])."""
    try:
        values = [int(x) for x in text.split(",")]
    except ValueError:
        values = []
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(
            f"expected layer widths, positive integers such as 128 or 128,128, got {text!r}"
        )
    return values


def add_flags(
    parser: argparse.ArgumentParser,
    cls: type,
    skip: Sequence[str] = (),
    types: dict[str, Callable[[str], Any]] | None = None,
    also: Sequence[str] = (),
) -> list[str]:
    """Add `--field-name` for each top-level scalar field of `cls` (and fields given a type in `types`).

    `also` names fields the caller adds its own flags for. The names land in `args.config_flags`,
    which `flag_values` reads. Returns the names.
    """
    docs, types = field_docs(cls), dict(types or {})
    names = []
    for f in fields(cls):
        default = f.default_factory() if f.default_factory is not MISSING else f.default  # type: ignore[misc]
        if f.name in skip or f.name in also or not (f.name in types or isinstance(default, bool | int | float | str)):
            continue
        convert = types.get(f.name) or (
            parse_bool
            if isinstance(default, bool)
            else Number(float).flag()
            if isinstance(default, float)
            else type(default)
        )
        parser.add_argument(
            "--" + f.name.replace("_", "-"),
            type=convert,
            default=None,
            help=f"{docs.get(f.name, '')} (default {default})",
        )
        names.append(f.name)
    parser.set_defaults(config_flags=[*names, *also])
    return names


def add_set_option(parser: argparse.ArgumentParser, example: str) -> None:
    """Add `--set KEY=VALUE` (repeatable)."""
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help=f"override one config field, value as TOML, e.g. {example} (repeatable; wins over every flag)",
    )  # fmt: skip


def flag_values(args: argparse.Namespace) -> dict[str, Any]:
    """{field: value} of the generated config flags given on the command line."""
    return {name: getattr(args, name) for name in getattr(args, "config_flags", []) if getattr(args, name) is not None}


def build_sections(cls: type, values: dict[str, Any], prefix: str = "") -> Any:
    """A dataclass config (sections as nested dataclasses) from nested dicts: unknown keys and wrong types are
    one-line errors naming the key (the AlphaZero and MuZero configs)."""
    known = {f.name: f for f in fields(cls)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        where = f"[{prefix.rstrip('.')}] " if prefix else ""
        raise ValueError(f"unknown config keys {where}{[prefix + u for u in unknown]}; known: {sorted(known)}")
    kwargs: dict[str, Any] = {}
    for name, value in values.items():
        f = known[name]
        default = f.default_factory() if f.default_factory is not MISSING else f.default  # type: ignore[misc]
        if is_dataclass(default):
            if not isinstance(value, dict):
                raise ValueError(f"config key {prefix + name!r} is a section (a TOML table), got {value!r}")
            kwargs[name] = build_sections(type(default), value, prefix + name + ".")
        else:
            kwargs[name] = coerce_value(prefix + name, default, value)
    return cls(**kwargs)


def coerce_value(name: str, default: Any, value: Any) -> Any:
    """`value` checked against the default's type (ints accepted for floats)."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        value = float(value) if ok else value
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, list):
        ok = isinstance(value, list)
    else:
        ok = isinstance(value, type(default))
    if not ok:
        raise ValueError(f"config key {name!r} must be a {type(default).__name__}, got {value!r}")
    return value


def check_cubeless_game(spec: str, learner: str) -> None:
    """ValueError (one line) unless `spec` is a game spec of a game without the doubling cube (the learner has no cube model)."""
    try:
        game = GameSpec.parse(spec).make()
    except ValueError as e:
        raise ValueError(f"game: {e}") from None
    if game.cube is not None:
        raise ValueError(f"game {spec!r}: {learner} learns cubeless games (the network has no cube model)")
