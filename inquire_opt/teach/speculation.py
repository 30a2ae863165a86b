"""The next query before the answer: speculative learning steps for two-answer questions.

While a person looks at a question with two possible answers (a preference, a yes-or-no
judgement), the app learns from each answer in turn on a copy of the agent and of its random
stream, and selects the next query from the next state's sample set (drawn in the background
already), on the app's shared pool.  When the real answer comes, the branch of that answer is
adopted: the agent takes the copy's state, the stream is set to where the copy's stream
stood after the update, and the next selection returns the copy's selection with the stream
where it stood after that selection.  The other branch is discarded.

A branch is used only when it is what the ordinary path would compute: the same query, the
same answer (value and type), the stream at the same state before the update and after it,
the same query state and the same sample set object; otherwise the ordinary path runs, so a
session's records never depend on speculation.  The computation is the agent's own
``learn_many`` and ``select`` on a copy (a belief sampler and gain workspaces of its own),
so a hit gives the same numbers as the ordinary path: the learner's steps are deterministic
given their inputs and the stream.

Bounds: at most two branches of a session at once (a semaphore), a pool shared by the app
and sized by the cores, so one participant's speculation does not starve another's
ordinary work; a discarded branch stops at its next checkpoint (after its update, while it
waits for the sample set).
"""

from __future__ import annotations

import copy
import os
import pickle
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from inquire_opt._arrays import same_array

__all__ = ["Speculator", "two_answers", "shared_pool", "SpeculationStats"]

#: the agent's attributes a branch shares or replaces instead of copying (never adopted back)
_SHARED = ("domain", "belief_sampler", "workspace", "exact_workspace", "acquisition", "types")

_POOL: ThreadPoolExecutor | None = None
_POOL_LOCK = threading.Lock()


def shared_pool() -> ThreadPoolExecutor:
    """The app's pool for speculative work: one worker per core (at least 2, at most 4)."""
    global _POOL
    with _POOL_LOCK:
        if _POOL is None:
            _POOL = ThreadPoolExecutor(max(2, min(4, os.cpu_count() or 2)), thread_name_prefix="inquire-speculate")
        return _POOL


def two_answers(query) -> list | None:
    """The learner's two possible answers to ``query`` (a type of two choices, no editor), else None."""
    kind = query.kind
    try:
        if kind.n_choices(query) != 2:
            return None
        return [kind.answer_of_choice(query, c) for c in (0, 1)]
    except Exception:  # a type without a finite choice set (a demonstration, a correction)
        return None


def _same(a: Any, b: Any) -> bool:
    return type(a) is type(b) and a == b


def _same_state(a: Any, b: Any) -> bool:
    """The same query state: the same object, or equal values of the same type (the run's
    and the sample sets' lists of query states are drawn apart from the same seed)."""
    if a is b:
        return True
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and same_array(a, b)
    try:  # a domain's state object (a dataclass of arrays...): the same bytes
        return pickle.dumps(a, protocol=4) == pickle.dumps(b, protocol=4)
    except Exception:
        return False


def _rng_state(rng: np.random.Generator) -> dict:
    return copy.deepcopy(dict(rng.bit_generator.state))


@dataclass
class SpeculationStats:
    """What speculation did in a session: branches started, adopted updates and selections,
    misses (the answer or the state did not match), and the selections the ordinary path ran."""

    started: int = 0
    hits: int = 0
    select_hits: int = 0
    misses: int = 0
    discarded: int = 0
    ordinary_selections: int = 0
    queries: list = field(default_factory=list)  # per live answer: "hit", "miss" or "none"

    def as_timing(self) -> dict:
        return {
            "speculation_started": self.started,
            "speculation_hits": self.hits,
            "speculation_select_hits": self.select_hits,
            "speculation_misses": self.misses,
            "speculation_discarded": self.discarded,
            "speculation_ordinary_selections": self.ordinary_selections,
            "speculation_queries": list(self.queries),
        }


