"""The backgammon game: options, observations, records and positions; its states live in games/backgammon/state.py.

`games.make("backgammon", scoring=..., features=...)` builds this cubeless game; with `cube="money"` or
`match=N` the registry's factory (`games.backgammon.make_backgammon`) builds the cube game of
games/backgammon/cube.py instead.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from itertools import chain
from typing import Any

import numpy as np

import games.backgammon.bearoff as bearoff
import games.backgammon.plays as plays
import games.backgammon.view as view
from games.backgammon.features import in_contact
from games.backgammon.matchid import decode_match_id
from games.backgammon.state import (
    FEATURE_FUNCTIONS,
    FEATURE_SETS,
    FEATURE_UNITS,
    LETTERS,
    NUM_ACTIONS,
    RECORD_LINE,
    START,
    START_POSITION_ID,
    BackgammonState,
    board_units,
    check_scoring,
    decode_position_id,
    read_play_line,
    record_play_line,
    split_games,
    start_text,
)
from games.base import CHANCE, TERMINAL, Afterstates, Game, NotationError, Rolled, State, apply_all, split_turns

RESIGN_KINDS = ("single", "gammon", "backgammon")  # what a resignation concedes, worth 1, 2 and 3 points a cube


class Backgammon(Game):
    """Backgammon, cubeless, with gammons and backgammons (or win/loss only)."""

    name = "backgammon"
    num_actions = NUM_ACTIONS
    observation_shape = (204,)
    observation_bounds = (0.0, 7.5)
    has_chance = True
    max_game_length = 0

    player_names = ("X", "O")
    resign_kinds = RESIGN_KINDS  # a resignation concedes a single game, a gammon or a backgammon (`resign_points`)

    def __init__(
        self,
        scoring: str = "gammons",
        features: str = "none",
    ):
        check_scoring(scoring)
        self.scoring = scoring
        self.max_payoff = 3.0 if scoring == "gammons" else 1.0
        self._set_features(features)

    def _set_features(self, features: str) -> None:
        """The observation option: 'none' (Tesauro's units), 'hand' (19 hand features after them), 'extended' (41)."""
        if features not in FEATURE_SETS:
            raise ValueError(f"backgammon option features must be one of {', '.join(FEATURE_SETS)}, got {features!r}")
        self.features = features
        self.observation_shape = (type(self).observation_shape[0] + FEATURE_UNITS[features],)

    def initial_state(self) -> BackgammonState:
        """The standard start, at the opening roll (a chance node)."""
        return BackgammonState(self, (START, START), CHANCE, -1, ())

    def observations(self, states: Sequence[State], player: int) -> np.ndarray:
        """The states' observations seen by `player` in one numpy pass: [N, 204] float32 (= stacking observation())."""
        n = len(states)
        raw = bytes(chain.from_iterable(s.boards[player] + s.boards[1 - player] for s in states))
        boards = np.frombuffer(raw, dtype=np.uint8).reshape(n, 2, 26)  # [N, own/opp, 26]
        out = board_units(boards)
        for i, s in enumerate(states):
            if s._player == TERMINAL:
                continue
            out[i, 196 if s._turn == player else 197] = float(s._turn >= 0)
            for d in s.dice:
                out[i, 197 + d] += 1.0
        return self._with_features(out, boards)

    def board_observations(self, boards: np.ndarray, turn_unit: np.ndarray) -> np.ndarray:
        """Observations of dice-less positions from boards [N, 2, 26] uint8 (the viewer's first): [N, D] float32.

        turn_unit [N]: 196 where the viewer rolls next, 197 where the opponent does, -1 at a finished game
        (the units `observations` sets from a state's turn); afterstates have no dice.
        """
        out = board_units(boards)
        rows = np.flatnonzero(turn_unit >= 0)
        out[rows, turn_unit[rows]] = 1.0
        return self._with_features(out, boards)

    def _with_features(self, out: np.ndarray, boards: np.ndarray) -> np.ndarray:
        if self.features != "none":
            return np.concatenate([out, FEATURE_FUNCTIONS[self.features](boards)], axis=1)
        return out

    def afterstate_batch(self, nodes: Sequence[State]) -> Afterstates:
        """Every distinct afterstate of each decision node, as boards (games/backgammon/plays.py)."""
        if any(type(n) is not BackgammonState for n in nodes):  # cube states: their own plays()
            return super().afterstate_batch(nodes)
        return plays.afterstate_batch(self, nodes)

    def roll_batch(self, chance_nodes: Sequence[State]) -> Rolled:
        """Each chance node's 21 rolls and all their plays as boards, no decision node made (games/backgammon/plays.py)."""
        if any(type(c) is not BackgammonState or c._player != CHANCE or c._turn < 0 for c in chance_nodes):
            return super().roll_batch(chance_nodes)  # the opening roll, cube states
        return plays.roll_batch(self, chance_nodes)

    def position_class(self, state: State) -> int:
        """0 while the two armies can still meet (contact), 1 in a pure race (no checker has an opposing one ahead)."""
        return 0 if in_contact(state.boards) else 1

    def exact_value(self, state: State, player: int) -> float | None:
        """`player`'s exact cubeless expected payoff from the one-sided bear-off database (games/backgammon/bearoff.py),
        at a roll still to come when both sides are home and have borne off a checker (so no gammon is left)."""
        on_roll = state._turn
        cube = state.cube
        if not (state.is_chance() or (cube is not None and cube.decision == "double")) or on_roll not in (0, 1):
            return None
        first, second = state.boards[on_roll], state.boards[1 - on_roll]
        if not (first[0] and second[0]) or any(first[7:26]) or any(second[7:26]):
            return None
        p = bearoff.race_win_probability(first, second)  # the database is built and cached on first use (a minute)
        return 2.0 * p - 1.0 if player == on_roll else 1.0 - 2.0 * p

    def board_view(self, state: State) -> dict[str, Any]:
        """Points (player 0's numbering, > 0 player 0's), bar, off, dice, cube, match, to_move (games/backgammon/view.py)."""
        if not isinstance(state, BackgammonState):
            raise TypeError(f"not a backgammon state: {state!r}")
        return view.board_view(state)

    def action_squares(self, state: State, action: int) -> list[str | None] | None:
        """[from, to] of a checker move in absolute ids ("p24", "bar1", "off0"); None for a roll, pass or cube action."""
        if not isinstance(state, BackgammonState):
            raise TypeError(f"not a backgammon state: {state!r}")
        return view.action_squares(state, action)

    @property
    def options(self) -> dict[str, str]:
        """{"scoring": "gammons" or "winloss"}, and "features" when not 'none'."""
        return {"scoring": self.scoring, **self.features_option()}

    def features_option(self) -> dict[str, str]:
        """{"features": ...} when the observation carries hand features, else {} (the default game's identity)."""
        return {} if self.features == "none" else {"features": self.features}

    def facts(self) -> dict:
        """The game's facts, with the scoring option."""
        return {**super().facts(), "scoring": self.scoring}

    def __repr__(self) -> str:
        args = "".join(f", {k}={v!r}" for k, v in self.options.items() if (k, v) != ("scoring", "gammons"))
        return f"games.make('backgammon'{args})"

    def split_games(self, start: State, actions: Sequence[int]) -> list[tuple[State, list[int]]]:
        """The games of a match's steps from `start` (see `split_games`); a cubeless or money game is one."""
        return split_games(start, actions)

    def record_text(
        self, actions: Sequence[int], start: State | None = None, tags: dict[str, str] | None = None
    ) -> str:
        """A plain-text record: one line per play with the roll and the Position ID before it."""
        state = start if start is not None else self.initial_state()
        tags = dict(tags or {})
        resigned = tags.pop("Result", None)  # a game that ended by resignation (`resignation_tags`): its last line
        lines = ["; selfplay backgammon record (cubeless)"] + [f"; {k}: {v}" for k, v in tags.items()]
        lines.append(f"; start: {start_text(state)}")
        roll = ""
        n = 0
        for turn_start, turn in split_turns(state, actions):
            if turn_start.is_chance():
                roll = turn_start.turn_to_string(turn)
                continue
            n += 1
            lines.append(record_play_line(n, turn_start, turn, roll))
            roll = ""
        final = apply_all(state, actions)
        if final.is_terminal():
            lines.append(f"; result: {final.result_text()}")
        elif resigned:
            lines.append(f"; result: {resigned}")
        return "\n".join(lines) + "\n"

    def resign_points(self, state: State, kind: str) -> int:
        """The points a resignation of `kind` ('single', 'gammon' or 'backgammon') gives the opponent at `state`:
        1, 2 or 3 (1 with win/loss scoring), times the cube's value; a gammon or backgammon counts single under
        the Jacoby rule while the cube is centred."""
        if kind not in RESIGN_KINDS:
            raise ValueError(f"resign single, gammon or backgammon, not {kind!r}")
        points = 1 if self.scoring == "winloss" else RESIGN_KINDS.index(kind) + 1
        cube = state.cube
        if cube is not None:
            rules = self.cube
            if rules is not None and rules.jacoby and cube.value == 1 and cube.owner is None:
                points = 1
            points *= cube.value
        return points

    def parse_records(self, text: str) -> list[tuple[State, list[int], dict[str, str]]]:
        """The game of a `record_text` record: (start, actions, tags); one-line NotationError/IllegalActionError.

        Tags are the `; key: value` lines before `; start:`; each play line's roll (and the opening
        roll's note) gives the chance outcome before it, and its mover, dice and Position ID are
        checked against the replay. A play is replayed by `parse_move`, so the checker moves within
        a play may come back in another order than they were made (the same play, the same afterstate).
        """
        tags: dict[str, str] = {}
        start: BackgammonState | None = None
        start_text = ""
        state: BackgammonState | None = None
        actions: list[int] = []
        unfinished = 0
        for lineno, raw in enumerate(text.splitlines(), 1):
            line = raw.strip()
            if not line or line == "; selfplay backgammon record (cubeless)":
                continue
            if line.startswith("; selfplay backgammon record ("):
                raise NotationError(f"line {lineno}: the record is for {line[29:]}; this game is cubeless")
            if line.startswith(";"):
                key, sep, value = line[1:].strip().partition(":")
                key, value = key.strip(), value.strip()
                if sep and key == "start" and start_text == "":
                    start_text = value or "?"
                elif sep and key == "result" and start_text and not (state is not None and state.is_terminal()):
                    tags["Result"] = value  # a game that ended by resignation: the result line is its only result
                elif sep and key and not start_text:
                    tags[key] = value
                continue
            m = RECORD_LINE.match(line)
            if m is None:
                raise NotationError(
                    f"line {lineno}: cannot read {line!r}: expected a play line like "
                    f"'  1. X 31: 8/5 6/5   {START_POSITION_ID}' (a selfplay backgammon record)"
                )
            _, letter, d1, d2, _, _, opening = m.groups()
            if state is None:
                state = start = self._record_start(
                    start_text, LETTERS.index(letter), (int(d1), int(d2)), opening, lineno
                )
            if state.is_terminal():
                raise NotationError(f"line {lineno}: a play after the end of the game ({state.result_text()})")
            tags.pop("Result", None)  # a result line before more plays is no result
            state, turn = read_play_line(state, m, actions, f"line {lineno}")
            mover = state.current_player
            if unfinished:
                raise NotationError(f"line {unfinished}: the play is not complete, yet more plays follow")
            state = apply_all(state, turn)
            unfinished = lineno if state.current_player == mover else 0  # a record may end mid-play
            actions.extend(turn)
        if start is None:
            if not start_text:
                raise NotationError("not a selfplay backgammon record: no '; start:' line and no plays")
            start = self._record_start(start_text, None, None, None, 0)
        return [(start, actions, tags)]

    def _record_start(
        self, text: str, mover: int | None, dice: tuple[int, int] | None, opening: str | None, lineno: int
    ) -> BackgammonState:
        """The start of a record from its `; start:` text (and, for old records, the first play line)."""
        parts = text.split()
        if not parts or parts == ["?"]:
            raise NotationError(f"line {lineno}: the record has no '; start: POSITION-ID' line before its plays")
        if len(parts) == 1 and (opening is not None or mover is None) and parts[0] == START_POSITION_ID:
            return self.initial_state()
        if len(parts) == 1 and mover is not None:  # an old record: the first play line says who rolls
            parts.append(LETTERS[mover])
        return self.parse_position(" ".join(parts))

    def parse_position(self, text: str) -> BackgammonState:
        """'PID', 'PID O' or 'PID X 31': a Position ID, who is on roll (X = player 0, the default), the dice.

        gnubg's 'POSITIONID:MATCHID' is read too when its Match ID fits the cubeless game (money play,
        the cube centred at 1, no double offered, a game in play): it gives who is on roll and the dice.
        """
        if ":" in text:
            return self._parse_gnubg_id(text)
        parts = text.replace(":", " ").split()
        player, dice = 0, None
        try:
            if not parts:
                raise ValueError("no Position ID")
            for part in parts[1:]:
                if part.upper() in ("X", "O"):
                    player = "XO".index(part.upper())
                elif re.fullmatch(r"[1-6]-?[1-6]", part):
                    dice = (int(part[0]), int(part[-1]))
                else:
                    raise ValueError(f"unexpected {part!r}")
            return self.from_position_id(parts[0], dice=dice, player=player)
        except ValueError as e:
            raise NotationError(
                f"cannot read backgammon position {text!r} ({e}); write a gnubg Position ID, then optionally "
                f"who is on roll (X or O) and the dice, e.g. '{START_POSITION_ID} O 31'"
            ) from None

    def _parse_gnubg_id(self, text: str) -> BackgammonState:
        pid, _, mid = text.strip().partition(":")
        try:
            f = decode_match_id(mid.strip())
            if f.match_length:
                raise ValueError(
                    f"it is of a {f.match_length}-point match: use games.make('backgammon', match={f.match_length})"
                )
            if f.cube_value != 1 or f.double_offered:
                raise ValueError(
                    "it has the cube turned or a double offered: use games.make('backgammon', cube='money')"
                )
            if f.game_state != 1 or f.resignation:
                raise ValueError("it has no game in play")
            dice = f.dice if 0 not in f.dice else None
            return self.from_position_id(pid.strip(), dice=dice, player=f.player_on_roll)
        except ValueError as e:
            raise NotationError(f"cannot read backgammon position {text!r}: {e}") from None

    @staticmethod
    def roll_outcome(d1: int, d2: int, opening: bool = False) -> int:
        """The chance outcome id of a roll; ordinary turns take either order, the opening (d1 = player 0's die) not."""
        for d in (d1, d2):
            if not (isinstance(d, int) and 1 <= d <= 6):
                raise ValueError(f"dice must be ints 1..6, got ({d1!r}, {d2!r})")
        if opening:
            if d1 == d2:
                raise ValueError(f"the opening roll cannot be a double, got ({d1}, {d2})")
            return 6 * (d1 - 1) + (d2 - 1)
        hi, lo = max(d1, d2), min(d1, d2)
        return 6 * (hi - 1) + (lo - 1)

    @staticmethod
    def outcome_dice(outcome: int) -> tuple[int, int]:
        """The two dice of a chance outcome id (the higher first for ordinary rolls)."""
        if not (isinstance(outcome, int) and 0 <= outcome < 36):
            raise ValueError(f"chance outcome ids are 0..35, got {outcome!r}")
        return outcome // 6 + 1, outcome % 6 + 1

    def from_position_id(self, pid: str, dice: tuple[int, int] | None = None, player: int = 0) -> BackgammonState:
        """The position of a gnubg Position ID with `player` on roll; a chance node unless `dice` are given."""
        on_roll, other = decode_position_id(pid)
        return self._position(on_roll, other, dice, player)

    def from_points(
        self, own: dict[int, int], opponent: dict[int, int], dice: tuple[int, int] | None = None, player: int = 0
    ) -> BackgammonState:
        """A position from {point: checkers} per side, each in its own frame (25 = bar); the rest are borne off.

        `own` is the side of `player`, who is on roll; a chance node unless `dice` are given.
        """
        sides = []
        for side in (own, opponent):
            board = [0] * 26
            for point, n in side.items():
                if not (isinstance(point, int) and 1 <= point <= 25 and isinstance(n, int) and n >= 0):
                    raise ValueError(f"points are 1..25 (25 = bar) with counts >= 0, got {point!r}: {n!r}")
                board[point] = n
            if not 0 < sum(board) <= 15:
                raise ValueError(f"a side needs 1..15 checkers on the board or bar, got {sum(board)}")
            board[0] = 15 - sum(board)
            sides.append(tuple(board))
        for t in range(1, 25):
            if sides[0][t] and sides[1][25 - t]:
                raise ValueError(f"both sides have checkers on the mover's point {t}")
        return self._position(sides[0], sides[1], dice, player)

    def _position(self, on_roll: tuple, other: tuple, dice: tuple[int, int] | None, player: int) -> BackgammonState:
        if player not in (0, 1):
            raise ValueError(f"player must be 0 or 1, got {player!r}")
        boards = (on_roll, other) if player == 0 else (other, on_roll)
        if dice is None:
            return BackgammonState(self, boards, CHANCE, player, ())
        if len(dice) != 2 or not all(isinstance(d, int) and 1 <= d <= 6 for d in dice):
            raise ValueError(f"dice must be two ints 1..6, got {dice!r}")
        return BackgammonState.after_roll(self, boards, player, dice[0], dice[1])
