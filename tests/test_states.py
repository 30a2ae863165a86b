"""Choosing the query state too (inquire_opt.learning.states): the S = 1 records are INQUIRE's,
identical candidates choose as one state does, and the chosen state maximises Eq. 10 over
(state, type, query), checked against a brute-force loop over the dense gains."""

from __future__ import annotations

import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.acquisition.base import InformationGain
from inquire_opt.acquisition.information_gain import reward_matrix
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import SampleSizes, make_agent
from inquire_opt.learning.states import StateSelectingAgent, choose_state
from inquire_opt.running.records import QUERY_FIELDS, RECORD_FIELDS

COSTS = {"demonstration": 20.0, "preference": 10.0, "correction": 15.0, "binary": 5.0}


def _small(domain: str, agents, **kw) -> io.ExperimentConfig:
    return io.ExperimentConfig(
        domain=domain,
        agents=tuple(agents),
        n_trajectories=40,
        n_weights=12,
        n_queries=4,
        runs=2,
        n_test_states=2,
        seed=11,
        **kw,
    )


def _by_unit(records, agent):
    return {(r["task"], r["run"], r["query"]): r for r in records if r["agent"] == agent}


@pytest.mark.parametrize("domain", ["lds", "pizza"])
def test_with_one_state_the_records_are_inquires(domain):
    config = _small(domain, ("inquire", "inquire-s4"), agent_options={"inquire-s4": {"states": 1}})
    records, _ = io.run_experiment(config)
    plain, chooser = _by_unit(records, "inquire"), _by_unit(records, "inquire-s4")
    assert plain.keys() == chooser.keys()
    columns = [c for c in RECORD_FIELDS + QUERY_FIELDS if c != "agent"]
    for key, row in plain.items():
        assert {c: row.get(c) for c in columns} == {c: chooser[key].get(c) for c in columns}, key
        if key[2] > 0:
            assert chooser[key]["state_index"] == 0 and chooser[key]["state_candidates"] == 1


def test_other_agents_are_asked_from_the_first_candidate():
    """Adding a state-choosing agent changes no other agent's records."""
    alone, _ = io.run_experiment(_small("lds", ("inquire", "preferences-only")))
    beside, _ = io.run_experiment(_small("lds", ("inquire", "inquire-s4", "preferences-only")))
    for agent in ("inquire", "preferences-only"):
        a, b = _by_unit(alone, agent), _by_unit(beside, agent)
        assert a.keys() == b.keys()
        for key in a:
            assert a[key]["distance"] == b[key]["distance"] and a[key]["shown"] == b[key]["shown"]
    chosen = [r for r in beside if r["agent"] == "inquire-s4" and r["query"] > 0]
    assert {r["state_candidates"] for r in chosen} == {4}
    assert len({r["state_index"] for r in chosen}) > 1  # it does choose other states
    for r in chosen:  # the domain's description of the states: lds, the distance of x0 to the goal
        assert r["state_summary"] > 0 and r["state_summary_mean"] > 0


def _agent(domain, states, weighted, seed=0):
    agent = make_agent(
        "inquire-weighted-s4" if weighted else "inquire-s4",
        domain,
        costs=COSTS if weighted else None,
        sizes=SampleSizes(n_trajectories=30, n_weights=10),
        states=states,
    )
    agent.reset(np.random.default_rng(seed))
    return agent


@pytest.mark.parametrize("weighted", [False, True])
def test_identical_candidates_choose_as_one_state(weighted):
    domain = io.ExperimentConfig(domain="lds").resolve().make_domain()
    rng = np.random.default_rng(3)
    state = domain.random_state(rng)
    samples = domain.sample_trajectories(state, 30, rng)
    one = _agent(domain, 1, weighted).select(state, np.random.default_rng(5), samples=samples)
    index, many = _agent(domain, 4, weighted).select_state([(state, samples)] * 4, np.random.default_rng(5))
    assert index == 0
    assert many.query.interaction == one.query.interaction and many.value == one.value
    assert np.array_equal(many.query.trajectories.phi, one.query.trajectories.phi)


@pytest.mark.parametrize("weighted", [False, True])
@pytest.mark.parametrize("domain_name", ["lds", "pizza"])
def test_the_chosen_state_maximises_the_criterion(domain_name, weighted):
    """Brute force: every (state, type, query) scored by the dense gain (Eq. 9) over log cost
    (Eq. 10); the agent's choice is the maximum."""
    domain = io.ExperimentConfig(domain=domain_name).resolve().make_domain()
    gain = InformationGain()
    for seed in range(3):
        rng = np.random.default_rng(100 + seed)
        agent = _agent(domain, 5, weighted, seed)
        # a belief that has seen an answer, so the gains differ by state
        state0 = domain.random_state(rng)
        first = agent.select(state0, rng, samples=domain.sample_trajectories(state0, 30, rng))
        teacher = io.OracleTeacher(domain, domain.random_weights(rng))
        agent.learn(first.query, teacher.answer(first.query, rng), rng)
        offered = []
        for _ in range(5):
            s = domain.random_state(rng)
            offered.append((s, domain.sample_trajectories(s, 30, rng)))
        best = (-math.inf, None, None, None)
        for i, (_, samples) in enumerate(offered):
            r = reward_matrix(samples.phi, agent.belief.omega, agent.beta)
            for t in agent.types:
                v = gain.dense(t, r)
                q = int(np.argmax(v))
                score = v[q] / math.log(COSTS[t.name]) if weighted else v[q]
                if score > best[0] + 1e-12:
                    best = (score, i, t.name, q)
        index, selection = agent.select_state(offered, np.random.default_rng(0))
        assert (index, selection.query.interaction) == best[1:3]
        assert selection.score == pytest.approx(best[0], rel=1e-6)


