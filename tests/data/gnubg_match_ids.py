"""Run inside GNU Backgammon (`gnubg -t -q -r -p THIS`) by tests/test_backgammon_matchid.py.

Reads a JSON list of jobs from $SELFPLAY_JOBS; each job is a list of gnubg commands (e.g.
"set gnubgid PID:MID", or "new match 7", "set score 2 5", "set turn 1", "double"). After each
job it records gnubg's own reading of the position: its combined ID and the fields of
`gnubg.posinfo()` and `gnubg.cubeinfo()`. Writes the list of answers (JSON) to $SELFPLAY_ANSWERS.
"""

import json
import os

import gnubg  # noqa: F401 - provided by the gnubg executable

os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # gnubg's chatter
for command in ("set player 0 human", "set player 1 human", "set automatic game off", "set display off"):
    gnubg.command(command)

with open(os.environ["SELFPLAY_JOBS"]) as f:
    jobs = json.load(f)
answers = []
for job in jobs:
    answer = {}
    try:
        for command in job:
            gnubg.command(command)
        answer["id"] = gnubg.gnubgid()
        pos = gnubg.posinfo()
        answer.update(dice=list(pos["dice"]), turn=pos["turn"], doubled=pos["doubled"])
        answer.update(resigned=pos["resigned"], gamestate=pos["gamestate"])
        cube = gnubg.cubeinfo()  # fails once the match is over (gnubg: "error in SetCubeInfo")
        answer.update(cube=cube["cube"], owner=cube["cubeowner"], move=cube["move"], matchto=cube["matchto"])
        answer.update(score=list(cube["score"]), crawford=cube["crawford"], jacoby=cube["jacoby"])
    except Exception as e:  # noqa: BLE001 - gnubg raises plain exceptions; the test reports them
        answer["error"] = f"{type(e).__name__}: {e}".strip()
    answers.append(answer)
with open(os.environ["SELFPLAY_ANSWERS"], "w") as f:
    json.dump(answers, f)
