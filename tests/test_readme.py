"""The "own domain" tutorial (docs/tutorials/own-domain.rst, once the README's "Extending
inquire-opt") runs as it stands: its module, its command line and its 2-worker campaign
(whose records must equal a serial campaign's)."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


TUTORIAL = ROOT / "docs" / "tutorials" / "own-domain.rst"


def _blocks(language: str) -> list[str]:
    """The tutorial's code blocks of ``language`` (``console`` blocks as their ``$`` commands)."""
    from tests.test_docs_commands import rst_blocks

    blocks = [b for b in rst_blocks(TUTORIAL) if b.language == language]
    return [" ".join(b.commands()) if language == "console" else b.text for b in blocks]


def _env(folder: Path) -> dict:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [str(folder), os.environ.get("PYTHONPATH")])),
        "OPENBLAS_NUM_THREADS": "1",
    }


def test_the_own_domain_tutorial_runs_from_the_cli_and_a_two_worker_campaign(tmp_path):
    module = next(b for b in _blocks("python") if b.startswith("# mylab.py"))
    (tmp_path / "mylab.py").write_text(module)
    command = next(b for b in _blocks("console") if "--plugin mylab" in b)
    argv = shlex.split(command)
    assert argv[:2] == ["PYTHONPATH=.", "inquire-opt"]  # the tutorial runs from the folder holding mylab.py
    argv = [a for a in argv[2:] if not a.startswith("runs/")]
    assert argv[-1] == "--out"  # the tutorial's --out runs/mylab is replaced by the test's folder
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", *argv[:-1], "--quiet", "--out", str(out)],
        capture_output=True,
        text=True,
        env=_env(tmp_path),
        cwd=str(tmp_path),
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    records = (out / "records.csv").read_text().splitlines()
    # records.csv leads with the condition column (intended: run folders carry it too)
    assert any(",best-of-three," in r for r in records if r.split(",")[1] == "best-of-three-only")
    checked = subprocess.run(
        [
            sys.executable,
            "-c",
            "import mylab\nfrom inquire_opt.testing import check_domain, "
            "check_interaction\ncheck_domain(mylab.Reach())\ncheck_interaction(mylab.BestOfThree())",
        ],
        capture_output=True,
        text=True,
        env=_env(tmp_path),
        cwd=str(tmp_path),
        timeout=300,
    )
    assert checked.returncode == 0, checked.stderr[-3000:]  # the checkers the tutorial recommends pass on it
    config = json.loads((out / "config.json").read_text())
    assert config["interactions"] == ["demonstration", "preference", "correction", "binary", "best-of-three"]

    campaign = next(b for b in _blocks("python") if "run_campaign" in b)
    script = campaign + textwrap.dedent("""
        serial = io.run_campaign(config, "runs/serial", backend="serial")
        print(json.dumps({"same": serial.records == result.records, "n": len(result.records),
                          "types": sorted({r["interaction"] for r in result.records})}))
    """)
    proc = subprocess.run(
        [sys.executable, "-c", "import json\n" + script],
        capture_output=True,
        text=True,
        env=_env(tmp_path),
        cwd=str(tmp_path),
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["same"] and result["n"] == 2 * 2 * 2 * 7
    assert "best-of-three" in result["types"]
    # the example's finish=io.report_campaign wrote the campaign's report
    folder = tmp_path / "runs" / "mylab-campaign"
    assert (folder / "auc.md").is_file() and (folder / "times.csv").is_file()
    assert (folder / "figures" / "distance.png").is_file() and (folder / "figures" / "distance.svg").is_file()
