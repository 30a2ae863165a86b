"""The harness of the reliability matrix (``benchmarks/reliability_matrix.py``): running one case
in this process, telling a clean refusal from a traceback, and the kinds of case."""

import contextlib
import csv
import hashlib
import io as _io
import json
import os
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402, F401
from inquire_opt._io import csv_text, read_csv
from inquire_opt.cli import main  # noqa: E402
from inquire_opt.errors import InquireError  # noqa: E402

TINY = ["-N", "8", "-M", "4", "--queries", "2", "--runs", "1", "--tests", "2", "--quiet"]
RESUMABLE = ["-N", "8", "-M", "4", "--queries", "3", "--runs", "2", "--tests", "2", "--quiet", "--seed", "11"]
TIMEOUT = 60
ROOT = Path(tempfile.mkdtemp(prefix="reliability-matrix-"))


# --------------------------------------------------------------------------- running one case
class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang(f"more than {TIMEOUT} s")


def cli(argv: list[str]) -> tuple[int | None, str, str]:
    """(exit status, stderr, traceback or "") of ``inquire-opt ARGV`` run in this process."""
    err = _io.StringIO()
    out = _io.StringIO()
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code if isinstance(exc.code, int) else 2
    except Hang:
        raise
    except BaseException:  # noqa: BLE001 - a traceback: not clean
        return None, err.getvalue(), traceback.format_exc(limit=3)
    return code, err.getvalue(), ""


def clean_refusal(code, err: str, tb: str, *fragments: str) -> tuple[bool, str]:
    lines = [line for line in err.splitlines() if line.strip()]
    if tb:
        return False, "traceback: " + tb.strip().splitlines()[-1]
    if code != 2:
        return False, f"exit {code} (expected 2): {err.strip()[-160:]}"
    errors = [line for line in lines if line.startswith("inquire-opt: error:") or line.startswith("inquire-opt ")]
    argparse_error = any(": error: " in line for line in lines) and not errors
    if not argparse_error and len(errors) != 1:
        return False, f"{len(errors)} error lines: {err.strip()[-160:]}"
    missing = [f for f in fragments if f not in err]
    if missing:
        return False, f"message lacks {missing}: {err.strip()[-200:]}"
    return True, (errors or lines)[-1][:160]


def folder_digest(path: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(path.rglob("*")):
        if p.is_file() and p.name != ".lock":
            h.update(str(p.relative_to(path)).encode())
            h.update(p.read_bytes())
    return h.hexdigest()


Case = tuple[str, str, Callable[[Path], tuple[bool, str]]]  # (category, name, check)
#: every case, in the order the case modules add them
CASES: list[Case] = []


def case(category: str, name: str):
    def add(fn):
        CASES.append((category, name, fn))
        return fn

    return add


def refused_cli(
    category: str, name: str, argv: list[str], *fragments: str, tiny: bool = True, during_run: bool = False
) -> None:
    """A command refused with one line; before anything is written, or (``during_run``: a plugin
    that fails while the run goes) with the folder saying how the run ended, so it resumes."""

    def check(tmp: Path) -> tuple[bool, str]:
        out = tmp / "out"
        args = [argv[0], *(TINY if tiny else []), *argv[1:]]
        if "--out" not in args and argv[0] in ("run", "reproduce"):
            args += ["--out", str(out)]
        ok, detail = clean_refusal(*cli(args), *fragments)
        written = out.exists() and any(p.name != ".lock" for p in out.iterdir())
        if ok and written and not during_run:
            return False, f"refused but wrote {sorted(p.name for p in out.iterdir())}"
        if ok and written:
            status = json.loads((out / "config.json").read_text()).get("status", "")
            if not status.startswith("failed: PluginError") and not status.startswith("failed: SolverError"):
                return False, f"the folder's status is {status[:80]!r}, not the plugin's failure"
        return ok, detail

    CASES.append((category, name, check))


def finished_cli(category: str, name: str, argv: list[str], check_out: Callable[[Path], str] | None = None) -> None:
    def check(tmp: Path) -> tuple[bool, str]:
        out = tmp / "out"
        code, err, tb = cli([argv[0], *TINY, *argv[1:], "--out", str(out)])
        if tb or code != 0:
            return False, f"exit {code}: {(tb or err).strip()[-200:]}"
        problem = check_out(out) if check_out else ""
        return not problem, problem or "finished"

    CASES.append((category, name, check))


def refused_api(category: str, name: str, call: Callable[[], object], fragment: str = "") -> None:
    def check(tmp: Path) -> tuple[bool, str]:
        try:
            call()
        except InquireError as exc:
            text = str(exc)
            if "\n" in text:
                return False, f"a message of several lines: {text[:120]!r}"
            if fragment and fragment not in text:
                return False, f"message lacks {fragment!r}: {text[:160]}"
            return True, text[:160]
        except Hang:
            raise
        except BaseException as exc:  # noqa: BLE001
            return False, f"raw {type(exc).__name__}: {str(exc)[:160]}"
        return False, "accepted silently"

    CASES.append((category, name, check))


def _records_finite(out: Path) -> str:
    with open(out / "records.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    bad = [r for r in rows if not np.isfinite(float(r["distance"])) or not 0 <= float(r["distance"]) <= 1]
    return f"{len(bad)} records with impossible distances" if bad else ""


def _rows(path: Path) -> list[dict]:
    return read_csv(path)


def _write(path: Path, rows: list[dict]) -> None:
    path.write_text(csv_text(rows, list(rows[0])))
