"""One unit of Algorithm 3 (an agent on one task's run), in parts that each do one thing.

:func:`inquire_opt.running.experiment.run_unit` is the public entry; it builds a
:class:`UnitRun` and runs it.  The constructor sets the unit up (its domain, task data,
query states and sample sets, its three generators, the agent, the teacher and the
starting belief); :meth:`UnitRun.run` records the belief before any query and then asks
batch after batch until K queries are asked or a stopping rule fires: each batch is
selected (:meth:`UnitRun._select`), asked of the teacher (:meth:`UnitRun._ask`), learned
from (:meth:`UnitRun._update`) and recorded (:meth:`UnitRun._log`); :meth:`UnitRun.timing`
reports the clocks and counters.  The draws are those of the single function it replaced,
in the same order, so the records are unchanged.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from inquire_opt.core.costs import cost_of
from inquire_opt.core.metrics import distance, performance
from inquire_opt.core.types import SKIP, Belief
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import SampleSizes, TeacherModel, agent_spec, make_agent
from inquire_opt.learning.asking import AskingOptions
from inquire_opt.learning.batch import select_batch
from inquire_opt.learning.stopping import Stopping
from inquire_opt.running.guard import guard_domain, guard_teacher
from inquire_opt.running.records import QueryRecord, query_columns
from inquire_opt.running.seeds import SeedKey, agent_key, rng_for, seed_sequence
from inquire_opt.running.tasks import TaskData, _candidates, candidate_states, prepare_run, prepare_task, query_states
from inquire_opt.teachers.oracle import CommonSamples

__all__ = ["UnitRun"]


class UnitRun:
    """The state of one unit while it runs (see the module's docstring and
    :func:`~inquire_opt.running.experiment.run_unit` for the arguments)."""

    def __init__(
        self,
        config,
        unit,
        *,
        domain=None,
        task_cache: dict | None = None,
        run_samples: list | None = None,
        belief_sampler=None,
        on_query=None,
        oracle_samples: dict | None = None,
        on_agent: Callable[[Any, np.random.Generator], None] | None = None,
    ) -> None:
        self.t0 = time.perf_counter()
        self.config, self.unit, self.on_query, self.oracle_samples = config, unit, on_query, oracle_samples
        self.domain = guard_domain(domain or config.make_domain(), config.domain)
        cache = task_cache if task_cache is not None else {}
        if unit.task not in cache:
            cache[unit.task] = prepare_task(config, unit.task, self.domain)
        self.task: TaskData = cache[unit.task]
        self.states = query_states(config, self.domain, unit.task, unit.run)
        self.samples = run_samples if run_samples is not None else prepare_run(config, unit.task, unit.run, self.domain)
        if len(self.samples) != len(self.states):
            raise ConfigurationError(
                f"run_samples holds {len(self.samples)} sample sets for {len(self.states)} queries"
            )
        self.agent_rng, self.teacher_rng, self.eval_rng = self._generators()
        self.agent = self._make_agent(belief_sampler)
        self.stats_before = dict(getattr(self.domain, "stats", {}))
        self.teacher = self._make_teacher()
        self.belief = self._start()
        if on_agent is not None:
            on_agent(self.agent, self.agent_rng)
        self.records: list[dict] = []
        self.cumulative = 0.0
        self.select_times: list[float] = []
        self.update_times: list[float] = []
        self.candidate_seconds = 0.0  # drawing the extra candidates' sample sets (not in the selection's clock)
        self.k = self.n_batches = 0

    # ------------------------------------------------------------------ set-up
    def _generators(self) -> tuple[np.random.Generator, ...]:
        """The agent's, the teacher's and the evaluation's generators (key ``(AGENT, task, run, crc32)``)."""
        unit = self.unit
        stream = agent_spec(unit.agent).stream or unit.agent  # an agent paired with another shares its streams
        seq = seed_sequence(self.config.seed, SeedKey.AGENT, unit.task, unit.run, agent_key(stream))
        return tuple(np.random.Generator(np.random.PCG64(s)) for s in seq.spawn(3))

    def _make_agent(self, belief_sampler):
        config = self.config
        return make_agent(
            self.unit.agent,
            self.domain,
            costs=config.costs,
            sizes=SampleSizes(n_trajectories=config.n_trajectories, n_weights=config.n_weights),
            teacher_model=TeacherModel(beta=config.beta),
            belief_sampler=belief_sampler if belief_sampler is not None else config.make_belief_sampler(),
            acquisition=config.acquisition,
            interactions=config.interactions,
            options=config.agent_options.get(self.unit.agent, {}),
        )

    def _make_teacher(self):
        config, unit = self.config, self.unit
        teacher = guard_teacher(config.make_teacher(self.domain, self.task.w_star), config.teacher)
        if callable(getattr(teacher, "share_samples", None)):  # the oracle: T' common to the run's agents
            common = (SeedKey.ORACLE_SAMPLES, unit.task, unit.run)
            teacher.share_samples(CommonSamples(config.seed, common, cache=self.oracle_samples))
        return teacher

    def _start(self) -> Belief:
        """The agent reset to the run's starting belief: every agent of a run begins from the same
        belief (key ``(INITIAL_BELIEF, task, run)``)."""
        start = rng_for(self.config.seed, SeedKey.INITIAL_BELIEF, self.unit.task, self.unit.run)
        initial = Belief.uniform(self.domain.dim, self.config.n_weights, start)
        return self.agent.reset(self.agent_rng, initial=initial)

    # ------------------------------------------------------------------ records
    def _test_rewards(self, w_hat: np.ndarray) -> np.ndarray:
        """The true reward of what ``w_hat`` picks in each test state."""
        task = self.task
        if task.test_phi is not None:  # performance="samples": the best of each test state's set under w_hat
            return np.array([phi[int(np.argmax(phi @ w_hat))] @ task.w_star for phi in task.test_phi])
        return np.array(
            [self.domain.optimal_trajectory(s, w_hat, self.eval_rng).reward(task.w_star) for s in task.test_states]
        )

    def _performances(self, estimates: dict) -> dict:
        """Each estimate's performance per test state (the two coincide before any feedback: one
        optimiser pass per test state, not two)."""
        task = self.task
        perfs = {"mean": performance(self._test_rewards(estimates["mean"]), task.reward_min, task.reward_max)}
        same = np.array_equal(estimates["mean"], estimates["fit"])
        perfs["fit"] = (
            perfs["mean"]
            if same
            else performance(self._test_rewards(estimates["fit"]), task.reward_min, task.reward_max)
        )
        return perfs

    def record(
        self,
        k: int,
        interaction: str,
        gain: float,
        cost: float,
        cumulative: float,
        belief: Belief,
        selection=None,
        answer=None,
    ) -> dict:
        """The record of query ``k`` (0: before any query); its columns are
        :mod:`inquire_opt.running.records`'."""
        unit, w_star, estimate = self.unit, self.task.w_star, self.config.estimate
        estimates = {"mean": belief.mean, "fit": belief.w_hat}
        perfs = self._performances(estimates)
        perf = perfs[estimate]
        return {
            "agent": unit.agent,
            "task": unit.task,
            "run": unit.run,
            "query": k,
            "interaction": interaction,
            "gain": gain,
            "cost": cost,
            "cumulative_cost": cumulative,
            "distance": distance(estimates[estimate], w_star),
            "performance": float(perf.mean()),
            "above_optimum": int(np.count_nonzero(perf > 1 + 1e-9)),
            "spread": belief.spread,
            "estimate_status": belief.info.get("estimate_status", ""),
            "distance_mean": distance(estimates["mean"], w_star),
            "distance_fit": distance(estimates["fit"], w_star),
            "performance_mean": float(perfs["mean"].mean()),
            "performance_fit": float(perfs["fit"].mean()),
            "estimate_iterations": int(belief.info.get("estimate_iterations", 0)),
            **query_columns(selection, answer, belief, w_star),
            # an agent with per-type betas (betas="estimate" or a mapping): each type's beta after query k
            **({"betas": json.dumps(belief.info["betas"], sort_keys=True)} if "betas" in belief.info else {}),
        }

    # ------------------------------------------------------------------ the loop
    def run(self) -> tuple[list[dict], dict]:
        """The unit's K + 1 records (or fewer, when a stopping rule ends it) and its timing."""
        config, unit = self.config, self.unit
        self.records = [self.record(0, "", 0.0, 0.0, 0.0, self.belief)]
        self.choosing = callable(getattr(self.agent, "select_state", None))  # chooses its query state too
        self.extra = (
            candidate_states(config, self.domain, unit.task, unit.run, self.agent.n_states) if self.choosing else None
        )
        self.asking = AskingOptions.from_mapping(config.asking)
        if self.choosing and self.asking.batch > 1:
            raise ConfigurationError(f"{unit.agent} chooses its query state: it asks one question at a time (batch 1)")
        self.stopping = Stopping(self.asking.stop)
        self.stopping.start(self.belief)
        while self.k < len(self.states) and self.stopping.reason is None:
            batch, seconds, choice = self._select()
            asked = self._ask(batch)
            beliefs, update_seconds = self._update(asked)
            self._log(asked, beliefs, seconds, update_seconds, choice)
        if self.stopping:  # why the run ended, in its last record and its timing
            self.records[-1]["stop"] = self.stopping.reason or "queries"
        return self.records, self.timing()

    def _select(self) -> tuple[list, float, tuple | None]:
        """The next batch, as (sample set index, selection) pairs, the seconds selection took, and for
        an agent that chooses its query state (index chosen, candidates offered, their summaries)."""
        k, states, samples, agent, asking = self.k, self.states, self.samples, self.agent, self.asking
        state, sample_set = states[k], samples[k]
        choice = None
        if self.choosing:
            assert self.extra is not None  # run() draws the candidate states of every agent that chooses
            tc = time.perf_counter()
            offered = _candidates(
                self.config, self.domain, self.unit, k, state, sample_set, self.extra[k], self.oracle_samples
            )
            summaries = [self.domain.describe_state(s) for s, _ in offered]
            self.candidate_seconds += time.perf_counter() - tc
        ts = time.perf_counter()
        if self.choosing:
            index, selection = agent.select_state(offered, self.agent_rng)
            batch = [(k, selection)]
            choice = (index, offered, summaries)
        elif asking.batch == 1:
            batch = [(k, agent.select(state, self.agent_rng, samples=sample_set))]
        else:  # B questions from the batch's B query states' sample sets, pooled
            chunk = range(k, min(k + asking.batch, len(states)))
            picked = select_batch(
                agent,
                [(states[i], samples[i]) for i in chunk],
                len(chunk),
                self.agent_rng,
                method=asking.batch_method,
                scenarios=asking.batch_scenarios,
            )
            batch = [(chunk[j], sel) for j, sel in picked]
        return batch, time.perf_counter() - ts, choice

    def _ask(self, batch: list) -> list[tuple]:
        """The teacher's answers to the batch, until a stopping rule says not to ask: (selection,
        answer, cost, cumulative cost, sample set index) each."""
        costs, stopping = self.config.costs, self.stopping
        asked = []
        for position, (set_index, selection) in enumerate(batch):
            cost = cost_of(costs, selection.query.kind)  # a skipped question costs its cost too
            if stopping and stopping.before(
                selection.values if position == 0 else None,
                self.agent.answer_probability,
                lambda name: cost_of(costs, name),
                cost,
                self.cumulative,
            ):
                break
            answer = self.teacher.answer(selection.query, self.teacher_rng)
            self.cumulative += cost
            asked.append((selection, answer, cost, self.cumulative, set_index))
        return asked

    def _update(self, asked: list[tuple]) -> tuple[list[Belief], float]:
        """The agent learns from the batch's answers at once: the belief shown with each answered
        query (it changes once, after the batch) and the seconds the update took."""
        tu = time.perf_counter()
        beliefs: list[Belief] = []
        if asked:
            self.n_batches += 1
            before = self.belief
            self.belief = self.agent.learn_many([(sel.query, answer) for sel, answer, *_ in asked], self.agent_rng)
            beliefs = [before] * (len(asked) - 1) + [self.belief]
            if self.stopping:
                self.stopping.after(self.belief, any(a is not SKIP for _, a, *_ in asked))
        return beliefs, time.perf_counter() - tu

    def _log(
        self, asked: list[tuple], beliefs: list[Belief], seconds: float, update_seconds: float, choice: tuple | None
    ) -> None:
        """A record per answered query, its clocks, and ``on_query``."""
        unit = self.unit
        for position, ((selection, answer, cost, total, set_index), shown) in enumerate(zip(asked, beliefs)):
            self.k += 1
            self.select_times.append(seconds if position == 0 else 0.0)  # the batch's clock on its first and last
            self.update_times.append(update_seconds if position == len(asked) - 1 else 0.0)
            record = self.record(
                self.k, selection.query.interaction, selection.value, cost, total, shown, selection, answer
            )
            if self.asking.batch > 1:  # which batch, and which query state's sample set T the query came from
                record.update(batch=self.n_batches, batch_set=set_index + 1)
            if choice is not None:  # which of the S candidates it chose, and what the domain says of them
                index, offered, summaries = choice
                known = None not in summaries
                record.update(
                    state_index=index,
                    state_candidates=len(offered),
                    state_summary=summaries[index] if known else None,
                    state_summary_mean=float(np.mean(summaries)) if known else None,
                )
            self.records.append(record)
            if self.on_query is not None:
                self.on_query(
                    QueryRecord(
                        unit.agent,
                        unit.task,
                        unit.run,
                        self.k,
                        selection,
                        answer,
                        shown,
                        record,
                        self.select_times[-1],
                        self.update_times[-1],
                    )
                )

    # ------------------------------------------------------------------ timing
    def timing(self) -> dict:
        """The unit's clocks and the teacher's, agent's and domain's counters."""
        unit, stopping, teacher = self.unit, self.stopping, self.teacher
        timing = {
            "agent": unit.agent,
            "task": unit.task,
            "run": unit.run,
            "seconds": time.perf_counter() - self.t0,
            "select_seconds": sum(self.select_times),
            "update_seconds": sum(self.update_times),
            "query_select_seconds": self.select_times,  # the per-query clock: times.csv, not the records
            "query_update_seconds": self.update_times,
            **({"candidate_seconds": self.candidate_seconds} if self.choosing else {}),
            **(
                {
                    "stop_reason": self.records[-1]["stop"],
                    "stop_query": self.k,
                    **{f"stop_{m}": v for m, v in stopping.measures.items()},
                }
                if stopping
                else {}
            ),
            "correction_fallbacks": teacher.stats["correction_fallbacks"],
            "correction_short_samples": teacher.stats["correction_short_samples"],
        }
        timing.update(self._counters())
        return timing

    def _counters(self) -> dict:
        """The teacher's errors per noisy type, the questions it declined, and the domain's own
        counters (optimiser fallbacks, unfinished searches, ...) for this unit."""
        asked = set(self.agent.interactions) | set(self.domain.interactions)
        noisy = [t for t in getattr(self.teacher, "noise", ()) if t in asked]
        counters = {f"noise_{t}": self.teacher.stats[f"noise_{t}"] for t in noisy}
        counters.update({f"skips_{t}": n for t, n in Counter(q.interaction for q in self.agent.skips).items()})
        for key, value in dict(getattr(self.domain, "stats", {})).items():
            if isinstance(value, (int, float)):
                counters[f"domain_{key}"] = value - self.stats_before.get(key, 0)
        return counters
