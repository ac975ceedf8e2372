"""Shared config plumbing (training/config.py): TOML text round-trips, unknown keys, field docs."""

import tomllib
from dataclasses import dataclass, field

import pytest

from training.config import check_keys, field_docs, to_toml


@dataclass
class Example:
    """A config with one of each kind of value."""

    rate: float = 1e-05
    """a small float"""
    name: str = 'say "hi" \\ bye'
    """a string that needs escaping"""
    flags: list[str] = field(default_factory=lambda: ["alphabeta:depth=2", "random"])
    """a list of specs"""
    on: bool = True


def test_to_toml_round_trips_through_tomllib_with_tables():
    values = {"a": 3, "b": 0.1, "c": False, "d": 'q"uote', "e": [1, 2], "sec": {"x": "y", "z": [0.5]}}
    assert tomllib.loads(to_toml(values)) == values


def test_check_keys_names_the_unknown_and_the_known_keys():
    check_keys(Example, {"rate": 1.0}, "example config")
    with pytest.raises(ValueError, match=r"unknown example config keys \['speed'\]; known: flags, name, on, rate"):
        check_keys(Example, {"speed": 2, "rate": 1.0}, "example config")


def test_field_docs_are_the_strings_under_each_field():
    assert field_docs(Example) == {
        "rate": "a small float",
        "name": "a string that needs escaping",
        "flags": "a list of specs",
    }
