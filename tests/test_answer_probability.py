"""Answer probability per type (a Beta posterior), selection by p_i * gain_i, and costs fitted from answer times."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.costs import PAPER_COSTS, fit_costs, parse_costs
from inquire_opt.core.types import SKIP
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import SampleSizes, make_agent
from inquire_opt.learning.answers import AnswerAwareAgent, AnswerModel
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import run_experiment
from inquire_opt.teach.export import study_costs


def test_beta_update_by_hand():
    model = AnswerModel(["correction", "binary"], prior=0.8, strength=5)  # Beta(4, 1)
    assert model.parameters("correction") == pytest.approx((4.0, 1.0)) and model.probability("binary") == 0.8
    model.update("correction", True)
    model.update("correction", False)
    model.update("correction", False)
    assert model.parameters("correction") == pytest.approx((5.0, 3.0))
    assert model.probability("correction") == pytest.approx(5 / 8) and model.probability("binary") == 0.8
    model.reset()
    assert model.probability("correction") == 0.8
    with pytest.raises(ConfigurationError, match="knows the types"):
        model.update("preference", True)


@pytest.mark.parametrize(
    "prior, strength, words",
    [
        (1.0, 2, "strictly between"),
        (0.0, 2, "strictly between"),
        (0.5, 0, "> 0"),
        (0.5, math.inf, "finite"),
        ("x", 2, "finite"),
    ],
)
def test_bad_priors_are_refused(prior, strength, words):
    with pytest.raises(ConfigurationError, match=words):
        AnswerModel(["binary"], prior=prior, strength=strength)


def _agent(name, **options):
    domain = io.make_domain("lds")
    agent = make_agent(
        name, domain, costs=dict(PAPER_COSTS), sizes=SampleSizes(n_trajectories=16, n_weights=10), **options
    )
    rng = np.random.default_rng(1)
    agent.reset(rng)
    return domain, agent, rng


def test_a_skip_changes_no_belief_only_the_answer_model():
    domain, agent, rng = _agent("inquire-answers", answer_prior=0.5, answer_strength=2)
    state = domain.random_state(rng)
    selection = agent.select(state, rng)
    before = agent.belief
    assert agent.learn(selection.query, SKIP, rng) is before
    assert not agent.feedback and agent.skips == [selection.query]
    kind = selection.query.interaction
    assert agent.answers.parameters(kind) == pytest.approx((1.0, 2.0)) and agent.answer_probability(
        kind
    ) == pytest.approx(1 / 3)


@pytest.mark.parametrize("name, weighted", [("inquire-answers", False), ("inquire-weighted-answers", True)])
def test_the_type_is_chosen_by_answer_probability_times_gain(name, weighted):
    domain, agent, rng = _agent(name)
    plain = make_agent(
        "inquire-weighted" if weighted else "inquire",
        domain,
        costs=dict(PAPER_COSTS),
        sizes=SampleSizes(n_trajectories=16, n_weights=10),
    )
    plain.reset(np.random.default_rng(1), initial=agent.belief)
    state = domain.random_state(rng)
    samples = domain.sample_trajectories(state, 16, rng)
    first = plain.select(state, rng, samples=samples).query.interaction
    for _ in range(6):  # the plain agent's favourite is declined again and again
        agent.answers.update(first, False)
    selection = agent.select(state, rng, samples=samples)
    p = {t: agent.answer_probability(t) for t in selection.values}
    scale = {t: math.log(PAPER_COSTS[t]) if weighted else 1.0 for t in selection.values}
    scores = {t: p[t] * v / scale[t] for t, v in selection.values.items()}
    assert selection.query.interaction == max(scores, key=scores.get) != first
    assert selection.score == pytest.approx(scores[selection.query.interaction])


def _tiny(**kw):
    base = dict(
        domain="lds",
        n_trajectories=20,
        n_weights=10,
        n_queries=8,
        runs=2,
        n_test_states=1,
        seed=5,
        teacher="noisy:correction.skip=1",
    )
    return ExperimentConfig(**{**base, **kw})


def test_an_agent_that_learns_skips_stops_asking_the_declined_type():
    records, timings = run_experiment(_tiny(agents=("corrections-only", "inquire", "inquire-answers")))
    asked = {
        a: [r["interaction"] for r in records if r["agent"] == a and r["query"] > 0]
        for a in ("inquire", "inquire-answers")
    }
    plain_c, aware_c = asked["inquire"].count("correction"), asked["inquire-answers"].count("correction")
    assert aware_c <= plain_c and aware_c < len(asked["inquire-answers"])
    # inquire-answers shares inquire's streams: the same first question, the same skip draw
    first = [r for r in records if r["query"] == 1 and r["agent"] in ("inquire", "inquire-answers") and r["run"] == 0]
    assert first[0]["interaction"] == first[1]["interaction"] and first[0].get("skipped") == first[1].get("skipped")


def test_answer_model_options_reach_the_agent_and_default_records_stay():
    config = _tiny(
        agents=("inquire-answers",),
        agent_options={"inquire-answers": {"answer_prior": 0.999, "answer_strength": 1000}},
        teacher="oracle",
    )
    near_one, _ = run_experiment(config)
    plain, _ = run_experiment(_tiny(agents=("inquire",), teacher="oracle"))
    # an oracle never skips: p stays above 0.999, too close to 1 to change the choice of type here
    assert [r["interaction"] for r in near_one] == [r["interaction"] for r in plain]
    agent = make_agent(
        "inquire-answers", io.make_domain("lds"), answer_prior=0.3, sizes=SampleSizes(n_trajectories=16, n_weights=8)
    )
    assert isinstance(agent, AnswerAwareAgent) and agent.answer_probability("binary") == pytest.approx(0.3)


# ------------------------------------------------------------------ costs from answer times
def test_costs_fitted_from_median_answer_times_by_hand():
    costs = fit_costs({"preference": [3, 4, 5], "correction": [10, 20], "binary": [2, None, 0]})
    # medians 4, 15, 2 (mean 7); the paper's mean cost of the three types is (10 + 15 + 5) / 3 = 10
    assert costs == pytest.approx({"preference": 40 / 7, "correction": 150 / 7, "binary": 20 / 7})
    with pytest.raises(ConfigurationError, match="no answer time"):
        fit_costs({"binary": [0]})
    with pytest.raises(ConfigurationError, match="> 1"):
        fit_costs({"binary": [1], "correction": [100]})  # binary would cost 10 / 101 * ...: below 1


def test_costs_file_from_a_study_export_is_read_by_costs_at_file(tmp_path):
    records = [
        {"query": q, "interaction": t, "answer_seconds": s}
        for q, (t, s) in enumerate(
            [("", ""), ("binary", 2.0), ("correction", 12.0), ("correction", 18.0), ("binary", 4.0), ("binary", "")]
        )
    ]
    fitted = study_costs(records)
    assert fitted["median_seconds"] == {"binary": 3.0, "correction": 15.0} and fitted["answers"] == {
        "binary": 2,
        "correction": 2,
    }
    path = tmp_path / "costs.json"
    path.write_text(json.dumps(fitted))
    costs = parse_costs(f"@{path}")
    assert costs["binary"] == pytest.approx(10 * 3 / 9) and costs["correction"] == pytest.approx(10 * 15 / 9)
    assert costs["preference"] == PAPER_COSTS["preference"]  # a type the file does not name keeps the paper's
    (tmp_path / "plain.json").write_text(json.dumps({"binary": 3}))
    assert parse_costs(f"@{tmp_path / 'plain.json'}")["binary"] == 3.0
    (tmp_path / "bad.json").write_text("[1, 2]")
    for spec, words in [
        (f"@{tmp_path / 'bad.json'}", "not a {type: cost}"),
        (f"@{tmp_path / 'none.json'}", "cannot read"),
    ]:
        with pytest.raises(ConfigurationError, match=words):
            parse_costs(spec)
    assert study_costs([{"query": 1, "interaction": "binary", "answer_seconds": ""}]) is None
