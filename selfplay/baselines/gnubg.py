"""GNU Backgammon as an opponent and an oracle: one long-lived gnubg process per `Gnubg` object.

We drive gnubg through its embedded Python (`gnubg -t -q -r -p selfplay/baselines/gnubg_script.py`), not
its `external` socket interface: the embedded module gives us, in one process over two pipes,
exactly the calls we need — `findbestmove` for any board, dice and evaluation context (so one
process serves every ply/level), `hint` to list every legal play (the oracle tests), `evaluate`,
and Position IDs computed by gnubg itself — with no port to pick, no FIBS board strings, and no
race between starting a server and connecting to it. Answers are JSON lines on a private copy of
gnubg's stdout; its own chatter goes to /dev/null.

In a cubeless game every play is cubeless (money game, centered cube, no Jacoby rule, so gammons
count). With the doubling cube (money play, matches) gnubg knows the cube, the Jacoby and beaver
rules, the match length, score and Crawford game: its plays are cubeful and its cube decisions are
its own (`cfevaluate`: no double / double-take / double-pass equities and the proper action). Each
answer has a deadline: a dead, missing or stuck gnubg raises `GnubgError` with one line, never
hangs. `close()` (or garbage collection, or interpreter exit) ends the process.

Agents: `gnubg:ply=N` (0..2 plies, no noise, gnubg's normal move filter) and `gnubg:level=NAME`,
gnubg 1.07's own predefined settings (eval.c `aecSettings` and `aiSettingsMoveFilter`):
beginner, casual, intermediate, advanced and expert are 0-ply with deterministic noise 0.060,
0.050, 0.040, 0.015 and 0; `world-class` is 2-ply, pruning, no noise, the normal move filter
(what gnubg's `hint` and `eval` use out of the box); `supremo` is 2-ply with the large filter and
`grandmaster` 3-ply with the large filter. In a game with the cube (money or match) checker play is
cubeful — at the match score, cube level and Crawford game — unless `cubeful=false`; cube decisions
are always cubeful, at the agent's plies. `evaluate`'s play equities stay cubeless 0..N-ply values.
Every move gnubg returns is checked against our own legal plays; a mismatch is a `GnubgError`, not a
silent substitution. `world_class_hints` asks a separate, fresh gnubg for its interactive `hint`
at World Class, through its command line (`selfplay bench gnubg-hint` compares an agent with it; the figures
are in docs/results/cube.md).
"""

from __future__ import annotations

import json
import os
import re
import select
import shutil
import subprocess
import tempfile
import time
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from games import Game, State, Turn
from games.agent import (
    AgentSpecError,
    Evaluation,
    Number,
    TurnAgent,
    boolean,
    check_options,
    cube_action_named,
    is_cube_decision,
)
from games.backgammon import PASS, BackgammonState, encode_position_id
from games.backgammon.matchid import encode_match_id
from games.base import split_turns

SCRIPT = Path(__file__).with_name("gnubg_script.py")
MARK = b"@selfplay@ "
DEFAULT_BINARIES = ("gnubg", "/usr/games/gnubg")

# gnubg's move filters (eval.h MOVEFILTER_NORMAL and MOVEFILTER_LARGE, gnubg 1.07): for a search of
# `ply` plies, at each shallower `level`, (ply, level, accept, extra, threshold): keep the best `accept`
# plays and up to `extra` more within `threshold` of the best; accept -1 skips that level. Levels not
# listed keep gnubg's "keep none beyond" default ({-1, 0, 0}, which the 0-ply filter never reaches).
MOVE_FILTERS: dict[str, tuple[tuple[int, int, int, int, float], ...]] = {
    "normal": (
        (1, 0, 0, 8, 0.16),
        (2, 0, 0, 8, 0.16),
        (2, 1, -1, 0, 0.0),
        (3, 0, 0, 8, 0.16),
        (3, 1, -1, 0, 0.0),
        (3, 2, 0, 2, 0.04),
        (4, 0, 0, 8, 0.16),
        (4, 1, -1, 0, 0.0),
        (4, 2, 0, 2, 0.04),
        (4, 3, -1, 0, 0.0),
    ),
    "large": (
        (1, 0, 0, 16, 0.32),
        (2, 0, 0, 16, 0.32),
        (2, 1, -1, 0, 0.0),
        (3, 0, 0, 16, 0.32),
        (3, 1, -1, 0, 0.0),
        (3, 2, 0, 4, 0.08),
        (4, 0, 0, 16, 0.32),
        (4, 1, -1, 0, 0.0),
        (4, 2, 0, 4, 0.08),
        (4, 3, -1, 0, 0.0),
    ),
}


