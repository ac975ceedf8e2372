"""models/MANIFEST.toml lists what is shipped: each file with its hash, size and the agent that plays it."""

from __future__ import annotations

import hashlib
import shutil
import tomllib
from pathlib import Path

import pytest

import games
from selfplay.agents import make_agent

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "models" / "MANIFEST.toml"
FIELDS = {
    "path": str, "game": str, "agent": str, "sha256": str, "bytes": int, "made_by": list, "made_from": str,
    "code": str, "commit": str, "strength": str, "measured_by": list, "measured": str, "results": str,
}  # fmt: skip
UNLISTED_OK = {"README.md", "MANIFEST.toml"}  # what models/ may hold besides the listed networks


def spec_file(spec: str) -> tuple[str, str | None]:
    """(kind, positional argument) of an agent spec `kind[:ARG][,key=value...]`: the file it names, or 'builtin'."""
    kind, _, rest = spec.strip().partition(":")
    args = [item.strip() for item in rest.split(",") if item.strip() and "=" not in item]
    return kind, args[0] if args else None


def builtin_paths() -> dict[str, str]:
    """Agent kinds with a shipped `KIND:builtin` network -> its repo-relative path."""
    from training.td import BUILTIN

    return {"td": BUILTIN.resolve().relative_to(ROOT).as_posix()}


def manifest_problems(root: Path, manifest: dict, builtins: dict[str, str]) -> list[str]:
    """One line for each way `manifest` and the files disagree under `root` (a repository root); [] if none.

    Every table needs FIELDS with their types; its file must exist with its sha256 and bytes; its agent spec
    must name the file (`KIND:PATH`, or `KIND:builtin` where `builtins[KIND]` is PATH); each file is listed
    once; and every file under root/models, in subfolders too, is listed or is README.md / MANIFEST.toml.
    """
    problems: list[str] = []
    listed: dict[str, str] = {}
    for name, entry in manifest.items():
        if not isinstance(entry, dict):
            problems.append(f"{name}: not a table")
            continue
        bad = [f"{key} ({kind.__name__})" for key, kind in FIELDS.items() if not isinstance(entry.get(key), kind)]
        if bad:
            problems.append(f"{name}: missing or mistyped {', '.join(bad)}")
            continue
        path = entry["path"]
        if path in listed:
            problems.append(f"{name}: {path} is listed by {listed[path]} too")
        listed[path] = name
        kind, arg = spec_file(entry["agent"])
        named = builtins.get(kind) if arg == "builtin" else arg
        if named != path:
            problems.append(f"{name}: agent {entry['agent']!r} plays {named}, not {path}")
        file = root / path
        if not file.is_file():
            problems.append(f"{name}: {path} does not exist")
            continue
        data = file.read_bytes()
        if len(data) != entry["bytes"]:
            problems.append(f"{name}: {path} has {len(data)} bytes, the manifest says {entry['bytes']}")
        digest = hashlib.sha256(data).hexdigest()
        if digest != entry["sha256"]:
            problems.append(f"{name}: {path} has sha256 {digest}, the manifest says {entry['sha256']}")
    for file in sorted((root / "models").rglob("*")):
        rel = file.relative_to(root).as_posix()
        free = file.parent == root / "models" and file.name in UNLISTED_OK
        if file.is_file() and not free and rel not in listed:
            problems.append(f"{rel}: in models/ but not in the manifest")
    return problems


def shipped() -> dict:
    return tomllib.loads(MANIFEST.read_text())


def test_the_manifest_matches_the_shipped_files():
    manifest = shipped()
    assert manifest_problems(ROOT, manifest, builtin_paths()) == []
    assert len(manifest) >= 7  # alphazero, dqn and ppo on tic-tac-toe and checkers; td:builtin
    assert {e["game"] for e in manifest.values()} == {"tictactoe", "checkers", "backgammon"}


