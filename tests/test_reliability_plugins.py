"""Issue 29, item 3: a misbehaving plugin is one error line naming the plugin, the method and what
was wrong; the finished units are kept (the run folder resumes); the shipped checkers catch the
same cases before a run.

The plugins live in a module written for this file (``rel_badplug``): a domain, a teacher or a
solver that each break one rule, and modules that fail on import.
"""

from __future__ import annotations

import csv
import sys
import textwrap

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.cli import main
from inquire_opt.errors import ConfigurationError, PluginError, SolverError
from inquire_opt.running.guard import GuardedDomain, guard_domain
from inquire_opt.testing import ContractError, check_domain, check_solver, check_teacher

PLUGIN = "rel_badplug"
SOURCE = '''
import dataclasses
import numpy as np
from inquire_opt.domains.parameter_estimation import ParameterEstimation
from inquire_opt.core.types import Trajectory, TrajectorySet
from inquire_opt.teachers.oracle import OracleTeacher
from inquire_opt.solvers.gradient_ascent import GradientAscent

class WrongDim(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        t = super().sample_trajectories(state, n, rng)
        return TrajectorySet(np.hstack([t.phi, t.phi[:, :1]]))
class TooFew(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        return super().sample_trajectories(state, n - 1, rng)
class TooMany(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        return super().sample_trajectories(state, n + 3, rng)
class ReturnsNone(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        return None
class ReturnsArray(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        return super().sample_trajectories(state, n, rng).phi
class OptimalArray(ParameterEstimation):
    def optimal_trajectory(self, state, w, rng=None):
        return np.asarray(w)
class NanFeatures(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        t = super().sample_trajectories(state, n, rng)
        phi = t.phi.copy(); phi[1, 0] = np.nan
        return TrajectorySet(phi)
class NanDistance(ParameterEstimation):
    def distance(self, trajectories, reference):
        d = super().distance(trajectories, reference); d[0] = np.nan; return d
class NegDistance(ParameterEstimation):
    def distance(self, trajectories, reference):
        return -super().distance(trajectories, reference) - 1.0
class ShortDistance(ParameterEstimation):
    def distance(self, trajectories, reference):
        return super().distance(trajectories, reference)[:-1]
class ConstantFeatures(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        t = super().sample_trajectories(state, n, rng)
        return TrajectorySet(np.repeat(t.phi[:1], n, axis=0))
class RaisingDomain(ParameterEstimation):
    def sample_trajectories(self, state, n, rng):
        raise KeyError("no such state")
class LateFail(ParameterEstimation):
    """returns None from the (fail_after + 1)-th sample set of this process on"""
    def __init__(self, dim: int = 8, fail_after: int = 6):
        super().__init__(dim); self.calls = 0; self.fail_after = fail_after
    def sample_trajectories(self, state, n, rng):
        self.calls += 1
        if self.calls > self.fail_after:
            return None
        return super().sample_trajectories(state, n, rng)

class RaisingTeacher(OracleTeacher):
    def answer(self, query, rng):
        raise RuntimeError("teacher broke")
class BadAnswerTeacher(OracleTeacher):
    def answer(self, query, rng):
        return "yes please"
class OutOfRangeTeacher(OracleTeacher):
    def answer(self, query, rng):
        return 7 if query.interaction == "preference" else super().answer(query, rng)
class BadTrajectoryTeacher(OracleTeacher):
    def answer(self, query, rng):
        return Trajectory(np.ones(3)) if query.interaction == "correction" else super().answer(query, rng)
class MutatingTeacher(OracleTeacher):
    def answer(self, query, rng):
        a = super().answer(query, rng)
        object.__setattr__(query, "index", (0, 1) if query.index != (0, 1) else (1, 2))
        return a

class _Bad(GradientAscent):
    mode = ""
    def fit(self, feedback, starts, *, tol=None):
        r = super().fit(feedback, starts, tol=tol)
        if self.mode == "rows":
            return dataclasses.replace(r, w=r.w[:, :-1])
        if self.mode == "nan":
            return dataclasses.replace(r, log_likelihood=np.full(len(starts), np.nan))
        if self.mode == "status":
            return dataclasses.replace(r, status="optimal")
        if self.mode == "none":
            return None
        if self.mode == "raise":
            raise ZeroDivisionError("solver broke")
        return r
class RowsSolver(_Bad):
    name = "rows"; mode = "rows"
class NanSolver(_Bad):
    name = "nan"; mode = "nan"
class StatusSolver(_Bad):
    name = "status"; mode = "status"
class NoneSolver(_Bad):
    name = "none"; mode = "none"
class RaiseSolver(_Bad):
    name = "raise"; mode = "raise"
'''

IMPORT_FAILURES = {
    "rel_synerr": ("def f(:\n", "a syntax error at"),
    "rel_raiser": ("raise RuntimeError('boom at import')\n", "importing it raised RuntimeError: boom at import"),
    "rel_exiter": ("import sys\nsys.exit(3)\n", "importing it called sys.exit(3)"),
}


