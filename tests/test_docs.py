"""The guide's code runs as written (docs/guide.rst), in a fresh process."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide.rst"


def code_blocks(text: str) -> list[str]:
    """The bodies of the ``.. code-block:: python`` directives, dedented."""
    blocks = []
    for m in re.finditer(r"^\.\. code-block:: python\n\n((?:(?:    .*)?\n)+)", text, flags=re.M):
        blocks.append(textwrap.dedent(m.group(1)))
    return blocks


def test_the_guide_has_its_three_parts():
    text = GUIDE.read_text()
    for title in ("The learning loop by hand", "Writing a domain", "Reading records with pandas"):
        assert title in text
    assert len(code_blocks(text)) == 4


def test_the_guides_code_runs(tmp_path):
    pytest.importorskip("pandas")
    code = "\n".join(code_blocks(GUIDE.read_text()))
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=str(tmp_path), env=env, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = proc.stdout
    assert "records of K = 4" in out and "select_seconds" in out and "interaction" in out
    assert re.search(r"^6 \w+ ", out, flags=re.M)  # the hand loop's sixth query
