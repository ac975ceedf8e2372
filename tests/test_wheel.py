"""The built wheel installs into a fresh venv and runs `selfplay games` (package data included)."""

import os
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_installs_and_runs_in_a_fresh_venv(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(dist), str(ROOT)],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (wheel,) = dist.glob("selfplay-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([py, "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True, timeout=300)
    # Dependencies come from the test's own environment, appended after the fresh venv's
    # site-packages, so the project itself can only be imported from the wheel.
    site = Path(subprocess.check_output([py, "-c", "import site; print(site.getsitepackages()[0])"], text=True).strip())
    (site / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(
        [env_dir / "bin" / "selfplay", "games"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "tictactoe" in out.stdout
    where = subprocess.check_output(
        [
            py,
            "-c",
            "import games, importlib.resources as r; print(games.__file__); print(len([*r.files('games.checkers').joinpath('data').iterdir(), *r.files('games.backgammon').joinpath('data').iterdir()])); print(r.files('selfplay.baselines').joinpath('data/pubeval_weights.tsv').is_file()); print(r.files('selfplay.web').joinpath('static/index.html').is_file())",
        ],
        cwd=tmp_path,
        env=env,
        text=True,
    ).split()
    assert where[0].startswith(str(site)), where  # imported from the wheel, not the checkout
    assert int(where[1]) >= 2 and where[2] == "True"  # the data files shipped (checkers ballots, MET, pubeval weights)
    assert where[3] == "True"  # the page of `selfplay serve` (selfplay/web/static) shipped