@pytest.fixture(scope="module", autouse=True)
def plugin_path(tmp_path_factory):
    root = tmp_path_factory.mktemp("plugins")
    (root / f"{PLUGIN}.py").write_text(textwrap.dedent(SOURCE))
    for name, (source, _) in IMPORT_FAILURES.items():
        (root / f"{name}.py").write_text(source)
    sys.path.insert(0, str(root))
    yield root
    sys.path.remove(str(root))
    for name in [PLUGIN, *IMPORT_FAILURES]:
        sys.modules.pop(name, None)


TINY = ["-N", "8", "-M", "4", "--queries", "2", "--runs", "1", "--tests", "2", "--quiet"]


def _run(capsys, tmp_path, *args):
    code = main(["run", "--plugin", PLUGIN, *TINY, "--out", str(tmp_path / "out"), *args])
    err = capsys.readouterr().err
    return code, err


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err
    assert len(lines) == 1, err
    assert lines[0].startswith("inquire-opt: error: ")
    return lines[0]


# (plugin option, reference, agent [and options], fragments the one line names)
MISBEHAVING = {
    "features of the wrong dimension": (
        "--domain",
        "WrongDim",
        "inquire",
        ("sample_trajectories", "shape (8, 9)", "expected (8, 8)"),
    ),
    "too few trajectories": (
        "--domain",
        "TooFew",
        "inquire",
        ("sample_trajectories", "returned 7 trajectories, expected 8"),
    ),
    "too many trajectories": ("--domain", "TooMany", "inquire", ("sample_trajectories", "returned 11 trajectories")),
    "None instead of a TrajectorySet": (
        "--domain",
        "ReturnsNone",
        "inquire",
        ("returned None, expected a TrajectorySet",),
    ),
    "an array instead of a TrajectorySet": (
        "--domain",
        "ReturnsArray",
        "inquire",
        ("returned a ndarray, expected a TrajectorySet",),
    ),
    "an array instead of a Trajectory": (
        "--domain",
        "OptimalArray",
        "inquire --performance optimise",
        ("optimal_trajectory", "expected a Trajectory"),
    ),
    "NaN features": ("--domain", "NanFeatures", "inquire", ("sample_trajectories", "finite")),
    "NaN distances": ("--domain", "NanDistance", "corrections-only", ("distance", "NaN, infinite or negative")),
    "negative distances": (
        "--domain",
        "NegDistance",
        "corrections-only",
        ("distance", "distances are finite and >= 0"),
    ),
    "distances of the wrong shape": ("--domain", "ShortDistance", "corrections-only", ("distance", "returned shape (")),
    "constant features": ("--domain", "ConstantFeatures", "inquire", ("constant features",)),
    "a domain that raises": ("--domain", "RaisingDomain", "inquire", ("sample_trajectories", "raised KeyError")),
    "a teacher that raises": (
        "--teacher",
        "RaisingTeacher",
        "inquire",
        ("answer()", "raised RuntimeError: teacher broke"),
    ),
    "a teacher's bad answer": ("--teacher", "BadAnswerTeacher", "preferences-only", ("answer()", "'yes please'")),
    "a teacher's out-of-range choice": (
        "--teacher",
        "OutOfRangeTeacher",
        "preferences-only",
        ("answer()", "choice 0 .. 1"),
    ),
    "a teacher's bad trajectory": (
        "--teacher",
        "BadTrajectoryTeacher",
        "corrections-only",
        ("answer() to a correction query", "shape (3,)"),
    ),
    "a teacher that mutates the query": ("--teacher", "MutatingTeacher", "preferences-only", ("changed the query",)),
    "a solver's rows of the wrong shape": (
        "--solver",
        "RowsSolver",
        "preferences-only",
        ("solver 'rows' fit()", "(4, 7)"),
    ),
    "a solver's NaN likelihood": ("--solver", "NanSolver", "preferences-only", ("solver 'nan' fit()", "non-finite")),
    "a solver's status string": ("--solver", "StatusSolver", "preferences-only", ("status 'optimal' (str)",)),
    "a solver returning None": (
        "--solver",
        "NoneSolver",
        "preferences-only",
        ("returned None, expected a SolverResult",),
    ),
    "a solver that raises": ("--solver", "RaiseSolver", "preferences-only", ("fit() raised ZeroDivisionError",)),
}


@pytest.mark.parametrize("case", list(MISBEHAVING))
def test_a_misbehaving_plugin_is_one_line_naming_it(case, capsys, tmp_path):
    option, name, agent, fragments = MISBEHAVING[case]
    reference = f"{PLUGIN}:{name}"
    code, err = _run(capsys, tmp_path, option, reference, "--agent", *agent.split())
    line = _one_error_line(err)
    assert code == 2
    kind = {"--domain": "domain", "--teacher": "teacher", "--solver": "solver"}[option]
    assert kind in line and (reference in line or name.replace("Solver", "").lower() in line)
    for fragment in fragments:
        assert fragment in line, line