@dataclass(frozen=True)
class Level:
    """One of gnubg's predefined playing levels: plies, deterministic noise and the move filter."""

    ply: int
    noise: float = 0.0
    movefilter: str = "normal"


# gnubg 1.07's predefined settings (eval.c aecSettings, aiSettingsMoveFilter; all cubeful, deterministic):
# the 0-ply levels differ by noise only; World Class and Supremo share the 2-ply context and differ by filter.
LEVELS: dict[str, Level] = {
    "beginner": Level(0, 0.060),
    "casual": Level(0, 0.050),
    "intermediate": Level(0, 0.040),
    "advanced": Level(0, 0.015),
    "expert": Level(0, 0.0),
    "world-class": Level(2),
    "supremo": Level(2, movefilter="large"),
    "grandmaster": Level(3, movefilter="large"),
}


class GnubgError(RuntimeError):
    """gnubg is missing, died, timed out, or answered something we cannot accept."""


def find_gnubg() -> str | None:
    """The gnubg executable: $SELFPLAY_GNUBG, then `gnubg` on PATH, then /usr/games/gnubg; None if absent."""
    env = os.environ.get("SELFPLAY_GNUBG")
    if env:
        return env if os.access(env, os.X_OK) else None
    for name in DEFAULT_BINARIES:
        found = shutil.which(name)
        if found:
            return found
    return None


def eval_context(ply: int = 0, noise: float = 0.0, cubeful: bool = False) -> dict[str, Any]:
    """A gnubg evaluation context (cubeless unless `cubeful`): `ply` plies (pruning above 0), deterministic noise."""
    return {"cubeful": int(cubeful), "plies": ply, "deterministic": 1, "prune": int(ply > 0), "noise": float(noise)}


def cube_info(state: BackgammonState) -> dict[str, Any] | None:
    """gnubg's cube-info of a cube or match state for its player on roll (our players are gnubg's); None if cubeless."""
    rules, cube = state.game.cube, state.cube
    if rules is None or cube is None:
        return None
    owner = cube.owner
    return {
        "cube": cube.value,
        "cubeowner": -1 if owner is None else owner,
        "move": state.turn,
        "matchto": rules.match_length,
        "score": list(cube.score),
        "crawford": int(cube.crawford),
        "jacoby": int(rules.jacoby),
        "beavers": int(rules.beavers),
        "bgv": 0,
    }


def gnubg_cube_words(text: str) -> tuple[bool, str]:
    """(double?, reply) from gnubg's proper cube action ('Double, take', 'Too good to redouble, pass', ...)."""
    t = text.strip().lower()
    double = t.startswith(("double", "redouble", "optional"))
    reply = "beaver" if "beaver" in t else "drop" if "pass" in t else "take"
    return double, reply


def gnubg_board(state: BackgammonState) -> list[list[int]]:
    """gnubg's board for the player to move (or roll): [opponent's 25, on-roll's 25], points 1..24 then bar."""
    p = state.turn if state.turn in (0, 1) else 0
    me, op = state.boards[p], state.boards[1 - p]
    return [list(op[1:26]), list(me[1:26])]


def _kill(proc: subprocess.Popen, log) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    for f in (proc.stdin, proc.stdout, log):
        try:
            f.close()
        except OSError:
            pass


