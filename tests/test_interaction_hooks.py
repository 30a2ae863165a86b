"""A kind of question is one unit: the hooks of InteractionType, their generic defaults,
and the types written only through them (weak preference, and a type defined here).

``BestOfThree`` below implements only the abstract interface of InteractionType (no hook):
it runs under the oracle and the noisy teacher, INQUIRE offers it, the terminal reads it
and the study app serves it with the generic widget (the server in
tests/test_teach_browser.py imports this module with ``INQUIRE_TEST_TYPES=1``, which
registers it).
"""

from __future__ import annotations

import ast
import itertools
import math
import os
from pathlib import Path

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.interactions import INTERACTIONS, PAPER_INTERACTIONS, InteractionType, register_interaction
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import SKIP
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import run_experiment
from inquire_opt.testing import check_interaction
from inquire_opt.testing.enumeration import enumerated_gain

ROOT = Path(__file__).resolve().parents[1]


class BestOfThree(InteractionType):
    """The teacher picks the best of the disjoint triple (3q, 3q+1, 3q+2): only the abstract interface."""

    name = "best-of-three-test"
    agent_name = "best-of-three-test-only"
    query_order = "disjoint triples (3q, 3q+1, 3q+2) of T"

    def num_queries(self, n):
        return n // 3

    def log_probabilities(self, r):
        q = r.shape[0] // 3
        x = r[: 3 * q].reshape(q, 3, r.shape[1])
        return x - np.logaddexp.reduce(x, axis=1, keepdims=True)

    def make_query(self, index, samples):
        shown = [3 * int(index), 3 * int(index) + 1, 3 * int(index) + 2]
        return io.Query(self, samples.state, samples.take(shown), samples=samples, index=int(index))

    def implication(self, feedback):
        phi = feedback.query.trajectories.phi
        return phi[[feedback.answer]], np.delete(phi, feedback.answer, axis=0)


if os.environ.get("INQUIRE_TEST_TYPES") == "1":  # the study-app server of the browser test
    register_interaction(BestOfThree(), replace=True)


@pytest.fixture
def best_of_three():
    register_interaction(BestOfThree(), replace=True)
    yield INTERACTIONS.get(BestOfThree.name)
    INTERACTIONS.unregister(BestOfThree.name)


def _tiny(**kw) -> ExperimentConfig:
    base = dict(
        domain="lds", n_trajectories=24, n_weights=10, n_queries=4, runs=2, n_test_states=1, seed=3, agents=("inquire",)
    )
    return ExperimentConfig(**{**base, **kw})


# ------------------------------------------------------------------ a type with no hooks at all
def test_a_type_with_only_the_interface_runs_under_the_oracle_and_the_noisy_teacher(best_of_three):
    domain = io.make_domain("lds")
    assert best_of_three.name in domain.interactions  # INQUIRE offers it (a plugin is offered by default)
    for teacher in ("oracle", "noisy:beta=3", "noisy:model=error,epsilon=0.5"):
        records, _ = run_experiment(
            _tiny(
                teacher=teacher,
                interactions=("preference", BestOfThree.name),
                agents=("inquire", "best-of-three-test-only"),
            )
        )
        asked = [r for r in records if r["query"] > 0 and r["interaction"] == BestOfThree.name]
        assert asked and all(r["answer"] in (0, 1, 2) for r in asked)
        assert all(r["cost"] == io.core.interactions.base.GENERIC_COST for r in asked)  # its default cost
    # --costs names no cost for it: it costs its default_cost, and the weighted agent asks it
    records, _ = run_experiment(_tiny(interactions=("binary", BestOfThree.name), agents=("inquire-weighted",)))
    assert {r["interaction"] for r in records if r["query"] > 0} <= {"binary", BestOfThree.name}


def test_the_generic_oracle_and_noise_follow_the_types_own_model(best_of_three):
    domain = io.make_domain("lds")
    rng = np.random.default_rng(0)
    w = domain.random_weights(rng)
    samples = domain.sample_trajectories(domain.random_state(rng), 12, rng)
    q = best_of_three.make_query(2, samples)
    oracle = io.OracleTeacher(domain, w, n_trajectories=20)
    assert oracle.answer(q, rng) == int(np.argmax(q.trajectories.phi @ w))  # the most likely: the best of three
    noisy = io.make_teacher("noisy", domain, w, n_trajectories=20, **{f"{BestOfThree.name}.beta": 0.0})
    draws = [noisy.answer(q, np.random.default_rng(s)) for s in range(300)]
    assert set(draws) == {0, 1, 2}  # beta = 0: uniform over the three
    wrong = io.make_teacher("noisy", domain, w, n_trajectories=20, **{f"{BestOfThree.name}.epsilon": 1.0})
    assert all(wrong.answer(q, np.random.default_rng(s)) != oracle.answer(q, rng) for s in range(50))
    assert best_of_three.choice_labels(q) == ["Option A", "Option B", "Option C"]
    assert best_of_three.parse_text("3", q) == 2 and best_of_three.describe_answer(q, 1) == "Option B"
    with pytest.raises(ValueError):
        best_of_three.parse_answer({"choice": 3}, q, None)


