"""The tutorials of the documentation run as written.

A fenced block preceded by the line ``<!-- test: run -->`` is run (```bash through bash with
``-euo pipefail``, ```python by the interpreter running the tests); one preceded by
``<!-- test: file NAME -->`` is written to NAME. A page's blocks run in order in one empty
temporary folder, with ``semiactive`` on PATH running this checkout's package. Blocks without
a marker (installs, commands that need a real cluster) are shown, not run.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TUTORIALS = ROOT / "docs" / "tutorials"
PAGES = ("paper", "identify", "own-controller", "benchmark", "sweep")
"""The tutorials, in the order of the site's navigation."""

MARKER = re.compile(r"^<!-- test: (run|file [\w.\-]+) -->\n```(\w+)\n(.*?)^```$", re.M | re.S)
ANY_MARKER = re.compile(r"<!-- test:.*?-->")


def blocks(page: str) -> list[tuple[str, str, str]]:
    """The marked blocks of a tutorial page: (action, language, code), in order."""
    return [(m.group(1), m.group(2), m.group(3)) for m in MARKER.finditer(page)]


def test_every_marker_is_followed_by_a_block_and_every_page_runs_something():
    """A marker with a typo, or one not directly above its fence, would silently run nothing."""
    for name in PAGES:
        text = (TUTORIALS / f"{name}.md").read_text()
        found = blocks(text)
        assert len(ANY_MARKER.findall(text)) == len(found), name
        assert any(action == "run" for action, _, _ in found), name
        for action, lang, _ in found:
            assert lang in ("bash", "python") or action.startswith("file"), (name, lang)


def test_every_command_in_a_tutorial_is_a_command_of_the_cli():
    """The commands a tutorial runs exist, with the options it gives them (a renamed option
    would only fail in the slow runs)."""
    from semiactive.cli.main import cli

    for name in PAGES:
        for action, lang, code in blocks((TUTORIALS / f"{name}.md").read_text()):
            if action != "run" or lang != "bash":
                continue
            for line in code.replace("\\\n", " ").splitlines():
                words = shlex.split(line, comments=True)
                if not words or words[0] != "semiactive":
                    continue
                command = cli.commands.get(words[1])
                assert command is not None, (name, line)
                known = {opt for p in command.params for opt in (*p.opts, *p.secondary_opts)}
                for word in words[2:]:
                    if word.startswith("--"):
                        assert word.split("=")[0] in known, (name, word)


def _env(tmp_path: Path) -> dict[str, str]:
    """The environment of a tutorial: ``semiactive`` is the installed console script beside this
    Python (the package the rest of the suite imports, with its compiled cache), and the
    tutorial's own files are importable."""
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env["PATH"]])
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    return env


def run_page(name: str, tmp_path: Path) -> int:
    """Run the page's marked blocks in order in ``tmp_path``; the number of blocks run."""
    env = _env(tmp_path)
    ran = 0
    for i, (action, lang, code) in enumerate(blocks((TUTORIALS / f"{name}.md").read_text())):
        if action.startswith("file "):
            (tmp_path / action.removeprefix("file ")).write_text(code)
            continue
        cmd = (["bash", "-euo", "pipefail", "-c", code] if lang == "bash"
               else [sys.executable, "-c", code])  # fmt: skip
        proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                              timeout=280)  # fmt: skip
        assert proc.returncode == 0, (
            f"{name}.md, block {i + 1} ({lang}) exited {proc.returncode}:\n{code}\n"
            f"--- stdout\n{proc.stdout[-3000:]}\n--- stderr\n{proc.stderr[-3000:]}"
        )
        ran += 1
    return ran


@pytest.mark.slow
@pytest.mark.timeout(900)
@pytest.mark.parametrize("name", PAGES)
def test_tutorial_runs_as_written(name, tmp_path):
    if name == "benchmark":
        pytest.importorskip("casadi")
    if name == "sweep":
        pytest.importorskip("distributed")
        pytest.importorskip("pyarrow")
    assert run_page(name, tmp_path) > 0, f"{name}.md has no block to run"