class Gnubg:
    """One gnubg process answering requests (see selfplay/baselines/gnubg_script.py); use as a context manager."""

    def __init__(self, binary: str | None = None, timeout: float = 30.0, start_timeout: float = 60.0):
        path = binary or find_gnubg()
        if path is None or not (os.path.isfile(path) and os.access(path, os.X_OK)):
            tried = path or os.environ.get("SELFPLAY_GNUBG") or "gnubg on PATH, /usr/games/gnubg"
            raise GnubgError(
                f"GNU Backgammon not found (tried {tried}); install it with `apt-get install gnubg`"
                " or point SELFPLAY_GNUBG at the executable"
            )
        self.binary = path
        self.timeout = timeout
        self._log = tempfile.TemporaryFile()
        try:
            self._proc = subprocess.Popen(
                [path, "-t", "-q", "-r", "-p", str(SCRIPT)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=self._log,
                cwd=tempfile.gettempdir(),
            )
        except OSError as e:
            raise GnubgError(f"cannot start gnubg ({path}): {e}") from None
        self._buf = b""
        self._finalizer = weakref.finalize(self, _kill, self._proc, self._log)
        ready = self._read(start_timeout)
        if not ready.get("ready"):
            self.close()
            raise GnubgError(f"gnubg did not start its driver: {ready}")

    def _stderr_tail(self) -> str:
        try:
            self._log.seek(0)
            text = self._log.read().decode(errors="replace").strip().splitlines()
        except (OSError, ValueError):
            return ""
        return text[-1] if text else ""

    def _read(self, timeout: float) -> dict:
        deadline = time.monotonic() + timeout
        fd = self._proc.stdout.fileno()
        while True:
            line, sep, rest = self._buf.partition(b"\n")
            if sep and line.startswith(MARK):
                self._buf = rest
                return json.loads(line[len(MARK) :])
            if sep:  # gnubg's own output (its banner): skip
                self._buf = rest
                continue
            left = deadline - time.monotonic()
            if left <= 0:
                self.close()
                raise GnubgError(f"gnubg did not answer within {timeout:g} s; the process was stopped")
            ready, _, _ = select.select([fd], [], [], left)
            if not ready:
                continue
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                code = self._proc.wait()
                tail = self._stderr_tail()
                self.close()
                raise GnubgError(f"gnubg exited (status {code})" + (f": {tail}" if tail else ""))
            self._buf += chunk

    def request(self, req: dict, timeout: float | None = None) -> dict:
        """Send one request and wait for its answer; GnubgError on any failure."""
        if self.closed:
            raise GnubgError("gnubg has been closed")
        try:
            self._proc.stdin.write((json.dumps(req) + "\n").encode())
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError):
            code = self._proc.poll()
            self.close()
            raise GnubgError(f"gnubg is not running (status {code})") from None
        answer = self._read(self.timeout if timeout is None else timeout)
        if "error" in answer:
            raise GnubgError(f"gnubg: {answer['error']}")
        return answer

    @property
    def closed(self) -> bool:
        """Whether the process has been ended."""
        return not self._finalizer.alive

    def close(self) -> None:
        """Ask gnubg to quit, then end the process."""
        if self.closed:
            return
        try:
            if self._proc.poll() is None:
                self._proc.stdin.write(b'{"op": "quit"}\n')
                self._proc.stdin.flush()
                self._proc.wait(timeout=5)
        except (OSError, subprocess.TimeoutExpired):
            pass
        self._finalizer()

    def __enter__(self) -> Gnubg:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- requests -------------------------------------------------------------------------------

    def best_move(
        self,
        board: list[list[int]],
        dice: tuple[int, int],
        ec: dict[str, Any],
        ci: dict[str, Any] | None = None,
        movefilter: str | None = None,
    ) -> list[int]:
        """gnubg's move tuple (from, to, ...; 1-based, bar 25, off 0) for the side on roll; [] when it cannot move.

        `movefilter` names one of MOVE_FILTERS; None leaves gnubg's current one (its default: normal).
        """
        req: dict[str, Any] = {"op": "best", "board": board, "dice": list(dice), "ec": ec}
        if ci is not None:
            req["ci"] = ci
        if movefilter is not None:
            req["mf"] = [list(f) for f in MOVE_FILTERS[movefilter]]
        return self.request(req)["move"]

    def probabilities(
        self, board: list[list[int]], ec: dict[str, Any], ci: dict[str, Any] | None = None
    ) -> list[float]:
        """gnubg's cubeless outputs for the side on roll: win, win gammon, win backgammon, lose gammon, lose backgammon."""
        req: dict[str, Any] = {"op": "probs", "board": board, "ec": ec}
        if ci is not None:
            req["ci"] = ci
        return self.request(req)["probs"]

    def met(self, length: int = 25) -> dict[str, list]:
        """gnubg's match equity table: {"pre": rows, "post": [for player 0, for player 1]}."""
        return self.request({"op": "met", "length": length})

    def cube(self, board: list[list[int]], ci: dict[str, Any], ec: dict[str, Any]) -> dict[str, Any]:
        """gnubg's cube analysis for the side on roll: {"cube": [optimal, no double, take, drop], "action", "mwc"?}."""
        return self.request({"op": "cube", "board": board, "ci": ci, "ec": ec})

    def legal_plays(
        self, items: list[tuple[str, int, int]], timeout: float | None = None
    ) -> list[list[tuple[str, str]]]:
        """For each (position ID, d1, d2): gnubg's distinct plays as (move text, afterstate position ID)."""
        t = timeout if timeout is not None else self.timeout + 0.2 * len(items)
        answer = self.request({"op": "moves", "items": [list(i) for i in items]}, timeout=t)
        return [[(text, pid) for text, pid in plays] for plays in answer["moves"]]

    def move_filter(self) -> list[tuple[int, int, int, int, float]]:
        """gnubg's current move filter as (ply, level, accept, extra, threshold) rows (see MOVE_FILTERS)."""
        return [
            (int(p), int(lv), int(a), int(x), float(t))
            for p, lv, a, x, t in self.request({"op": "hintfilter"})["filter"]
        ]

    def board(self, pid: str) -> list[list[int]]:
        """gnubg's own reading of a Position ID: [not-on-roll's 25, on-roll's 25]."""
        return self.request({"op": "board", "pid": pid})["board"]

    def hint_equities(self, items: list[tuple[str, int, int]]) -> list[dict[str, float]]:
        """For each (position ID, d1, d2): {afterstate Position ID (mover's view): cubeless 0-ply equity}.

        gnubg's `hint`, far faster than `equities` for many boards (each `evaluate` call costs ~10 ms).
        """
        answer = self.request(
            {"op": "hints", "items": [list(i) for i in items]}, timeout=self.timeout + 0.1 * len(items)
        )
        return [{pid: float(e) for pid, e in hints} for hints in answer["hints"]]

    def analyse_game(self, start: State, actions: list[int], ply: int = 0, timeout: float = 300.0) -> list[dict]:
        """gnubg's own `analyse game` of a cubeless backgammon game from the opening: one dict per play that moved.

        Each has the Position ID before the play (`board`), gnubg's `skill` mark ('', 'doubtful',
        'bad', 'very bad', by its thresholds 0.04/0.08/0.16) and `luck` of the roll. Passes are skipped.
        """

        plays = []
        for turn_start, turn in split_turns(start, actions):
            if turn_start.is_chance() or not isinstance(turn_start, BackgammonState):
                continue
            if turn == (PASS,):
                plays.append([turn_start.current_player, turn_start.dice[0], turn_start.dice[-1], "", ""])
                continue
            steps = []
            for a in turn:
                src, die = a // 6 + 1, a % 6 + 1
                steps.append(f"{'bar' if src == 25 else src}/{'off' if src - die <= 0 else src - die}")
            d = turn_start.dice
            plays.append([turn_start.current_player, d[0], d[-1], turn_start.position_id(), " ".join(steps)])
        return self.request({"op": "analyse", "plays": plays, "plies": ply}, timeout=timeout)["moves"]

    def equities(self, boards: list[list[list[int]]], ec: dict[str, Any]) -> list[float]:
        """Cubeless equities of boards for the side on roll in each."""
        return self.request({"op": "eval", "boards": boards, "ec": ec})["equity"]


