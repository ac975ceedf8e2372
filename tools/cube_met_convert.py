"""Convert a GNU Backgammon match equity table (XML, met.dtd) to the JSON that games/backgammon/equity.py reads.

    python tools/cube_met_convert.py /usr/share/gnubg/met/Kazaross-XG2.xml games/backgammon/data/met-kazaross-xg2.json

Writes package data (games/backgammon/data/met-*.json); tests/games/backgammon/test_equity.py checks the shipped
file against gnubg's XML with `convert` where gnubg is installed.

The JSON keeps the table's own comment (copyright and licence notice) and its name, description and
length, `pre` (rows: the player's away score - 1, columns: the opponent's away score - 1; the
player's match-winning chance) and `post` (the trailer's chance post-Crawford, index = its away score - 1).
"""

from __future__ import annotations

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def convert(src: Path) -> dict:
    """The table of a gnubg MET XML file as a JSON-ready dict."""
    text = src.read_text()
    comment = text.split("<!--", 1)[1].split("-->", 1)[0].strip() if "<!--" in text else ""
    root = ET.fromstring(text.split("]>", 1)[-1] if "<!DOCTYPE" in text and "]>" in text else _strip_doctype(text))
    info = root.find("info")
    pre = [[float(me.text) for me in row.findall("me")] for row in root.find("pre-crawford-table").findall("row")]
    posts = root.findall("post-crawford-table")
    if len(posts) != 1 or posts[0].get("player") != "both":
        raise ValueError(f"{src}: expected one post-Crawford table for both players")
    post = [float(me.text) for me in posts[0].find("row").findall("me")]
    n = int(info.find("length").text)
    if len(pre) != n or any(len(r) != n for r in pre) or len(post) != n:
        raise ValueError(f"{src}: table is not {n} x {n} with a post-Crawford row of {n}")
    return {
        "name": info.find("name").text.strip(),
        "description": " ".join(info.find("description").text.split()),
        "source": f"GNU Backgammon 1.07 {src.name} (transcribed by Michael Petch)",
        "notice": comment,
        "length": n,
        "pre": pre,
        "post": post,
    }


def _strip_doctype(text: str) -> str:
    start = text.find("<!DOCTYPE")
    if start < 0:
        return text
    end = text.find(">", start)
    return text[:start] + text[end + 1 :]


def main(argv: list[str]) -> int:
    """Convert argv[1] (XML) to argv[2] (JSON)."""
    if len(argv) != 3:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    table = convert(Path(argv[1]))
    rows = ",\n  ".join(json.dumps(r) for r in table["pre"])
    head = json.dumps({k: v for k, v in table.items() if k not in ("pre", "post")}, indent=1)[:-2]
    Path(argv[2]).write_text(f'{head},\n "pre": [\n  {rows}\n ],\n "post": {json.dumps(table["post"])}\n}}\n')
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
