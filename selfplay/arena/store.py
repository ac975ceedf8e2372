"""The arena's SQLite store: every finished game with its moves, result and timings.

One file (default `arena.sqlite`) in WAL mode, so several arena processes may write at once
and readers never block writers. The schema is versioned (`meta.schema_version`) and migrated
forward on open (a database of a newer schema is refused with one line, so an old selfplay never
misreads one). Every game has a key (`game_key`: the game, the agents in seat order, the chance seed
and the opening), unique in the store, so a game already stored is never stored again, whatever schedule
asks for it. Records are buffered and committed in one transaction at least every
`commit_interval` seconds, so a killed arena loses at most the last second of games. Schema v5 adds a cache of each
game's luck by a reference evaluator (`lucks`, `record_lucks`; selfplay/arena/luck.py).
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from selfplay.agents import canonical_identity
from selfplay.arena.match import GameRecord

APPLICATION = "selfplay-arena"
SCHEMA_VERSION = 5
FORFEIT_KINDS = (
    "crash",
    "illegal",
    "time",
)  # the agent raised (a bug in code), played an illegal move, ran out of time


def game_key(game: str, agents: Sequence[str], seed: int, opening: Sequence[int]) -> str | None:
    """A game's key in the store: its game spec, agents in seat order (the pairing and the colours), chance seed and
    opening (action ids). Two games of one key are the same game, so the store keeps one. None where both agents
    have one name (agents not made from specs, say two `RandomAgent`s): their colours cannot be told apart."""
    if agents[0] == agents[1]:
        return None
    text = json.dumps([game, list(agents), int(seed), [int(a) for a in opening]])
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _canonical_agents_and_keys(conn: sqlite3.Connection) -> None:
    """Migration to v4 (issue 43): agent names in canonical form, a key for every game, later copies marked.

    Two spellings of one agent (`mcts:sims=10,c=2` and `mcts:c=2.0,sims=10`) become its one canonical name; then
    each game gets its key, the oldest of several games with one key keeps it and the later copies are kept
    (nothing is deleted) but marked `duplicate_of` that game, so they are read and rated no more.
    """
    names = [r[0] for r in conn.execute("SELECT agent0 FROM games UNION SELECT agent1 FROM games")]
    for name in names:
        canonical = canonical_identity(name)
        if canonical != name:
            conn.execute("UPDATE games SET agent0 = ? WHERE agent0 = ?", (canonical, name))
            conn.execute("UPDATE games SET agent1 = ? WHERE agent1 = ?", (canonical, name))
    first: dict[str, int] = {}
    rows = conn.execute("SELECT id, game, agent0, agent1, seed, opening, actions FROM games ORDER BY id").fetchall()
    for id_, game, a0, a1, seed, opening, actions in rows:
        key = game_key(game, (a0, a1), seed, json.loads(actions)[: len(json.loads(opening))])
        if key is None:
            continue
        if key in first:
            conn.execute("UPDATE games SET duplicate_of = ? WHERE id = ?", (first[key], id_))
        else:
            first[key] = id_
            conn.execute("UPDATE games SET game_key = ? WHERE id = ?", (key, id_))


# Forward migrations: MIGRATIONS[v] takes a database from version v - 1 to v (SQL, or a function of the connection).
MIGRATIONS: dict[int, list[str | Callable[[sqlite3.Connection], None]]] = {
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
    # v4 (issue 43): agents are stored under their canonical spec, and every game under its unique key
    # (`game_key`), so neither a respelt agent nor a re-run schedule stores a game twice.
    4: [
        "ALTER TABLE games ADD COLUMN game_key TEXT",
        "ALTER TABLE games ADD COLUMN duplicate_of INTEGER",
        _canonical_agents_and_keys,
        "CREATE UNIQUE INDEX games_by_key ON games (game_key)",
    ],
    # v5 (issues 44, 46): a cache of each game's luck by a reference evaluator (selfplay/arena/luck.py), so a
    # luck-adjusted table costs the evaluator's time once per game and evaluator; and the index of a game's stored
    # games in id order, so a page (`Store.page`, the web arena) steps through the index instead of sorting every
    # matching row (100,000 games: the last page 535 -> ~20 ms). Only a table and an index: the games are untouched.
    5: [
        "CREATE INDEX games_by_game_id ON games (game, id) WHERE duplicate_of IS NULL",
        """CREATE TABLE luck (
            game_id INTEGER NOT NULL REFERENCES games (id),
            evaluator TEXT NOT NULL,
            luck0 REAL NOT NULL,
            luck1 REAL NOT NULL,
            rolls INTEGER NOT NULL,
            PRIMARY KEY (game_id, evaluator)
        )""",
    ],
}
# Columns each version added, read as NULL from a read-only, unmigrated older file.
ADDED_COLUMNS = {2: ("forfeit_kind",), 3: ("game_options", "cube_value", "score0", "score1"), 4: ("game_key",)}


COLUMNS = (
    "id, game, run, pairing, game_index, pair, agent0, agent1, seed, opening, moves, actions, players,"
    " move_seconds, payoff0, payoff1, result, forfeit, forfeit_kind, started, finished, game_options, cube_value,"
    " score0, score1, game_key"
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
    game_key: str | None = None  # the game's unique key (store.game_key); None for games stored before schema v4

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
                for step in MIGRATIONS[v]:
                    if callable(step):
                        step(self.conn)
                    else:
                        self.conn.execute(step)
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
                game_key(record.game, record.agents, record.seed, record.actions[: len(record.opening)]),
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
                    " finished, game_options, cube_value, score0, score1, game_key)"
                    f" VALUES ({', '.join('?' * 25)})",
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

    def results(self, game: str | None = None) -> list[StoredGame]:
        """Stored games as games() gives them but without their move lists (opening, moves, actions, players and
        move times empty): what rating fits and tallies read, at a fraction of the cost (100,000 games: the JSON of
        the moves is most of the time and memory)."""
        return list(self.iter_games(game, light=True))

    def iter_games(
        self, game: str | None = None, agent: str | None = None, run: str | None = None, light: bool = False
    ) -> Iterator[StoredGame]:
        """Like games(), lazily (`light`: without the move lists, as `results`)."""
        self.flush()
        where, args = self._where(game, agent)
        if run is not None:
            where.append("run = ?")
            args.append(run)
        columns = self._columns()
        if light:  # the move lists read as empty JSON arrays: nothing of them leaves the database
            heavy = ("opening", "moves", "actions", "players", "move_seconds")
            columns = ", ".join("'[]'" if c.strip() in heavy else c for c in columns.split(", "))
        sql = (
            f"SELECT {columns} FROM games"
            + (" WHERE " + " AND ".join(where) if where else "")
            + " ORDER BY finished, id"
        )
        for row in self.conn.execute(sql, args):
            yield self._canonical(_stored(row))

    def game(self, game_id: int) -> StoredGame | None:
        """The stored game with this id, or None."""
        self.flush()
        columns = self._columns()
        row = self.conn.execute(f"SELECT {columns} FROM games WHERE id = ?", (int(game_id),)).fetchone()
        return self._canonical(_stored(row)) if row is not None else None

    def page(
        self,
        game: str | None = None,
        agent: str | None = None,
        result: str | None = None,
        min_plies: int | None = None,
        max_plies: int | None = None,
        offset: int = 0,
        limit: int = 50,
    ) -> tuple[int, list[StoredGame]]:
        """(how many games match, the `limit` of them from `offset` in id order): one COUNT(*) and one paged query,
        so a store of 100,000 games is never read whole.

        `result`: '1-0', '0-1' or '1/2-1/2' (player 0 first), or with `agent` 'win', 'draw' or 'loss' (that agent's,
        either colour); plies count every step of the game (chance outcomes included, `len(actions)`).
        """
        self.flush()
        where, args = self._where(game, agent)
        if result in ("1-0", "0-1", "1/2-1/2"):
            where.append("result = ?")
            args.append(result)
        elif result in ("win", "loss", "draw") and agent is not None:
            cmp = {"win": ">", "loss": "<", "draw": "="}[result]
            where.append(f"((agent0 = ? AND payoff0 {cmp} payoff1) OR (agent1 = ? AND payoff1 {cmp} payoff0))")
            args += [agent, agent]
        elif result is not None:
            raise ValueError(f"result {result!r}: give 1-0, 0-1 or 1/2-1/2 (or win, draw or loss with an agent)")
        if min_plies is not None:
            where.append("json_array_length(actions) >= ?")
            args.append(int(min_plies))
        if max_plies is not None:
            where.append("json_array_length(actions) <= ?")
            args.append(int(max_plies))
        condition = " WHERE " + " AND ".join(where) if where else ""
        (total,) = self.conn.execute(f"SELECT COUNT(*) FROM games{condition}", args).fetchone()
        sql = f"SELECT {self._columns()} FROM games{condition} ORDER BY id LIMIT ? OFFSET ?"
        rows = self.conn.execute(sql, [*args, int(limit), int(offset)]).fetchall()
        return int(total), [self._canonical(_stored(row)) for row in rows]

    def _where(self, game: str | None, agent: str | None) -> tuple[list[str], list[Any]]:
        """The WHERE conditions and their arguments of current games, of one game and one agent (either colour)."""
        where, args = self._current(), []
        if game is not None:
            where.append("game = ?")
            args.append(game)
        if agent is not None:
            where.append("(agent0 = ? OR agent1 = ?)")
            args += [agent, agent]
        return where, args

    def _current(self) -> list[str]:
        """The WHERE condition that leaves out the later copies of a game (marked by the v4 migration)."""
        return ["duplicate_of IS NULL"] if self.version >= 4 else []

    def _canonical(self, game: StoredGame) -> StoredGame:
        """A game of a read-only, unmigrated older file with its agents named as v4 names them (canonically)."""
        if self.version < 4:
            game.agents = (canonical_identity(game.agents[0]), canonical_identity(game.agents[1]))
        return game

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
        conditions = self._current() + (["game = ?"] if game else [])
        w = "WHERE " + " AND ".join(conditions) if conditions else ""
        args = [game, game] if game else []
        names = (r[0] for r in self.conn.execute(sql.format(w=w), args))
        if self.version < 4:
            names = (canonical_identity(n) for n in names)
        return sorted(set(names))

    def game_names(self) -> list[str]:
        """Games with stored results, sorted."""
        self.flush()
        return [r[0] for r in self.conn.execute("SELECT DISTINCT game FROM games ORDER BY game")]

    def done(self, run: str) -> set[tuple[int, int]]:
        """(pairing, game_index) of every stored game of schedule `run`."""
        self.flush()
        rows = self.conn.execute("SELECT pairing, game_index FROM games WHERE run = ?", (run,))
        return {(p, i) for p, i in rows}

    def game_keys(self) -> set[str]:
        """The key (`game_key`) of every stored game: a task whose key is here is played no more."""
        self.flush()
        if self.version < 4:
            return set()
        return {r[0] for r in self.conn.execute("SELECT game_key FROM games WHERE game_key IS NOT NULL")}

    def games_by_key(self, keys: set[str]) -> list[StoredGame]:
        """The stored games whose key is in `keys`, oldest first (whichever schedule stored them)."""
        self.flush()
        if self.version < 4:
            return []
        wanted, columns, found = sorted(k for k in keys if k is not None), self._columns(), []
        for start in range(0, len(wanted), 500):  # SQLite's limit on bound parameters, well inside
            chunk = wanted[start : start + 500]
            sql = f"SELECT {columns} FROM games WHERE game_key IN ({', '.join('?' * len(chunk))})"
            found += [_stored(row) for row in self.conn.execute(sql, chunk)]
        return sorted(found, key=lambda g: (g.finished, g.id))

    def lucks(self, evaluator: str, game_ids: Sequence[int]) -> dict[int, tuple[float, float, int]]:
        """{game id: (luck of player 0, of player 1, rolls valued)} cached for `evaluator` (selfplay/arena/luck.py);
        empty for a file older than schema v5 (read-only, unmigrated: it has no cache)."""
        self.flush()
        if self.version < 5:
            return {}
        wanted, found = sorted({int(i) for i in game_ids}), {}
        for start in range(0, len(wanted), 500):  # SQLite's limit on bound parameters, well inside
            chunk = wanted[start : start + 500]
            sql = (f"SELECT game_id, luck0, luck1, rolls FROM luck WHERE evaluator = ?"
                   f" AND game_id IN ({', '.join('?' * len(chunk))})")  # fmt: skip
            found.update({g: (l0, l1, n) for g, l0, l1, n in self.conn.execute(sql, [evaluator, *chunk])})
        return found

    def record_lucks(self, evaluator: str, rows: Sequence[tuple[int, float, float, int]]) -> None:
        """Cache (game id, luck of player 0, of player 1, rolls valued) for `evaluator`, in one transaction."""
        if self.readonly:
            raise StoreError(f"{self.path} is open read-only: the luck cannot be stored")
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            self.conn.executemany("INSERT OR REPLACE INTO luck VALUES (?, ?, ?, ?, ?)",
                                  [(int(g), evaluator, float(a), float(b), int(n)) for g, a, b, n in rows])  # fmt: skip
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise

    def schedules(self) -> list[tuple[str, str, list[str], int]]:
        """(run key, game, agents, games) of every stored schedule, oldest first."""
        self.flush()
        w = " AND duplicate_of IS NULL" if self.version >= 4 else ""
        rows = self.conn.execute(
            "SELECT run, game, group_concat(agent0, char(10)), group_concat(agent1, char(10)), count(*), min(id)"
            f" FROM games WHERE run IS NOT NULL{w} GROUP BY run, game ORDER BY min(id)"
        )
        return [(run, game, sorted(set(a0.split("\n")) | set(a1.split("\n"))), n) for run, game, a0, a1, n, _ in rows]


def _stored(row: tuple) -> StoredGame:
    (id_, game, run, pairing, game_index, pair, a0, a1, seed, opening, moves, actions, players, secs, p0, p1,
     result, forfeit, forfeit_kind, started, finished, options, cube, score0, score1, key) = row  # fmt: skip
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
        game_key=key,
    )
