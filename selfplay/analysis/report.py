"""The analysis as text (one line a move, a summary per player) and as JSON."""

from __future__ import annotations

import json

from selfplay.analysis.core import MARKS, Analysis


def unit_text(analysis: Analysis) -> str:
    """'match-winning chance', 'equity (points per game ...)' or 'win-probability points'."""
    if analysis.unit == "match-winning chance":
        return "match-winning chance (0.01 = 1 %)"
    if analysis.unit == "equity":
        per = ", per cube value" if analysis.game.cube is not None else ""
        return f"equity (points per game{per})"
    return "win-probability points"


def format_text(analysis: Analysis) -> str:
    """The report: a header, one line a move, then a summary per player."""
    a = analysis
    limits = ", ".join(f"{name} >= {limit:g}" for name, limit in zip(MARKS, a.thresholds, strict=True))
    lines = [
        f"analysis of {a.source or 'a game'}: {a.game.name}, agent {a.agent}",
        f"loss in {unit_text(a)}; marks: {limits}",
    ]
    letters = a.game.player_names
    width = max([12] + [len(m.move) for m in a.moves] + [len(m.best) for m in a.moves])
    roll = a.game.has_chance
    head = f"{'ply':>4}  {'player':<7}" + (f"{'roll':<5}" if roll else "")
    lines.append(f"{head}{'move':<{width + 2}}{'best':<{width + 2}}{'loss':>7}  mark")
    game_number = a.moves[0].game_number if a.moves else 0
    for m in a.moves:
        if m.game_number != game_number:  # a match: a break between its games, with the result of the one ended
            if game_number in a.game_results:
                lines.append(f"result of game {game_number + 1}: {a.game_results[game_number]}")
            game_number = m.game_number
            lines.append(f"-- game {game_number + 1} --")
        text = f"{m.ply:>4}  {letters[m.player]:<7}" + (f"{m.dice:<5}" if roll else "")
        best = "=" if m.best == m.move else m.best
        loss = f"{m.loss:7.3f}" if not m.forced else f"{'forced':>7}"
        lines.append(f"{text}{m.move:<{width + 2}}{best:<{width + 2}}{loss}  {m.mark}".rstrip())
    if a.result:
        lines.append(f"result: {a.result}")
    lines += [f"note: {n}" for n in a.notes]
    lines.append("")
    for row in a.summary()["players"]:
        errors = ", ".join(f"{row['errors'][name]} {name}" for name in MARKS)
        text = (
            f"{_who(letters[row['player']], row['name'])}: {row['moves']} move{'s' if row['moves'] != 1 else ''} ({row['unforced']} unforced); "
            f"errors: {errors}; loss {row['total_loss']:.3f} total, {row['average_loss']:.4f} per unforced move"
        )
        if "error_rate_mwc" in row:
            text += f"; error rate {row['error_rate_mwc']:.2f} % match-winning chance/move"
        elif roll:
            text += f"; error rate {row['error_rate_mp']:.1f} mp/move"
        if roll:
            if row.get("luck") is not None:
                text += f"; luck {row['luck']:+.3f} ({row['luck_rate_mp']:+.1f} mp/roll)"
        lines.append(text)
    if roll and a.luck_agent:
        lines.append(f"luck valued by {a.luck_agent}")
    return "\n".join(lines) + "\n"


def format_json(analyses: list[Analysis]) -> str:
    """One game: {"moves": [...], "summary": {...}}; several (a PDN file): {"games": [that, ...]}."""
    if len(analyses) == 1:
        data = analyses[0].to_json()
        data["summary"]["source"] = analyses[0].source
    else:
        data = {"games": []}
        for a in analyses:
            one = a.to_json()
            one["summary"]["source"] = a.source
            data["games"].append(one)
    return json.dumps(data, indent=1) + "\n"


def _who(letter: str, name: str) -> str:
    return name if name.startswith(letter) else f"{letter} ({name})"
