"""A participant's session: the experiment's own learning run with a person as the teacher.

:class:`SessionRunner` runs :func:`inquire_opt.running.experiment.run_unit` (Algorithm 3,
unchanged: the same seeds, agent, belief updates and records as ``inquire-opt run``) in a
thread, with a :class:`PersonTeacher` whose ``answer`` waits for the person.  Answers
already saved are given back at once, in order, so a session restarted from the seed
replays to exactly the query it stopped at (the learner's draws are seeded; the teacher
draws nothing).  The page reads the pending query, the belief it was chosen under (a
belief sampler that remembers the latest belief, :class:`WatchedBeliefs`) and what the
thread is doing (``phase``).

Sample sets are drawn as the run reaches them (:class:`~inquire_opt.teach.samples.LazySamples`,
each from its own seed exactly as :func:`~inquire_opt.running.experiment.prepare_run` draws
it), and the next ones are drawn in the background while the person answers (in the app, in
worker processes: :mod:`inquire_opt.teach.background`), so the expensive rollouts of Lunar
Lander do not delay the next query.  For a question of two possible answers, the next query
is computed for both answers while the person looks (:mod:`inquire_opt.teach.speculation`);
the records are the same either way.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.teacher import Teacher
from inquire_opt.core.types import Belief, Query, Trajectory
from inquire_opt.learning.beliefs import BeliefSampler
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import Unit, prepare_task, run_unit
from inquire_opt.running.seeds import SeedKey, rng_for
from inquire_opt.teach.background import WorkerPool
from inquire_opt.teach.samples import LazySamples
from inquire_opt.teach.speculation import Speculator

__all__ = [
    "PersonTeacher",
    "SessionRunner",
    "Pending",
    "LazySamples",
    "WatchedBeliefs",
    "StudyShared",
]  # LazySamples: teach.samples


class PersonTeacher(Teacher):
    """A teacher whose answers come from ``ask(query)`` (a person, through the app)."""

    name = "person"

    def __init__(self, domain: Domain, w_star=None, *, ask: Callable[[Query], Any]) -> None:
        super().__init__(domain, None)  # a person has no w*
        self._ask = ask

    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        self.stats[f"answers_{query.interaction}"] += 1
        return self._ask(query)


class WatchedBeliefs(BeliefSampler):
    """A belief sampler that delegates to ``inner`` and remembers the latest belief."""

    name = "watched"

    def __init__(
        self, inner: BeliefSampler, initial: Belief, on_phase: Callable[[str], None] = lambda text: None
    ) -> None:
        self.inner, self.latest, self.on_phase = inner, initial, on_phase
        self.trusted, self.config = inner.trusted, inner.config

    def update(self, feedback, previous, rng):
        self.on_phase("learning from your answer")
        self.latest = self.inner.update(feedback, previous, rng)
        self.on_phase("choosing its next question")
        return self.latest


@dataclass(frozen=True, eq=False)
class Pending:
    """Query ``k`` (1-based) waiting for the person, with the belief it was chosen under."""

    k: int
    query: Query
    belief: Belief
    ready_at: float

    @property
    def best(self) -> Trajectory:
        """The robot's current best trajectory: the best of the query's sample set under its estimate."""
        samples = self.query.samples if self.query.samples is not None else self.query.trajectories
        return samples[int(np.argmax(samples.phi @ self.belief.mean))]


class StudyShared:
    """What the sessions of one study share: the configuration and the task's data
    (``w*``, test states; computed once, under a lock)."""

    def __init__(self, name: str, config: ExperimentConfig) -> None:
        self.name, self.config = name, config
        self._lock = threading.Lock()
        self.task_cache: dict = {}

    def task(self, domain: Domain):
        with self._lock:
            if 0 not in self.task_cache:
                self.task_cache[0] = prepare_task(self.config, 0, domain)
            return self.task_cache[0]


class _Stopped(BaseException):
    """Raised in a session's thread by :meth:`SessionRunner.stop` (through run_unit, unhandled)."""


