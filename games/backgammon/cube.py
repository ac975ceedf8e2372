"""Backgammon with the doubling cube: money play and N-point matches (Crawford rule), gnubg Match IDs.

`games.make("backgammon", cube="money")` and `games.make("backgammon", match=7)` build `CubeBackgammon`
(`Backgammon.__new__` dispatches here, so the cubeless game's code and speed are untouched).
docs/backgammon.md has the rules, defaults, flow, action ids, observation layout and Match ID.

Flow of one game: the opening roll (no cube action before it) -> plays ... -> when a player is about
to roll and may double (money, or a match game that is not the Crawford game; the cube centred or
theirs; the doubled cube within `CUBE_LIMIT`), that player decides first: `[ROLL, DOUBLE]`. ROLL -> the
usual chance node; DOUBLE -> the opponent decides `[TAKE, DROP]` (+ `BEAVER` in money play with beavers
on): TAKE -> the cube doubles and the taker owns it, then the doubler rolls; BEAVER -> the taker takes
and redoubles at once (cube x4, the beaver keeps the cube; no raccoons), then the doubler rolls;
DROP -> the game ends and the doubler wins the cube's value before the double. A player who may not
double goes straight to the chance node. A game borne off is worth cube x 1/2/3 (x1 with
`scoring="winloss"`; money with the Jacoby rule: x1 while the cube is centred at 1).

A match is one State sequence: when a game ends and nobody has reached N, the next state is the
opening roll of the next game with the score updated, the cube centred at 1, `crawford` True exactly
in the game after a player first reaches N-1, `game_number` + 1 and `game_result` naming the game just
ended. The state is terminal only when the match is won; `returns()` is (+1, -1) or (-1, +1). Money
play is one game: `returns()` are the points won. `split_games(start, actions)` cuts a match's steps
into its games.

Match ID (gnubg 1.07's 12-character key; our player i is gnubg's player i): `state.match_id()`,
`game.from_ids(pid, mid)`; the bit layout and codec are in `games.backgammon.matchid`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np

from games.backgammon.game import Backgammon
from games.backgammon.matchid import (
    CUBE_LIMIT,
    GAME_DROP,
    GAME_NONE,
    GAME_OVER,
    GAME_PLAYING,
    GAME_RESIGNED,
    MID_RE,
    MatchIdFields,
    decode_match_id,
    encode_match_id,
)
from games.backgammon.state import (
    LETTERS,
    NUM_ACTIONS,
    RECORD_LINE,
    START,
    START_POSITION_ID,
    BackgammonState,
    check_scoring,
    decode_position_id,
    encode_position_id,
    read_play_line,
    record_play_line,
    split_games,
)
from games.base import (
    CHANCE,
    TERMINAL,
    CubeRules,
    CubeView,
    GameResult,
    IllegalActionError,
    NotationError,
    State,
    Turn,
    apply_all,
    as_action,
    split_turns,
)

# Cube decisions, after the checker-play ids (NUM_ACTIONS = 151); ROLL = "no double".
ROLL = NUM_ACTIONS
DOUBLE = NUM_ACTIONS + 1
TAKE = NUM_ACTIONS + 2
DROP = NUM_ACTIONS + 3
BEAVER = NUM_ACTIONS + 4
NUM_CUBE_ACTIONS = NUM_ACTIONS + 5
CUBE_WORDS = {ROLL: "roll", DOUBLE: "double", TAKE: "take", DROP: "drop", BEAVER: "beaver"}
OBSERVATION_SIZE = 211
AWAY_SCALE = 25  # away-scores in the observation: min(away, 25) / 25

# gnubg 1.07's money-session defaults (`show jacoby`, `show beavers`): the Jacoby rule on, beavers on
# (gnubg allows 3 beavers/raccoons; this engine allows one beaver and no raccoon).
DEFAULT_JACOBY = True
DEFAULT_BEAVERS = True

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _bool_option(name: str, value: object, default: bool) -> bool:
    if value is None:
        return default
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.strip().lower() in _TRUE + _FALSE:
        return value.strip().lower() in _TRUE
    raise ValueError(f"backgammon option {name} must be true or false, got {value!r}")


def _match_option(value: object) -> int:
    if isinstance(value, str) and value.strip().isdigit():
        value = int(value.strip())
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 32767:
        raise ValueError(f"backgammon option match must be a match length 1..32767 (points), got {value!r}")
    return value


class CubeBackgammon(Backgammon):
    """Backgammon with the doubling cube: money play (`cube="money"`) or an N-point match (`match=N`)."""

    num_actions = NUM_CUBE_ACTIONS
    observation_shape = (OBSERVATION_SIZE,)

    def __init__(
        self,
        scoring: str = "gammons",
        cube: str | None = None,
        match: object = None,
        jacoby: object = None,
        beavers: object = None,
        features: str = "none",
    ):
        check_scoring(scoring)
        if cube is not None and match is not None:
            raise ValueError("backgammon takes cube='money' or match=N, not both (a match always has the cube)")
        if cube is not None and cube != "money":
            raise ValueError(f"backgammon option cube must be 'money' (or use match=N for match play), got {cube!r}")
        if match is not None and (jacoby is not None or beavers is not None):
            raise ValueError("backgammon options jacoby and beavers are for money play (cube='money'), not matches")
        self.scoring = scoring
        self.match_length = 0 if match is None else _match_option(match)
        self.jacoby = self.match_length == 0 and _bool_option("jacoby", jacoby, DEFAULT_JACOBY)
        self.beavers = self.match_length == 0 and _bool_option("beavers", beavers, DEFAULT_BEAVERS)
        self.cube = CubeRules(
            kind="match" if self.match_length else "money",
            match_length=self.match_length,
            jacoby=self.jacoby,
            beavers=self.beavers,
            crawford=self.match_length > 0,
            limit=CUBE_LIMIT,
        )
        per_cube = 3.0 if scoring == "gammons" else 1.0
        self.max_payoff = 1.0 if self.match_length else per_cube * CUBE_LIMIT
        self._set_features(features)

    def initial_state(self) -> CubeState:
        """The opening roll of the first game (score 0-0, cube centred at 1)."""
        return self.opening()

    def opening(self, score: Sequence[int] = (0, 0), crawford: bool = False, game_number: int = 0) -> CubeState:
        """The opening roll of a game of the match at `score` (the Crawford game if `crawford`)."""
        score = self._check_score(score, crawford)
        return _cube_state(
            BackgammonState(self, (START, START), CHANCE, -1, ()), 1, None, score, crawford, game_number, None, None
        )

    @property
    def options(self) -> dict[str, object]:
        """{"scoring", "cube": "money", "jacoby", "beavers"} or {"scoring", "match": N}."""
        if self.match_length:
            return {"scoring": self.scoring, "match": self.match_length, **self.features_option()}
        cube = {"cube": "money", "jacoby": self.jacoby, "beavers": self.beavers}
        return {"scoring": self.scoring, **cube, **self.features_option()}

    def facts(self) -> dict:
        """The game's facts with its options."""
        return {**super().facts(), **self.options}

    def __repr__(self) -> str:
        args = "".join(f", {k}={v!r}" for k, v in self.options.items() if (k, v) != ("scoring", "gammons"))
        return f"games.make('backgammon'{args})"

    def observations(self, states: Sequence[State], player: int) -> np.ndarray:
        """[N, 211] float32: the cubeless units of each state (204, 223 or 245 with features), then its cube block."""
        base = super().observations(states, player)
        if not states:
            return np.zeros((0, *self.observation_shape), dtype=np.float32)
        block = np.array([s.cube_block(player) for s in states], dtype=np.float32)  # [N, 7]
        return np.concatenate([base, block], axis=1)

    # -- records --------------------------------------------------------------------------------

    def record_header(self) -> str:
        """The first line of this game's records, naming its options (a reader checks it)."""
        if self.match_length:
            rules = f"{self.match_length}-point match"
        else:
            rules = f"money, Jacoby {'on' if self.jacoby else 'off'}, beavers {'on' if self.beavers else 'off'}"
        scoring = ", win/loss scoring" if self.scoring == "winloss" else ""
        return f"; selfplay backgammon record ({rules}{scoring})"

    def record_text(
        self, actions: Sequence[int], start: State | None = None, tags: dict[str, str] | None = None
    ) -> str:
        """A plain-text record: the cubeless play lines, cube lines ('  7. O: double'), and in a match a line per game.

        A cube line carries gnubg's combined ID of the state it was decided in. "No double" (ROLL) is
        not written: a play line right after a player's ROLL/DOUBLE decision says they rolled. A game that
        ended by resignation (`resignation_tags`' `Result`) ends with its result line.
        """
        tags = dict(tags or {})
        resigned = tags.pop("Result", None)
        state = start if start is not None else self.initial_state()
        return self.record_pieces_text([(state, actions, {"Result": resigned} if resigned else {})], tags)

    def record_pieces_text(
        self, pieces: Sequence[tuple[State, Sequence[int], dict[str, str]]], tags: dict[str, str] | None = None
    ) -> str:
        """The record of a match in pieces (`resign_game`): each (start, steps, result tags), one record text.

        Each piece but the last ends with a game resigned (its `Result` tag is that game's result line) and
        the next starts at the next game's opening: its '; game N: X a, O b' line, which a reader checks
        against `resign_game`, follows the result line. The moves are numbered on across the pieces.
        """
        tags = dict(tags or {})
        lines = [self.record_header()] + [f"; {k}: {v}" for k, v in tags.items()]
        lines.append(f"; start: {_record_start_text(pieces[0][0])}")
        n = 0
        for k, (start, actions, result) in enumerate(pieces):
            resigned = result.get("Result")
            if k + 1 < len(pieces) and not resigned:
                raise ValueError(f"piece {k + 1} of the record is followed by another, yet no game of it was resigned")
            for game_start, steps in split_games(start, actions):
                if self.match_length:
                    lines.append(f"; game {game_start.game_number + 1}: {_score_text(game_start)}")
                roll = ""
                node = game_start
                for turn_start, turn in split_turns(game_start, steps):
                    node = apply_all(turn_start, turn)
                    if turn_start.is_chance():
                        roll = turn_start.turn_to_string(turn)
                        continue
                    if turn_start.cube_decision is not None:
                        if turn != (ROLL,):
                            n += 1
                            who = LETTERS[turn_start.current_player]
                            word = turn_start.turn_to_string(turn)
                            lines.append(f"{n:>3}. {who}: {word:<31} {turn_start.gnubg_id()}")
                        continue
                    n += 1
                    lines.append(record_play_line(n, turn_start, turn, roll))
                    roll = ""
                if node.game_result is not None and (node.is_terminal() or node.game_number != game_start.game_number):
                    lines.append(f"; result: {node.result_text() or _game_result_text(node.game_result, self.jacoby)}")
                elif resigned:
                    lines.append(f"; result: {resigned}")  # the unfinished (last) game of the piece was resigned
        return "\n".join(lines) + "\n"

    def parse_records(self, text: str) -> list[tuple[State, list[int], dict[str, str]]]:
        """The game (money) or match of a `record_text` record: [(start, actions, tags)]; one-line errors.

        The header must name this game's options; play lines are read as in the cubeless record, cube
        lines by their word (their ID is checked against the replay), and a ROLL is put in where a play
        follows a player's ROLL/DOUBLE decision. A match with a game resigned in it (`record_pieces_text`)
        is several pieces: a result line that no play or drop explains, then the next game's line, whose
        score says who resigned for how many points; the next piece starts at `resign_game`'s opening.
        """
        tags: dict[str, str] = {}
        pieces: list[tuple[State, list[int], dict[str, str]]] = []
        start: CubeState | None = None
        state: CubeState | None = None
        game_start: CubeState | None = None  # the state at the current game's start: has the game ended since?
        actions: list[int] = []
        result: str | None = None  # the result line of a game no step ended (a resignation), until a step follows
        header = self.record_header()
        for lineno, raw in enumerate(text.splitlines(), 1):
            line = raw.strip()
            where = f"line {lineno}"
            if not line:
                continue
            if line.startswith("; selfplay backgammon record"):
                if line != header:
                    raise NotationError(f"{where}: the record is for {line[29:]}, this game is {header[29:]}")
                continue
            if line.startswith(";"):
                key, sep, value = line[1:].strip().partition(":")
                key, value = key.strip(), value.strip()
                if key == "start" and start is None:
                    start = state = game_start = self._read_record_start(value, where)
                elif key.startswith("game ") and state is not None:
                    if result is not None and not _ended_since(state, game_start):  # the game before was resigned
                        pieces.append((start, actions, {**tags, "Result": result}))
                        start = state = self._read_resignation(state, value, result, where)
                        actions, result = [], None
                    self._check_game_line(state, key, value, where)
                    game_start = state
                elif key == "result" and state is not None and not _ended_since(state, game_start):
                    result = value  # a game that ended by resignation: the result line is its only result
                elif sep and key and start is None:
                    tags[key] = value
                continue
            if state is None:
                raise NotationError(f"{where}: the record has no '; start: POSITION-ID' line before its moves")
            result = None  # a result line before more moves is no result of the game
            cube = _CUBE_LINE.match(line)
            if cube is not None:
                state = self._replay_cube_line(state, cube, actions, where)
                continue
            m = RECORD_LINE.match(line)
            if m is None:
                raise NotationError(
                    f"{where}: cannot read {line!r}: expected a play line like '  1. X 31: 8/5 6/5   "
                    f"4HPwATDgc/ABMA' or a cube line like '  2. O: double   PID:MID'"
                )
            state = self._replay_play_line(state, m, actions, where)
        if start is None:
            raise NotationError("not a selfplay backgammon record: no '; start:' line")
        pieces.append((start, actions, {**tags, "Result": result} if result is not None else dict(tags)))
        return pieces

    def _read_resignation(self, state: CubeState, score_text: str, result: str, where: str) -> CubeState:
        """The next game's opening after the game at `state` was resigned: who resigned and for how many points
        from the score the next game's line names (the score of the game resigned plus the points conceded)."""
        m = re.match(r"^X (\d+), O (\d+)(, Crawford)?$", score_text)
        gained = None if m is None else (int(m.group(1)) - state.score[0], int(m.group(2)) - state.score[1])
        if gained is None or min(gained) != 0 or max(gained) <= 0:
            raise NotationError(
                f"{where}: after the resigned game ({result}) the score {score_text!r} does not add one side's"
                f" points to {_score_text(state)}"
            )
        winner = 0 if gained[0] else 1
        try:
            return self.resign_game(state, 1 - winner, gained[winner])
        except ValueError as e:
            raise NotationError(f"{where}: the resigned game ({result}) cannot give that score: {e}") from None

    def resign_game(self, state: State, resigner: int, points: int) -> CubeState | None:
        """A match: the state after `resigner` resigns the game at `state`, conceding `points` (`resign_points`:
        the cube's value x 1, 2 or 3): the next game's opening, its `game_result` of kind 'resign', the score
        updated and the Crawford rule applied as after any game (`_end_game`); or the match's end, the
        points taking the winner to the match length. Money play: None (the resignation ends the game)."""
        if not self.match_length:
            return None
        if not isinstance(state, CubeState) or state.game is not self:
            raise ValueError(f"not a state of this match: {state!r}")
        if state.is_terminal():
            raise ValueError(f"the match is over ({state.result_text()}): there is no game to resign")
        if resigner not in (0, 1):
            raise ValueError(f"the resigner is player 0 or 1, not {resigner!r}")
        allowed = sorted({self.resign_points(state, kind) for kind in self.resign_kinds})
        if points not in allowed:
            shown = ", ".join(str(p) for p in allowed)
            raise ValueError(
                f"a resignation with the cube at {state.cube_value} concedes {shown} points, not {points!r}"
            )
        return state._end_game(state, 1 - resigner, points, "resign")

    def _read_record_start(self, text: str, where: str) -> CubeState:
        if text == START_POSITION_ID:
            return self.initial_state()
        try:
            return self.parse_position(text)
        except NotationError as e:
            raise NotationError(f"{where}: {e}") from None

    def _check_game_line(self, state: CubeState, key: str, value: str, where: str) -> None:
        """'; game 3: X 2, O 1' must name the replay's game and score."""
        if key != f"game {state.game_number + 1}" or value != _score_text(state):
            raise NotationError(
                f"{where}: the record says '{key}: {value}'; the replay is at game {state.game_number + 1}"
                f" ({_score_text(state)})"
            )

    def _replay_cube_line(self, state: CubeState, m: re.Match, actions: list[int], where: str) -> CubeState:
        _, letter, word, gid = m.groups()
        if state.is_terminal():
            raise NotationError(f"{where}: a cube action after the end ({state.result_text()})")
        if state.current_player != LETTERS.index(letter) or state.cube_decision is None:
            raise IllegalActionError(f"{where}: {letter} cannot {word} here: {state.render().splitlines()[-1].strip()}")
        if gid != state.gnubg_id():
            raise NotationError(f"{where}: ID {gid} differs from the replay's {state.gnubg_id()}")
        try:
            (action,) = state.parse_move(word)
        except ValueError as e:
            raise IllegalActionError(f"{where}: cannot read {word!r}: {e}") from None
        actions.append(action)
        return state.apply(action)

    def _replay_play_line(self, state: CubeState, m: re.Match, actions: list[int], where: str) -> CubeState:
        mover = LETTERS.index(m.group(2))
        if state.is_terminal():
            raise NotationError(f"{where}: a play after the end ({state.result_text()})")
        if state.cube_decision == "double" and state.current_player == mover:
            actions.append(ROLL)  # a play after the on-roll decision: the player rolled
            state = state.apply(ROLL)
        state, turn = read_play_line(state, m, actions, where)
        actions.extend(turn)
        return apply_all(state, turn)

    # -- building any cube or match state ------------------------------------------------------

    def _check_score(self, score: Sequence[int], crawford: bool) -> tuple[int, int]:
        try:
            a, b = (int(x) for x in score)
        except (TypeError, ValueError):
            raise ValueError(f"score must be two ints (player 0's points, player 1's), got {score!r}") from None
        n = self.match_length
        if not n:
            if crawford:
                raise ValueError("money play has no Crawford game")
            if a < 0 or b < 0 or max(a, b) > 0x7FFF:
                raise ValueError(f"a money session's score is 0..32767 for each player, got ({a}, {b})")
            return (a, b)
        if not (0 <= a < n and 0 <= b < n):
            raise ValueError(f"a score in a {n}-point match is 0..{n - 1} for each player, got ({a}, {b})")
        if crawford and (a == n - 1) == (b == n - 1):
            raise ValueError(f"the Crawford game needs exactly one player at {n - 1} (match point), got ({a}, {b})")
        return (a, b)

    def from_points(
        self,
        own: dict[int, int],
        opponent: dict[int, int],
        dice: tuple[int, int] | None = None,
        player: int = 0,
        *,
        cube_value: int = 1,
        cube_owner: int | None = None,
        score: Sequence[int] = (0, 0),
        crawford: bool = False,
        double_offered: bool = False,
    ) -> CubeState:
        """A cube/match position from point counts (see `Backgammon.from_points`) and the cube, score, Crawford.

        `player` is on roll. Without dice the state is that player's cube decision when they may double,
        else the chance node; `double_offered=True` is the opponent's take decision on `player`'s double.
        """
        base = super().from_points(own, opponent, dice, player)
        return self._cube_position(base, cube_value, cube_owner, score, crawford, double_offered)

    def from_position_id(
        self,
        pid: str,
        dice: tuple[int, int] | None = None,
        player: int = 0,
        *,
        cube_value: int = 1,
        cube_owner: int | None = None,
        score: Sequence[int] = (0, 0),
        crawford: bool = False,
        double_offered: bool = False,
    ) -> CubeState:
        """A cube/match position from a Position ID with `player` on roll and the cube, score, Crawford."""
        base = super().from_position_id(pid, dice, player)
        return self._cube_position(base, cube_value, cube_owner, score, crawford, double_offered)

    def _cube_position(
        self,
        base: BackgammonState,
        cube_value: int,
        cube_owner: int | None,
        score: Sequence[int],
        crawford: bool,
        double_offered: bool,
    ) -> CubeState:
        if not (isinstance(cube_value, int) and 1 <= cube_value <= CUBE_LIMIT and cube_value & (cube_value - 1) == 0):
            raise ValueError(f"the cube value is a power of 2 from 1 to {CUBE_LIMIT}, got {cube_value!r}")
        if cube_owner not in (None, 0, 1):
            raise ValueError(f"the cube owner is None (centred), 0 or 1, got {cube_owner!r}")
        if (cube_owner is None) != (cube_value == 1):
            raise ValueError(
                f"a centred cube is at 1 and a cube at 2 or more has an owner, got {cube_value} owned by {cube_owner}"
            )
        score = self._check_score(score, crawford)
        if crawford and cube_value != 1:
            raise ValueError("nobody doubles in the Crawford game: the cube is centred at 1")
        state = _cube_state(base, cube_value, cube_owner, score, crawford, 0, None, None)
        turn = base._turn
        if double_offered:
            if not base.is_chance():
                raise ValueError("a double is offered before the roll: give no dice with double_offered=True")
            if not state._may_double(turn):
                raise ValueError(f"{LETTERS[turn]} may not double here ({state.why_no_double(turn)})")
            return state._offer()
        if base.is_chance() and state._may_double(turn):
            return state._on_roll_decision()
        return state

    def from_ids(self, position_id: str, match_id: str) -> CubeState:
        """The state of a gnubg Position ID and Match ID (gnubg's combined form is 'POSITIONID:MATCHID')."""
        f = decode_match_id(match_id)
        n = self.match_length
        if f.match_length != n:
            have = f"a {f.match_length}-point match" if f.match_length else "money play"
            want = f"a {n}-point match" if n else "money play"
            raise ValueError(f"Match ID {match_id} is for {have}; this game is {want}")
        if not n and f.jacoby != self.jacoby:
            rule = "with" if f.jacoby else "without"
            raise ValueError(
                f"Match ID {match_id} is for money play {rule} the Jacoby rule; this game has jacoby={self.jacoby}"
            )
        if f.game_state == GAME_RESIGNED or f.resignation:
            raise ValueError(f"Match ID {match_id} holds a resignation, which this engine does not play")
        if f.game_state == GAME_NONE:
            decode_position_id(position_id)  # checked, though the opening starts from the standard position
            return self.opening(f.score, f.crawford)
        if f.game_state in (GAME_OVER, GAME_DROP):
            raise ValueError(f"Match ID {match_id} is of a finished game; give a position with the game on")
        dice = f.dice if f.dice != (0, 0) else None
        if (dice is None) != (0 in f.dice):
            raise ValueError(f"Match ID {match_id} has one die only: {f.dice}")
        if f.double_offered and f.turn == f.player_on_roll:
            raise ValueError(
                f"Match ID {match_id}: a beaver awaits the doubler's answer (gnubg's beaver); this engine plays"
                " a beaver at once (cube x4, kept by the beaver): give the position after it"
            )
        if f.double_offered and dice is not None:
            raise ValueError(f"Match ID {match_id}: a double is offered before the roll, yet dice are rolled")
        if not f.double_offered and f.turn != f.player_on_roll:
            raise ValueError(f"Match ID {match_id}: the player to decide is not on roll, yet no double is offered")
        return self.from_position_id(
            position_id,
            dice,
            f.player_on_roll,
            cube_value=f.cube_value,
            cube_owner=f.cube_owner,
            score=f.score,
            crawford=f.crawford,
            double_offered=f.double_offered,
        )

    def parse_position(self, text: str) -> CubeState:
        """gnubg's 'POSITIONID:MATCHID' (or 'PID MID'); else a Position ID with who rolls and dice, cube centred."""
        parts = text.replace(":", " ").split()
        if ":" in text or (len(parts) == 2 and MID_RE.match(parts[1])):
            pid, _, mid = text.strip().partition(":") if ":" in text else (parts[0], "", parts[1])
            try:
                return self.from_ids(pid.strip(), mid.strip())
            except ValueError as e:
                raise NotationError(f"cannot read backgammon position {text!r}: {e}") from None
        # The cubeless reader calls this game's from_position_id, which already gives the cube game's state with
        # the cube centred (at the on-roll decision where the player may double): wrapping it again would drop
        # that decision (roll/double legal, but `cube.decision` None).
        return super().parse_position(text)


