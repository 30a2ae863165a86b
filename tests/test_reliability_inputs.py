"""Reliability of the API's edges: bad inputs are ConfigurationErrors with a message (never a
raw IndexError, TypeError or NaN), options from files cannot name files or change output,
absurd sizes are refused before any work, and interrupts end the work (SIGINT inside an
IPOPT solve, SIGTERM under ``terminate_as_interrupt``)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt._validate import check_memory, estimate_bytes, physical_memory
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.errors import ConfigurationError, SolverError
from inquire_opt.learning.beliefs import make_belief_sampler
from inquire_opt.learning.weight_solvers import SOLVERS, check_result, make_solver

ROOT = Path(__file__).resolve().parents[1]
HAS_CASADI = SOLVERS.get("ipopt").available()
HAS_CLARABEL = SOLVERS.get("clarabel").available()
needs_casadi = pytest.mark.skipif(not HAS_CASADI, reason="casadi not installed")

_rng = np.random.default_rng(0)
PHI = _rng.standard_normal((12, 4))
OMEGA = io.core.types.unit_rows(_rng.standard_normal((6, 4)))
SAMPLES = io.TrajectorySet(PHI)
PREFERENCE = io.get_interaction("preference")


# ------------------------------------------------------------------ bad inputs: messages
BAD_INPUTS = {
    "beta None": (lambda: io.information_gain("preference", PHI, OMEGA, None), "beta"),
    "beta array": (lambda: io.information_gain("preference", PHI, OMEGA, np.array([1.0, 2.0])), "one number"),
    "beta list": (lambda: io.information_gain("correction", PHI, OMEGA, [20.0]), "one number"),
    "beta text": (lambda: io.information_gain("binary", PHI, OMEGA, "20"), "beta"),
    "phi text": (lambda: io.information_gain("preference", PHI.astype(str), OMEGA, 20.0), "text"),
    "omega text": (lambda: io.information_gain("preference", PHI, [["a", "b", "c", "d"]], 20.0), "text"),
    "phi ragged": (lambda: io.information_gain("preference", [[1.0, 2.0], [3.0]], OMEGA, 20.0), "rectangular"),
    "type name list": (lambda: io.information_gain(["preference"], PHI, OMEGA, 20.0), "by name"),
    "beta 1e308": (lambda: io.information_gain("preference", PHI, OMEGA, 1e308), "beta = 1e+308"),
    "features 1e307": (lambda: io.information_gain("correction", PHI * 1e307, OMEGA, 20.0), "rescale the features"),
    "reward spread overflows": (
        lambda: io.reward_matrix(np.array([[1.0], [-1.0]]), np.array([[1.0]]), 1e308),
        "overflow",
    ),
    "preference answer 1.0": (lambda: io.Feedback(PREFERENCE.make_query(0, SAMPLES), 1.0), "integer index"),
    "binary answer a list": (
        lambda: io.Feedback(io.get_interaction("binary").make_query(0, SAMPLES), [True], contrast=SAMPLES),
        "binary",
    ),
    "feedback without query": (lambda: io.Feedback("not a query", 0), "Query"),
    "query shows garbage": (lambda: io.Query(PREFERENCE, None, "garbage"), "TrajectorySet"),
    "query kind garbage": (lambda: io.Query("preference", None, SAMPLES.take([0, 1])), "interaction type"),
    "query index garbage": (lambda: io.Query(PREFERENCE, None, SAMPLES.take([0, 1]), index="garbage"), "index"),
    "query index negative": (lambda: io.Query(PREFERENCE, None, SAMPLES.take([0, 1]), index=(-1, 2)), "index"),
    "empty trajectory": (lambda: io.Trajectory([]), "at least one feature"),
    "trajectory of text": (lambda: io.Trajectory(["1", "2"]), "text"),
    "trajectory set without features": (lambda: io.TrajectorySet(np.zeros((3, 0))), "at least one feature"),
    "belief without features": (lambda: io.Belief(np.zeros((3, 0)), np.zeros(0)), "at least one feature"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_inputs_are_configuration_errors_with_a_message(case):
    call, fragment = BAD_INPUTS[case]
    with np.errstate(all="raise"):  # no overflow warning on the way to the error either
        with pytest.raises(ConfigurationError) as info:
            call()
    assert isinstance(info.value, io.InquireError)
    assert fragment in str(info.value)


def test_good_inputs_still_pass():
    assert io.information_gain("preference", PHI, OMEGA, 20).shape == (66,)
    assert io.information_gain("binary", PHI.tolist(), OMEGA, np.float64(20.0)).shape == (12,)
    assert io.information_gain("correction", PHI, OMEGA, np.array(20.0)).shape == (12,)  # a 0-d array is one number
    assert io.Feedback(PREFERENCE.make_query(0, SAMPLES), np.int64(1)).c_plus.shape == (1, 4)
    assert io.Trajectory([1, 2]).dim == 2 and io.Trajectory(np.array([True, False])).dim == 2


@pytest.mark.skipif(not HAS_CLARABEL, reason="cvxpy/clarabel not installed")
def test_clarabel_zero_solution_is_a_solver_failure():
    a, b = np.array([[1.0, 0.0]]), np.array([[0.0, 1.0]])
    feedback = FeedbackSet.from_sets(
        [(a, b), (b, a)], 0.0
    )  # beta = 0: a constant likelihood, the ball optimum is w = 0
    result = make_solver("clarabel").fit(feedback, np.array([[1.0, 0.2]]))
    assert result.status is io.SolverStatus.FAILED
    with pytest.raises(SolverError, match="clarabel") as info:
        check_result(result)
    assert not isinstance(info.value, ConfigurationError)
    assert "w = 0" in str(info.value)


# ------------------------------------------------------------------ options from files are data
UNSAFE = [
    ("ipopt", {"ipopt_options": {"output_file": "/tmp/inquire-ipopt.log"}}, "output_file"),
    ("ipopt", {"ipopt_options": {"file_print_level": 5}}, "file_print_level"),
    ("ipopt", {"ipopt_options": {"print_level": 5}}, "print_level"),
    ("ipopt", {"ipopt_options": {"option_file_name": "/tmp/ipopt.opt"}}, "option_file_name"),
    ("ipopt", {"ipopt_options": {"hsllib": "/tmp/libhsl.so"}}, "hsllib"),
    ("ipopt", {"ipopt_options": {"sb": "no"}}, "sb"),
    ("ipopt", {"ipopt_options": {"print_timing_statistics": "yes"}}, "print_timing_statistics"),
    ("clarabel", {"clarabel_options": {"verbose": True}}, "verbose"),
    ("clarabel", {"clarabel_options": {"solver_path": ["CLARABEL"]}}, "solver_path"),
]


def _available(name):
    return SOLVERS.get(name).available()


@pytest.mark.parametrize("name, options, option", UNSAFE, ids=[u[2] for u in UNSAFE])
def test_options_that_name_files_or_print_are_refused_unless_trusted(name, options, option):
    if not _available(name):
        pytest.skip(f"{name} not installed")
    with pytest.raises(ConfigurationError, match=option) as info:
        make_solver(name, trusted=False, **options)
    assert "read from a folder" in str(info.value)
    assert make_solver(name, **options).trusted  # the user's own call may give them
    assert make_solver(name, trusted=True, **options).config[f"{name}_options"] == options[f"{name}_options"]


@pytest.mark.parametrize(
    "name, options",
    [
        ("ipopt", {"tol": 1e-8, "ipopt_options": {"print_level": 0, "sb": "yes", "mu_strategy": "adaptive"}}),
        ("clarabel", {"clarabel_options": {"verbose": False, "max_iter": 50}}),
        ("gradient-ascent", {"step": 1e-3}),
    ],
)
def test_ordinary_options_pass_untrusted(name, options):
    if not _available(name):
        pytest.skip(f"{name} not installed")
    assert not make_solver(name, trusted=False, **options).trusted


@needs_casadi
@pytest.mark.parametrize("sampler", ["restarts", "metropolis"])
def test_belief_samplers_pass_the_flag_to_their_estimate_solver(sampler, tmp_path):
    # IPOPT opens its output file when the options are checked: keep it out of the working directory
    log = str(tmp_path / "x.log")
    options = {"estimate_solver": "ipopt", "estimate_options": {"ipopt_options": {"output_file": log}}}
    with pytest.raises(ConfigurationError, match="output_file"):
        make_belief_sampler(sampler, trusted=False, **options)
    assert make_belief_sampler(sampler, **options).estimator.trusted


# ------------------------------------------------------------------ sizes that cannot fit
def test_memory_estimate_refuses_what_cannot_fit_and_says_how_much():
    paper = estimate_bytes(1000, 100, 20, dim=8, runs=10, agents=7, held_runs=10)
    assert check_memory(paper, available=8 * 2**30) == paper["total"] < 2**30
    for n, m, k, part in [
        (10**12, 100, 20, "pair gains"),
        (1000, 100, 10**13, "likelihood"),
        (1000, 10**9, 20, "gain"),
    ]:
        with pytest.raises(ConfigurationError, match="needs about") as info:
            check_memory(estimate_bytes(n, m, k), what=f"N={n}, M={m}, K={k}", available=32 * 2**30)
        assert f"N={n}" in str(info.value) and part in str(info.value) and "34.4 GB" in str(info.value)
    assert physical_memory() is None or physical_memory() > 2**26
    with pytest.raises(ConfigurationError):
        check_memory(estimate_bytes(10**12, 100, 20))  # this machine's memory by default


# ------------------------------------------------------------------ interrupts end the work
_PRELUDE = """
import os, signal, sys, threading, time
signal.signal(signal.SIGINT, signal.default_int_handler)  # a background shell may start us with SIGINT ignored
os.environ["OPENBLAS_NUM_THREADS"] = "1"
import numpy as np
"""

_IPOPT_FIT = """
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.solvers.ipopt import Ipopt
rng = np.random.default_rng(0)
sets = [(r[:1], r[1:]) for r in (rng.standard_normal((200, 12)) for _ in range(100))]
feedback = FeedbackSet.from_sets(sets, 20.0)
solver = Ipopt(max_iter=3000, tol=1e-14)
def work():
    solver.fit(feedback, rng.standard_normal((3, 12)))
