"""The repository's text names no machine: no absolute path of a work machine, and links that resolve.

Two checks over the files git knows (tracked, and new files not ignored):

- no line holds an absolute path under the work, temporary, home or root folders of the machine it was
  written on (relative forms such as ``runs/NAME`` or ``runs/scratch/x.pt`` are what the docs use instead);
- every relative markdown link and image in docs/**/*.md and README.md points to a file or folder that
  exists (web links and in-page anchors are not checked).

Each check has a planted-failure test beside it, so a checker that finds nothing is itself caught.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not contain the patterns it looks for.
_FOLDERS = ("wo" + "rk", "t" + "mp", "ho" + "me", "ro" + "ot")
# An absolute path starts at a slash that no word or path character (letter, digit, "_", ".", "~",
# "$", "}", "-") precedes: "runs/NAME/x" and "../NAME/x" are relative; after a space, a backtick, "=",
# "(" or another slash (a file URL) the slash starts an absolute path.
ABSOLUTE_PATH = re.compile(r"(?<![\w.~$}-])/(?:" + "|".join(_FOLDERS) + r")/")

BINARY_SUFFIXES = {
    ".pt",
    ".pth",
    ".png",
    ".jpg",
    ".jpeg",
    ".gif",
    ".pdf",
    ".sqlite",
    ".db",
    ".npz",
    ".npy",
    ".zip",
    ".gz",
    ".tgz",
    ".bz2",
    ".xz",
    ".whl",
    ".pkl",
    ".pickle",
    ".so",
    ".pyc",
    ".bin",
}


def repository_files(root: Path = ROOT) -> list[Path]:
    """Tracked files and new files git does not ignore, that exist in the working tree."""
    try:
        out = subprocess.run(
            ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
            cwd=root,
            capture_output=True,
            check=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    names = sorted({n for n in out.decode("utf-8", "surrogateescape").split("\0") if n})
    files = []
    for name in names:
        if name.split("/", 1)[0] == ".git":
            continue
        path = root / name
        if path.is_file() and not path.is_symlink():
            files.append(path)
    return files


def text_of(path: Path) -> str | None:
    """The file's text, or None for a binary file (by suffix, or a NUL byte in its first 8 KiB)."""
    if path.suffix.lower() in BINARY_SUFFIXES:
        return None
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    return data.decode("utf-8", "replace")


def absolute_path_hits(paths: list[Path], root: Path = ROOT) -> list[str]:
    """'file:line: text' for every line of a text file that holds an absolute machine path."""
    hits = []
    for path in paths:
        text = text_of(path)
        if text is None:
            continue
        name = path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)
        for number, line in enumerate(text.splitlines(), 1):
            if ABSOLUTE_PATH.search(line):
                hits.append(f"{name}:{number}: {line.strip()[:160]}")
    return hits


def test_no_absolute_machine_paths_in_the_repository():
    hits = absolute_path_hits(repository_files())
    assert not hits, f"{len(hits)} lines name an absolute path of a machine:\n" + "\n".join(hits)


def test_the_path_checker_catches_a_planted_path(tmp_path):
    planted = tmp_path / "notes.md"
    planted.write_text(
        "relative: runs/td18, runs/" + _FOLDERS[1] + "/x.pt, ../" + _FOLDERS[1] + "/y, $HOME/" + _FOLDERS[1] + "/z\n"
        "python " + "/" + _FOLDERS[0] + "/main/.venv/bin/python -m selfplay\n"
        "--db `" + "/" + _FOLDERS[1] + "/x.sqlite`\n"
        "PYTHONPATH=" + "/" + _FOLDERS[2] + "/me/checkout\n"
        "file://" + "/" + _FOLDERS[3] + "/data\n",
        encoding="utf-8",
    )
    (tmp_path / "weights.pt").write_bytes(b"/" + _FOLDERS[0].encode() + b"/in a binary file\n")
    hits = absolute_path_hits(sorted(tmp_path.iterdir()), root=tmp_path)
    assert [h.split(":", 2)[:2] for h in hits] == [["notes.md", str(n)] for n in (2, 3, 4, 5)]


# --- relative links in the markdown docs -----------------------------------------------------

FENCE = re.compile(r"^\s*(```|~~~)")
INLINE_CODE = re.compile(r"(`+)(?:(?!\1).)+?\1")
LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*(<[^>\n]*>|[^)\s]+)(?:\s+(?:\"[^\"]*\"|'[^']*'))?\s*\)")


def markdown_links(text: str) -> list[tuple[int, str]]:
    """(line, target) of every inline link and image outside code blocks and code spans."""
    links = []
    in_fence = False
    for number, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line):
            in_fence = not in_fence
            continue
        if in_fence:
            continue
        for match in LINK.finditer(INLINE_CODE.sub("", line)):
            links.append((number, match.group(1).strip("<>")))
    return links


def broken_links(paths: list[Path], root: Path = ROOT) -> list[str]:
    """'file:line: target' for every relative link whose file does not exist."""
    broken = []
    for path in paths:
        for number, target in markdown_links(path.read_text(encoding="utf-8")):
            if re.match(r"[a-zA-Z][a-zA-Z0-9+.-]*:", target) or target.startswith("#"):
                continue  # http(s), mailto, ...: not checked; an anchor in the same page
            file_part = target.split("#", 1)[0].split("?", 1)[0]
            resolved = (root / file_part.lstrip("/")) if file_part.startswith("/") else path.parent / file_part
            if not resolved.exists():
                name = path.relative_to(root).as_posix() if path.is_relative_to(root) else str(path)
                broken.append(f"{name}:{number}: {target}")
    return broken


def markdown_docs(root: Path = ROOT) -> list[Path]:
    return sorted((root / "docs").rglob("*.md")) + [root / "README.md"]


def test_relative_markdown_links_and_images_resolve():
    broken = broken_links(markdown_docs())
    assert not broken, f"{len(broken)} links point to no file:\n" + "\n".join(broken)


def test_the_link_checker_catches_a_planted_broken_link(tmp_path):
    (tmp_path / "docs" / "img").mkdir(parents=True)
    (tmp_path / "docs" / "img" / "curve.png").write_bytes(b"")
    (tmp_path / "docs" / "results").mkdir()
    page = tmp_path / "docs" / "results" / "topic.md"
    page.write_text(
        "![fine](../img/curve.png) [fine](../img/curve.png#top) [web](https://example.org/x.md)\n"
        "[anchor](#section) `[in code](missing.md)`\n"
        "![broken](img/curve.png)\n"
        "```\n[in a block](missing.md)\n```\n"
        '[broken too](../nowhere.md "a title")\n',
        encoding="utf-8",
    )
    assert broken_links([page], root=tmp_path) == [
        "docs/results/topic.md:3: img/curve.png",
        "docs/results/topic.md:7: ../nowhere.md",
    ]