def test_the_check_reports_a_wrong_hash_a_wrong_size_a_missing_file_and_unlisted_files(tmp_path):
    (tmp_path / "models" / "run").mkdir(parents=True)
    (tmp_path / "data").mkdir()
    good, changed = b"a network", b"another network"
    (tmp_path / "models" / "good.pt").write_bytes(good)
    (tmp_path / "models" / "changed.pt").write_bytes(changed)
    (tmp_path / "models" / "stray.pt").write_bytes(b"research")
    (tmp_path / "models" / "run" / "README.md").write_text("a run record")  # README.md is only free at the top
    (tmp_path / "models" / "README.md").write_text("what is shipped")
    (tmp_path / "data" / "net.pt").write_bytes(good)

    def entry(path, agent, data):
        base = {key: kind() for key, kind in FIELDS.items()}
        return {**base, "path": path, "agent": agent, "sha256": hashlib.sha256(data).hexdigest(), "bytes": len(data)}

    manifest = {
        "good": entry("models/good.pt", "az:models/good.pt,sims=50", good),
        "builtin": entry("data/net.pt", "td:builtin", good),
        "changed": entry("models/changed.pt", "dqn:models/changed.pt", good),
        "gone": entry("models/gone.pt", "ppo:models/gone.pt", good),
        "elsewhere": entry("models/good.pt", "ppo:models/other.pt", good),
        "thin": {"path": "models/thin.pt", "agent": "td:models/thin.pt", "bytes": "12"},
    }
    assert manifest_problems(tmp_path, manifest, {"td": "data/net.pt"}) == [
        f"changed: models/changed.pt has {len(changed)} bytes, the manifest says {len(good)}",
        f"changed: models/changed.pt has sha256 {hashlib.sha256(changed).hexdigest()}, the manifest says {hashlib.sha256(good).hexdigest()}",
        "gone: models/gone.pt does not exist",
        "elsewhere: models/good.pt is listed by good too",
        "elsewhere: agent 'ppo:models/other.pt' plays models/other.pt, not models/good.pt",
        "thin: missing or mistyped game (str), sha256 (str), bytes (int), made_by (list), made_from (str), code (str), commit (str), strength (str), measured_by (list), measured (str), results (str)",
        "models/run/README.md: in models/ but not in the manifest",
        "models/stray.pt: in models/ but not in the manifest",
    ]
    assert manifest_problems(tmp_path, {"builtin": manifest["builtin"]}, {"td": "data/other.pt"})[0] == (
        "builtin: agent 'td:builtin' plays data/other.pt, not data/net.pt"
    )
    # the shipped manifest against a copy of the shipped files: clean, then one byte changed and a research
    # checkpoint put back
    copy, manifest = tmp_path / "repo", shipped()
    for e in manifest.values():
        (copy / e["path"]).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / e["path"], copy / e["path"])
    shutil.copyfile(MANIFEST, copy / "models" / "MANIFEST.toml")
    assert manifest_problems(copy, manifest, builtin_paths()) == []
    name, first = next(iter(manifest.items()))
    data = (copy / first["path"]).read_bytes()
    (copy / first["path"]).write_bytes(data[:-1] + bytes([data[-1] ^ 1]))
    (copy / "models" / "td-hand-325k.pt").write_bytes(b"research")
    problems = manifest_problems(copy, manifest, builtin_paths())
    assert len(problems) == 2 and problems[0].startswith(f"{name}: {first['path']} has sha256 ")
    assert problems[1] == "models/td-hand-325k.pt: in models/ but not in the manifest"


def test_each_entry_names_a_results_page_that_exists():
    for name, entry in shipped().items():
        page = entry["results"].split(",")[0]
        assert (ROOT / page).is_file(), f"{name}: results page {page} does not exist"


@pytest.mark.parametrize("name", sorted(shipped()))
def test_each_shipped_agent_loads_its_file_and_plays_a_legal_move(name, monkeypatch, one_torch_thread):
    entry = shipped()[name]
    monkeypatch.chdir(ROOT)  # the specs name files from the repository root
    game = games.make(entry["game"])
    agent = make_agent(entry["agent"], game, seed=0)
    assert Path(agent.checkpoint_path or spec_file(entry["agent"])[1]).resolve() == (ROOT / entry["path"]).resolve()
    assert agent.identity.endswith("#" + entry["sha256"][:8])  # the arena's identity hashes the manifest's file
    state = game.initial_state()
    while state.is_chance():  # backgammon's opening roll: the first outcome
        state = state.apply(state.chance_outcomes()[0][0])
    assert agent.act(state) in state.legal_actions()