work()  # compile once
"""

_LDS_OPTIMISE = """
from inquire_opt.core.domain import make_domain
domain = make_domain("lds")
rng = np.random.default_rng(0)
state, w = domain.random_state(rng), domain.random_weights(rng)
def work():
    domain.optimal_trajectory(state, w)
work()  # compile once
"""

_SIGINT_AFTER = """
import casadi
_call, inside = casadi.Function.__call__, threading.Event()
def _watched(self, *args, **kwargs):  # the interrupt must land inside a solve, not between two
    inside.set()
    try:
        return _call(self, *args, **kwargs)
    finally:
        inside.clear()
casadi.Function.__call__ = _watched
def _interrupt():
    time.sleep(0.3)
    inside.wait()
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=_interrupt, daemon=True).start()
t0 = time.perf_counter()
try:
    while time.perf_counter() - t0 < 4.0:  # far longer than the 0.3 s before the interrupt
        work()
except KeyboardInterrupt:
    print(f"INTERRUPTED after {time.perf_counter() - t0:.2f}s", flush=True)
    sys.exit(3)
print("FINISHED: the interrupt was swallowed", flush=True)
"""


def _run_child(code: str, timeout: float = 90) -> subprocess.CompletedProcess:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, cwd=ROOT, env=env
    )


@needs_casadi
@pytest.mark.parametrize("work", [_IPOPT_FIT, _LDS_OPTIMISE], ids=["ipopt-weight-fit", "lds-optimal-trajectory"])
def test_sigint_during_an_ipopt_solve_raises_keyboard_interrupt(work):
    proc = _run_child(_PRELUDE + work + _SIGINT_AFTER)
    assert proc.returncode == 3, proc.stdout + proc.stderr[-2000:]
    seconds = float(proc.stdout.split("after ")[1].rstrip("s\n"))
    assert seconds < 2.0, proc.stdout  # at the point it is seen, not after the work


class _WrappingSolver:
    """Stands in for a CasADi solver hit by SIGINT outside IPOPT's loop: the handler's
    KeyboardInterrupt comes back as a RuntimeError (seen on CI, stop 22)."""

    def __call__(self, **inputs):
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler runs here
        except KeyboardInterrupt:
            raise RuntimeError("Error in Function::call for 'inquire_mle' [IpoptInterface]: KeyboardInterrupt")  # noqa: B904 (CasADi's own, chained as it chains it)
        raise AssertionError("the SIGINT handler did not run")

    def stats(self):
        return {"return_status": "Solve_Succeeded"}


def test_an_interrupt_casadi_reports_as_a_runtime_error_is_a_keyboard_interrupt():
    from inquire_opt.solvers.trajectory import solve_ipopt

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            solve_ipopt(_WrappingSolver())
        with pytest.raises(RuntimeError, match="singular"):  # other errors pass through unchanged
            solve_ipopt(_Raising(RuntimeError("singular KKT")))
    finally:
        signal.signal(signal.SIGINT, before)


class _Raising:
    def __init__(self, error):
        self.error = error

    def __call__(self, **inputs):
        raise self.error


def test_a_swallowing_handler_watch_restores_the_handlers():
    from inquire_opt.solvers.trajectory import _HandlerWatch

    before = signal.getsignal(signal.SIGINT)
    with _HandlerWatch() as watch:
        assert signal.getsignal(signal.SIGINT) is not before or not callable(before)
    assert signal.getsignal(signal.SIGINT) is before and watch.raised == []


_SIGTERM_CHILD = """
from inquire_opt.running.executors import terminate_as_interrupt
before = signal.getsignal(signal.SIGTERM)
try:
    with terminate_as_interrupt():
        if len(sys.argv) > 1:
            exec(sys.argv[1])  # some IPOPT work to be terminated inside
        print("READY", flush=True)
        while True:
            work() if len(sys.argv) > 1 else time.sleep(0.05)
except KeyboardInterrupt as exc:
    restored = signal.getsignal(signal.SIGTERM) == before
    print(f"INTERRUPTED {exc} restored={restored}", flush=True)
    sys.exit(3)
"""


@pytest.mark.parametrize("work", [None, _IPOPT_FIT], ids=["sleeping", "ipopt-weight-fit"])
def test_sigterm_under_terminate_as_interrupt_exits_through_keyboard_interrupt(work):
    if work is not None and not HAS_CASADI:
        pytest.skip("casadi not installed")
    args = [sys.executable, "-c", _PRELUDE + _SIGTERM_CHILD] + ([work] if work else [])
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT, env=env)
    try:
        assert proc.stdout.readline().strip() == "READY", proc.stderr.read()
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 3, out + err[-2000:]
    assert "INTERRUPTED terminated by signal SIGTERM restored=True" in out
