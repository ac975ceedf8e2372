"""Reading an arena database from a test while (or after) another process writes it."""

from __future__ import annotations

import sqlite3
from pathlib import Path


def stored_games(db: Path) -> int:
    """Games in an arena database that may not exist yet (0 then, and 0 before its schema is written)."""
    if not db.exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
        try:
            return con.execute("SELECT count(*) FROM games").fetchone()[0]
        finally:
            con.close()
    except sqlite3.Error:  # the schema is not written yet
        return 0
