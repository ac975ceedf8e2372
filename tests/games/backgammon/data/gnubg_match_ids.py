"""Run inside GNU Backgammon (`gnubg -t -q -r -p THIS`) by tests/games/backgammon/test_matchid.py.

Reads a JSON list of jobs from $SELFPLAY_JOBS; each job is a list of gnubg commands (e.g.
"set gnubgid PID:MID", or "new match 7", "set score 2 5", "set turn 1", "double"). After each
job it records gnubg's own reading of the position: its combined ID and the fields of
`gnubg.posinfo()` and `gnubg.cubeinfo()`. Writes one JSON answer per line to $SELFPLAY_ANSWERS as it
goes (so that a crash names its job).
"""

import json
import os

import gnubg  # noqa: F401 - provided by the gnubg executable

NO_CUBEINFO = "#no cubeinfo"  # a job marked so skips cubeinfo(): gnubg 1.07 crashes on a match cube of 256+
os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # gnubg's chatter
for command in ("set player 0 human", "set player 1 human", "set automatic game off", "set display off"):
    gnubg.command(command)

with open(os.environ["SELFPLAY_JOBS"]) as f:
    jobs = json.load(f)
out = open(os.environ["SELFPLAY_ANSWERS"], "w")  # noqa: SIM115 - written line by line until the end
for job in jobs:
    answer = {}
    try:
        for command in job:
            if command != NO_CUBEINFO:
                gnubg.command(command)
        answer["id"] = gnubg.gnubgid()
        pos = gnubg.posinfo()
        answer.update(dice=list(pos["dice"]), turn=pos["turn"], doubled=pos["doubled"])
        answer.update(resigned=pos["resigned"], gamestate=pos["gamestate"])
        if NO_CUBEINFO in job:
            raise LookupError("cubeinfo not asked")
        cube = gnubg.cubeinfo()  # fails once the match is over (gnubg: "error in SetCubeInfo")
        answer.update(cube=cube["cube"], owner=cube["cubeowner"], move=cube["move"], matchto=cube["matchto"])
        answer.update(score=list(cube["score"]), crawford=cube["crawford"], jacoby=cube["jacoby"])
    except Exception as e:  # noqa: BLE001 - gnubg raises plain exceptions; the test reports them
        answer["error"] = f"{type(e).__name__}: {e}".strip()
    out.write(json.dumps(answer) + "\n")
    out.flush()
out.close()
