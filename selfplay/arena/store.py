"""The arena's SQLite store: every finished game with its moves, result and timings.

One file (default `arena.sqlite`) in WAL mode, so several arena processes may write at once
and readers never block writers. The schema is versioned (`meta.schema_version`) and migrated
forward on open (a database of a newer schema is refused with one line, so an old selfplay never
misreads one). Records are buffered and committed in one transaction at least every
`commit_interval` seconds, so a killed arena loses at most the last second of games.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from selfplay.arena.match import GameRecord

APPLICATION = "selfplay-arena"
SCHEMA_VERSION = 3
FORFEIT_KINDS = (
    "crash",
    "illegal",
    "time",
)  # the agent raised (a bug in code), played an illegal move, ran out of time

# Forward migrations: MIGRATIONS[v] takes a database from version v - 1 to v.
MIGRATIONS: dict[int, list[str]] = {
    1: [
        "CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)",
        """CREATE TABLE games (
            id INTEGER PRIMARY KEY,
            game TEXT NOT NULL,
            run TEXT,
            pairing INTEGER,
            game_index INTEGER,
            pair INTEGER,
            agent0 TEXT NOT NULL,
            agent1 TEXT NOT NULL,
            seed INTEGER NOT NULL,
            opening TEXT NOT NULL,
            moves TEXT NOT NULL,
            actions TEXT NOT NULL,
            players TEXT NOT NULL,
            move_seconds TEXT NOT NULL,
            payoff0 REAL NOT NULL,
            payoff1 REAL NOT NULL,
            result TEXT NOT NULL,
            forfeit TEXT,
            started TEXT NOT NULL,
            finished TEXT NOT NULL,
            UNIQUE (run, pairing, game_index)
        )""",
        "CREATE INDEX games_by_game ON games (game, finished)",
    ],
    2: [
        "ALTER TABLE games ADD COLUMN forfeit_kind TEXT",
        """UPDATE games SET forfeit_kind = CASE
            WHEN forfeit LIKE '%) crashed: %' THEN 'crash'
            WHEN forfeit LIKE '%) illegal move: %' THEN 'illegal'
            WHEN forfeit LIKE '%) took %' THEN 'time' END
           WHERE forfeit IS NOT NULL""",
    ],
    # v3 (issue 19): `game` is the game's canonical spec (`backgammon`, `backgammon,cube=money,...`), so a
    # cubeless and a money session are different games to ratings; the resolved options, the final cube
    # value and the final (match) score are kept with each game. v2 rows were all played with the game's
    # default options, so their `game` (the bare name) is already their canonical spec; their new columns
    # stay NULL (options: the default game's; no cube).
    3: [
        "ALTER TABLE games ADD COLUMN game_options TEXT",
        "ALTER TABLE games ADD COLUMN cube_value INTEGER",
        "ALTER TABLE games ADD COLUMN score0 INTEGER",
        "ALTER TABLE games ADD COLUMN score1 INTEGER",
    ],
}
# Columns each version added, read as NULL from a read-only, unmigrated older file.
ADDED_COLUMNS = {2: ("forfeit_kind",), 3: ("game_options", "cube_value", "score0", "score1")}


COLUMNS = (
    "id, game, run, pairing, game_index, pair, agent0, agent1, seed, opening, moves, actions, players,"
    " move_seconds, payoff0, payoff1, result, forfeit, forfeit_kind, started, finished, game_options, cube_value,"
    " score0, score1"
)


class StoreError(ValueError):
    """The database file cannot be used as an arena store."""


@dataclass
class StoredGame:
    """One game as read back from the store."""

    id: int
    game: str  # the game's canonical spec, as text: `games.spec.GameSpec.parse(game)` reads it back
    run: str | None
    pairing: int | None
    game_index: int | None
    pair: int | None
    agents: tuple[str, str]
    seed: int
    opening: list[str]
    moves: list[str]
    actions: list[int]
    players: list[int]
    move_seconds: list[float]
    payoffs: tuple[float, float]
    result: str
    forfeit: str | None
    forfeit_kind: str | None  # one of FORFEIT_KINDS when the game ended by forfeit
    started: str
    finished: str
    game_options: dict[str, Any] | None = None  # resolved options; None for games stored before schema v3
    cube_value: int | None = None  # the final cube value (games with a doubling cube)
    final_score: tuple[int, int] | None = None  # the final score (points of player 0, of player 1), where kept

    def score(self, player: int) -> float:
        """1, 0.5 or 0 for `player`."""
        if self.payoffs[player] > self.payoffs[1 - player]:
            return 1.0
        if self.payoffs[player] < self.payoffs[1 - player]:
            return 0.0
        return 0.5


class Store:
    """An arena database: `record(game_record)`, `games(...)`, `agents(...)`."""

    def __init__(self, path: str | Path = "arena.sqlite", commit_interval: float = 1.0, readonly: bool = False):
        self.path = Path(path)
        self.commit_interval = commit_interval
        self.readonly = readonly
        self._pending: list[tuple] = []
        self._last_commit = time.monotonic()
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a directory, not an arena database file")
        if readonly and not self.path.is_file():
            raise StoreError(f"no arena database at {self.path}")
        try:
            if readonly:  # reading ratings must work on a file we may not write (and never changes it)
                self.conn = sqlite3.connect(f"{self.path.resolve().as_uri()}?mode=ro", uri=True, isolation_level=None)
            else:
                self.conn = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            self.conn.execute("PRAGMA busy_timeout = 30000")
            self._open_schema()
            if not readonly:
                self.conn.execute("PRAGMA journal_mode = WAL")
                self.conn.execute("PRAGMA synchronous = NORMAL")
        except sqlite3.DatabaseError as e:
            raise StoreError(f"{self.path} is not a readable arena database ({e})") from None

    def _open_schema(self) -> None:
        tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not tables:
            if self.readonly:
                raise StoreError(f"{self.path} is an empty database, not an arena store")
            self._migrate(0)
            self.version = SCHEMA_VERSION
            return
        if "meta" not in tables:
            raise StoreError(f"{self.path} is an SQLite file but not a selfplay arena database (no meta table)")
        meta = dict(self.conn.execute("SELECT key, value FROM meta"))
        if meta.get("application") != APPLICATION:
            raise StoreError(f"{self.path} is an SQLite file of another application ({meta.get('application')!r})")
        version = int(meta.get("schema_version", "0"))
        if version > SCHEMA_VERSION:
            raise StoreError(f"{self.path} has schema version {version}; this selfplay reads up to {SCHEMA_VERSION}")
        self.version = version
        if version < SCHEMA_VERSION and not self.readonly:
            self._migrate(version)
            self.version = SCHEMA_VERSION

    def _migrate(self, version: int) -> None:
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            for v in range(version + 1, SCHEMA_VERSION + 1):
                for sql in MIGRATIONS[v]:
                    self.conn.execute(sql)
            self.conn.execute("INSERT OR REPLACE INTO meta VALUES ('application', ?)", (APPLICATION,))
            self.conn.execute("INSERT OR REPLACE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise

    def record(
        self, record: GameRecord, run: str | None = None, pairing: int | None = None, game_index: int | None = None
    ) -> None:
        """Queue a finished game; committed within `commit_interval` seconds (or on flush/close)."""
        self._pending.append(
            (
                record.game,
                run,
                pairing,
                game_index,
                record.extra.get("pair"),
                record.agents[0],
                record.agents[1],
                record.seed,
                json.dumps(record.opening),
                json.dumps(record.moves),
                json.dumps(record.actions),
                json.dumps(record.players),
                json.dumps([round(t, 6) for t in record.move_seconds]),
                record.payoffs[0],
                record.payoffs[1],
                record.result,
                record.extra.get("forfeit"),
                record.extra.get("forfeit_kind"),
                record.started,
                record.finished,
                json.dumps(record.game_options),
                record.cube_value,
                None if record.score is None else record.score[0],
                None if record.score is None else record.score[1],
            )
        )
        if time.monotonic() - self._last_commit >= self.commit_interval:
            self.flush()

    def flush(self) -> None:
        """Commit every queued game in one transaction."""
        if self._pending:
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                self.conn.executemany(
                    "INSERT OR IGNORE INTO games (game, run, pairing, game_index, pair, agent0, agent1, seed, opening,"
                    " moves, actions, players, move_seconds, payoff0, payoff1, result, forfeit, forfeit_kind, started,"
                    " finished, game_options, cube_value, score0, score1)"
                    f" VALUES ({', '.join('?' * 24)})",
                    self._pending,
                )
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise
            self._pending.clear()
        self._last_commit = time.monotonic()

    def close(self) -> None:
        """Commit what is queued and close the file."""
        try:
            self.flush()
        finally:
            self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def games(self, game: str | None = None, agent: str | None = None, run: str | None = None) -> list[StoredGame]:
        """Stored games, oldest first, optionally of one game, one agent (either colour) or one run."""
        return list(self.iter_games(game, agent, run))

    def iter_games(
        self, game: str | None = None, agent: str | None = None, run: str | None = None
    ) -> Iterator[StoredGame]:
        """Like games(), lazily."""
        self.flush()
        where, args = [], []
        if game is not None:
            where.append("game = ?")
            args.append(game)
        if agent is not None:
            where.append("(agent0 = ? OR agent1 = ?)")
            args += [agent, agent]
        if run is not None:
            where.append("run = ?")
            args.append(run)
        columns = self._columns()
        sql = (
            f"SELECT {columns} FROM games"
            + (" WHERE " + " AND ".join(where) if where else "")
            + " ORDER BY finished, id"
        )
        for row in self.conn.execute(sql, args):
            yield _stored(row)

    def game(self, game_id: int) -> StoredGame | None:
        """The stored game with this id, or None."""
        self.flush()
        columns = self._columns()
        row = self.conn.execute(f"SELECT {columns} FROM games WHERE id = ?", (int(game_id),)).fetchone()
        return _stored(row) if row is not None else None

    def _columns(self) -> str:
        """The SELECT list: columns a read-only, unmigrated older file lacks are read as NULL."""
        names = COLUMNS.split(", ")
        for version, added in ADDED_COLUMNS.items():
            if self.version < version:
                names = ["NULL" if n.strip() in added else n for n in names]
        return ", ".join(names)

    def agents(self, game: str | None = None) -> list[str]:
        """Identities of every agent with a stored game, sorted."""
        self.flush()
        sql = "SELECT agent0 FROM games {w} UNION SELECT agent1 FROM games {w}"
        w = "WHERE game = ?" if game else ""
        args = [game, game] if game else []
        return sorted(r[0] for r in self.conn.execute(sql.format(w=w), args))

    def game_names(self) -> list[str]:
        """Games with stored results, sorted."""
        self.flush()
        return [r[0] for r in self.conn.execute("SELECT DISTINCT game FROM games ORDER BY game")]

    def done(self, run: str) -> set[tuple[int, int]]:
        """(pairing, game_index) of every stored game of schedule `run`."""
        self.flush()
        rows = self.conn.execute("SELECT pairing, game_index FROM games WHERE run = ?", (run,))
        return {(p, i) for p, i in rows}


def _stored(row: tuple) -> StoredGame:
    (id_, game, run, pairing, game_index, pair, a0, a1, seed, opening, moves, actions, players, secs, p0, p1,
     result, forfeit, forfeit_kind, started, finished, options, cube, score0, score1) = row  # fmt: skip
    return StoredGame(
        id=id_,
        game=game,
        run=run,
        pairing=pairing,
        game_index=game_index,
        pair=pair,
        agents=(a0, a1),
        seed=seed,
        opening=json.loads(opening),
        moves=json.loads(moves),
        actions=json.loads(actions),
        players=json.loads(players),
        move_seconds=json.loads(secs),
        payoffs=(p0, p1),
        result=result,
        forfeit=forfeit,
        forfeit_kind=forfeit_kind,
        started=started,
        finished=finished,
        game_options=None if options is None else json.loads(options),
        cube_value=cube,
        final_score=None if score0 is None or score1 is None else (score0, score1),
    )