class SessionRunner:
    """One participant's learning run in a thread; ``decode(saved_answer, query, domain)``
    turns a saved answer back into the learner's form (the same function checks live ones)."""

    def __init__(
        self,
        shared: StudyShared,
        session,
        store,
        decode: Callable[[Any, Query, Domain], Any],
        *,
        speculate: bool = True,
        pool=None,
        ahead: int = 3,
        prepare: Callable[[Query, Belief, Callable[[], bool]], None] | None = None,
        workers: WorkerPool | None = None,
        show_ahead: Callable[[Query, Belief], None] | None = None,
    ) -> None:
        """``speculate``: the next query for both answers of a two-answer question while the
        person looks, on ``pool`` (the app's); ``ahead``: the sample sets drawn ahead in the
        background, in ``workers`` (a worker lane of the app) or else in a thread;
        ``prepare(query, belief, cancelled)``: called on a speculative branch's next query (the
        app renders its pictures; ``cancelled()`` turns True when the branch is dropped);
        ``show_ahead(query, belief)``: called on each query just before the person is shown it
        (it must return at once: the app starts rendering its pictures in worker processes)."""
        self.shared, self.session, self.store, self.decode = shared, session, store, decode
        self.speculate, self._pool, self.ahead, self.prepare = speculate, pool, max(1, int(ahead)), prepare
        self.workers, self.show_ahead = workers, show_ahead
        self.speculator: Speculator | None = None
        self.timing: dict | None = None
        self.token = session.token
        self.saved = [a["answer"] for a in store.answers(self.token)]
        self.k_total = shared.config.n_queries
        self._cond = threading.Condition()
        self.pending: Pending | None = None
        self._answer: Any = None
        self.asked = 0
        self.done = session.finished is not None
        self.error: str | None = None
        self.phase = "finished" if self.done else "starting"
        self._thread: threading.Thread | None = None
        self._stopped = False  # stop(): the researcher withdrew or deleted the session
        self._viewed = 0  # the last query whose page was served

    # ------------------------------------------------------------ the thread
    def start(self) -> SessionRunner:
        if not self.done and self._thread is None:
            self._thread = threading.Thread(target=self._main, name=f"inquire-session-{self.session.run}", daemon=True)
            self._thread.start()
        return self

    def _set_phase(self, text: str) -> None:
        with self._cond:
            self.phase = text
            self._cond.notify_all()

    def _main(self) -> None:
        config = self.shared.config
        try:
            domain, spare = config.make_domain(), config.make_domain()
            self.domain = domain
            self._set_phase("getting ready")
            self.shared.task(domain)
            initial = Belief.uniform(
                domain.dim, config.n_weights, rng_for(config.seed, SeedKey.INITIAL_BELIEF, 0, self.session.run)
            )
            watched = WatchedBeliefs(config.make_belief_sampler(), initial, on_phase=self._set_phase)
            self.beliefs = watched
            self.samples = samples = LazySamples(
                config,
                domain,
                spare,
                0,
                self.session.run,
                on_wait=lambda k: self._set_phase(f"trying out {config.n_trajectories} ways to do the task"),
                workers=self.workers,
            )
            samples.prefetch_next(self.ahead)  # the sets do not depend on the answers: drawn ahead from the start
            teacher: Any = PersonTeacher  # a teacher class where the configuration names one
            person = replace(config, teacher=teacher, teacher_options={"ask": self._ask})
            records, timing = run_unit(
                person,
                Unit(self.session.agent, 0, self.session.run),
                domain=domain,
                task_cache=self.shared.task_cache,
                run_samples=cast(list, samples),  # indexed like the list of sets run_unit usually gets
                belief_sampler=watched,
                on_agent=self._attach,
            )
            if self.speculator is not None:  # what speculation did (a clock-like column: not in the records)
                timing.update(self.speculator.stats.as_timing())
            if self.workers is not None:  # where the sample sets were drawn ("threads": the domain did not pickle)
                timing["sample_sets_drawn_in"] = samples.where
            self.timing = timing
            self.store.finish(self.token, records, timing)
            with self._cond:
                self.done, self.phase = True, "finished"
                self._cond.notify_all()
        except _Stopped:
            self._drop_background()
            with self._cond:
                self.phase = "stopped"
                self._cond.notify_all()
        except BaseException as exc:  # shown on the page and to the researcher
            self._drop_background()
            with self._cond:
                self.error = f"{type(exc).__name__}: {exc}"
                self.phase = "failed"
                self._cond.notify_all()

    def _drop_background(self) -> None:
        """The run ended early: its speculative branches and the sample sets ahead are not needed."""
        if self.speculator is not None:
            self.speculator.discard()
        samples = getattr(self, "samples", None)
        if samples is not None:
            samples.close()

    def _attach(self, agent, rng) -> None:
        """run_unit's ``on_agent``: speculation for an agent that asks one question at a time
        from the run's query states (not one choosing its states, not batches)."""
        from inquire_opt.learning.asking import AskingOptions

        config = self.shared.config
        if (
            not self.speculate
            or callable(getattr(agent, "select_state", None))
            or AskingOptions.from_mapping(config.asking).batch != 1
        ):
            return

        def adopted(belief) -> None:
            self.beliefs.latest = belief
            self._set_phase("choosing its next question")

        self.speculator = Speculator(config.make_belief_sampler, self._pool, on_adopt=adopted, on_selected=self.prepare)
        self.speculator.attach(agent, rng)

    def _speculate(self, query: Query) -> None:
        """While the person looks at ``query``: branches for its possible answers, each
        selecting from the next query state's sample set (the one drawn in the background)."""
        if self.speculator is None:
            return
        samples = self.samples
        j = getattr(samples, "_next", 0)
        if j >= len(samples.states):  # the last query: the branches learn only
            self.speculator.start(query, None, lambda cancelled: None)
        else:
            self.speculator.start(query, samples.states[j], lambda cancelled: samples.peek(j, cancelled))

    def _ask(self, query: Query) -> Any:
        """Called by the teacher in the session thread: a saved answer, or wait for the person."""
        with self._cond:
            self.asked += 1
            k = self.asked
            if k <= len(self.saved):
                self.phase = f"catching up with your answers ({k} of {len(self.saved)})"
                return self.decode(self.saved[k - 1], query, self.domain)
        self.store.mark_ready(self.token, k)
        if self.show_ahead is not None:
            self.show_ahead(query, self.beliefs.latest)
        with self._cond:
            self.pending = Pending(k, query, self.beliefs.latest, time.time())
            self.phase = "waiting for your answer"
            self._cond.notify_all()
        # the background work waits until the page is served (and a moment for the browser to
        # draw it), so it does not compete with the page the person is about to see
        with self._cond:
            end = time.monotonic() + self.SHOWN_WAIT
            while self._viewed < k and self._answer is None and not self._stopped and time.monotonic() < end:
                self._cond.wait(max(0.0, end - time.monotonic()))
        if self._viewed >= k:
            time.sleep(self.PAINT_GRACE)
        self.samples.prefetch_next(self.ahead)
        if self._answer is None:
            self._speculate(query)
        with self._cond:
            while self._answer is None and not self._stopped:
                self._cond.wait()
            if self._stopped:
                raise _Stopped()
            answer, self._answer = self._answer, None
            return answer

    # ------------------------------------------------------------ the app
    #: seconds the background work waits for the pending query's page to be served, then for the browser to draw it
    SHOWN_WAIT, PAINT_GRACE = 1.0, 0.15

    def viewed(self, k: int) -> None:
        """The page of query ``k`` was served (the app's route calls it after rendering)."""
        with self._cond:
            self._viewed = max(self._viewed, k)
            self._cond.notify_all()

    def submit(self, k: int, payload: Any, check: Callable[[Pending], Any]) -> None:
        """Check and save the person's answer ``payload`` to query ``k``, then hand it over.

        ``check(pending)`` returns the learner's form of the answer or raises; nothing is
        saved unless it passes.  The answer is committed before the learner sees it."""
        from inquire_opt.teach.answers import AnswerError

        with self._cond:
            pending = self.pending
            if self.done:
                raise AnswerError(409, "this session is finished")
            if pending is None:
                raise AnswerError(409, "no query is waiting for an answer yet; reload the page")
            if k != pending.k:
                raise AnswerError(
                    409,
                    f"this answers query {k}, but the current query is {pending.k} "
                    "(an old or repeated answer); reload the page",
                )
            answer = check(pending)
            self.store.save_answer(self.token, k, pending.query.interaction, payload)
            self.saved.append(payload)
            self._answer, self.pending = answer, None  # a second answer to query k now finds no query
            self.phase = "learning from your answer"
            self._cond.notify_all()

    def stop(self) -> None:
        """End the session's thread (the researcher withdrew or deleted the session): its wait
        for an answer ends the run, which saves nothing more."""
        with self._cond:
            self._stopped = True
            self._cond.notify_all()

    def wait_ready(self, timeout: float) -> bool:
        """Wait until a query is pending, the session finished or failed (True), or ``timeout``."""
        end = time.monotonic() + timeout
        with self._cond:
            while self.pending is None and not self.done and self.error is None:
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(left)
            return True

    @property
    def answered(self) -> int:
        return len(self.saved)
