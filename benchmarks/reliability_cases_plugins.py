"""The reliability matrix's cases of misbehaving plugins (a module of them written at setup), of
interrupts and resume, and of tampered folders (none of them issue 29's own cases)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

from reliability_cases_inputs import small
from reliability_harness import (
    CASES,
    RESUMABLE,
    ROOT,
    _rows,
    _write,
    case,
    clean_refusal,
    cli,
    folder_digest,
    refused_cli,
)

import inquire_opt as io
import inquire_opt.cli.commands as commands
from inquire_opt import testing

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


# --------------------------------------------------------------------------- misbehaving plugins (new cases)
P = "plugins"


def plugin_cli(name: str, option: str, ref: str, agent: str, *fragments: str, extra: tuple = ()) -> None:
    refused_cli(
        P,
        name,
        ["run", "--plugin", PLUGIN, option, f"{PLUGIN}:{ref}", "--agent", agent, *extra],
        *fragments,
        during_run=True,
    )


plugin_cli("random_weights not unit", "--domain", "LongWeights", "inquire", "random_weights", "unit vector")
plugin_cli("random_weights of the wrong shape", "--domain", "ShortWeights", "inquire", "random_weights")
plugin_cli(
    "least_optimal_trajectory None",
    "--domain",
    "LeastNone",
    "inquire",
    "least_optimal_trajectory",
    "None",
    extra=("--performance", "optimise"),
)
plugin_cli("distance returns a list", "--domain", "DistanceList", "corrections-only", "distance", "list")
plugin_cli("distance inf", "--domain", "InfDistance", "corrections-only", "distance")
plugin_cli("dim = 0", "--domain", "ZeroDim", "inquire", "ZeroDim")
plugin_cli("random_state raises", "--domain", "StateCrash", "inquire", "random_state", "IndexError")
plugin_cli(
    "optimal trajectory of 7 features",
    "--domain",
    "WrongDimOptimal",
    "demo-only",
    "optimal_trajectory",
    "(7,)",
    extra=("--performance", "optimise"),
)
plugin_cli(
    "wrong only from the 6th sample set",
    "--domain",
    "SlowlyWrong",
    "inquire",
    "returned 7 trajectories",
    extra=("--runs", "3"),
)
plugin_cli("a float for a choice", "--teacher", "FloatChoice", "preferences-only", "answer()", "index")
plugin_cli("a bool for a choice", "--teacher", "BoolChoice", "preferences-only", "answer()")
plugin_cli("a trajectory for a binary answer", "--teacher", "TrajectoryForBinary", "binary-only", "answer()", "bool")
plugin_cli("None for every answer", "--teacher", "NoneAnswer", "inquire", "answer()")
plugin_cli("a correction with NaN features", "--teacher", "NanTrajectory", "corrections-only", "answer()", "finite")
plugin_cli(
    "a teacher that moves the query's state", "--teacher", "StateMutator", "preferences-only", "changed the query"
)
plugin_cli("a solver's inf in w", "--solver", "InfW", "preferences-only", "inf-w", "non-finite")
plugin_cli("a solver's start statuses as strings", "--solver", "StartStatuses", "preferences-only", "start statuses")
plugin_cli("a solver's transposed w", "--solver", "Transposed", "preferences-only", "shape")
plugin_cli("a solver's short log_likelihood", "--solver", "ShortLikelihood", "preferences-only", "log_likelihood")
plugin_cli("a solver returning a tuple", "--solver", "TupleResult", "preferences-only", "tuple")
plugin_cli("a solver raising OSError", "--solver", "OSErrorSolver", "preferences-only", "OSError")
for module, fragment in (
    ("matrix_missing_dep", "definitely_not_installed_dep"),
    ("matrix_value_error", "ValueError"),
    ("matrix_exit0", "sys.exit(0)"),
    ("matrix_indent", "syntax error"),
):
    refused_cli(P, f"module {module} as --plugin", ["run", "--plugin", module], module, fragment)
refused_cli(
    P,
    "a reference to a class that is not a Domain",
    ["run", "--domain", "matrix_not_domain:Thing"],
    "not a Domain subclass",
)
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
interrupted_then_resumed(
    "after 3 units, pizza static",
    ["--domain", "pizza", "--static-state", "--agent", "inquire", "--agent", "corrections-only"],
    3,
)
interrupted_then_resumed(
    "after 2 units, a noisy teacher",
    ["--agent", "inquire", "--agent", "preferences-only", "--teacher", "noisy:beta=3"],
    2,
)
interrupted_then_resumed("after 1 unit, batches of 2", ["--agent", "inquire", "--batch", "2", "--queries", "4"], 1)
interrupted_then_resumed("after 1 unit, a kl stopping rule", ["--agent", "inquire", "--stop", "kl=0.5,patience=1"], 1)
interrupted_then_resumed("after 0 units", ["--agent", "inquire"], 0)
interrupted_then_resumed(
    "a crash (RuntimeError) after 2 units", ["--agent", "inquire", "--agent", "binary-only"], 2, RuntimeError
)


@case(R, "a campaign interrupted after 2 units resumes to identical tables")
def _campaign_resume(tmp):
    cfg = io.CampaignConfig(
        conditions=(io.Condition("parameter-estimation"), io.Condition("pizza", True)),
        agents=("inquire", "preferences-only"),
        base={**small, "n_queries": 2, "runs": 2},
    )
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
        return {
            p.relative_to(folder).as_posix(): json.loads(p.read_text())["records"]
            for p in sorted((folder / "units").rglob("*.json"))
        }

    a, b = records(tmp / "c"), records(tmp / "whole")
    same = a == b and len(a) == 8
    return same, f"{len(a)} units' records identical" if same else "records differ"


# --------------------------------------------------------------------------- tampered folders (new cases)
T = "tampered folders"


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
tampered(
    "two rows swapped",
    lambda r: _write(r / "records.csv", (lambda rs: [rs[1], rs[0], *rs[2:]])(_rows(r / "records.csv"))),
    "",
)
tampered(
    "records.csv with a user column",
    lambda r: _write(r / "records.csv", [{**row, "my_note": "ok"} for row in _rows(r / "records.csv")]),
    expect="finish",
)
tampered("units.csv deleted (nothing claimed finished)", lambda r: (r / "units.csv").unlink(), expect="finish")
tampered(
    "a unit listed twice", lambda r: _write(r / "units.csv", (lambda us: [*us, us[0]])(_rows(r / "units.csv"))), ""
)
tampered("config.json not JSON", lambda r: (r / "config.json").write_text("{not json"), "config.json")
tampered("config.json a list", lambda r: (r / "config.json").write_text("[]"), "config.json")
tampered(
    "config.json estimate changed",
    lambda r: (r / "config.json").write_text(
        json.dumps({**json.loads((r / "config.json").read_text()), "estimate": "fit"})
    ),
    "estimate",
)
tampered(
    "config.json teacher_options added",
    lambda r: (r / "config.json").write_text(
        json.dumps({**json.loads((r / "config.json").read_text()), "teacher_options": {"alpha": 0.5}})
    ),
    "teacher_options",
)
tampered(
    "config.json fingerprint removed",
    lambda r: (r / "config.json").write_text(
        json.dumps({k: v for k, v in json.loads((r / "config.json").read_text()).items() if k != "fingerprint"})
    ),
    "",
)
tampered("times.csv deleted", lambda r: (r / "times.csv").unlink(), expect="finish")
tampered(
    "records.csv a symlink to another file",
    lambda r: ((r / "records.csv").unlink(), (r / "records.csv").symlink_to("/etc/hostname")),
    "",
)
tampered("units.csv empty (nothing claimed finished)", lambda r: (r / "units.csv").write_text(""), expect="finish")


@case(T, "a campaign unit file with an edited distance")
def _campaign_unit(tmp):
    cfg = io.CampaignConfig(
        conditions=(io.Condition("parameter-estimation"),), agents=("inquire",), base={**small, "runs": 2}
    )
    io.run_campaign(cfg, tmp / "c", backend="serial")
    unit = sorted((tmp / "c" / "units").rglob("*.json"))[0]
    data = json.loads(unit.read_text())
    data["records"][1]["distance"] = 0.01
    unit.write_text(json.dumps(data))
    code, err, tb = cli(["reproduce", "--resume", str(tmp / "c"), "--quiet", "--backend", "serial"])
    return (not tb and code in (1, 2) and "checksum" in err.lower() or "damaged" in err.lower()), (tb or err).strip()[
        -160:
    ]


@case(T, "a campaign unit file renamed to another run")
def _campaign_rename(tmp):
    cfg = io.CampaignConfig(
        conditions=(io.Condition("parameter-estimation"),), agents=("inquire",), base={**small, "runs": 3}
    )
    io.run_campaign(cfg, tmp / "c", backend="serial")
    units = sorted((tmp / "c" / "units").rglob("*.json"))
    units[-1].unlink()
    units[0].rename(units[-1])
    code, err, tb = cli(["reproduce", "--resume", str(tmp / "c"), "--quiet", "--backend", "serial"])
    return (not tb and code in (1, 2)), (tb or err).strip()[-160:]
