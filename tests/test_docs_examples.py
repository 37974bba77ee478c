"""Every shell and Python example of the README and of docs/ runs, as a reader would run it.

The examples are the fenced blocks tagged ``sh`` or ``python``. Each page's examples run in
order in one fresh temporary folder (a later block may use what an earlier one wrote, as
on the page), holding a copy of the checkout's ``examples/`` and ``data/`` and a link ``.venv`` to the test
venv, so that the paths the pages use (``examples/reach.csv``, ``data/bundled/...``,
``.venv/bin/activate``) are there. Shell blocks run in
``bash -e -o pipefail`` with the test venv's ``bin`` first on ``PATH`` (as after
``. .venv/bin/activate``); Python blocks are saved as a script and run with the venv's Python.
A block must exit with status 0.

An HTML comment on the line before a block changes that (docs_test_marks lists them):

* ``<!-- docs-test: fails -->``: the block shows an error: it must exit with status 2 and print
  one ``armrobot: error:`` line;
* ``<!-- docs-test: long -->``: a long example (it still runs; the mark tells the reader);
* ``<!-- docs-test: make -->``: the set-up commands (``make run``, ``make test``), which this run
  is part of: checked with ``make -n`` (each target exists and would run) instead;
* ``<!-- docs-test: skip REASON -->``: not run, for the reason given (servers on other machines).

Fences of other languages (``text`` for output, ``json``, ``c``, ...) are not examples; a fence
without a language is refused, so no example escapes untagged.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
RUN = {"sh": "shell", "python": "python"}
NOT_EXAMPLES = {"text", "json", "c", "xml", "yaml", "toml", "modelica", "csv", "ini"}
MARK = re.compile(r"<!--\s*docs-test:\s*(fails|long|make|skip)\b\s*(.*?)\s*-->")
FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,})(?P<info>[^`\n]*)$")
TIMEOUT = 900  # s for one block, a ceiling against hangs (the long examples take a few minutes on a loaded machine)


@dataclass
class Block:
    page: Path
    line: int           # 1-based line of the opening fence
    language: str
    code: str
    mark: str = ""      # fails, long, make, skip or ""
    reason: str = ""

    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks(page: Path) -> list[Block]:
    """The fenced blocks of `page`, with the docs-test mark of the line before each."""
    lines = page.read_text().splitlines()
    found, k = [], 0
    while k < len(lines):
        m = FENCE.match(lines[k])
        if not m:
            k += 1
            continue
        indent, fence, info = m["indent"], m["fence"], m["info"].strip()
        end = next((j for j in range(k + 1, len(lines))
                    if lines[j].strip().startswith(fence) and not lines[j].strip().strip("`")), None)
        assert end is not None, f"{page}:{k + 1}: a fence that is never closed"
        code = "\n".join(line[len(indent):] if line.startswith(indent) else line.lstrip()
                         for line in lines[k + 1:end]) + "\n"
        before = lines[k - 1] if k else ""
        mark = MARK.search(before)
        found.append(Block(page, k + 1, info.split()[0] if info else "", code,
                           mark[1] if mark else "", mark[2] if mark else ""))
        k = end + 1
    return found


EXAMPLES = {page: [b for b in blocks(page) if b.language in RUN] for page in PAGES}


def test_every_fence_says_what_it_is():
    """An untagged fence could hide an example from this test: every fence names its language."""
    untagged = [b.where() for page in PAGES for b in blocks(page)
                if not (b.language in RUN or b.language in NOT_EXAMPLES or b.language.startswith("{"))]
    assert not untagged, f"fences without a known language (sh, python, text, json, ...): {untagged}"


def test_marks_are_few_and_say_why():
    """Only the set-up commands are not run as written, and every skip gives its reason."""
    marked = [b for bs in EXAMPLES.values() for b in bs if b.mark in ("make", "skip")]
    assert all(b.reason for b in marked if b.mark == "skip"), [b.where() for b in marked if not b.reason]
    assert len([b for b in marked if b.mark == "skip"]) <= 2, [b.where() for b in marked]
    assert all(line.strip().startswith(("make ", "#")) or not line.strip()
               for b in marked if b.mark == "make" for line in b.code.splitlines())


def _folder(tmp_path: Path) -> Path:
    """A reader's working folder: the checkout's examples/ and data/ (copies) and its .venv (a link to
    the venv running the tests) beside whatever the page writes."""
    for name in ("examples", "data"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / ".venv").symlink_to(BIN.parent, target_is_directory=True)
    return tmp_path


def _environment(folder: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(PATH=f"{BIN}{os.pathsep}{env.get('PATH', '')}", VIRTUAL_ENV=str(BIN.parent), MPLBACKEND="Agg",
               PYTHONPATH="", HOME=env.get("HOME", str(folder)))
    env.pop("PYTHONHOME", None)
    return env


def run_block(block: Block, folder: Path, number: int) -> subprocess.CompletedProcess:
    """Run one example in `folder` as a reader would."""
    env = _environment(folder)
    if block.mark == "make":
        targets = [line.split()[1] for line in block.code.splitlines() if line.strip().startswith("make ")]
        return subprocess.run(["make", "-n", *targets], cwd=ROOT, env=env, capture_output=True, text=True,
                              timeout=TIMEOUT)
    if block.language == "python":
        script = folder / f"example_{number}.py"
        script.write_text(block.code)
        command = [str(BIN / "python"), str(script)]
    else:
        command = ["bash", "-e", "-o", "pipefail", "-c", block.code]
    return subprocess.run(command, cwd=folder, env=env, capture_output=True, text=True, timeout=TIMEOUT)


def _check(block: Block, run: subprocess.CompletedProcess) -> None:
    said = f"{block.where()} ({block.language}{', ' + block.mark if block.mark else ''}):\n{block.code}\n" \
           f"--- stdout ---\n{run.stdout[-3000:]}\n--- stderr ---\n{run.stderr[-3000:]}"
    if block.mark == "fails":
        assert run.returncode == 2 and "armrobot: error:" in run.stderr, said
        errors = [line for line in run.stderr.splitlines() if line.startswith("armrobot: error:")]
        assert len(errors) == 1, said
    else:
        assert run.returncode == 0, said


@pytest.mark.parametrize("page", [p for p in PAGES if EXAMPLES[p]], ids=lambda p: str(p.relative_to(ROOT)))
def test_the_examples_of_the_page_run(page, tmp_path):
    folder = _folder(tmp_path)
    timings = []
    for number, block in enumerate(EXAMPLES[page], 1):
        if block.mark == "skip":
            continue
        t0 = time.perf_counter()
        run = run_block(block, folder, number)
        timings.append(f"{block.where()} {time.perf_counter() - t0:.1f} s")
        _check(block, run)
    print("\n".join(timings))
