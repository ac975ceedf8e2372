"""PDN 3.0 as text, without any game's rules: tag sections, movetext tokens and their layout.

`games.checkers` writes its records with `game_text`; `games.checkers.pdn` reads and writes
whole files on top of it, replaying the moves in the checkers engine. Nothing here imports a game.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Mapping, Sequence

# Result codes, left score the first mover's (PDN 2.0 6.1.1.1.1.5; PDN 3.0 ResultType Default and
# International), to '1-0' first mover won, '0-1' second mover won, '1/2-1/2' draw, '*' unknown.
RESULTS = {
    "1-0": "1-0",
    "0-1": "0-1",
    "1/2-1/2": "1/2-1/2",
    "*": "*",
    "2-0": "1-0",
    "0-2": "0-1",
    "1-1": "1/2-1/2",
    "0-0": "*",  # both lose (a forfeit by both): no winner this engine can record
}
SEVEN_TAGS = ("Event", "Site", "Date", "Round", "Black", "White", "Result")
TAG_RE = re.compile(r'^\[\s*([A-Za-z0-9_]+)\s+"((?:[^"\\]|\\.)*)"\s*\]$')
DEFAULT_TAGS = {"Event": "?", "Site": "?", "Date": "????.??.??", "Round": "?", "Black": "?", "White": "?"}


def syntax_error(source: str, lineno: int, problem: str) -> ValueError:
    """The error for a problem on line `lineno` of `source`."""
    return ValueError(f"{source} line {lineno}: {problem}")


def tokens(text: str, source: str) -> Iterator[tuple[int, str, str]]:
    """(line number, kind, text) for tags ('tag') and movetext tokens ('tok'), comments dropped."""
    depth_var = 0
    in_comment = 0  # line where an open comment began
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not in_comment and not depth_var and line.startswith("["):
            m = TAG_RE.match(line)
            if not m:
                raise syntax_error(source, lineno, f'malformed tag {line!r}: expected [Name "value"]')
            yield lineno, "tag", line
            continue
        if not in_comment and line.startswith("%"):
            continue  # escape line
        i = 0
        while i < len(line):
            ch = line[i]
            if in_comment:
                j = line.find("}", i)
                if j < 0:
                    break
                in_comment = 0
                i = j + 1
                continue
            if ch == "{":
                in_comment = lineno
                i += 1
                continue
            if ch == "}":
                raise syntax_error(source, lineno, "'}' without an opening '{'")
            if ch == ";":
                break
            if ch == "(":
                depth_var += 1
                i += 1
                continue
            if ch == ")":
                if not depth_var:
                    raise syntax_error(source, lineno, "')' without an opening '('")
                depth_var -= 1
                i += 1
                continue
            if ch.isspace():
                i += 1
                continue
            j = i
            while j < len(line) and not line[j].isspace() and line[j] not in "{}();":
                j += 1
            if not depth_var:
                yield lineno, "tok", line[i:j]
            i = j
    if in_comment:
        raise syntax_error(source, in_comment, "comment '{' is never closed")
    if depth_var:
        raise syntax_error(source, len(text.splitlines()), "a variation '(' is never closed")


def tag_value(raw: str) -> tuple[str, str]:
    """(name, value) of a tag line that `tokens` yielded, escapes undone."""
    m = TAG_RE.match(raw)
    if m is None:
        raise ValueError(f'malformed tag {raw!r}: expected [Name "value"]')
    return m.group(1), m.group(2).replace('\\"', '"').replace("\\\\", "\\")


def quote(value: str) -> str:
    """A tag value with backslashes and quotes escaped."""
    return value.replace("\\", "\\\\").replace('"', '\\"')


def game_text(
    tags: Mapping[str, str], moves: Sequence[str], result: str, first_player_moves: bool, width: int = 79
) -> str:
    """One game's PDN block: the seven standard tags ('?' if missing), the others, movetext wrapped at `width`.

    `first_player_moves`: whether the first move is the first player's (Black's in checkers);
    if not, the movetext starts with '1...'.
    """
    lines = [f'[{name} "{quote(tags.get(name, "?"))}"]' for name in SEVEN_TAGS]
    lines += [f'[{name} "{quote(v)}"]' for name, v in tags.items() if name not in SEVEN_TAGS]
    toks = []
    number = 1
    first_to_move = first_player_moves
    for i, move in enumerate(moves):
        if first_to_move:
            toks.append(f"{number}.")
        elif i == 0:
            toks.append(f"{number}...")
        toks.append(move)
        if not first_to_move:
            number += 1
        first_to_move = not first_to_move
    toks.append(result)
    text_lines, cur = [], ""
    for tok in toks:
        if cur and len(cur) + 1 + len(tok) > width:
            text_lines.append(cur)
            cur = tok
        else:
            cur = f"{cur} {tok}" if cur else tok
    text_lines.append(cur)
    return "\n".join(lines) + "\n\n" + "\n".join(text_lines) + "\n"


__all__ = [
    "DEFAULT_TAGS",
    "RESULTS",
    "SEVEN_TAGS",
    "TAG_RE",
    "game_text",
    "quote",
    "syntax_error",
    "tag_value",
    "tokens",
]