def game_over(state: State) -> bool:
    """Whether a play ended the game: a terminal state, or (in a match) the next game's opening."""
    return state.is_terminal() or (state.cube is not None and state.cube.game_result is not None)


def game_points(state: State, player: int) -> float:
    """`player`'s points of a game that is over at `state` (cubeless units: 1, 2 or 3; negative for a loss)."""
    result = None if state.cube is None else state.cube.game_result
    if result is None:
        return float(state.returns()[player])
    points = result.points / result.cube_value
    return points if result.winner == player else -points


def turn_start(state: BackgammonState) -> bool:
    """Whether the mover has the whole roll still to play (gnubg's hint needs a roll, not a half-played one)."""
    dice = state.dice
    return len(dice) == 4 or (len(dice) == 2 and dice[0] != dice[1])


def play_from_move(state: BackgammonState, move: list[int]) -> tuple[int, ...]:
    """Our action sequence for a gnubg move tuple at `state` (a turn start); GnubgError if it is not legal here."""
    plays = state.plays()
    if not move:
        if plays[0].actions == (PASS,):
            return (PASS,)
        raise GnubgError(f"gnubg found no move in {state.position_id()} {state.dice}, but we have legal plays")
    mover = state.current_player
    me, op = list(state.boards[mover]), list(state.boards[1 - mover])
    for frm, to in zip(move[0::2], move[1::2], strict=True):
        if not (1 <= frm <= 25 and 0 <= to < frm) or me[frm] <= 0:
            raise GnubgError(f"gnubg returned an impossible move {move} in {state.position_id()}")
        me[frm] -= 1
        me[to] += 1
        if to and op[25 - to] == 1:
            op[25 - to] = 0
            op[25] += 1
    target = (tuple(me), tuple(op)) if mover == 0 else (tuple(op), tuple(me))
    for t in plays:
        if t.afterstate.boards == target or (me[0] == 15 and game_over(t.afterstate)):
            return t.actions
    raise GnubgError(
        f"gnubg's move {move} is not a legal play in {state.position_id()} with dice {state.dice} by our rules"
    )


