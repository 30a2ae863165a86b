"""The public checkers of :mod:`inquire_opt.testing`: every built-in plugin passes them,
and deliberately broken plugins fail them with a message that names the broken rule."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.acquisition import information_gain as G
from inquire_opt.core.interactions import InteractionType, Preference
from inquire_opt.core.teacher import Teacher
from inquire_opt.core.types import Belief
from inquire_opt.domains.parameter_estimation import ParameterEstimation
from inquire_opt.errors import InquireError
from inquire_opt.learning.beliefs import BeliefSampler
from inquire_opt.learning.weight_solvers import SOLVERS, SolverResult, WeightSolver
from inquire_opt.teachers.oracle import ORACLE_ANSWERS
from inquire_opt.testing import (
    CheckReport,
    ContractError,
    check_belief,
    check_domain,
    check_interaction,
    check_solver,
    check_teacher,
)

from .test_solver_contract import solver_params  # one list of the installed solvers

#: small domain options (as in fast_campaign) so the whole built-in pass stays fast
SMALL = {"lander": {"pool_size": 40, "cem_iterations": 1, "cem_population": 8}, "lds": {"n_starts": 1}}
KINDS = ["demonstration", "preference", "correction", "binary"]


def test_contract_error_is_an_inquire_error_and_an_assertion():
    assert issubclass(ContractError, InquireError) and issubclass(ContractError, AssertionError)


# ------------------------------------------------------------------ built-ins pass


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=pytest.mark.slow) if n == "gymnasium" else n for n in io.DOMAINS.names()]
)  # the adapter's own tests check it small
def test_every_registered_domain_passes(name):
    report = check_domain(name, n=8, seed=0, **SMALL.get(name, {}))
    assert isinstance(report, CheckReport) and "sample_trajectories is deterministic under a seed" in report
    assert "optimal_trajectory scores at least the best sample" in report
    assert name in str(report)


@pytest.mark.parametrize("kind", KINDS)
def test_every_built_in_interaction_type_passes(kind):
    report = check_interaction(kind)
    assert "gains match the enumeration of Eq. 9 from the dense probabilities" in report
    assert "log_probabilities follow the paper's model (Eq. 3-8)" in report
    assert "the implication of an answer gives c+ and c- of dimension d" in report  # the oracle answered
    assert not report.skipped


@pytest.mark.parametrize("kind", KINDS)
def test_interaction_types_pass_on_a_robot_domain(kind):
    check_interaction(kind, domain=io.make_domain("pizza"), n=5, seed=3)


@pytest.mark.parametrize("name", solver_params())
def test_every_available_solver_passes(name):
    # Clarabel through cvxpy: a second fit of the same feedback by the same instance differs by
    # 3e-6 to 1e-5 (measured; a fresh instance reproduces the first fit exactly): the cached
    # problem is not re-solved from scratch.  See test_clarabel_refit_is_bit_identical
    tolerance = {"clarabel": 1e-4}.get(name, 1e-10)
    report = check_solver(name, determinism_tolerance=tolerance)
    assert "the optimum of a consistent 2-D problem is reached (exhaustive grid)" in report
    assert "an unknown option is refused with an error naming it" in report


@pytest.mark.skipif(not SOLVERS.get("clarabel").available(), reason="cvxpy/clarabel not installed")
def test_clarabel_refit_is_bit_identical():
    """cvxpy warm-starts a cached problem from its last solution unless told not to."""
    check_solver("clarabel")


@pytest.mark.parametrize("name", io.BELIEFS.names())
def test_every_belief_sampler_passes(name):
    report = check_belief(name)
    assert any(rule.startswith("the belief does not collapse") for rule in report)


@pytest.mark.parametrize("name, options", [("parameter-estimation", {}), ("lds", {"n_starts": 1})])
def test_the_oracle_passes(name, options):
    domain = io.make_domain(name, **options)
    report = check_teacher("oracle", domain, n_trajectories=50)
    for kind in domain.interactions:
        assert f"answers to {kind} queries are accepted by the type" in report
        assert f"answers to {kind} queries are deterministic under a seed" in report
    assert "preference answers beat chance on easy pairs" in report


def test_a_fifth_type_is_checked_with_the_generic_oracle_or_a_given_answer():
    class Triple(InteractionType):
        name = "triple-checker-test"
        agent_name = "triple-checker-test-only"
        query_order = "consecutive triples (q, q+1, q+2)"
        with_index = True

        def num_queries(self, n):
            return n - 2

        def log_probabilities(self, r):
            x = r[np.arange(r.shape[0] - 2)[:, None] + np.arange(3)]
            return x - np.logaddexp.reduce(x, axis=1, keepdims=True)

        def make_query(self, index, samples):
            return io.Query(
                self,
                samples.state,
                samples.take([index, index + 1, index + 2]),
                samples=samples,
                index=index if self.with_index else None,
            )

        def implication(self, feedback):
            phi = feedback.query.trajectories.phi
            return phi[[feedback.answer]], np.delete(phi, feedback.answer, axis=0)

    report = check_interaction(Triple())  # the generic oracle: the most likely of the three under w*
    assert "the implication of an answer gives c+ and c- of dimension d" in report and not report.skipped
    without = Triple()
    without.with_index = False  # the generic hooks find a query's row by its index: a clear refusal
    with pytest.raises(ContractError, match="need the query's index"):
        check_interaction(without)
    report = check_interaction(without, answer=lambda query, rng: 1, hooks=False)
    assert "the implication of an answer gives c+ and c- of dimension d" in report and not report.skipped


@pytest.fixture
def labplugins(monkeypatch):
    """The researcher's plugin package of tests/fixtures on sys.path, unregistered afterwards."""
    monkeypatch.syspath_prepend(str(Path(__file__).resolve().parent / "fixtures"))
    yield
    for name in ("choice-of-three", "labplugins.triple:ChoiceOfThree"):
        io.INTERACTIONS.unregister(name)
    ORACLE_ANSWERS.unregister("choice-of-three")
    for module in [m for m in sys.modules if m == "labplugins" or m.startswith("labplugins.")]:
        del sys.modules[module]


