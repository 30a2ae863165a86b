"""Learning quality is a behaviour: small learning curves on every domain, fixed seeds.

These are the tests that would have caught the published linear-system anomaly (a
demonstration that taught nothing, an estimate that overfit): INQUIRE's mean
distance to w* after K queries must end below its start and below the same agent
asking random queries of the same types, under the paper's oracle (demonstrations
the best of the oracle's own sample set, Eq. 68) and under the optimiser's
demonstrations; and one demonstration must narrow the belief on the linear system
and the lander.  Measured values (seed 5, N = 60, M = 20, K = 6, 3 runs) are in
the comments; the bounds leave a margin for platform differences.
"""

from __future__ import annotations

import numpy as np
import pytest

import inquire_opt as io

SMALL = dict(n_trajectories=60, n_weights=20, n_queries=6, runs=3, n_test_states=2, performance="samples", seed=5)
FAST_OPTIONS = {"lander": {"pool_size": 40, "cem_iterations": 1, "cem_population": 8}, "lds": {"n_starts": 1}}
# the linear system needs a few more samples than the rest: at N = 60, M = 20 its decoupled
# closeness features are poorly covered and INQUIRE ends 0.247 from w* (0.150 at N = 200, M = 40)
SIZES = {"lds": dict(n_trajectories=200, n_weights=40)}


def _distances(domain: str, oracle: str, acquisition: str, agent: str = "inquire", **overrides) -> tuple[float, float]:
    """Mean distance to w* before any query and after the last, over the runs."""
    config = io.ExperimentConfig(
        domain=domain,
        agents=(agent,),
        acquisition=acquisition,
        domain_options=FAST_OPTIONS.get(domain, {}),
        teacher_options={"demonstration": oracle},
        **{**SMALL, **SIZES.get(domain, {}), **overrides},
    )
    records, _ = io.run_experiment(config)
    k = config.n_queries
    start = np.mean([r["distance"] for r in records if r["query"] == 0])
    end = np.mean([r["distance"] for r in records if r["query"] == k])
    return float(start), float(end)


# measured end distance (INQUIRE / random queries), start in parentheses:
# parameter estimation 0.143 / 0.242 (0.476); lds (N = 200, M = 40) 0.150 / 0.229 (0.396),
# optimal oracle 0.120;
# pizza 0.098 / 0.351 (0.717), optimal 0.101; lander 0.070 / 0.173 (0.467), optimal 0.096
CASES = [
    ("parameter-estimation", "samples"),
    ("lds", "samples"),
    ("lds", "optimal"),
    ("pizza", "samples"),
    ("pizza", "optimal"),
    ("lander", "samples"),
    pytest.param("lander", "optimal", marks=pytest.mark.slow),
]  # ~16 s; lander-samples stays in the default run


@pytest.mark.parametrize("domain,oracle", CASES)
def test_inquire_learns_faster_than_random_queries(domain, oracle):
    start, inquire = _distances(domain, oracle, "information-gain")
    _, random = _distances(domain, oracle, "random")
    assert inquire < 0.6 * start, f"INQUIRE did not learn on {domain}: {start:.3f} -> {inquire:.3f}"
    assert inquire < random - 0.02, f"INQUIRE {inquire:.3f} is not ahead of random queries {random:.3f} on {domain}"


def _spread_after_one_demonstration(domain: str, oracle: str, **agent_options) -> tuple[float, float]:
    config = io.ExperimentConfig(
        domain=domain,
        agents=("demo-only",),
        domain_options=FAST_OPTIONS.get(domain, {}),
        teacher_options={"demonstration": oracle},
        agent_options={"demo-only": agent_options},
        **{**SMALL, "n_queries": 1},
    )
    records, _ = io.run_experiment(config)
    before = np.mean([r["spread"] for r in records if r["query"] == 0])
    after = np.mean([r["spread"] for r in records if r["query"] == 1])
    return float(before), float(after)


# measured spread (mean distance of the samples to their mean), before -> after one
# demonstration of the paper's oracle: lds 0.964 -> 0.670, lander 0.969 -> 0.695
@pytest.mark.parametrize("domain", ["lds", "lander"])
def test_one_demonstration_narrows_the_belief(domain):
    before, after = _spread_after_one_demonstration(domain, "samples")
    assert after < before - 0.15, f"one demonstration left the belief on {domain} at {before:.3f} -> {after:.3f}"


# measured with the optimiser's demonstrations (seed 5): the default learner (c- = T)
# 0.964 -> 0.899; comparing the demonstration also with its own neighbourhood
# (demonstration_contrast="both", scale 0.1) 0.964 -> 0.758 (on the strongly coupled system
# of earlier versions: 0.888 against 0.604)
def test_a_learner_that_compares_optima_with_their_neighbourhood_profits_from_them():
    before, plain = _spread_after_one_demonstration("lds", "optimal")
    _, both = _spread_after_one_demonstration("lds", "optimal", demonstration_contrast="both")
    assert plain > before - 0.15  # a true optimum against random samples says little ...
    assert both < plain - 0.1  # ... against alternatives of its own quality it says more