def test_the_checker_exercises_every_hook_of_a_type_with_none(best_of_three):
    report = check_interaction(best_of_three)
    for rule in (
        "noisy_answer answers what the implication accepts (Boltzmann)",
        "the noisy teacher skips with skip=1",
        "a person's choices: labels, text answers and answer_of_choice agree",
        "the widget reference names a study-app widget",
        "default_cost is a number > 1",
    ):
        assert rule in report
    assert not report.skipped


@pytest.mark.parametrize("name", [*(t.name for t in PAPER_INTERACTIONS), "weak-preference", "ranking"])
def test_the_checker_passes_on_every_built_in_type(name):
    check_interaction(name)


# ------------------------------------------------------------------ what is type-specific lives with the type
NAMES = {t.name for t in PAPER_INTERACTIONS} | {"weak-preference", "ranking"}
#: modules outside a type's own that still name a built-in type, each with its reason
ALLOWED = {
    "inquire_opt/paper.py": "the paper's costs (footnote 2), a table of its facts by type",
    "inquire_opt/learning/agent_registry.py": "DemPref is defined by its two types (Palan et al. 2019)",
    "inquire_opt/testing/enumeration.py": "the slow reference of the paper's Eq. 5-8, written apart from the types",
    "inquire_opt/testing/teacher.py": "a check that a teacher's comparisons beat chance on easy pairs",
    "inquire_opt/running/presets.py": "the oracle's option named demonstration (its source), not the type",
    "domains/parameter_estimation.py": "the paper's parameter estimation has no demonstrations (Appendix B.1)",
    "inquire_opt/acquisition/information_gain.py": "labels of the blocked kernels' screening statistics",
}