class GnubgAgent(TurnAgent):
    """Plays GNU Backgammon's chosen move at each turn (cubeless), validated against our legal plays."""

    kind = "gnubg"
    games = ("backgammon",)
    option_types: dict[str, Any] = {
        "ply": int,
        "level": str,
        "cubeful": boolean,
        "timeout": Number(float, above=0),
    }
    # cubeful=true is how gnubg:ply=N has always played a game with the cube, so it is the default and
    # stored names (gnubg:ply=2 in an arena) keep their meaning: `gnubg:ply=2,cubeful=true` is `gnubg:ply=2`.
    option_defaults: dict[str, Any] = {"timeout": 30.0, "cubeful": True}

    def __init__(
        self,
        ply: int = 0,
        noise: float = 0.0,
        gnubg: Gnubg | None = None,
        timeout: float = 30.0,
        cubeful: bool = True,
        movefilter: str = "normal",
    ):
        if movefilter not in MOVE_FILTERS:
            raise ValueError(f"unknown gnubg move filter {movefilter!r}; filters: {', '.join(MOVE_FILTERS)}")
        self.ec = eval_context(ply, noise)  # cubeless: mid-turn plays and `evaluate`'s play equities
        self.cubeful = cubeful  # cubeful checker play where the game has a cube
        self.movefilter = movefilter
        self._gnubg = gnubg
        self._own = gnubg is None
        self._timeout = timeout

    @property
    def gnubg(self) -> Gnubg:
        """The gnubg process (started on first use)."""
        if self._gnubg is None or self._gnubg.closed:
            self._gnubg = Gnubg(timeout=self._timeout)
        return self._gnubg

    def choose_turn(self, state: State) -> tuple[int, ...]:
        """gnubg's whole play for this turn."""
        if not isinstance(state, BackgammonState):
            raise ValueError("the gnubg agent plays backgammon only")
        return self.choose_play(state)

    def choose_play(self, state: BackgammonState) -> tuple[int, ...]:
        """gnubg's whole play from `state` (findbestmove at a turn start, best evaluated afterstate mid-turn)."""
        if state.legal_actions() == [PASS]:
            return (PASS,)
        dice = state.dice
        if len(dice) == 4 or (len(dice) == 2 and dice[0] != dice[1]):  # a turn start
            ci = cube_info(state)
            # Without a cube there is nothing to be cubeful about (gnubg with `set cube use off` plays so too).
            ec = {**self.ec, "cubeful": int(self.cubeful and ci is not None)}
            move = self.gnubg.best_move(gnubg_board(state), (dice[0], dice[-1]), ec, ci, self.movefilter)
            return play_from_move(state, move)
        # Mid-turn (a turn someone else began): rank our remaining plays by gnubg's evaluation.
        plays = state.plays()
        wins = [t for t in plays if game_over(t.afterstate)]
        if wins:
            return max(wins, key=lambda t: game_points(t.afterstate, state.current_player)).actions
        equities = self.gnubg.equities([gnubg_board(t.afterstate) for t in plays], self.ec)
        best = min(range(len(plays)), key=lambda i: equities[i])  # equities are for the opponent, on roll next
        return plays[best].actions

    def cube_analysis(self, state: BackgammonState) -> dict[str, Any]:
        """gnubg's cube analysis at a cube decision, for the player on roll (cubeful, at this agent's plies)."""
        return self.gnubg.cube(gnubg_board(state), cube_info(state), {**self.ec, "cubeful": 1})

    def cube_action(self, state: State) -> int:
        """gnubg's own cube action: double or roll; take, drop or beaver (a beaver only where legal)."""
        double, reply = gnubg_cube_words(self.cube_analysis(state)["action"])  # type: ignore[arg-type]
        if state.cube.decision == "double":
            return cube_action_named(state, "double" if double else "roll")
        legal = {state.action_to_string(a) for a in state.legal_actions()}
        return cube_action_named(state, reply if reply in legal else "take")

    def _cube_evaluation(self, state: BackgammonState) -> Evaluation:
        """Evaluation at a cube decision: gnubg's equities (points, the cube included; or MWC) and its words."""
        answer = self.cube_analysis(state)
        view = state.cube
        _, nd, dt, dp = answer["mwc"] if "mwc" in answer else [v * view.value for v in answer["cube"]]
        units = "mwc" if "mwc" in answer else "points"
        double, reply = gnubg_cube_words(answer["action"])
        word = ("double" if double else "roll") if view.decision == "double" else reply
        best = (min(dt, dp) if double else nd) if view.decision == "double" else min(dt, dp)
        value = 2 * best - 1 if units == "mwc" else best
        value = value if state.current_player == state.turn else -value
        legal = {state.action_to_string(a): a for a in state.legal_actions()}
        top = ((legal.get(word, legal.get("take", state.legal_actions()[0])), value),)
        cube = {"no double": nd, "double, take": dt, "double, drop": dp}
        return Evaluation(
            value, top, unit="equity", cube=cube, cube_units=units, cube_decision=answer["action"].lower()
        )

    def play_equities(self, states: list[BackgammonState]) -> list[list[tuple[Turn, float]]]:
        """For each state, every distinct play with its cubeless equity for the mover, in `plays()` order.

        A play's equity is minus gnubg's equity of its afterstate for the opponent, on roll next
        (how gnubg scores a move at this agent's plies); a play that ends the game scores its
        points. All the states' afterstates go to gnubg in one request.
        """
        all_plays = [s.plays() for s in states]
        if self.ec["plies"] == 0 and not self.ec["noise"] and all(turn_start(s) for s in states):
            return self._hint_play_equities(states, all_plays)
        boards, where = [], []
        for j, plays in enumerate(all_plays):
            for i, t in enumerate(plays):
                if not game_over(t.afterstate):
                    boards.append(gnubg_board(t.afterstate))
                    where.append((j, i))
        eqs = self.gnubg.equities(boards, self.ec) if boards else []
        values = [
            [game_points(t.afterstate, s.current_player) if game_over(t.afterstate) else 0.0 for t in plays]
            for s, plays in zip(states, all_plays, strict=True)
        ]
        for (j, i), e in zip(where, eqs, strict=True):
            values[j][i] = -float(e)
        return [list(zip(plays, v, strict=True)) for plays, v in zip(all_plays, values, strict=True)]

    def _hint_play_equities(
        self, states: list[BackgammonState], all_plays: list[list[Turn]]
    ) -> list[list[tuple[Turn, float]]]:
        """play_equities at 0-ply through gnubg's hint (one request; the same equities, much faster)."""
        items = [(s.position_id(), s.dice[0], s.dice[-1]) for s in states]
        out = []
        for s, plays, hints in zip(states, all_plays, self.gnubg.hint_equities(items), strict=True):
            mover = s.current_player
            scored = []
            for t in plays:
                after = t.afterstate
                if game_over(after) or t.actions == (PASS,):
                    value = game_points(after, mover) if game_over(after) else None
                else:
                    value = hints.get(encode_position_id(after.boards[mover], after.boards[1 - mover]))
                if value is None:  # a pass, or a play gnubg did not list: ask for its afterstate
                    value = -self.gnubg.equities([gnubg_board(after)], self.ec)[0]
                scored.append((t, value))
            out.append(scored)
        return out

    def evaluate(self, state: State) -> Evaluation | None:
        """The best play's equity (mover's view, cubeless) and every complete play's, best first."""
        return self.evaluate_many([state])[0]

    def evaluate_many(self, states: Sequence[State]) -> list[Evaluation | None]:
        """`evaluate` of every state, in one gnubg request."""
        out: list[Evaluation | None] = [None] * len(states)
        for i, s in enumerate(states):
            if is_cube_decision(s):
                out[i] = self._cube_evaluation(s)  # type: ignore[arg-type]
        ok = [
            i
            for i, s in enumerate(states)
            if isinstance(s, BackgammonState) and s.current_player in (0, 1) and not is_cube_decision(s)
        ]
        for i, scored in zip(ok, self.play_equities([states[i] for i in ok]), strict=True):  # type: ignore[misc]
            ranked = sorted(scored, key=lambda tv: -tv[1])
            turns = tuple((tuple(t.actions), v) for t, v in ranked)
            top: dict[int, float] = {}
            for actions, v in turns:
                top.setdefault(actions[0], v)
            out[i] = Evaluation(turns[0][1], tuple(top.items()), unit="equity", turns=turns)
        return out

    @classmethod
    def from_spec(cls, game: Game, seed: int | None, arg: str | None, options: dict[str, str]) -> GnubgAgent:
        """`gnubg:ply=N[,cubeful=BOOL]` and `gnubg:level=NAME[,cubeful=BOOL]` (see the module docstring)."""
        opts = check_options("gnubg", arg, options, cls.option_types)
        if "ply" in opts and "level" in opts:
            raise AgentSpecError("agent 'gnubg': give ply=N or level=NAME, not both")
        timeout = opts.get("timeout", cls.option_defaults["timeout"])
        cubeful = opts.get("cubeful", cls.option_defaults["cubeful"])
        if "level" in opts:
            name = opts["level"]
            if name not in LEVELS:
                raise AgentSpecError(f"agent 'gnubg': unknown level {name!r}; levels: {', '.join(LEVELS)}")
            level = LEVELS[name]
            return cls(level.ply, level.noise, timeout=timeout, cubeful=cubeful, movefilter=level.movefilter)
        ply = opts.get("ply", 0)
        if not 0 <= ply <= 2:
            raise AgentSpecError(f"agent 'gnubg': ply must be 0, 1 or 2, got {ply} (level=grandmaster plays 3)")
        return cls(ply=ply, timeout=timeout, cubeful=cubeful)

    def close(self) -> None:
        """End the gnubg process if this agent started it."""
        if self._own and self._gnubg is not None:
            self._gnubg.close()