def test_no_second_demonstration_from_a_state_when_demonstrations_are_optima():
    """With demonstrations modelled as optima, the same state gives the same answer again:
    INQUIRE asks at most one demonstration per state in the static condition (the paper's
    learner, c- = T with a fresh T' per answer, may ask again)."""

    def asked(**options):
        config = io.ExperimentConfig(
            domain="lds",
            agents=("inquire",),
            static_state=True,
            domain_options=FAST_OPTIONS["lds"],
            teacher_options={"demonstration": "optimal"},
            agent_options={"inquire": options},
            **{**SMALL, "n_queries": 8, "runs": 2},
        )
        records, _ = io.run_experiment(config)
        return [sum(r["interaction"] == "demonstration" for r in records if r["run"] == run) for run in range(2)]

    assert max(asked()) >= 2  # measured 3 and 2: the paper's learner repeats the optimum's demonstration
    assert all(n <= 1 for n in asked(demonstration_contrast="both"))
    assert all(n <= 1 for n in asked(repeat_demonstrations=False))
    with pytest.raises(io.ConfigurationError, match="demonstration_contrast"):
        io.make_agent("inquire", io.make_domain("lds"), type_options={"demonstration_contrast": "optimum"})


def test_binary_answers_read_by_the_gains_model_teach_more_than_table_1s_sets():
    """A positive binary answer means "q is in the top quarter of T'" (Eq. 72).  Read as a
    demonstration of q among T (Table 1's sets, ``binary_update="softmax"``) it claims
    too much and binary-only learning on the linear system stalls; read by the model the
    gain assumed (Eq. 8: q against the mean of T, the default) it keeps learning.
    Measured (seed 5, N = 60, M = 20, K = 10, 4 runs): distance AUC 3.16 against 3.80,
    last distance 0.262 against 0.363.  At the paper's scale (10 runs, lds changing, on the
    strongly coupled system of earlier versions): 4.95 against 6.39 (the paper: 4.91)."""

    def auc(update: str) -> float:
        config = io.ExperimentConfig(
            domain="lds",
            agents=("binary-only",),
            domain_options=FAST_OPTIONS["lds"],
            agent_options={"binary-only": {"binary_update": update}},
            **{**SMALL, "n_queries": 10, "runs": 4},
        )
        records, _ = io.run_experiment(config)
        return float(sum(np.mean([r["distance"] for r in records if r["query"] == k]) for k in range(11)))

    mean, softmax = auc("mean"), auc("softmax")
    assert mean < softmax - 0.3, f"binary-only AUC {mean:.2f} (mean) is not below {softmax:.2f} (softmax)"


@pytest.mark.parametrize("domain", ["parameter-estimation", "lds", "pizza"])
def test_binary_answers_judged_against_the_rest_of_the_query_set_still_teach(domain):
    """The default binary contrast is T \\ q (Table 1: the rest of the set q was chosen
    from), not N fresh samples (the original implementation).  It must keep binary-only
    learning, about as fast as with fresh samples.  Measured (seed 5, N = 60, M = 20,
    K = 10, 8 runs), AUC T \\ q / fresh and end / start distance with T \\ q:
    parameter estimation 4.31 / 3.95, 0.288 / 0.487; lds 3.23 / 3.11, 0.271 / 0.488;
    pizza 3.63 / 3.75, 0.144 / 0.542.  At the paper's scale (10 runs) binary-only's
    five-column mean went from 5.58 (fresh) to 5.42 (T \\ q)."""

    def curve(contrast: str) -> tuple[float, float, float]:
        config = io.ExperimentConfig(
            domain=domain,
            agents=("binary-only",),
            domain_options=FAST_OPTIONS.get(domain, {}),
            agent_options={"binary-only": {"binary_contrast": contrast}},
            **{**SMALL, "n_queries": 10, "runs": 8},
        )
        records, _ = io.run_experiment(config)
        mean = [np.mean([r["distance"] for r in records if r["query"] == k]) for k in range(11)]
        return float(sum(mean)), float(mean[0]), float(mean[-1])

    (auc, start, end), (fresh_auc, _, _) = curve("query"), curve("fresh")
    assert end < 0.7 * start, f"binary-only with T \\ q did not learn on {domain}: {start:.3f} -> {end:.3f}"
    assert auc < fresh_auc + 0.6, f"binary-only AUC {auc:.2f} with T \\ q, {fresh_auc:.2f} with fresh samples"


def test_in_the_static_state_the_papers_oracle_repeats_its_demonstration():
    """T' is "resampled for each query state" (Appendix B.2): from the static state every
    demonstration is the same trajectory, so demo-only stalls after its first one (the
    paper's demo-only: 4.26 static against 2.10 changing on the linear system), while
    INQUIRE turns to preferences.  Measured (seed 5, N = 200, M = 40, K = 8, 3 runs):
    demo-only 0.216 after one demonstration, 0.244 after eight, AUC 2.25; INQUIRE 1.74;
    preferences-only 2.34; with ``resample="query"`` demo-only gets 8 different
    demonstrations and reaches 0.157 (AUC 1.81)."""

    def run(agent: str, **teacher):
        config = io.ExperimentConfig(
            domain="lds",
            agents=(agent,),
            static_state=True,
            domain_options=FAST_OPTIONS["lds"],
            teacher_options=teacher,
            **{**SMALL, **SIZES["lds"], "n_queries": 8},
        )
        records, _ = io.run_experiment(config)
        curve = [np.mean([r["distance"] for r in records if r["query"] == k]) for k in range(9)]
        demos = {str(r["answer_phi"]) for r in records if r["run"] == 0 and r["interaction"] == "demonstration"}
        return curve, len(demos)

    demo, distinct = run("demo-only")
    assert distinct == 1 and demo[-1] > demo[1] - 0.01
    fresh, distinct_fresh = run("demo-only", resample="query")
    assert distinct_fresh == 8 and fresh[-1] < demo[-1] - 0.04
    inquire, _ = run("inquire")
    preferences, _ = run("preferences-only")
    assert sum(inquire) < sum(demo) - 0.2 and sum(inquire) < sum(preferences) - 0.2