@pytest.mark.parametrize("module", list(IMPORT_FAILURES))
@pytest.mark.parametrize("how", ["--plugin", "--domain"])
def test_a_plugin_module_that_fails_on_import_is_one_line(module, how, capsys, tmp_path):
    args = ["--plugin", module] if how == "--plugin" else ["--domain", f"{module}:Thing"]
    code = main(["run", *TINY, "--out", str(tmp_path / "out"), *args])
    line = _one_error_line(capsys.readouterr().err)
    assert code == 2 and f"cannot import plugin module {module!r}" in line or f"cannot import {module!r}" in line
    assert IMPORT_FAILURES[module][1] in line
    assert not (tmp_path / "out").exists()  # refused before anything was written


def test_a_failing_plugin_keeps_the_finished_units_and_the_folder_resumes(capsys, tmp_path):
    """Run 2 of 3 fails (the domain returns None from its 7th sample set on); the two finished
    units stay, the resume runs the third, and the records equal those of a run that never failed."""
    domain = f"{PLUGIN}:LateFail"
    base = ["--domain", domain, "--agent", "preferences-only", "--runs", "3"]
    code, err = _run(capsys, tmp_path, *base)
    assert code == 2 and "sample_trajectories" in _one_error_line(err)
    with open(tmp_path / "out" / "units.csv", newline="") as fh:
        assert [r["run"] for r in csv.DictReader(fh)] == ["0", "1"]
    assert main(["run", "--resume", str(tmp_path / "out"), "--plugin", PLUGIN, "--quiet"]) == 0
    capsys.readouterr()
    whole = tmp_path / "whole"
    assert (
        main(["run", "--plugin", PLUGIN, *TINY, *base, "--domain-option", "fail_after=1000", "--out", str(whole)]) == 0
    )
    capsys.readouterr()
    assert (tmp_path / "out" / "records.csv").read_text() == (whole / "records.csv").read_text()


def test_the_guard_changes_no_value_and_keeps_the_domain_s_attributes():
    inner = io.make_domain("pizza")
    guarded = guard_domain(inner, "pizza")
    assert isinstance(guarded, io.Domain) and guard_domain(guarded) is guarded
    assert (
        guarded.name == "pizza"
        and guarded.dim == 4
        and guarded.has_state
        and guarded.interactions == inner.interactions
    )
    state = guarded.random_state(np.random.default_rng(3))
    a = guarded.sample_trajectories(state, 6, np.random.default_rng(4))
    b = inner.sample_trajectories(state, 6, np.random.default_rng(4))
    assert np.array_equal(a.phi, b.phi)
    stateless = guard_domain(io.make_domain("parameter-estimation"))
    assert stateless.has_state is False and "demonstration" not in stateless.interactions
    import pickle

    again = pickle.loads(pickle.dumps(guarded))
    assert isinstance(again, GuardedDomain) and again.name == "pizza"


def test_the_guard_lets_the_library_s_own_errors_through():
    guarded = guard_domain(io.make_domain("parameter-estimation"))
    with pytest.raises(ConfigurationError) as info:
        guarded.optimal_trajectory(None, np.ones(3), np.random.default_rng(0))
    assert not isinstance(info.value, PluginError)


# ------------------------------------------------------------------ the checkers, before a run
DOMAIN_CASES = [
    "WrongDim",
    "TooFew",
    "TooMany",
    "ReturnsNone",
    "ReturnsArray",
    "OptimalArray",
    "NanFeatures",
    "NanDistance",
    "NegDistance",
    "ShortDistance",
    "ConstantFeatures",
    "RaisingDomain",
]


@pytest.mark.parametrize("name", DOMAIN_CASES)
def test_check_domain_catches_the_same_domains(name):
    with pytest.raises(ContractError, match="check_domain"):
        check_domain(f"{PLUGIN}:{name}", n=6)


@pytest.mark.parametrize(
    "name", ["RaisingTeacher", "BadAnswerTeacher", "OutOfRangeTeacher", "BadTrajectoryTeacher", "MutatingTeacher"]
)
def test_check_teacher_catches_the_same_teachers(name):
    with pytest.raises(ContractError, match="check_teacher"):
        check_teacher(f"{PLUGIN}:{name}", "parameter-estimation", n=6)


@pytest.mark.parametrize("name", ["RowsSolver", "NanSolver", "StatusSolver", "NoneSolver", "RaiseSolver"])
def test_check_solver_catches_the_same_solvers(name):
    with pytest.raises(ContractError, match="check_solver"):
        check_solver(f"{PLUGIN}:{name}")


@pytest.mark.parametrize("module", list(IMPORT_FAILURES))
def test_check_domain_names_a_module_that_fails_on_import(module):
    with pytest.raises(ContractError) as info:
        check_domain(f"{module}:Thing")
    assert IMPORT_FAILURES[module][1] in str(info.value) and "the domain can be built" in str(info.value)


def test_the_good_plugins_pass_the_checkers():
    assert len(check_domain("parameter-estimation", n=6)) > 5
    assert len(check_teacher("oracle", "parameter-estimation", n=6)) > 3


def test_a_solver_fit_result_is_checked_in_python_too():
    solver = io.make_solver(f"{PLUGIN}:NoneSolver")
    with pytest.raises(SolverError, match="returned None, expected a SolverResult"):
        solver.fit(io.FeedbackSet.from_sets([], 20.0), np.eye(8)[:2])