# -- gnubg's own hint at World Class: the independent check of `gnubg:level=world-class` ---------------------

# gnubg's interactive evaluation (what `hint` uses) at World Class, spelled out: 2-ply, cubeful, pruning,
# no noise, for checker play and cube decisions alike. The move filter is left at gnubg's own default
# (normal); gnubg labels each hint with the predefined setting its context and filter match, so the
# check asks gnubg itself to confirm "[world class]" instead of trusting our MOVE_FILTERS table.
WORLD_CLASS_COMMANDS = tuple(
    f"set evaluation {what} evaluation {setting}"
    for what in ("chequerplay", "cubedecision")
    for setting in ("plies 2", "cubeful on", "prune on", "noise 0", "deterministic on")
)
_HINT_MARK = "Setting GNUbg ID "


@dataclass(frozen=True)
class Hint:
    """gnubg's `hint` at one decision: the top play (gnubg's move text and setting label) or the proper cube action."""

    move: str = ""
    label: str = ""
    cube: str = ""


def hint_commands(state: BackgammonState) -> list[str]:
    """The gnubg commands that set up `state` (a turn start or a cube decision) and ask for its hint."""
    rules = state.game.cube
    if rules is None:
        raise ValueError("world_class_hints takes money or match states (a game with the cube)")
    commands = []
    if not rules.match_length:
        commands += [f"set jacoby {'on' if rules.jacoby else 'off'}", f"set beavers {int(bool(rules.beavers))}"]
    fields = state.match_id_fields()
    take = state.cube.decision == "take"
    if take:  # gnubg cannot read a Match ID with the double offered: set the doubler on roll, then double
        fields = fields._replace(double_offered=False, turn=fields.player_on_roll)
    p = fields.player_on_roll
    pid = encode_position_id(state.boards[p], state.boards[1 - p])
    commands.append(f"set gnubgid {pid}:{encode_match_id(fields)}")
    return commands + (["double"] if take else []) + ["hint"]


