"""The practice question: one question before query 1, answered like a real one, never learned from.

A participant who has never seen the pages learns how to answer on a question that does not
count.  The practice question is shown on the same page, with the same widget, buttons, keys
and skip as a real one, under a "practice" banner.  Its answer is checked by the type's own
:meth:`~inquire_opt.core.interactions.InteractionType.parse_answer` (so a mistake gets the
same message a real one would) and saved in the study database's ``practice`` table, apart
from the answers the learner reads; the export writes it to ``practice.csv``, never to
``records.csv``.

The question is drawn outside the learning run, from its own seed stream
``rng_for(seed, PRACTICE_STREAM, run)``: a random state of the domain, :data:`PRACTICE_SAMPLES`
sampled trajectories from it, and a random query of the practice kind over them.  The learner's
draws are untouched, so a session with a practice question has exactly the records of one
without (a test compares them), and a restarted server shows the same practice question.

Which kind (the study's ``practice`` text, ``teach --practice``): ``"auto"`` (the default of a
study made by the command) is a comparison when the participant's agent asks comparisons,
else the first kind it asks; a type's name asks that kind; ``"none"`` (or no setting, a study
made from Python) asks none.  A session that already has real answers (made before the setting)
is not asked one.
"""

from __future__ import annotations

import threading
import time
from typing import Any

from inquire_opt.core.interactions import get_interaction
from inquire_opt.core.interactions.preference import PairQueries
from inquire_opt.core.types import Belief, Query
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.agents import agent_spec, agent_types
from inquire_opt.running.seeds import SeedKey, rng_for
from inquire_opt.teach.answers import AnswerError, learner_answer
from inquire_opt.teach.session import Pending

__all__ = ["PracticeQuestions", "practice_kind", "practice_query", "PRACTICE_STREAM", "PRACTICE_SAMPLES"]

#: the seed-tree key of the practice questions (every key: :class:`~inquire_opt.running.seeds.SeedKey`)
PRACTICE_STREAM = SeedKey.PRACTICE
#: trajectories sampled for a practice question (enough for any built-in kind and its alternatives)
PRACTICE_SAMPLES = 8


def practice_kind(setting: Any, config, domain, agent: str):
    """The interaction type of a session's practice question, or None for no practice.

    ``setting``: ``"auto"`` or True (a comparison when ``agent`` asks them, else its first kind),
    a type's name, or ``"none"``/False/None."""
    if setting in (None, False, "none", ""):
        return None
    asked = agent_types(agent_spec(agent), domain, config.interactions)
    if setting in (True, "auto"):  # a comparison of two (the easiest to learn) if the agent asks one
        kinds = [get_interaction(name) for name in asked]
        return next((k for k in kinds if isinstance(k, PairQueries)), kinds[0])
    if not isinstance(setting, str):
        raise ConfigurationError(f"practice must be 'auto', 'none' or an interaction type's name, got {setting!r}")
    kind = get_interaction(setting)
    if kind.name not in domain.supported_interactions:
        raise ConfigurationError(
            f"practice {setting!r}: domain {domain.name} does not ask it (it asks "
            f"{', '.join(domain.supported_interactions)}); give one of them, 'auto' or 'none'"
        )
    return kind


def practice_query(kind, config, domain, run: int) -> Query:
    """Participant ``run``'s practice question of ``kind`` on ``domain`` (deterministic per run)."""
    rng = rng_for(config.seed, PRACTICE_STREAM, run)
    state = domain.random_state(rng) if domain.has_state else None
    n = PRACTICE_SAMPLES
    kind.check_samples(n)
    samples = domain.sample_trajectories(state, n, rng)
    return kind.make_query(int(rng.integers(kind.num_queries(n))), samples)


class PracticeQuestions:
    """The practice questions of the app's sessions: which session is due one, the question
    (built once per session, as :class:`~inquire_opt.teach.session.Pending` with ``k = 0`` and
    the initial belief), and the answer, checked and saved in the store's practice table."""

    def __init__(self, store) -> None:
        self.store = store
        self._lock = threading.Lock()
        self._pending: dict[str, Pending] = {}
        self._viewed: dict[str, float] = {}

    def due(self, runner, texts: dict) -> bool:
        """Whether ``runner``'s participant is to answer a practice question now."""
        return (
            texts.get("practice") not in (None, False, "none", "")
            and not runner.done
            and runner.answered == 0
            and self.store.practice_answer(runner.token) is None
        )

    def pending(self, runner, shared, view, texts: dict) -> Pending:
        """The practice question of ``runner``'s session (drawn on the view's domain, under its lock)."""
        token = runner.token
        with self._lock:
            if token not in self._pending:
                config, session = shared.config, runner.session
                with view.lock:
                    kind = practice_kind(texts.get("practice"), config, view.domain, session.agent)
                    query = practice_query(kind, config, view.domain, session.run)
                belief = Belief.uniform(
                    view.domain.dim, config.n_weights, rng_for(config.seed, SeedKey.INITIAL_BELIEF, 0, session.run)
                )
                self._pending[token] = Pending(0, query, belief, time.time())
            self._viewed.setdefault(token, time.time())
            return self._pending[token]

    def submit(self, runner, shared, view, texts: dict, saved: dict, alternatives) -> None:
        """Check the practice answer ``saved`` (as a real answer is checked) and save it; a 409
        when no practice question is due."""
        if not self.due(runner, texts):
            raise AnswerError(409, "there is no practice question to answer; reload the page")
        pending = self.pending(runner, shared, view, texts)
        learner_answer(saved, pending.query, view, alternatives)  # refused like a real answer, changes nothing
        self.store.save_practice(runner.token, pending.query.interaction, saved, self._viewed.get(runner.token))