def _cube_state(
    base: BackgammonState,
    cube_value: int,
    cube_owner: int | None,
    score: tuple[int, int],
    crawford: bool,
    game_number: int,
    cube_decision: str | None,
    game_result: GameResult | None,
) -> CubeState:
    """A CubeState with `base`'s board, roll and player, and the given cube facts."""
    s = CubeState.__new__(CubeState)
    s.game = base.game
    s.boards = base.boards
    s._player = base._player
    s._turn = base._turn
    s.dice = base.dice
    s._left = base._left
    s._legal = base._legal
    s._blk = base._blk
    s.cube_value = cube_value
    s.cube_owner = cube_owner
    s.score = score
    s.crawford = crawford
    s.game_number = game_number
    s.cube_decision = cube_decision
    s.game_result = game_result
    return s


class CubeState(BackgammonState):
    """A position of a cube game or match: the board and roll, the cube, the score, the cube decision."""

    __slots__ = ("cube_value", "cube_owner", "score", "crawford", "game_number", "cube_decision", "game_result")

    # -- facts ----------------------------------------------------------------------------------

    @property
    def cube(self) -> CubeView:
        """The cube and match facts of this state (see `games.base.CubeView`)."""
        return CubeView(
            self.cube_value,
            self.cube_owner,
            self.cube_decision,
            self.score,
            self.game.match_length,
            self.crawford,
            self.game_number,
            self.game_result,
        )

    @property
    def match_length(self) -> int:
        """The match length N (0 for money play)."""
        return self.game.match_length

    @property
    def double_offered(self) -> bool:
        """Whether a double awaits the opponent's take or drop."""
        return self.cube_decision == "take"

    def may_double(self, player: int) -> bool:
        """Whether `player` could double before their next roll (the cube, the Crawford game, the limit)."""
        return self._may_double(player)

    def _may_double(self, player: int) -> bool:
        return (
            not self.crawford
            and (self.cube_owner is None or self.cube_owner == player)
            and 2 * self.cube_value <= CUBE_LIMIT
        )

    def why_no_double(self, player: int) -> str:
        """Why `player` may not double here, in words ('' if they may)."""
        if self.crawford:
            return "nobody doubles in the Crawford game"
        if self.cube_owner is not None and self.cube_owner != player:
            return f"the cube is {LETTERS[self.cube_owner]}'s"
        if 2 * self.cube_value > CUBE_LIMIT:
            return f"the cube is at its limit ({CUBE_LIMIT})"
        return ""

    # -- transitions ----------------------------------------------------------------------------

    def _like(self, base: BackgammonState, cube_decision: str | None = None) -> CubeState:
        return _cube_state(
            base,
            self.cube_value,
            self.cube_owner,
            self.score,
            self.crawford,
            self.game_number,
            cube_decision,
            None,
        )

    def _on_roll_decision(self) -> CubeState:
        """This chance node turned into the player on roll's ROLL/DOUBLE decision."""
        s = _cube_state(
            self, self.cube_value, self.cube_owner, self.score, self.crawford, self.game_number, "double", None
        )
        s._player = self._turn
        s._legal = [ROLL, DOUBLE]
        return s

    def _offer(self) -> CubeState:
        """The opponent's TAKE/DROP(/BEAVER) decision on the player on roll's double."""
        s = _cube_state(
            self, self.cube_value, self.cube_owner, self.score, self.crawford, self.game_number, "take", None
        )
        s._player = 1 - self._turn
        s._legal = [TAKE, DROP] + ([BEAVER] if self.game.beavers and 4 * self.cube_value <= CUBE_LIMIT else [])
        return s

    def _rolling(self, cube_value: int, cube_owner: int | None) -> CubeState:
        """The chance node of the player on roll, with the cube as given."""
        s = _cube_state(self, cube_value, cube_owner, self.score, self.crawford, self.game_number, None, None)
        s._player = CHANCE
        s._legal = None
        return s

    def _after(self, base: BackgammonState) -> CubeState:
        """The cube game's state for a state the cubeless rules reached from this one."""
        if isinstance(base, CubeState):
            return base
        player = base._player
        if player == TERMINAL:
            points = base.points() if self.game.scoring == "gammons" else 1
            kind = ("single", "gammon", "backgammon")[base.points() - 1]
            if self.game.jacoby and self.cube_value == 1:
                points = 1  # the Jacoby rule: no gammons with the cube not turned
            return self._end_game(base, base._turn, points * self.cube_value, kind)
        state = self._like(base)
        if player == CHANCE and base._turn >= 0 and state._may_double(base._turn):
            return state._on_roll_decision()
        return state

    def _end_game(self, base: BackgammonState, winner: int, points: int, kind: str) -> CubeState:
        """The state after a game ends: money: terminal; a match: the next game's opening, or terminal at N."""
        result = GameResult(winner, points, kind, self.cube_value)
        end = BackgammonState(self.game, base.boards, TERMINAL, winner, ())
        n = self.game.match_length
        old = self.score
        score = (old[0] + points, old[1]) if winner == 0 else (old[0], old[1] + points)
        if not n:  # the session's score, as gnubg keeps it; the returns are this game's points
            return _cube_state(end, self.cube_value, self.cube_owner, score, False, self.game_number, None, result)
        if score[winner] >= n:
            return _cube_state(
                end, self.cube_value, self.cube_owner, score, self.crawford, self.game_number, None, result
            )
        crawford = max(score) == n - 1 and max(old) < n - 1
        opening = BackgammonState(self.game, (START, START), CHANCE, -1, ())
        return _cube_state(opening, 1, None, score, crawford, self.game_number + 1, None, result)

    def apply(self, action: int) -> CubeState:
        """The state after a checker move, PASS, a roll, or a cube action."""
        if type(action) is not int:
            action = as_action(action, self)
        decision = self.cube_decision
        if decision is None:
            return self._after(super().apply(action))
        if action not in self._legal:
            raise self.illegal(action)
        if action == ROLL:
            return self._rolling(self.cube_value, self.cube_owner)
        if action == DOUBLE:
            return self._offer()
        if action == TAKE:
            return self._rolling(2 * self.cube_value, 1 - self._turn)
        if action == BEAVER:
            return self._rolling(4 * self.cube_value, 1 - self._turn)
        return self._end_game(self, self._turn, self.cube_value, "drop")  # DROP

    def plays(self) -> list[Turn]:
        """One Turn per distinct afterstate: the cube actions at a cube decision, else the distinct plays."""
        if self.cube_decision is not None:
            return [Turn((a,), self.apply(a)) for a in self._legal]
        return [Turn(t.actions, self._after(t.afterstate)) for t in super().plays()]

    # -- results ----------------------------------------------------------------------------------

    def returns(self) -> tuple[float, float]:
        """Money: (+v, -v) for the winner of v points; a match: (+1, -1) for the match winner; (0, 0) before."""
        if self._player != TERMINAL:
            return (0.0, 0.0)
        v = 1.0 if self.game.match_length else float(self.game_result.points)
        return (v, -v) if self._turn == 0 else (-v, v)

    def points(self) -> int:
        """The points the last game was worth to its winner (cube included); 0 before the end."""
        return self.game_result.points if self._player == TERMINAL else 0

    def result_text(self) -> str:
        """E.g. 'X wins (gammon, cube 2, 4 points)' or 'O wins the match 7-5'; empty before the end."""
        if self._player != TERMINAL:
            return ""
        text = _game_result_text(self.game_result, self.game.jacoby)
        if self.game.match_length:
            w = self._turn
            text += f"; {LETTERS[w]} wins the match {self.score[w]}-{self.score[1 - w]}"
        return text

    def afterstate_features(self) -> np.ndarray:
        """The 198 units for the player who has just played, also when the opponent's cube decision comes next."""
        if self.cube_decision == "double":
            return self.features(1 - self._turn)
        return super().afterstate_features()

    # -- observation ------------------------------------------------------------------------------

    def cube_block(self, player: int) -> list[float]:
        """The 7 cube units from `player`'s view: log2(cube)/12, own cube, their cube, double offered, aways, Crawford."""
        n = self.game.match_length
        if n:
            away = [max(0, min(n - self.score[p], AWAY_SCALE)) / AWAY_SCALE for p in (player, 1 - player)]
        else:
            away = [0.0, 0.0]
        return [
            (self.cube_value.bit_length() - 1) / 12,
            float(self.cube_owner == player),
            float(self.cube_owner == 1 - player),
            float(self.cube_decision == "take"),
            away[0],
            away[1],
            float(self.crawford),
        ]

    def observation(self, player: int) -> np.ndarray:
        """float32 [211]: the cubeless 204 units, then the cube block (see docs/backgammon.md)."""
        return np.concatenate([super().observation(player), np.array(self.cube_block(player), dtype=np.float32)])

    def key(self) -> tuple:
        """The cubeless key plus the cube value and owner, score, Crawford flag and cube decision."""
        return (*super().key(), self.cube_value, self.cube_owner, self.score, self.crawford, self.cube_decision)

    # -- notation ---------------------------------------------------------------------------------

    def action_to_string(self, action: int) -> str:
        """'roll', 'double', 'take', 'drop', 'beaver' for cube actions; else as in the cubeless game."""
        if self._player >= 0 and action in CUBE_WORDS:
            return CUBE_WORDS[action]
        return super().action_to_string(action)

    def turn_to_string(self, actions: Sequence[int]) -> str:
        """A cube action's word, a play in gnubg's notation, or a roll."""
        if self.cube_decision is not None:
            return " ".join(self.action_to_string(a) for a in actions)
        return super().turn_to_string(actions)

    def parse_move(self, text: str) -> list[int]:
        """Cube words ('double', 'roll', 'take', 'drop', 'beaver'; gnubg's 'accept', 'reject', 'pass') or a play."""
        word = text.strip().lower()
        decision = self.cube_decision
        if decision == "double":
            if word in ("roll", "r", "no double"):
                return [ROLL]
            if word in ("double", "d"):
                return [DOUBLE]
            if not word:
                raise NotationError("cannot read an empty move: you are on roll: type 'roll' or 'double'")
            raise IllegalActionError(f"you are on roll: type 'roll' or 'double' (not {text.strip()!r})")
        if decision == "take":
            if word in ("take", "accept", "t"):
                return [TAKE]
            if word in ("drop", "pass", "reject", "p"):
                return [DROP]
            if word in ("beaver", "redouble", "b"):
                if BEAVER in self._legal:
                    return [BEAVER]
                why = (
                    "beavers are off in this game"
                    if self.game.match_length == 0
                    else "there are no beavers in match play"
                )
                if self.game.beavers:
                    why = f"a beaver would pass the cube's limit ({CUBE_LIMIT})"
                raise IllegalActionError(f"{why}: type 'take' or 'drop'")
            offer = f"{LETTERS[self._turn]} doubles to {2 * self.cube_value}"
            more = ", 'drop' or 'beaver'" if BEAVER in self._legal else " or 'drop'"
            if not word:
                raise NotationError(f"cannot read an empty move: {offer}: type 'take'{more}")
            raise IllegalActionError(f"{offer}: type 'take'{more} (not {text.strip()!r})")
        if word in CUBE_WORDS.values() or word in ("accept", "reject", "redouble"):
            raise IllegalActionError(self._cube_word_refusal(word))
        return super().parse_move(text)

    def _cube_word_refusal(self, word: str) -> str:
        """Why a cube word typed off a cube decision is refused."""
        if self._player == TERMINAL:
            return f"the {'match' if self.game.match_length else 'game'} is over: {self.result_text()}"
        if word == "double":
            if self._player == CHANCE and self._turn >= 0:
                return f"you cannot double: {self.why_no_double(self._turn)}"
            if self._player == CHANCE:
                return "nobody doubles before the opening roll"
            return "the dice are rolled: a double comes before the roll; play the dice"
        if word == "roll":
            return "the dice are rolled: play them" if self._player >= 0 else "the dice are to be rolled"
        return "no double has been offered"

    # -- Match ID ---------------------------------------------------------------------------------

    def match_id(self) -> str:
        """gnubg's Match ID of this state (see the module docstring); ValueError mid-play."""
        return encode_match_id(self.match_id_fields())

    def match_id_fields(self) -> MatchIdFields:
        """The gnubg Match ID fields of this state."""
        player, turn = self._player, self._turn
        dice = (0, 0)
        if player == TERMINAL:
            # as gnubg leaves a finished game: after a play the loser is on roll; after a drop the
            # doubler is, and the turn is the dropper's
            if self.game_result.kind == "drop":
                state, on_roll, decides = GAME_DROP, turn, 1 - turn
            elif self.game_result.kind == "resign":  # the match ended by a resignation (`resign_game`)
                state, on_roll, decides = GAME_RESIGNED, 1 - turn, 1 - turn
            else:
                state, on_roll, decides = GAME_OVER, 1 - turn, 1 - turn
        elif turn < 0:
            state, on_roll, decides = GAME_NONE, 0, 0
        else:
            state, on_roll = GAME_PLAYING, turn
            decides = player if player >= 0 else turn
            if player >= 0 and self.cube_decision is None:
                d = self.dice
                if not (len(d) == 4 or (len(d) == 2 and d[0] != d[1])):
                    raise ValueError("a Match ID names the roll at the start of a play; this state is in mid-play")
                dice = (d[0], d[-1])
        return MatchIdFields(
            cube_value=self.cube_value,
            cube_owner=self.cube_owner,
            player_on_roll=on_roll,
            crawford=self.crawford,
            game_state=state,
            turn=decides,
            double_offered=self.cube_decision == "take",
            resignation=0,
            dice=dice,
            match_length=self.game.match_length,
            score=self.score,
            jacoby=self.game.jacoby,
        )

    def gnubg_id(self) -> str:
        """gnubg's combined 'POSITIONID:MATCHID', the Position ID from the Match ID's player on roll."""
        fields = self.match_id_fields()
        p = fields.player_on_roll
        return f"{encode_position_id(self.boards[p], self.boards[1 - p])}:{encode_match_id(fields)}"

    # -- display ----------------------------------------------------------------------------------

    def cube_text(self) -> str:
        """'cube 1, centred', 'cube 4, X's' and, in a match, 'match to 7: X 3, O 5, Crawford game'."""
        owner = "centred" if self.cube_owner is None else f"{LETTERS[self.cube_owner]}'s"
        text = f"cube {self.cube_value}, {owner}"
        n = self.game.match_length
        if n:
            text += f"   match to {n}: X {self.score[0]}, O {self.score[1]}"
            if self.crawford:
                text += ", Crawford game"
        return text

    def render(
        self, viewer: int | None = None, color: bool = False, last: Sequence[int] = (), before: State | None = None
    ) -> str:
        """The board (see `BackgammonState.render`), the cube and the match score, and the cube decision."""
        if (last and last[0] in CUBE_WORDS) or self._turn < 0:
            last = ()  # a cube action is in the status line; a new game's board has no last play
        lines = super().render(viewer, color, last, before).split("\n")
        status = lines.pop()
        t, p = self._turn, self._player
        if self.cube_decision == "double":
            status = f" {LETTERS[t]} (player {t}) on roll: 'roll' or 'double'   Position ID {self.position_id()}"
        elif self.cube_decision == "take":
            more = ", 'drop' or 'beaver'" if BEAVER in self._legal else " or 'drop'"
            status = (
                f" {LETTERS[p]} (player {p}): {LETTERS[t]} doubles to {2 * self.cube_value}, 'take'{more}"
                f"   Position ID {self.position_id()}"
            )
        elif p == CHANCE and t < 0 and self.game_result is not None:
            status = f" {_game_result_text(self.game_result, self.game.jacoby)}; game {self.game_number + 1}: {status.strip()}"
        try:
            status += f"   Match ID {self.match_id()}"
        except ValueError:
            pass
        lines.append(f" {self.cube_text()}")
        lines.append(status)
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"<backgammon {self.position_id()} player={self._player} dice={self.dice} {self.cube_text()}>"