def test_a_researchers_own_plugins_pass(labplugins):
    """What a lab runs in its CI: the checkers on its own domain, type, solver and teacher."""
    domain = io.make_domain("labplugins.toy:ToyDomain", spread=0.5)
    check_domain(domain)
    report = check_interaction("labplugins.triple:ChoiceOfThree", n=9, domain=domain)
    assert "the implication of an answer gives c+ and c- of dimension d" in report  # the oracle learnt it
    check_solver("labplugins.solver:SphereSearch")
    report = check_teacher(
        "labplugins.teacher:EpsilonTeacher",
        domain,
        epsilon=0.0,
        n_trajectories=20,
        easy_pairs=5,
        interactions=[*domain.interactions, "choice-of-three"],
    )
    assert "answers to choice-of-three queries are accepted by the type" in report


# ------------------------------------------------------------------ broken plugins fail


def broken(rule):
    return pytest.raises(ContractError, match=rf"rule '{rule}' broken")


class UnseededSampling(ParameterEstimation):
    name = "unseeded-sampling"

    def sample_trajectories(self, state, n, rng):
        return super().sample_trajectories(state, n, np.random.default_rng())  # fresh entropy


class FixedSampling(ParameterEstimation):
    name = "fixed-sampling"

    def sample_trajectories(self, state, n, rng):
        return super().sample_trajectories(state, n, np.random.default_rng(1234))


class WrongDimension(ParameterEstimation):
    name = "wrong-dimension"

    def sample_trajectories(self, state, n, rng):
        return io.TrajectorySet(phi=np.ones((n, self.dim + 1)))


def test_domain_whose_sampling_ignores_the_seed_fails():
    with broken("sample_trajectories is deterministic under a seed") as info:
        check_domain(UnseededSampling())
    assert str(info.value).startswith("check_domain(UnseededSampling 'unseeded-sampling'): rule")
    with broken("sample_trajectories changes with the seed"):
        check_domain(FixedSampling())


def test_domain_with_wrong_feature_dimension_fails():
    with broken("sample_trajectories returns a TrajectorySet of n rows with finite phi of dimension d") as info:
        check_domain(WrongDimension())
    assert "expected (8, 8)" in str(info.value)


class Unnormalised(Preference):
    name = "unnormalised-checker-test"

    def log_probabilities(self, r):
        return super().log_probabilities(r) + 0.1


def test_interaction_whose_probabilities_do_not_sum_to_one_fails():
    with broken("each \\(q, w\\) is a distribution over the choices"):
        check_interaction(Unnormalised())


def test_interaction_whose_fast_gains_disagree_with_enumeration_fails(monkeypatch):
    monkeypatch.setattr(
        io.get_interaction("preference"), "gain_kernel", lambda kind, r, ws: 1.01 * G.preference_gains(r, ws)
    )
    with broken("gains match the enumeration of Eq. 9 from the dense probabilities"):
        check_interaction("preference")


class NonUnit(WeightSolver):
    name = "non-unit-checker-test"

    def fit(self, feedback, starts, *, tol=None):
        inner = io.make_solver("gradient-ascent").fit(feedback, starts)
        return SolverResult(
            2.0 * inner.w, inner.status, inner.log_likelihood, inner.iterations, inner.time, solver=self.name
        )


def test_solver_returning_non_unit_vectors_fails():
    with broken("results are unit vectors of shape \\(S, d\\) with per-start arrays of length S"):
        check_solver(NonUnit())


class Collapsing(BeliefSampler):
    name = "collapsing-checker-test"

    def update(self, feedback, previous, rng):
        w = previous.omega[0]
        return Belief(omega=np.repeat(w[None], previous.size, axis=0), w_hat=w)


def test_belief_that_collapses_to_one_point_fails():
    with pytest.raises(
        ContractError, match=r"the belief does not collapse \(spread > 0.02\)' broken: spread [-+.e0-9]+ after 4"
    ):
        check_belief(Collapsing())


class WrongAnswers(Teacher):
    name = "wrong-answers"

    def answer(self, query, rng):
        return "the left one"


def test_teacher_answering_with_the_wrong_type_fails():
    domain = io.make_domain("parameter-estimation")
    with broken("answers to preference queries are accepted by the type") as info:
        check_teacher(WrongAnswers(domain), domain, interactions=["preference"])
    assert "'the left one'" in str(info.value)


class RaisingDistance(ParameterEstimation):
    name = "raising-distance"

    def distance(self, trajectories, reference):
        raise TypeError("no distance here")


def test_an_exception_inside_a_rule_breaks_it_and_is_kept_as_the_cause():
    with broken("distance returns \\(n,\\) finite non-negative values") as info:
        check_domain(RaisingDistance())
    assert "TypeError: no distance here" in str(info.value)
    assert isinstance(info.value.__cause__, TypeError)