def test_bad_state_options_are_refused():
    lds = io.ExperimentConfig(domain="lds").resolve().make_domain()
    with pytest.raises(ConfigurationError, match="states"):
        _agent(lds, 0, False)
    pe = io.ExperimentConfig(domain="parameter-estimation").resolve().make_domain()
    with pytest.raises(ConfigurationError, match="no query state"):
        make_agent("inquire-s4", pe, sizes=SampleSizes(n_trajectories=30, n_weights=10))
    agent = _agent(lds, 4, False)
    state = lds.random_state(np.random.default_rng(0))
    with pytest.raises(ConfigurationError, match="offered 2"):
        agent.select_state(
            [(state, lds.sample_trajectories(state, 30, np.random.default_rng(0)))] * 2, np.random.default_rng(0)
        )
    with pytest.raises(ConfigurationError, match="at least one"):
        choose_state(agent, [], np.random.default_rng(0))
    assert isinstance(agent, StateSelectingAgent)


def test_the_report_has_the_state_study_table_and_figure(tmp_path):
    from inquire_opt.reporting.report import write_report

    config = _small("lds", ("inquire", "inquire-s4", "preferences-only"))
    records, timings = io.run_experiment(config)
    records = [{"condition": "lds_changing", **r} for r in records]
    timings = [{"condition": "lds_changing", **t} for t in timings]
    out = write_report(tmp_path, records, timings, configs={"lds_changing": {"domain": "lds"}})
    table = (tmp_path / "states.md").read_text()
    row = next(line for line in table.splitlines() if line.startswith("| Linear system"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "INQUIRE" and cells[4].startswith("preferences-only")
    aucs = {a: sum(r["distance"] for r in records if r["agent"] == a) / config.runs for a in ("inquire", "inquire-s4")}
    assert float(cells[2]) == pytest.approx(aucs["inquire"], abs=0.006)
    assert float(cells[3].split()[0]) == pytest.approx(aucs["inquire-s4"], abs=0.006)
    assert (tmp_path / "figures" / "states.png").is_file() and tmp_path / "figures" / "states.png" in out["figures"]
    plain = tmp_path / "plain"
    write_report(plain, [r for r in records if r["agent"] != "inquire-s4"], figures=False)
    assert not (plain / "states.md").exists()


def test_a_column_with_fewer_runs_is_compared_on_the_same_runs():
    from inquire_opt.reporting.states import states_markdown

    config = _small("lds", ("inquire", "inquire-s4"))
    records, _ = io.run_experiment(config)
    records = [{"condition": "lds_changing", **r} for r in records]
    fewer = [r for r in records if r["agent"] == "inquire" or r["run"] == 0]  # S = 4: run 0 only

    def auc(agent, runs):
        rows = [r for r in fewer if r["agent"] == agent and r["run"] in runs]
        return sum(r["distance"] for r in rows) / len(runs)

    row = next(line for line in states_markdown(fewer).splitlines() if line.startswith("| Linear system"))
    cell = [c.strip() for c in row.strip("|").split("|")][3]
    assert float(cell.split()[0]) == pytest.approx(auc("inquire-s4", (0,)), abs=0.006)
    assert "(1 runs;" in cell and cell.endswith("on the same 1)")
    change, before = cell.split("; ")[1].split(" from S = 1's ")
    assert float(before.split()[0]) == pytest.approx(auc("inquire", (0,)), abs=0.006)
    assert float(change) == pytest.approx(auc("inquire-s4", (0,)) - auc("inquire", (0,)), abs=0.011)
    assert auc("inquire", (0,)) != pytest.approx(auc("inquire", (0, 1)), abs=0.01)  # the pairing matters here
    full = next(line for line in states_markdown(records).splitlines() if line.startswith("| Linear system"))
    assert "runs;" not in full


@pytest.mark.parametrize("static", [False, True])
def test_candidate_states_come_from_the_seed_and_grow_by_prefix(static):
    from inquire_opt.running.experiment import candidate_states, query_states

    config = _small("pizza", ("inquire",), static_state=static).resolve()
    domain = config.make_domain()
    four = candidate_states(config, domain, 0, 1, 4)
    sixteen = candidate_states(config, domain, 0, 1, 16)
    assert len(four) == config.n_queries and all(len(c) == 3 for c in four)
    for k in range(config.n_queries):
        assert [s.toppings.tolist() for s in sixteen[k][:3]] == [s.toppings.tolist() for s in four[k]]
    again = candidate_states(config, domain, 0, 1, 4)
    assert [s.toppings.tolist() for c in again for s in c] == [s.toppings.tolist() for c in four for s in c]
    firsts = [c[0].toppings.tolist() for c in four]
    assert (len({str(f) for f in firsts}) == 1) == static  # static: the same S states at every query
    own = query_states(config, domain, 0, 1)[0].toppings.tolist()
    assert own not in firsts  # the extra candidates are other states than the run's own


def test_a_campaign_leaves_state_choosers_out_of_stateless_domains():
    from inquire_opt.running.config import CampaignConfig, Condition

    campaign = CampaignConfig(
        (Condition("parameter-estimation"), Condition("lds")),
        ("inquire", "inquire-s4"),
        {"n_trajectories": 30, "n_weights": 10, "n_queries": 2, "runs": 1},
    )
    experiments = campaign.experiments()
    assert experiments["parameter_estimation"].agents == ("inquire",)
    assert experiments["lds_changing"].agents == ("inquire", "inquire-s4")
