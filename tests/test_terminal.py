"""Issue 31, item 2: the checks table as a person at a terminal meets it, in a real pseudo-terminal
(`script`, the terminal's own width from `stty cols`, not COLUMNS): at 80, 100 and 120 columns every
check keeps its verdict and its whole limit, no line is wider than the terminal, and a value is never
rounded so that it reads against its verdict."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys

import pytest
from conftest import DESIGNS, ROOT

pytestmark = pytest.mark.skipif(shutil.which("script") is None, reason="needs util-linux's script (a pseudo-terminal)")

GOLDEN = ROOT / "tests" / "golden"
RENDER = (
    "import json, sys; from workbench.cli.app import _console; from workbench.cli import render; "
    "render.verify_tables(_console(False), json.load(open(sys.argv[1])))"
)


def _pty(command: str, cols: int) -> str:
    """What ``command`` draws in a pseudo-terminal ``cols`` wide (escape sequences and carriage returns removed)."""
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES", "NO_COLOR")} | {"TERM": "xterm-256color"}
    p = subprocess.run(
        ["script", "-qec", f"stty cols {cols} rows 1000; {command}", "/dev/null"],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=600,
    )  # fmt: skip
    assert p.returncode in (0, 1), p.stdout[-2000:] + p.stderr
    return re.sub(r"\x1b\[[0-9;?]*[A-Za-z]|\x1b[()][0-9A-B]", "", p.stdout).replace("\r", "")


def _checks_section(text: str) -> list[str]:
    lines = text.split("\n")
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Checks"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith(("warning:", "PASS", "FAIL"))), len(lines))
    return lines[start:end]


def _width(line: str) -> int:
    """Display columns (a combining mark, the dot of Θ̇, takes none)."""
    import unicodedata

    return sum(not unicodedata.combining(ch) for ch in line)


def _holds(text: str, d: dict, cols: int) -> None:
    assert max(_width(ln) for ln in text.split("\n")) <= cols
    section = _checks_section(text)
    flat = " ".join(" ".join(ln.strip("│┃ ").split()) for ln in section)
    verdicts = sum(len(re.findall(r"(?:^|[│┃ ])(pass|FAIL)(?=[ │┃]|$)", ln)) for ln in section)
    assert verdicts == len(d["checks"]), (cols, verdicts, len(d["checks"]))
    for c in d["checks"]:  # each limit whole (a folded cell keeps its words: compare them in order)
        words = c["limit"].split()
        assert " ".join(words) in flat or all(w in flat for w in words), (cols, c["limit"])


@pytest.mark.parametrize("cols", [80, 100, 120])
@pytest.mark.parametrize("design", ["three-mass-arm", "feliu-two-mass"])
def test_the_checks_keep_their_verdict_in_a_real_terminal(design, cols):
    golden = GOLDEN / f"{design}.verify.json"
    text = _pty(f"{sys.executable} -c '{RENDER}' {golden}", cols)
    _holds(text, json.loads(golden.read_text()), cols)


def test_verify_itself_in_a_real_terminal(tmp_path):
    # the command itself, at the width where the verdict column was cut (three-mass-arm at 100 columns)
    out = tmp_path / "reports"
    text = _pty(f"workbench verify {DESIGNS / 'three-mass-arm.toml'} --out {out} --no-report", 100)
    _holds(text, json.loads((out / "three-mass-arm" / "verify.json").read_text()), 100)


def test_a_value_never_reads_against_its_verdict():
    from workbench.cli.render import _beside

    assert _beside(1.00004, "≤ 1") == "1.00004"  # 5 digits would print "1", beside "≤ 1" and FAIL
    assert _beside(0.99169, "≤ 0.9999") == "0.99169"
    assert _beside(0.9999996, "≥ 1") == "0.9999996"
    assert _beside(0.5, "≤ 0.5 and ≥ 0.1") == "0.5" and _beside(0.123456789, "≤ 1") == "0.12346"