def _score_text(state: CubeState) -> str:
    """'X 3, O 5' and ', Crawford' in the Crawford game."""
    return f"X {state.score[0]}, O {state.score[1]}" + (", Crawford" if state.crawford else "")


def _record_start_text(state: CubeState) -> str:
    """A record's start: the Position ID alone at the first opening, else gnubg's combined ID."""
    if state.turn < 0 and state.game_number == 0 and state.score == (0, 0) and not state.crawford:
        return state.position_id()
    return state.gnubg_id()


_CUBE_LINE = re.compile(r"^(\d+)\.\s+([XO]):\s+(double|take|drop|beaver)\s+([A-Za-z0-9+/]{14}:[A-Za-z0-9+/]{12})$")


def _ended_since(state: CubeState, game_start: CubeState | None) -> bool:
    """Whether the game begun at `game_start` has ended by `state`: the match is over or the next game is on."""
    return state.is_terminal() or (game_start is not None and state.game_number != game_start.game_number)


def _game_result_text(result: GameResult, jacoby: bool) -> str:
    """'X wins (gammon, cube 2, 4 points)', 'O wins (X dropped the cube at 2, 2 points)'."""
    w, v = result.winner, result.points
    pts = f"{v} point{'s' if v != 1 else ''}"
    if result.kind == "drop":
        return f"{LETTERS[w]} wins ({LETTERS[1 - w]} dropped the double, {pts})"
    if result.kind == "resign":  # `resign_game`: no step ended the game; the points say what was conceded
        level = {2: " a gammon", 3: " a backgammon"}.get(v // max(1, result.cube_value), "")
        cube = f", cube {result.cube_value}" if result.cube_value > 1 else ""
        return f"{LETTERS[w]} wins ({LETTERS[1 - w]} resigned{level}{cube}, {pts})"
    how = result.kind if result.kind != "single" else "single game"
    cube = f", cube {result.cube_value}" if result.cube_value > 1 else ""
    if jacoby and result.cube_value == 1 and result.kind != "single":
        how += ", counted single by the Jacoby rule"
    return f"{LETTERS[w]} wins ({how}{cube}, {pts})"


__all__ = [
    "BEAVER",
    "CUBE_LIMIT",
    "DOUBLE",
    "DROP",
    "NUM_CUBE_ACTIONS",
    "ROLL",
    "TAKE",
    "CubeBackgammon",
    "CubeState",
    "GameResult",
    "MatchIdFields",
    "decode_match_id",
    "encode_match_id",
]
