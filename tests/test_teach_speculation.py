"""The study app's speculation (inquire_opt.teach.speculation): the next query computed for both
answers of a two-answer question while the person looks, adopted only when it is what the
ordinary path computes.  A session's saved answers and records are the same byte for byte with
speculation on and off; a hit leaves the post-answer path no selection to run."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

from inquire_opt.teach.answers import learner_answer  # noqa: E402
from inquire_opt.teach.session import SessionRunner, StudyShared  # noqa: E402
from inquire_opt.teach.speculation import Speculator, two_answers  # noqa: E402
from inquire_opt.teach.study import Store, study_config  # noqa: E402
from inquire_opt.teach.views import make_view  # noqa: E402

SMALL = dict(n_trajectories=40, n_weights=12, n_queries=4, n_test_states=1)


def answer_of(query, k: int, think: float) -> dict:
    """The scripted person: a fixed answer of the query's type, after ``think`` seconds."""
    time.sleep(think)
    kind = query.interaction
    if kind == "preference":
        return {"choice": (k * 7 // 3) % 2}
    if kind == "binary":
        return {"choice": int(k % 3 == 0)}
    return {"controls": np.clip(np.asarray(query.trajectories[0].controls) * 0.5, -1, 1).tolist()}


def run_session(tmp_path, domain: str, agent: str, speculate: bool, think: float = 0.0, workers=None, **sizes):
    """A whole session driven through SessionRunner (sample sets drawn in ``workers``, a worker
    lane, else in a thread); (answers JSON, records JSON, timing, runner, post-answer seconds)."""
    config = study_config(domain, agents=(agent,), **{**SMALL, **sizes})
    store = Store(tmp_path / f"{domain}-{agent}-{speculate}-{workers is not None}.sqlite")
    store.create_study("s", config)
    session = store.create_session("s")
    view = make_view(config.make_domain())

    def decode(saved, query, dom):
        return learner_answer(saved, query, make_view(dom))

    runner = SessionRunner(
        StudyShared("s", config), session, store, decode, speculate=speculate, workers=workers
    ).start()
    post_answer, two = [], 0
    while True:
        assert runner.wait_ready(120)
        assert runner.error is None, runner.error
        if runner.done:
            break
        p = runner.pending
        runner.viewed(p.k)  # as the app's route does once it has rendered the page
        if speculate and two_answers(p.query):  # the person answers once the branches have started
            two += 1
            end = time.monotonic() + 30
            while runner.speculator.stats.started < 2 * two and time.monotonic() < end:
                time.sleep(0.01)
        saved = answer_of(p.query, p.k, think)
        t0 = time.perf_counter()
        runner.submit(p.k, saved, lambda pending: learner_answer(saved, pending.query, view))
        assert runner.wait_ready(120)
        post_answer.append(time.perf_counter() - t0)
    answers = [(a["k"], a["interaction"], a["answer"]) for a in store.answers(session.token)]
    records, timing = store.results(session.token)
    store.close()
    return json.dumps(answers), json.dumps(records), timing, runner, post_answer


@pytest.mark.parametrize(
    "domain,agent",
    [
        ("lds", "preferences-only"),
        ("pizza", "binary-only"),
        ("parameter-estimation", "preferences-only"),
        ("lds", "inquire"),
        ("pizza", "corrections-only"),
    ],
)
def test_records_are_the_same_with_and_without_speculation(tmp_path, domain, agent):
    off = run_session(tmp_path, domain, agent, speculate=False)
    on = run_session(tmp_path, domain, agent, speculate=True, think=0.3)
    assert on[0] == off[0]  # the answers saved, byte for byte
    assert on[1] == off[1]  # the learner's records, byte for byte
    assert "speculation_hits" not in off[2]
    kinds = [r["interaction"] for r in json.loads(on[1])[1:]]
    two = sum(k in ("preference", "binary") for k in kinds)
    # every two-answer question was speculated and its branch adopted (the person thought long enough)
    assert on[2]["speculation_hits"] == two
    assert on[2]["speculation_started"] == 2 * two
    if agent in ("preferences-only", "binary-only"):
        assert two == SMALL["n_queries"]
        # query 1 is selected by the ordinary path; every later one came from a branch
        assert on[2]["speculation_ordinary_selections"] == 1
        assert on[2]["speculation_select_hits"] == SMALL["n_queries"] - 1
        assert all(s < 0.05 for s in on[2]["query_select_seconds"][1:])  # no selection after the answer
    if agent == "corrections-only":  # nothing to speculate: every selection on the ordinary path
        assert on[2]["speculation_started"] == 0
        assert on[2]["speculation_ordinary_selections"] == SMALL["n_queries"]


def test_an_answer_before_the_branches_finish_waits_for_them_and_gives_the_same_records(tmp_path):
    off = run_session(tmp_path, "pizza", "preferences-only", speculate=False)
    on = run_session(tmp_path, "pizza", "preferences-only", speculate=True, think=0.0)  # answers at once
    assert (on[0], on[1]) == (off[0], off[1])
    # a branch still queued behind others' is dropped for the ordinary path (a miss), one running is waited for
    assert on[2]["speculation_hits"] + on[2]["speculation_misses"] == SMALL["n_queries"]
    assert on[2]["speculation_hits"] >= 1


def test_a_branch_is_refused_unless_query_answer_and_stream_match_and_a_hit_is_the_ordinary_result():
    """A branch answers the query it was started for, from the stream's state it was started at;
    a hit leaves the agent and its stream as the ordinary update and selection leave them."""
    import dataclasses

    from inquire_opt.core.domain import make_domain
    from inquire_opt.learning.agents import SampleSizes, make_agent
    from inquire_opt.running.seeds import rng_for

    config = study_config("pizza", agents=("preferences-only",), **SMALL)
    domain = make_domain("pizza")

    def fresh():
        agent = make_agent(
            "preferences-only",
            domain,
            sizes=SampleSizes(n_trajectories=40, n_weights=12),
            belief_sampler=config.make_belief_sampler(),
        )
        rng = rng_for(0, 1)
        agent.reset(rng)
        return agent, rng

    agent, rng = fresh()
    spec = Speculator(config.make_belief_sampler)
    spec.attach(agent, rng)
    state, nxt = domain.random_state(rng_for(0, 2)), domain.random_state(rng_for(0, 4))
    samples, later = (domain.sample_trajectories(s, 40, rng_for(0, j)) for s, j in ((state, 3), (nxt, 5)))
    query = agent.select(state, rng, samples=samples).query
    assert two_answers(query) == [0, 1]
    spec.start(query, nxt, lambda cancelled: later)
    spec.wait(60)
    rng.random()  # the stream moved after the branches started: no branch may be used
    agent.learn_many([(query, 1)], rng)
    assert (spec.stats.misses, spec.stats.hits) == (1, 0)
    spec.start(query, nxt, lambda cancelled: later)
    spec.wait(60)
    agent.learn_many([(dataclasses.replace(query), 0)], rng)  # another query object
    assert (spec.stats.misses, spec.stats.hits) == (2, 0)

    agent, rng = fresh()
    plain, plain_rng = fresh()
    spec = Speculator(config.make_belief_sampler)
    spec.attach(agent, rng)
    query = agent.select(state, rng, samples=samples).query
    plain_query = plain.select(state, plain_rng, samples=samples).query
    spec.start(query, nxt, lambda cancelled: later)
    spec.wait(60)
    belief = agent.learn_many([(query, 1)], rng)
    expected = plain.learn_many([(plain_query, 1)], plain_rng)
    assert spec.stats.hits == 1
    assert np.array_equal(belief.omega, expected.omega) and len(agent.feedback) == 1
    assert rng.bit_generator.state == plain_rng.bit_generator.state
    chosen, ordinary = agent.select(nxt, rng, samples=later), plain.select(nxt, plain_rng, samples=later)
    assert spec.stats.select_hits == 1 and spec.stats.ordinary_selections == 1  # only query 1's
    assert chosen.query.index == ordinary.query.index and chosen.values == ordinary.values
    assert rng.bit_generator.state == plain_rng.bit_generator.state


def test_the_next_query_after_a_preference_needs_no_learning_work_when_the_branch_hit(tmp_path):
    """N = 200, M = 30: with the person thinking, the post-answer path only adopts (well under a second)."""
    *_, timing, _, post = run_session(
        tmp_path, "lds", "preferences-only", speculate=True, think=1.5, n_trajectories=200, n_weights=30, n_queries=3
    )
    assert timing["speculation_select_hits"] == 2 and timing["speculation_hits"] == 3
    assert all(u < 0.05 for u in timing["query_update_seconds"])  # the update was adopted, not recomputed
    assert max(post[:-1]) < 0.5, post
