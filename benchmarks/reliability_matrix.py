"""An adversarial matrix of bad inputs, misbehaving plugins, interrupts, tampered folders and
numerics (issue 29's categories, on cases of its own, none of the issue's), each at tiny settings
in its own temporary folder.

A case is a command (``inquire-opt`` run in this process through ``inquire_opt.cli.main``) or an
API call, with the outcome it should have:

- ``refuse``: a :class:`~inquire_opt.errors.InquireError` (API) or exit status 2 with one
  ``inquire-opt: error:`` line and no traceback (CLI); for a folder, the folder left as it was;
- ``finish``: it ends normally, and where the case says so the result is checked (records of an
  interrupted-and-resumed run equal to an uninterrupted run's, byte for byte).

Anything else is not clean: an exception of another class, a traceback, a refusal of what should
run, a bad input that is accepted, a folder changed by a refused command, or a case that takes
more than 60 s (a hang).  Prints per category the cases tried and clean, then every unclean case.

    OPENBLAS_NUM_THREADS=1 python benchmarks/reliability_matrix.py [--out results/reliability/matrix.txt]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import hashlib
import io as _io
import json
import os
import shutil
import signal
import sys
import tempfile
import textwrap
import time
import traceback
from pathlib import Path
from typing import Callable

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402
from inquire_opt import testing  # noqa: E402
import inquire_opt.cli.commands as commands  # noqa: E402
from inquire_opt.cli import main  # noqa: E402
from inquire_opt.errors import InquireError  # noqa: E402

TINY = ["-N", "8", "-M", "4", "--queries", "2", "--runs", "1", "--tests", "2", "--quiet"]
RESUMABLE = ["-N", "8", "-M", "4", "--queries", "3", "--runs", "2", "--tests", "2", "--quiet", "--seed", "11"]
TIMEOUT = 60
ROOT = Path(tempfile.mkdtemp(prefix="reliability-matrix-"))

PLUGIN = "matrix_plugs"
PLUGIN_SOURCE = '''
import numpy as np
from inquire_opt.domains.parameter_estimation import ParameterEstimation
from inquire_opt.domains.pizza import PizzaArrangement
from inquire_opt.core.types import Trajectory, TrajectorySet
from inquire_opt.teachers.oracle import OracleTeacher
from inquire_opt.solvers.gradient_ascent import GradientAscent
import dataclasses

class LongWeights(ParameterEstimation):
    def random_weights(self, rng):
        return 3.0 * super().random_weights(rng)
class ShortWeights(ParameterEstimation):
    def random_weights(self, rng):
        return super().random_weights(rng)[:-2]
class LeastNone(ParameterEstimation):
    def least_optimal_trajectory(self, state, w, rng=None):
        return None
class DistanceList(ParameterEstimation):
    def distance(self, trajectories, reference):
        return list(super().distance(trajectories, reference))
class InfDistance(ParameterEstimation):
    def distance(self, trajectories, reference):
        d = super().distance(trajectories, reference); d[-1] = np.inf; return d
class ZeroDim(ParameterEstimation):
    def __init__(self):
        self.dim = 0
class StateCrash(PizzaArrangement):
    def random_state(self, rng):
        raise IndexError("list index out of range")
class WrongDimOptimal(PizzaArrangement):
    def optimal_trajectory(self, state, w, rng=None):
        return Trajectory(np.ones(7))
class SlowlyWrong(ParameterEstimation):
    """right for 5 sample sets, then one row short"""
    def __init__(self, dim: int = 8):
        super().__init__(dim); self.calls = 0
    def sample_trajectories(self, state, n, rng):
        self.calls += 1
        return super().sample_trajectories(state, n - (self.calls > 5), rng)

class FloatChoice(OracleTeacher):
    def answer(self, query, rng):
        a = super().answer(query, rng)
        return float(a) if query.interaction == "preference" else a
class BoolChoice(OracleTeacher):
    def answer(self, query, rng):
        return True if query.interaction == "preference" else super().answer(query, rng)
class TrajectoryForBinary(OracleTeacher):
    def answer(self, query, rng):
        return query.trajectories[0] if query.interaction == "binary" else super().answer(query, rng)
class NoneAnswer(OracleTeacher):
    def answer(self, query, rng):
        return None
class NanTrajectory(OracleTeacher):
    def answer(self, query, rng):
        a = super().answer(query, rng)
        if query.interaction == "correction":
            phi = a.phi.copy(); phi[0] = np.nan
            t = object.__new__(Trajectory)
            object.__setattr__(t, "phi", phi)
            for name in ("controls", "states", "start"):
                object.__setattr__(t, name, None)
            return t
        return a
class StateMutator(OracleTeacher):
    def answer(self, query, rng):
        a = super().answer(query, rng)
        object.__setattr__(query, "state", "moved")
        return a

class _Bad(GradientAscent):
    mode = ""
    def fit(self, feedback, starts, *, tol=None):
        r = super().fit(feedback, starts, tol=tol)
        if self.mode == "inf_w":
            w = r.w.copy(); w[0, 0] = np.inf
            return dataclasses.replace(r, w=w)
        if self.mode == "statuses":
            return dataclasses.replace(r, start_statuses=tuple("optimal" for _ in range(len(starts))))
        if self.mode == "transposed":
            return dataclasses.replace(r, w=r.w.T.copy())
        if self.mode == "ll_short":
            return dataclasses.replace(r, log_likelihood=r.log_likelihood[:1])
        if self.mode == "tuple":
            return (r.w, r.status)
        if self.mode == "oserror":
            raise OSError("license server unreachable")
        return r
class InfW(_Bad):
    name = "inf-w"; mode = "inf_w"
class StartStatuses(_Bad):
    name = "start-statuses"; mode = "statuses"
class Transposed(_Bad):
    name = "transposed"; mode = "transposed"
class ShortLikelihood(_Bad):
    name = "short-ll"; mode = "ll_short"
class TupleResult(_Bad):
    name = "tuple"; mode = "tuple"
class OSErrorSolver(_Bad):
    name = "oserror"; mode = "oserror"
'''
MODULES = {
    "matrix_missing_dep": "import definitely_not_installed_dep\n",
    "matrix_value_error": "raise ValueError('bad config at import')\n",
    "matrix_exit0": "import sys\nsys.exit(0)\n",
    "matrix_indent": "def f():\nreturn 1\n",
    "matrix_not_domain": "class Thing:\n    pass\n",
}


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
CASES: list[Case] = []


def case(category: str, name: str):
    def add(fn):
        CASES.append((category, name, fn))
        return fn
    return add


def refused_cli(category: str, name: str, argv: list[str], *fragments: str, tiny: bool = True,
                during_run: bool = False) -> None:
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


# --------------------------------------------------------------------------- cli options (new cases)
C = "cli options"
refused_cli(C, "lds n_segments=0", ["run", "--domain", "lds", "--domain-option", "n_segments=0"], "n_segments")
refused_cli(C, "parameter-estimation dim=1", ["run", "--domain-option", "dim=1"], "dim")
refused_cli(C, "dim=abc", ["run", "--domain-option", "dim=abc"], "dim")
refused_cli(C, "dim=100000", ["run", "--domain-option", "dim=100000"], "dim")
refused_cli(C, "radius=true (a bool for a number)", ["run", "--domain", "pizza", "--domain-option", "radius=true"], "radius")
refused_cli(C, "on_failure=maybe", ["run", "--domain", "pizza", "--domain-option", "on_failure=maybe"], "on_failure")
refused_cli(C, "min_toppings > max_toppings", ["run", "--domain", "pizza", "--domain-option", "min_toppings=5",
                                                "--domain-option", "max_toppings=3"], "min_toppings")
refused_cli(C, "lander n_segments=1000", ["run", "--domain", "lander", "--domain-option", "n_segments=1000"], "n_segments")
refused_cli(C, "lander simulator=box3d", ["run", "--domain", "lander", "--domain-option", "simulator=box3d"], "simulator")
refused_cli(C, "lds n_segments*hold too long", ["run", "--domain", "lds", "--domain-option", "n_segments=500",
                                                 "--domain-option", "hold=500"], "n_segments * hold")
refused_cli(C, "belief tune=-1", ["run", "--belief", "metropolis", "--belief-option", "tune=-1"], "tune")
refused_cli(C, "belief draws=[1]", ["run", "--belief", "metropolis", "--belief-option", "draws=[1]"], "draws")
refused_cli(C, "solver tol=0", ["run", "--solver-option", "tol=0"], "tol")
refused_cli(C, "solver nope=1", ["run", "--solver-option", "nope=1"], "nope")
refused_cli(C, "solver step=fast", ["run", "--solver-option", "step=fast"], "step")
refused_cli(C, "teacher alpha=2", ["run", "--teacher-option", "alpha=2"], "alpha")
refused_cli(C, "teacher n_trajectories=abc", ["run", "--teacher-option", "n_trajectories=abc"], "n_trajectories")
refused_cli(C, "teacher option without '='", ["run", "--teacher-option", "alpha"], "KEY=VALUE")
refused_cli(C, "teacher option '=3'", ["run", "--teacher-option", "=3"], "KEY=VALUE")
refused_cli(C, "--queries 0", ["run", "--queries", "0"], "K")
refused_cli(C, "-N 1", ["run", "-N", "1"], "N")
refused_cli(C, "--runs -3", ["run", "--runs", "-3"], "runs")
refused_cli(C, "--seed -1", ["run", "--seed", "-1"], "seed")
refused_cli(C, "--costs binary=1", ["run", "--costs", "binary=1"], "binary")
refused_cli(C, "--costs binary=abc", ["run", "--costs", "binary=abc"], "binary")
refused_cli(C, "--costs nope=3", ["run", "--costs", "nope=3"], "nope")
refused_cli(C, "--costs ','", ["run", "--costs", ","], "costs")
refused_cli(C, "--interactions nope", ["run", "--interactions", "nope"], "nope")
refused_cli(C, "--agent nope", ["run", "--agent", "nope"], "nope")
refused_cli(C, "--stop bogus=1", ["run", "--stop", "bogus=1"], "bogus")
refused_cli(C, "--batch 0", ["run", "--batch", "0"], "batch")
refused_cli(C, "--domain-option @missing", ["run", "--domain-option", "@/nonexistent/options.json"], "cannot read")
refused_cli(C, "--domain-option @directory", ["run", "--domain-option", "@/tmp"], "directory")
refused_cli(C, "--domain-option @list.json", ["run", "--domain-option", "@" + str(ROOT / "list.json")], "JSON object")
refused_cli(C, "--teacher-option @binary", ["run", "--teacher-option", "@" + str(ROOT / "binary.bin")], "UTF-8")
refused_cli(C, "--teacher noisy:model=bogus", ["run", "--teacher", "noisy:model=bogus"], "model")
refused_cli(C, "--teacher noisy:binary.nope=1", ["run", "--teacher", "noisy:binary.nope=1"], "nope")
refused_cli(C, "--teacher noisy:beta=-1", ["run", "--teacher", "noisy:beta=-1"], "beta")
refused_cli(C, "--teacher noisy:skip=2", ["run", "--teacher", "noisy:skip=2"], "skip")
refused_cli(C, "report --agents ','", ["report", str(ROOT / "made"), "--agents", ","], "--agents is empty", tiny=False)
refused_cli(C, "report --out ''", ["report", str(ROOT / "made"), "--out", ""], "--out is empty", tiny=False)
refused_cli(C, "reproduce --conditions nope", ["reproduce", "--fast", "--conditions", "nope_static"], "nope", tiny=False)
refused_cli(C, "reproduce --runs 0", ["reproduce", "--fast", "--runs", "0"], "runs", tiny=False)
refused_cli(C, "reproduce --resume ''", ["reproduce", "--resume", ""], "--resume is empty", tiny=False)
refused_cli(C, "run --resume a missing folder", ["run", "--resume", str(ROOT / "nowhere")], "nowhere", tiny=False)
finished_cli(C, "a good pizza option set", ["run", "--domain", "pizza", "--domain-option", "radius=12",
                                            "--domain-option", "max_toppings=4", "--agent", "inquire"], _records_finite)
finished_cli(C, "an integer for a float option (radius=12)", ["run", "--domain", "pizza", "--domain-option", "spacing=3",
                                                              "--agent", "preferences-only"])

# --------------------------------------------------------------------------- the Python API (new cases)
A = "python api"
E = io.ExperimentConfig
small = {"n_trajectories": 8, "n_weights": 4, "n_queries": 1, "runs": 1, "n_test_states": 1}
refused_api(A, "n_trajectories=2.5", lambda: E(**{**small, "n_trajectories": 2.5}).resolve(), "N")
refused_api(A, "seed='3'", lambda: E(**small, seed="3").resolve(), "seed")
refused_api(A, "beta='20'", lambda: E(**small, beta="20").resolve(), "beta")
refused_api(A, "beta=-1", lambda: E(**small, beta=-1.0).resolve(), "beta")
refused_api(A, "agents='inquire' (a string)", lambda: E(**small, agents="inquire").resolve(), "agents")
refused_api(A, "interactions='preference'", lambda: E(**small, interactions="preference").resolve(), "interactions")
refused_api(A, "estimate=None", lambda: E(**small, estimate=None).resolve(), "estimate")
refused_api(A, "performance='best'", lambda: E(**small, performance="best").resolve(), "performance")
refused_api(A, "asking=['value=1']", lambda: E(**small, asking=["value=1"]).resolve(), "asking")
refused_api(A, "plugins='mod'", lambda: E(**small, plugins="os.path").resolve(), "plugins")
refused_api(A, "make_domain pizza radius=None", lambda: io.make_domain("pizza", radius=None), "radius")
refused_api(A, "make_domain lds n_starts=2.0", lambda: io.make_domain("lds", n_starts=2.0), "n_starts")
refused_api(A, "make_teacher noisy beta='x'", lambda: io.make_teacher("noisy", io.make_domain("parameter-estimation"),
                                                                       np.eye(8)[0], beta="x"), "beta")
refused_api(A, "make_teacher oracle alpha=None", lambda: io.make_teacher("oracle", io.make_domain("parameter-estimation"),
                                                                          np.eye(8)[0], alpha=None), "alpha")
refused_api(A, "make_teacher w_star wrong shape", lambda: io.make_teacher("oracle", io.make_domain("parameter-estimation"),
                                                                           np.ones(3)), "shape")
refused_api(A, "make_solver step='x'", lambda: io.make_solver("gradient-ascent", step="x"), "step")
refused_api(A, "information_gain beta=-1", lambda: io.information_gain("preference", np.eye(4), np.eye(4), -1.0), "beta")
refused_api(A, "run_experiment(config=None)", lambda: io.run_experiment(None), "ExperimentConfig")
refused_api(A, "run_experiment(on_query='print')", lambda: io.run_experiment(E(**small), on_query="print"), "on_query")
refused_api(A, "CampaignConfig of strings", lambda: io.CampaignConfig(conditions=("pizza",),
                                                                       agents=("inquire",)).experiments(), "")
refused_api(A, "CampaignConfig.from_json([])", lambda: io.CampaignConfig.from_json([]), "campaign")
refused_api(A, "run_campaign workers=0", lambda: io.run_campaign(io.CampaignConfig(
    conditions=(io.Condition("parameter-estimation"),), agents=("inquire",), base=small), ROOT / "rc", workers=0), "workers")
refused_api(A, "run_campaign out=''", lambda: io.run_campaign(io.CampaignConfig(
    conditions=(io.Condition("parameter-estimation"),), agents=("inquire",), base=small), ""), "out")


def _agent():
    agent = io.make_agent("inquire", io.make_domain("parameter-estimation"), n_trajectories=8, n_weights=4)
    agent.reset(np.random.default_rng(0))
    return agent


refused_api(A, "agent.select rng=np.random (the module)", lambda: _agent().select(None, np.random), "Generator")
refused_api(A, "agent.learn a string answer", lambda: (lambda a: a.learn(a.select(None, np.random.default_rng(1)).query,
                                                                           "left", np.random.default_rng(2)))(_agent()), "")
refused_api(A, "agent.select samples=list", lambda: _agent().select(None, np.random.default_rng(0), samples=[1, 2]),
            "TrajectorySet")
refused_api(A, "make_agent costs={'binary': 0.5}", lambda: io.make_agent("inquire-weighted", io.make_domain("pizza"),
                                                                          costs={"binary": 0.5}), "binary")

# --------------------------------------------------------------------------- misbehaving plugins (new cases)
P = "plugins"


def plugin_cli(name: str, option: str, ref: str, agent: str, *fragments: str, extra: tuple = ()) -> None:
    refused_cli(P, name, ["run", "--plugin", PLUGIN, option, f"{PLUGIN}:{ref}", "--agent", agent, *extra],
                *fragments, during_run=True)


plugin_cli("random_weights not unit", "--domain", "LongWeights", "inquire", "random_weights", "unit vector")
plugin_cli("random_weights of the wrong shape", "--domain", "ShortWeights", "inquire", "random_weights")
plugin_cli("least_optimal_trajectory None", "--domain", "LeastNone", "inquire", "least_optimal_trajectory", "None",
           extra=("--performance", "optimise"))
plugin_cli("distance returns a list", "--domain", "DistanceList", "corrections-only", "distance", "list")
plugin_cli("distance inf", "--domain", "InfDistance", "corrections-only", "distance")
plugin_cli("dim = 0", "--domain", "ZeroDim", "inquire", "ZeroDim")
plugin_cli("random_state raises", "--domain", "StateCrash", "inquire", "random_state", "IndexError")
plugin_cli("optimal trajectory of 7 features", "--domain", "WrongDimOptimal", "demo-only", "optimal_trajectory", "(7,)",
           extra=("--performance", "optimise"))
plugin_cli("wrong only from the 6th sample set", "--domain", "SlowlyWrong", "inquire", "returned 7 trajectories",
           extra=("--runs", "3"))
plugin_cli("a float for a choice", "--teacher", "FloatChoice", "preferences-only", "answer()", "index")
plugin_cli("a bool for a choice", "--teacher", "BoolChoice", "preferences-only", "answer()")
plugin_cli("a trajectory for a binary answer", "--teacher", "TrajectoryForBinary", "binary-only", "answer()", "bool")
plugin_cli("None for every answer", "--teacher", "NoneAnswer", "inquire", "answer()")
plugin_cli("a correction with NaN features", "--teacher", "NanTrajectory", "corrections-only", "answer()", "finite")
plugin_cli("a teacher that moves the query's state", "--teacher", "StateMutator", "preferences-only", "changed the query")
plugin_cli("a solver's inf in w", "--solver", "InfW", "preferences-only", "inf-w", "non-finite")
plugin_cli("a solver's start statuses as strings", "--solver", "StartStatuses", "preferences-only", "start statuses")
plugin_cli("a solver's transposed w", "--solver", "Transposed", "preferences-only", "shape")
plugin_cli("a solver's short log_likelihood", "--solver", "ShortLikelihood", "preferences-only", "log_likelihood")
plugin_cli("a solver returning a tuple", "--solver", "TupleResult", "preferences-only", "tuple")
plugin_cli("a solver raising OSError", "--solver", "OSErrorSolver", "preferences-only", "OSError")
for module, fragment in (("matrix_missing_dep", "definitely_not_installed_dep"), ("matrix_value_error", "ValueError"),
                         ("matrix_exit0", "sys.exit(0)"), ("matrix_indent", "syntax error")):
    refused_cli(P, f"module {module} as --plugin", ["run", "--plugin", module], module, fragment)
refused_cli(P, "a reference to a class that is not a Domain", ["run", "--domain", "matrix_not_domain:Thing"],
            "not a Domain subclass")
refused_cli(P, "a reference to a missing attribute", ["run", "--domain", f"{PLUGIN}:Nope"], "no attribute")


@case(P, "check_domain catches weights that are not unit")
def _checker_weights(tmp):
    try:
        testing.check_domain(f"{PLUGIN}:LongWeights", n=6)
    except testing.ContractError as exc:
        return "random_weights" in str(exc), str(exc)[:160]
    return False, "check_domain passed a domain whose weights are not unit"


@case(P, "check_teacher catches a teacher that moves the state")
def _checker_mutation(tmp):
    try:
        testing.check_teacher(f"{PLUGIN}:StateMutator", "parameter-estimation", n=6)
    except testing.ContractError as exc:
        return "unchanged" in str(exc), str(exc)[:160]
    return False, "check_teacher passed"


@case(P, "check_solver catches a solver returning a tuple")
def _checker_tuple(tmp):
    try:
        testing.check_solver(f"{PLUGIN}:TupleResult")
    except testing.ContractError as exc:
        return "SolverResult" in str(exc), str(exc)[:160]
    return False, "check_solver passed"


# --------------------------------------------------------------------------- interrupts and resume (new cases)
R = "interrupts and resume"


def interrupted_then_resumed(name: str, extra: list[str], after: int, exception: type = KeyboardInterrupt) -> None:
    def check(tmp: Path) -> tuple[bool, str]:
        argv = ["run", *RESUMABLE, *extra]
        real, count = commands.run_unit, [0]

        def flaky(*args, **kwargs):
            count[0] += 1
            if count[0] > after:
                raise exception("stopped by the matrix")
            return real(*args, **kwargs)

        commands.run_unit = flaky
        try:
            code, err, tb = cli([*argv, "--out", str(tmp / "r")])
        finally:
            commands.run_unit = real
        want = 130 if exception is KeyboardInterrupt else 1
        if tb and exception is KeyboardInterrupt:
            return False, "traceback on the interrupt: " + tb.strip().splitlines()[-1]
        if exception is KeyboardInterrupt and code != want:
            return False, f"exit {code} after the interrupt (expected 130)"
        code, err, tb = cli(["run", "--resume", str(tmp / "r"), "--quiet"])
        if code != 0:
            return False, f"resume: exit {code}: {(tb or err).strip()[-160:]}"
        code, err, tb = cli([*argv, "--out", str(tmp / "whole")])
        if code != 0:
            return False, f"uninterrupted run: exit {code}"
        same = (tmp / "r" / "records.csv").read_bytes() == (tmp / "whole" / "records.csv").read_bytes()
        return same, "records identical byte for byte" if same else "records differ from the uninterrupted run's"
    CASES.append((R, name, check))


interrupted_then_resumed("after 1 unit, inquire + binary", ["--agent", "inquire", "--agent", "binary-only"], 1)
interrupted_then_resumed("after 3 units, pizza static", ["--domain", "pizza", "--static-state", "--agent", "inquire",
                                                          "--agent", "corrections-only"], 3)
interrupted_then_resumed("after 2 units, a noisy teacher", ["--agent", "inquire", "--agent", "preferences-only",
                                                             "--teacher", "noisy:beta=3"], 2)
interrupted_then_resumed("after 1 unit, batches of 2", ["--agent", "inquire", "--batch", "2", "--queries", "4"], 1)
interrupted_then_resumed("after 1 unit, a kl stopping rule", ["--agent", "inquire", "--stop", "kl=0.5,patience=1"], 1)
interrupted_then_resumed("after 0 units", ["--agent", "inquire"], 0)
interrupted_then_resumed("a crash (RuntimeError) after 2 units", ["--agent", "inquire", "--agent", "binary-only"], 2,
                         RuntimeError)


@case(R, "a campaign interrupted after 2 units resumes to identical tables")
def _campaign_resume(tmp):
    cfg = io.CampaignConfig(conditions=(io.Condition("parameter-estimation"), io.Condition("pizza", True)),
                            agents=("inquire", "preferences-only"), base={**small, "n_queries": 2, "runs": 2})
    import inquire_opt.running.campaign as campaign

    real, count = campaign.run_unit, [0]

    def flaky(*args, **kwargs):
        count[0] += 1
        if count[0] > 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    campaign.run_unit = flaky
    try:
        io.run_campaign(cfg, tmp / "c", backend="serial")
        return False, "the interrupt was swallowed"
    except KeyboardInterrupt:
        pass
    finally:
        campaign.run_unit = real
    io.run_campaign(cfg, tmp / "c", resume=True, backend="serial")
    io.run_campaign(cfg, tmp / "whole", backend="serial")

    def records(folder):
        return {p.relative_to(folder).as_posix(): json.loads(p.read_text())["records"]
                for p in sorted((folder / "units").rglob("*.json"))}

    a, b = records(tmp / "c"), records(tmp / "whole")
    same = a == b and len(a) == 8
    return same, f"{len(a)} units' records identical" if same else "records differ"


# --------------------------------------------------------------------------- tampered folders (new cases)
T = "tampered folders"


def _rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _write(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def tampered(name: str, damage: Callable[[Path], None], fragment: str = "", expect: str = "refuse") -> None:
    def check(tmp: Path) -> tuple[bool, str]:
        r = tmp / "r"
        shutil.copytree(ROOT / "interrupted", r)
        damage(r)
        before = folder_digest(r)
        code, err, tb = cli(["run", "--resume", str(r), "--quiet"])
        if expect == "finish":  # nothing claimed finished is rerun: the records end as an uninterrupted run's
            if code != 0:
                return False, f"exit {code}: {(tb or err).strip()[-160:]}"
            same = (r / "records.csv").read_bytes() == (ROOT / "uninterrupted" / "records.csv").read_bytes()
            if not same and "user column" not in name:
                return False, "finished, but the records differ from the uninterrupted run's"
            return True, "finished" + (", records identical to the uninterrupted run's" if same else "")
        ok, detail = clean_refusal(code, err, tb, fragment)
        if ok and folder_digest(r) != before:
            return False, "refused, but the folder was changed"
        return ok, detail
    CASES.append((T, name, check))


def _cell(column: str, value: str, row: int = 1):
    def damage(r: Path) -> None:
        rows = _rows(r / "records.csv")
        rows[row][column] = value
        _write(r / "records.csv", rows)
    return damage


tampered("a gain edited", _cell("gain", "0.123"), "checksum")
tampered("an interaction edited", _cell("interaction", "demonstration"), "checksum")
tampered("a w_hat entry edited", _cell("w_hat", "[1, 0, 0, 0, 0, 0, 0, 0]"), "checksum")
tampered("two rows swapped", lambda r: _write(r / "records.csv", (lambda rs: [rs[1], rs[0], *rs[2:]])(
    _rows(r / "records.csv"))), "")
tampered("records.csv with a user column", lambda r: _write(r / "records.csv", [
    {**row, "my_note": "ok"} for row in _rows(r / "records.csv")]), expect="finish")
tampered("units.csv deleted (nothing claimed finished)", lambda r: (r / "units.csv").unlink(), expect="finish")
tampered("a unit listed twice", lambda r: _write(r / "units.csv", (lambda us: [*us, us[0]])(_rows(r / "units.csv"))), "")
tampered("config.json not JSON", lambda r: (r / "config.json").write_text("{not json"), "config.json")
tampered("config.json a list", lambda r: (r / "config.json").write_text("[]"), "config.json")
tampered("config.json estimate changed", lambda r: (r / "config.json").write_text(
    json.dumps({**json.loads((r / "config.json").read_text()), "estimate": "fit"})), "estimate")
tampered("config.json teacher_options added", lambda r: (r / "config.json").write_text(
    json.dumps({**json.loads((r / "config.json").read_text()), "teacher_options": {"alpha": 0.5}})), "teacher_options")
tampered("config.json fingerprint removed", lambda r: (r / "config.json").write_text(
    json.dumps({k: v for k, v in json.loads((r / "config.json").read_text()).items() if k != "fingerprint"})), "")
tampered("times.csv deleted", lambda r: (r / "times.csv").unlink(), expect="finish")
tampered("records.csv a symlink to another file", lambda r: ((r / "records.csv").unlink(),
                                                              (r / "records.csv").symlink_to("/etc/hostname")), "")
tampered("units.csv empty (nothing claimed finished)", lambda r: (r / "units.csv").write_text(""), expect="finish")


@case(T, "a campaign unit file with an edited distance")
def _campaign_unit(tmp):
    cfg = io.CampaignConfig(conditions=(io.Condition("parameter-estimation"),), agents=("inquire",),
                            base={**small, "runs": 2})
    io.run_campaign(cfg, tmp / "c", backend="serial")
    unit = sorted((tmp / "c" / "units").rglob("*.json"))[0]
    data = json.loads(unit.read_text())
    data["records"][1]["distance"] = 0.01
    unit.write_text(json.dumps(data))
    code, err, tb = cli(["reproduce", "--resume", str(tmp / "c"), "--quiet", "--backend", "serial"])
    return (not tb and code in (1, 2) and "checksum" in err.lower() or "damaged" in err.lower()), (tb or err).strip()[-160:]


@case(T, "a campaign unit file renamed to another run")
def _campaign_rename(tmp):
    cfg = io.CampaignConfig(conditions=(io.Condition("parameter-estimation"),), agents=("inquire",),
                            base={**small, "runs": 3})
    io.run_campaign(cfg, tmp / "c", backend="serial")
    units = sorted((tmp / "c" / "units").rglob("*.json"))
    units[-1].unlink()
    units[0].rename(units[-1])
    code, err, tb = cli(["reproduce", "--resume", str(tmp / "c"), "--quiet", "--backend", "serial"])
    return (not tb and code in (1, 2)), (tb or err).strip()[-160:]


# --------------------------------------------------------------------------- report (new cases)
Q = "report"
refused_cli(Q, "report of an empty folder", ["report", str(ROOT / "empty")], "", tiny=False)
refused_cli(Q, "report of a file", ["report", str(ROOT / "list.json")], "", tiny=False)
refused_cli(Q, "report --conditions nope", ["report", str(ROOT / "made"), "--conditions", "nope", "--out",
                                            str(ROOT / "rep-cond")], "nope", tiny=False)
refused_cli(Q, "report --formats png,bmpx", ["report", str(ROOT / "made"), "--formats", "png,bmpx", "--out",
                                             str(ROOT / "rep-fmt")], "bmpx", tiny=False)
refused_cli(Q, "report --out a foreign non-empty folder", ["report", str(ROOT / "made"), "--out", str(ROOT / "foreign")],
            "", tiny=False)


@case(Q, "report of a folder with a NaN performance (caught by the checksum)")
def _report_nan(tmp):
    r = tmp / "r"
    shutil.copytree(ROOT / "made", r)
    rows = _rows(r / "records.csv")
    rows[1]["performance"] = "nan"
    _write(r / "records.csv", rows)
    return clean_refusal(*cli(["report", str(r), "--formats", "png"]), "checksum")


@case(Q, "report of a good folder into a new folder")
def _report_good(tmp):
    code, err, tb = cli(["report", str(ROOT / "made"), "--formats", "png", "--out", str(tmp / "rep")])
    ok = code == 0 and not tb and (tmp / "rep" / "auc.csv").is_file()
    return ok, "written" if ok else (tb or err).strip()[-160:]


# --------------------------------------------------------------------------- numerics (new cases)
N = "numerics"
refused_cli(N, "--beta 1e7", ["run", "--beta", "1e7"], "beta")
refused_cli(N, "--beta inf", ["run", "--beta", "inf"], "beta")
refused_cli(N, "noisy:binary.beta=1e200", ["run", "--teacher", "noisy:binary.beta=1e200"], "beta")
refused_cli(N, "noisy:epsilon=nan", ["run", "--teacher", "noisy:epsilon=nan"], "epsilon")
refused_cli(N, "noisy:model=boltzmann,demonstration.lower=0.2", ["run", "--teacher",
                                                                  "noisy:model=boltzmann,demonstration.lower=0.2"], "lower")
refused_cli(N, "--costs preference=inf", ["run", "--costs", "preference=inf"], "preference")
refused_cli(N, "lds x0_high=1e300", ["run", "--domain", "lds", "--domain-option", "x0_high=1e300"], "x0_high")
refused_cli(N, "pizza spacing=1e-30", ["run", "--domain", "pizza", "--domain-option", "spacing=1e-30"], "spacing")
finished_cli(N, "--beta 0 (a uniform learner)", ["run", "--beta", "0", "--agent", "inquire"], _records_finite)
finished_cli(N, "--beta 1e-300", ["run", "--beta", "1e-300", "--agent", "inquire"], _records_finite)
finished_cli(N, "--beta 1e6 (the largest)", ["run", "--beta", "1e6", "--agent", "preferences-only"], _records_finite)
finished_cli(N, "noisy:epsilon=1 (always wrong)", ["run", "--teacher", "noisy:epsilon=1", "--agent", "inquire"],
             _records_finite)
finished_cli(N, "noisy:skip=1 (never answers)", ["run", "--teacher", "noisy:skip=1", "--agent", "inquire"],
             _records_finite)
finished_cli(N, "noisy:beta=1e100 (the largest)", ["run", "--teacher", "noisy:beta=1e100", "--agent", "inquire"],
             _records_finite)
finished_cli(N, "--costs binary=1.0000001", ["run", "--costs", "binary=1.0000001", "--agent", "inquire-weighted"],
             _records_finite)
finished_cli(N, "pizza radius=10000 (the largest)", ["run", "--domain", "pizza", "--domain-option", "radius=10000",
                                                     "--agent", "preferences-only"], _records_finite)


# --------------------------------------------------------------------------- the run
def setup() -> None:
    (ROOT / "plugins").mkdir()
    (ROOT / "plugins" / f"{PLUGIN}.py").write_text(textwrap.dedent(PLUGIN_SOURCE))
    for name, source in MODULES.items():
        (ROOT / "plugins" / f"{name}.py").write_text(source)
    sys.path.insert(0, str(ROOT / "plugins"))
    (ROOT / "list.json").write_text("[1, 2]")
    (ROOT / "binary.bin").write_bytes(b"\xff\xfe\x00{")
    (ROOT / "empty").mkdir()
    (ROOT / "foreign").mkdir()
    (ROOT / "foreign" / "mine.txt").write_text("a user's file")
    with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
        assert main(["run", *TINY, "--agent", "inquire", "--out", str(ROOT / "made")]) == 0
    real, count = commands.run_unit, [0]

    def flaky(*args, **kwargs):
        count[0] += 1
        if count[0] > 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    commands.run_unit = flaky
    try:
        with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
            main(["run", *RESUMABLE, "--agent", "inquire", "--agent", "preferences-only", "--out", str(ROOT / "interrupted")])
    finally:
        commands.run_unit = real
    with contextlib.redirect_stdout(_io.StringIO()), contextlib.redirect_stderr(_io.StringIO()):
        assert main(["run", *RESUMABLE, "--agent", "inquire", "--agent", "preferences-only",
                     "--out", str(ROOT / "uninterrupted")]) == 0


def run(selected: str | None = None) -> list[tuple[str, str, bool, str, float]]:
    setup()
    signal.signal(signal.SIGALRM, _alarm)
    results = []
    for k, (category, name, check) in enumerate(CASES):
        if selected and selected not in f"{category}: {name}":
            continue
        tmp = ROOT / f"case{k:03d}"
        tmp.mkdir()
        t0 = time.perf_counter()
        signal.alarm(TIMEOUT)
        try:
            ok, detail = check(tmp)
        except Hang as exc:
            ok, detail = False, f"hang: {exc}"
        except BaseException as exc:  # noqa: BLE001 - the matrix itself must not stop
            ok, detail = False, f"raw {type(exc).__name__}: {str(exc)[:160]}"
        finally:
            signal.alarm(0)
        results.append((category, name, bool(ok), detail, time.perf_counter() - t0))
        print(f"{'clean' if ok else 'NOT CLEAN':>9}  {category}: {name}  ({time.perf_counter() - t0:.1f} s)",
              file=sys.stderr, flush=True)
    return results


def table(results) -> str:
    lines = ["# The fresh reliability matrix (benchmarks/reliability_matrix.py)", "",
             f"{len(results)} cases, tiny settings, each in its own temporary folder; "
             f"run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}", "",
             "| category | tried | clean |", "|---|---:|---:|"]
    categories = list(dict.fromkeys(r[0] for r in results))
    for c in categories:
        rows = [r for r in results if r[0] == c]
        lines.append(f"| {c} | {len(rows)} | {sum(r[2] for r in rows)} |")
    total, clean = len(results), sum(r[2] for r in results)
    lines.append(f"| **all** | **{total}** | **{clean} ({100 * clean / max(total, 1):.1f} %)** |")
    bad = [r for r in results if not r[2]]
    lines += ["", "## Not clean" if bad else "## Not clean: none", ""]
    lines += [f"- {c}: {n}: {d}" for c, n, _, d, _ in bad]
    lines += ["", "## Every case", ""]
    lines += [f"- [{'clean' if ok else 'NOT CLEAN'}] {c}: {n} ({s:.1f} s): {d}" for c, n, ok, d, s in results]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="also write the table here")
    parser.add_argument("--only", default=None, help="run the cases whose 'category: name' contains this")
    parser.add_argument("--memory", type=float, default=6.0, help="address-space limit in GB (a case that would fill "
                        "the memory fails with MemoryError instead)")
    args = parser.parse_args()
    import resource

    limit = int(args.memory * 2**30)
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    try:
        results = run(args.only)
        text = table(results)
        print(text)
        if args.out:
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            Path(args.out).write_text(text)
    finally:
        shutil.rmtree(ROOT, ignore_errors=True)