def parse_hint(block: str) -> Hint:
    """The top play or the proper cube action in the text gnubg wrote after one `set gnubgid`."""
    lines = block.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"\s*1\.\s+Cube(?:ful|less)\s+\d-ply\s+(.*?)\s+Eq\.:", line)
        if m:
            label = next((re.search(r"\[(.*)\]", t) for t in lines[i + 1 : i + 3] if "[" in t), None)
            return Hint(move=m.group(1), label=label.group(1) if label else "")
        if line.startswith("Proper cube action:"):
            return Hint(cube=re.sub(r"\s*\(.*\)\s*$", "", line.split(":", 1)[1]).strip())
    raise GnubgError(f"gnubg's hint has no top play and no cube action: {block.strip()[-200:]!r}")


def world_class_hints(
    states: Sequence[BackgammonState], binary: str | None = None, timeout: float = 900.0
) -> list[Hint]:
    """gnubg's own `hint` at World Class for each money or match state, from one fresh `gnubg -t` fed commands.

    A separate path from the agent's: gnubg's command line and its printed hint, not the embedded Python
    module; `-r` keeps a user's rc files out. Each state is a turn start (dice rolled) or a cube decision.
    """
    path = binary or find_gnubg()
    if path is None:
        raise GnubgError("GNU Backgammon not found; install it with `apt-get install gnubg`")
    commands = ["set player 0 human", "set player 1 human", *WORLD_CLASS_COMMANDS, "new session"]
    for s in states:
        commands += hint_commands(s)
    try:
        done = subprocess.run(
            [path, "-t", "-q", "-r"],
            input="\n".join(commands + ["quit", "y", ""]),
            capture_output=True,
            text=True,
            timeout=timeout,
            cwd=tempfile.gettempdir(),
        )
    except subprocess.TimeoutExpired:
        raise GnubgError(f"gnubg's hints did not finish within {timeout:g} s") from None
    blocks = done.stdout.split(_HINT_MARK)[1:]
    if len(blocks) != len(states):
        raise GnubgError(f"gnubg set up {len(blocks)} of {len(states)} positions: {done.stdout.strip()[-300:]!r}")
    return [parse_hint(b) for b in blocks]