def _name_constants():
    hits = []
    for folder in ("inquire_opt", "domains", "solvers"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            tree = ast.parse(path.read_text())
            docs = {
                id(n.body[0].value)
                for n in ast.walk(tree)
                if isinstance(n, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                and n.body
                and isinstance(n.body[0], ast.Expr)
                and isinstance(n.body[0].value, ast.Constant)
            }
            for node in ast.walk(tree):
                if isinstance(node, ast.Constant) and node.value in NAMES and id(node) not in docs:
                    hits.append((path.relative_to(ROOT).as_posix(), node.lineno, node.value))
    return hits


def test_no_module_outside_a_types_own_names_a_built_in_type():
    own = {f"inquire_opt/core/interactions/{n.replace('-', '_')}.py" for n in NAMES}
    stray = [h for h in _name_constants() if h[0] not in own and h[0] not in ALLOWED]
    assert not stray, f"type names outside the types' modules (move the behaviour into a hook): {stray}"
    used = {h[0] for h in _name_constants()}
    assert not set(ALLOWED) - used, f"exceptions no longer needed: {sorted(set(ALLOWED) - used)}"


# ------------------------------------------------------------------ weak preference (Davidson 1970)
def _davidson_loops(phi, omega, beta, nu):
    """P(first), P(second), P(tie) of every pair i < j, by plain loops in linear space."""
    n, m = len(phi), len(omega)
    out = []
    for i, j in itertools.combinations(range(n), 2):
        rows = []
        for k in range(m):
            ei, ej = math.exp(beta * float(phi[i] @ omega[k])), math.exp(beta * float(phi[j] @ omega[k]))
            tie = nu * math.sqrt(ei * ej)
            z = ei + ej + tie
            rows.append((ei / z, ej / z, tie / z))
        out.append(np.array(rows).T)
    return np.array(out)  # (Q, 3, M)


@pytest.mark.parametrize("seed, nu", [(0, 2.0), (1, 0.5), (2, 7.0)])
def test_weak_preference_probabilities_and_gains_equal_enumeration(seed, nu):
    rng = np.random.default_rng(seed)
    phi, omega = rng.normal(size=(7, 3)), io.Belief.uniform(3, 5, rng).omega
    kind = io.get_interaction("weak-preference").with_options(tie=nu)
    want = _davidson_loops(phi, omega, 2.0, nu)
    r = io.reward_matrix(phi, omega, 2.0)
    np.testing.assert_allclose(np.exp(kind.log_probabilities(r)), want, rtol=1e-9, atol=1e-15)
    gains = io.acquisition.information_gain.gains(kind, r)
    np.testing.assert_allclose(gains, enumerated_gain(want), rtol=1e-9, atol=1e-15)
    volume = io.get_acquisition("volume-removal")(kind, r)
    np.testing.assert_allclose(volume, 1 - (want.mean(axis=2) ** 2).sum(axis=1), rtol=1e-9)


def test_a_weak_preference_answer_enters_the_likelihood_as_davidsons_probability():
    rng = np.random.default_rng(4)
    domain = io.make_domain("parameter-estimation", dim=3)
    samples = domain.sample_trajectories(None, 6, rng)
    kind = io.get_interaction("weak-preference")
    q = kind.make_query(4, samples)
    omega = io.Belief.uniform(3, 9, rng).omega
    r = io.reward_matrix(samples.phi, omega, 20.0)
    model = kind.query_log_probabilities(q, r)  # (3, M)
    for choice in (0, 1, 2):
        fb = kind.make_feedback(q, choice, lambda: None)
        np.testing.assert_allclose(
            FeedbackSet.from_feedback([fb], 20.0).log_likelihood(omega), model[choice], rtol=1e-10, atol=1e-12
        )


def test_the_generic_oracle_says_about_equal_exactly_below_its_threshold():
    kind = io.get_interaction("weak-preference")  # nu = 2: a tie iff |r_i - r_j| < 2 log(2) / 20 = 0.0693
    domain = io.make_domain("parameter-estimation", dim=2)
    w = np.array([1.0, 0.0])
    for gap, want in ((0.06, 2), (0.08, 0), (-0.08, 1)):
        samples = io.TrajectorySet(phi=np.array([[0.5 + gap, 0.0], [0.5, 0.0], [0.1, 0.0]]))
        teacher = io.OracleTeacher(domain, w, n_trajectories=10)
        assert teacher.answer(kind.make_query(0, samples), np.random.default_rng(0)) == want


def test_weak_preferences_are_offered_when_named_and_learn():
    """Beyond the paper, so INQUIRE asks them only when named; named, its curve falls."""
    assert "weak-preference" not in io.make_domain("lds").interactions
    records, _ = run_experiment(
        _tiny(domain="pizza", n_queries=8, runs=4, agents=("weak-preferences-only",), n_trajectories=40)
    )
    first = np.mean([r["distance"] for r in records if r["query"] == 0])
    last = np.mean([r["distance"] for r in records if r["query"] == 8])
    assert last < 0.8 * first
    assert {r["answer"] for r in records if r["query"] > 0} <= {0, 1, 2}


# ------------------------------------------------------------------ skipping
def test_a_skipped_question_is_recorded_costs_its_cost_and_changes_no_belief():
    config = _tiny(teacher="noisy:correction.skip=1", agents=("corrections-only", "preferences-only"))
    records, timings = run_experiment(config)
    skipped = [r for r in records if r["agent"] == "corrections-only" and r["query"] > 0]
    assert skipped and all(r.get("skipped") == 1 and r["answer"] is None and r["answer_phi"] is None for r in skipped)
    assert [r["cumulative_cost"] for r in skipped[:3]] == [15.0, 30.0, 45.0]
    for run in (0, 1):  # the belief never moves: every estimate is the starting one
        rows = [r for r in records if r["agent"] == "corrections-only" and r["run"] == run]
        assert len({tuple(r["w_mean"]) for r in rows}) == 1
    assert [t["skips_correction"] for t in timings if t["agent"] == "corrections-only"] == [4, 4]
    assert not any("skipped" in r for r in records if r["agent"] == "preferences-only")


def test_skip_zero_changes_no_record_and_an_agent_learns_nothing_from_a_skip():
    base, _ = run_experiment(_tiny())
    same, _ = run_experiment(_tiny(teacher="noisy:skip=0"))
    assert same == base
    domain = io.make_domain("lds")
    agent = io.make_agent("inquire", domain, sizes=io.SampleSizes(n_trajectories=12, n_weights=6))
    rng = np.random.default_rng(0)
    before = agent.reset(rng)
    sel = agent.select(domain.random_state(rng), rng)
    assert agent.learn(sel.query, SKIP, rng) is before and agent.skips == [sel.query] and not agent.feedback


# ------------------------------------------------------------------ ranking of k (Plackett-Luce)
def _plackett_luce_loops(x, orders):
    """P(order | w) for the (k, M) rewards x, by plain loops in linear space."""
    out = np.zeros((len(orders), x.shape[1]))
    for o, order in enumerate(orders):
        for k in range(x.shape[1]):
            p = 1.0
            for j in range(len(order) - 1):
                p *= math.exp(x[order[j], k]) / sum(math.exp(x[order[i], k]) for i in range(j, len(order)))
            out[o, k] = p
    return out


@pytest.mark.parametrize("k", [2, 3, 4])
def test_ranking_probabilities_and_gains_equal_enumeration(k):
    rng = np.random.default_rng(k)
    phi, omega = rng.normal(size=(9, 3)), io.Belief.uniform(3, 6, rng).omega
    kind = io.get_interaction("ranking").with_options(k=k, candidates=5)
    r = io.reward_matrix(phi, omega, 1.5)
    log_p = kind.log_probabilities(r)
    sets = kind._sets(9)
    want = np.array([_plackett_luce_loops(r[list(s)], kind.orders) for s in sets])
    np.testing.assert_allclose(np.exp(log_p), want, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(io.acquisition.information_gain.gains(kind, r), enumerated_gain(want), rtol=1e-9)
    assert len(kind.orders) == math.factorial(k) and all(len(set(s)) == k for s in sets)


def test_greedy_candidates_find_the_best_triple_on_small_sets():
    """On N = 12 the best of every C(12, 3) = 220 triples, by enumeration, is among the 20
    greedy candidates (measured: 100 % of 40 draws at N = 12 and 16, 98 % at N = 20, the worst
    98 % of the best gain)."""
    from inquire_opt.core.interactions.ranking import _mutual_information, plackett_luce_log_probabilities

    kind = io.get_interaction("ranking")
    for seed in range(6):
        rng = np.random.default_rng(seed)
        domain = io.make_domain("pizza")
        samples = domain.sample_trajectories(domain.random_state(rng), 12, rng)
        r = io.reward_matrix(samples.phi, io.Belief.uniform(domain.dim, 20, rng).omega, 20.0)
        triples = np.array(list(itertools.combinations(range(12), 3)))
        every = _mutual_information(plackett_luce_log_probabilities(r[triples], kind.orders))
        greedy = io.acquisition.information_gain.gains(kind, r)
        assert greedy.max() == pytest.approx(every.max(), rel=1e-12)


def test_a_ranking_is_k_minus_1_likelihood_terms_equal_to_plackett_luce():
    rng = np.random.default_rng(8)
    domain = io.make_domain("parameter-estimation", dim=3)
    samples = domain.sample_trajectories(None, 10, rng)
    kind = io.get_interaction("ranking")
    omega = io.Belief.uniform(3, 7, rng).omega
    r = io.reward_matrix(samples.phi, omega, 20.0)
    kind.log_probabilities(r)
    q = kind.make_query(3, samples)
    for order in [(2, 0, 1), (0, 1, 2)]:
        made = kind.make_feedback(q, order, lambda: None)
        assert len(made) == 2
        got = FeedbackSet.from_feedback(made, 20.0).log_likelihood(omega)
        want = kind.query_log_probabilities(q, r)[kind.choice_of_answer(q, order)]
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)
    assert kind.parse_text("C > A > B", q) == (2, 0, 1) and kind.parse_answer({"order": [1, 2, 0]}, q, None) == (
        1,
        2,
        0,
    )
    with pytest.raises(ValueError):
        kind.parse_answer({"order": [1, 1, 0]}, q, None)
    teacher = io.OracleTeacher(domain, domain.random_weights(rng), n_trajectories=10)
    best_first = tuple(int(i) for i in np.argsort(-(q.trajectories.phi @ teacher.w_star)))
    assert teacher.answer(q, rng) == best_first  # the generic oracle: the order by reward


def test_rankings_learn_and_record_their_order():
    records, _ = run_experiment(
        _tiny(domain="pizza", n_queries=6, runs=3, agents=("rankings-only",), n_trajectories=30)
    )
    first = np.mean([r["distance"] for r in records if r["query"] == 0])
    last = np.mean([r["distance"] for r in records if r["query"] == 6])
    assert last < 0.8 * first
    asked = [r for r in records if r["query"] > 0]
    assert all(sorted(r["answer_order"]) == [0, 1, 2] and r["n_shown"] == 3 for r in asked)


def test_the_docs_example_of_a_new_type_runs_as_written(tmp_path):
    import re
    import subprocess
    import sys
    import textwrap

    text = (ROOT / "docs" / "interactions.rst").read_text()
    (block,) = [
        textwrap.dedent(m.group(1))
        for m in re.finditer(r"^\.\. code-block:: python\n\n((?:(?:    .*)?\n)+)", text, flags=re.M)
    ]
    done = subprocess.run(
        [sys.executable, "-c", block],
        capture_output=True,
        text=True,
        cwd=str(tmp_path),
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
        timeout=300,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "rule(s) passed" in done.stdout and "best-of-three" in done.stdout.splitlines()[-1]