@dataclass
class _Branch:
    answer: Any
    cancel: threading.Event
    future: Future | None = None
    clone: Any = None
    belief: Any = None
    after_update: dict | None = None
    state: Any = None
    samples: Any = None
    selection: Any = None
    after_select: dict | None = None


class Speculator:
    """Speculation for one session's agent: ``attach(agent, rng)`` once (run_unit's
    ``on_agent``), ``start`` while the person looks at a question, and the agent's
    ``learn_many`` and ``select`` then use a matching branch."""

    def __init__(
        self,
        make_sampler: Callable[[], Any],
        pool: ThreadPoolExecutor | None = None,
        on_adopt: Callable[[Any], None] = lambda belief: None,
        on_selected: Callable[[Any, Any, Callable[[], bool]], None] | None = None,
    ) -> None:
        self.make_sampler, self.pool, self.on_adopt = make_sampler, pool or shared_pool(), on_adopt
        #: (query, belief, cancelled) of a branch's next query: its pictures (cancelled(): the branch was dropped)
        self.on_selected = on_selected
        self.stats = SpeculationStats()
        self._slots = threading.BoundedSemaphore(2)  # at most two branches of this session at once
        self._samplers: list = []  # one belief sampler per running branch (reused)
        self._samplers_lock = threading.Lock()
        self._branches: list[_Branch] = []
        self._query = None
        self._before: dict | None = None
        self._adopted: _Branch | None = None
        self.agent: Any = None
        self.rng: np.random.Generator | None = None

    # ------------------------------------------------------------ wiring
    def attach(self, agent, rng: np.random.Generator) -> None:
        """Wrap ``agent``'s ``learn_many`` and ``select`` (instance attributes) to use branches."""
        self.agent, self.rng = agent, rng
        learn_many, select = agent.learn_many, agent.select

        def speculative_learn_many(answered, rng_):
            branch = self._take_update(answered, rng_)
            if branch is None:
                return learn_many(answered, rng_)
            return branch.belief

        def speculative_select(state, rng_, *, samples=None):
            selection = self._take_select(state, rng_, samples)
            if selection is None:
                self.stats.ordinary_selections += 1
                return select(state, rng_, samples=samples)
            return selection

        agent.learn_many, agent.select = speculative_learn_many, speculative_select

    # ------------------------------------------------------------ the branches
    def start(self, query, next_state: Any, next_samples: Callable[[Callable[[], bool]], Any]) -> None:
        """Start a branch per possible answer of ``query`` (nothing for other types);
        ``next_samples(cancelled)`` gives the sample set of the next state ``next_state`` (a
        domain's state may be None), or None when there is no next query or set."""
        self.discard()
        answers = two_answers(query) if self.agent is not None else None
        if not answers:
            return
        assert self.rng is not None  # attached (answers is None otherwise)
        before = _rng_state(self.rng)
        self._query, self._before = query, before
        for answer in answers:
            branch = _Branch(answer, threading.Event())
            branch.future = self.pool.submit(self._run, branch, query, next_state, next_samples, before)
            self._branches.append(branch)
            self.stats.started += 1

    def _sampler(self):
        with self._samplers_lock:
            return self._samplers.pop() if self._samplers else self.make_sampler()

    def _clone(self, sampler):
        """A copy of the agent that shares its domain and acquisition, with a belief sampler
        and gain workspaces of its own; everything else (feedback, belief, betas...) copied."""
        agent = self.agent
        clone = copy.copy(agent)
        memo: dict = {id(x): x for x in list(agent.feedback) + list(agent.skips)}
        for name, value in vars(agent).items():
            if name in ("learn_many", "select"):
                continue
            if name not in _SHARED:
                setattr(clone, name, copy.deepcopy(value, memo))
        vars(clone).pop("learn_many", None)
        vars(clone).pop("select", None)
        clone.belief_sampler = sampler
        workspace = type(agent.workspace)(precision=agent.workspace.precision)
        clone.workspace = workspace
        clone.exact_workspace = (
            workspace
            if agent.exact_workspace is agent.workspace
            else type(agent.exact_workspace)(precision=agent.exact_workspace.precision)
        )
        return clone

    def _run(self, branch: _Branch, query, next_state, next_samples, before: dict) -> None:
        with self._slots:
            if branch.cancel.is_set():
                return
            sampler = self._sampler()
            try:
                assert self.rng is not None
                rng = np.random.Generator(type(self.rng.bit_generator)())
                rng.bit_generator.state = copy.deepcopy(before)
                clone = self._clone(sampler)
                branch.belief = clone.learn_many([(query, branch.answer)], rng)
                branch.clone, branch.after_update = clone, _rng_state(rng)
                if branch.cancel.is_set():
                    return
                samples = next_samples(branch.cancel.is_set)
                if samples is None or branch.cancel.is_set():
                    return
                branch.state, branch.samples = next_state, samples
                branch.selection = clone.select(next_state, rng, samples=samples)
                branch.after_select = _rng_state(rng)
                if self.on_selected is not None:  # apart: the answer does not wait for the pictures
                    self.pool.submit(self._prepare, branch)
            finally:
                with self._samplers_lock:
                    self._samplers.append(sampler)

    def _prepare(self, branch: _Branch) -> None:
        if branch.cancel.is_set():  # the other answer was given
            return
        on_selected = self.on_selected
        try:
            if on_selected is not None:
                on_selected(branch.selection.query, branch.belief, branch.cancel.is_set)
        except Exception:  # a picture that fails now fails again, and is reported, on the page
            pass

    def wait(self, timeout: float | None = None) -> None:
        """Wait until the current branches have finished (or ``timeout``)."""
        for branch in list(self._branches):
            if branch.future is not None:
                try:
                    branch.future.result(timeout)
                except Exception:
                    pass

    def discard(self) -> None:
        """Drop the current branches (they stop at their next checkpoint)."""
        for branch in self._branches:
            branch.cancel.set()
            if branch.future is not None and branch.future.cancel():
                pass
            self.stats.discarded += 1
        self._branches, self._query, self._before = [], None, None

    # ------------------------------------------------------------ adopting
    def _take_update(self, answered, rng: np.random.Generator) -> _Branch | None:
        self._adopted = None
        branches, query, before = self._branches, self._query, self._before
        if not branches:
            self.stats.queries.append("none")
            return None
        match = None
        if len(answered) == 1 and answered[0][0] is query and rng is self.rng and rng.bit_generator.state == before:
            match = next((b for b in branches if _same(b.answer, answered[0][1])), None)
        for b in branches:
            if b is not match:
                b.cancel.set()
        if match is not None and match.future is not None and match.future.cancel():
            match = None  # still queued behind other sessions' branches: the ordinary path is sooner
        if match is not None and match.future is not None:
            match.future.result()  # started before the answer: at most what the ordinary path takes
        self._branches, self._query, self._before = [], None, None
        self.stats.discarded += len(branches) - (match is not None)
        if match is None or match.after_update is None:
            self.stats.misses += 1
            self.stats.queries.append("miss")
            return None
        # adopt: the agent's state and the stream as after the copy's update
        for name, value in vars(match.clone).items():
            if name not in _SHARED:
                setattr(self.agent, name, value)
        rng.bit_generator.state = match.after_update
        self._adopted = match
        self.stats.hits += 1
        self.stats.queries.append("hit")
        self.on_adopt(match.belief)
        return match

    def _take_select(self, state, rng, samples):
        branch, self._adopted = self._adopted, None
        if branch is None or branch.selection is None:
            return None
        if not (
            _same_state(state, branch.state)
            and samples is branch.samples
            and rng is self.rng
            and rng.bit_generator.state == branch.after_update
        ):
            return None
        rng.bit_generator.state = branch.after_select
        self.stats.select_hits += 1
        return branch.selection
