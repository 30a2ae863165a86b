"""check_teacher: the contract of a Teacher plugin."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from inquire_opt.core.domain import make_domain
from inquire_opt.core.interactions import get_interaction
from inquire_opt.core.teacher import Teacher, make_teacher
from inquire_opt.core.types import SKIP
from inquire_opt.running.guard import query_fingerprint
from inquire_opt.teachers.oracle import OracleTeacher
from inquire_opt.testing._base import CheckReport, _Broken, _require, _rng, _Rules, _same

__all__ = ["check_teacher"]


def check_teacher(
    teacher: Any,
    domain: Any,
    w_star: np.ndarray | None = None,
    *,
    interactions: Sequence[str] | None = None,
    n: int = 8,
    seed: int = 0,
    easy_pairs: int | None = None,
    **teacher_options: Any,
) -> CheckReport:
    """Check a :class:`~inquire_opt.core.teacher.Teacher` (an instance, or a name or
    class built by ``make_teacher(teacher, domain, w_star, **teacher_options)``) on
    ``domain`` (instance or name).

    Rules, for every type in ``interactions`` (default: those the domain offers) that
    the teacher can answer (``can_answer``; the others are reported as skipped): the
    answers to queries made from N = ``n`` sampled trajectories are accepted by the
    type (``make_feedback`` builds a Feedback whose c+ and c- have dimension d), leave
    the query as it was asked, and are deterministic under a seed.  With ``easy_pairs`` (default 5 for the oracle,
    else off): on that many best-versus-worst pairs, shown both ways, the preference
    answers are right at least half the time (never worse than chance).
    """
    rules = _Rules("check_teacher", teacher)
    g = _rng(seed)
    with rules.rule("the teacher can be built"):
        dom = make_domain(domain)
        if w_star is None:
            w_star = getattr(teacher, "w_star", None)
        if w_star is None:
            w_star = dom.random_weights(g)
        if not isinstance(teacher, Teacher):
            teacher = make_teacher(teacher, dom, w_star, **teacher_options)
        _require(isinstance(teacher, Teacher), f"{teacher!r} is not a Teacher")
    names = list(dom.interactions if interactions is None else interactions)
    state = dom.random_state(g)
    samples = dom.sample_trajectories(state, n, g)
    for name in names:
        if not teacher.can_answer(name):
            rules.skip(f"answers to {name} queries", "the teacher cannot answer them")
            continue
        _check_answers(rules, teacher, dom, get_interaction(name), samples, n, seed)
    if easy_pairs is None and isinstance(teacher, OracleTeacher):
        easy_pairs = 5
    if easy_pairs and "preference" in names and teacher.can_answer("preference"):
        _check_easy_pairs(rules, teacher, dom, w_star, easy_pairs, g, n, seed)
    return rules.done()


def _check_answers(rules: _Rules, teacher: Teacher, dom, kind, samples, n: int, seed: int) -> None:
    """The teacher's answers to queries of one type: accepted, leaving the query as it was, deterministic."""
    name = kind.name
    n_q = kind.num_queries(n)
    queries = [kind.make_query(i, samples) for i in sorted({0, n_q // 2, n_q - 1})]
    with rules.rule(f"answers to {name} queries are accepted by the type"):
        for q in queries:
            reply = teacher.answer(q, _rng(seed))
            if reply is SKIP:  # a teacher may decline
                continue
            try:
                made = kind.make_feedback(q, reply, lambda q=q: dom.sample_trajectories(q.state, n, _rng(seed)))
            except Exception as exc:  # noqa: BLE001
                raise _Broken(f"the answer {reply!r} to query {q.index!r} was refused: {exc}") from exc
            for fb in made if isinstance(made, (list, tuple)) else [made]:
                _require(
                    fb.c_plus.shape[1] == dom.dim and fb.c_minus.shape[1] == dom.dim,
                    f"c+ {fb.c_plus.shape} and c- {fb.c_minus.shape} for d = {dom.dim}",
                )
    with rules.rule(f"answers to {name} queries leave the query unchanged"):
        for q in [kind.make_query(i, samples) for i in sorted({0, n_q // 2, n_q - 1})]:  # fresh: never answered
            before = query_fingerprint(q)
            teacher.answer(q, _rng(seed))
            _require(
                query_fingerprint(q) == before,
                f"answering query {q.index!r} changed the query (its index, state or shown trajectories)",
            )
    with rules.rule(f"answers to {name} queries are deterministic under a seed"):
        for q in queries:
            a, b = teacher.answer(q, _rng(seed)), teacher.answer(q, _rng(seed))
            _require(_same(a, b), f"two answers to query {q.index!r} from the same seed differ: {a!r} vs {b!r}")


def _check_easy_pairs(rules: _Rules, teacher: Teacher, dom, w_star, easy_pairs: int, g, n: int, seed: int) -> None:
    """On best-versus-worst pairs, shown both ways, the preference answers are right at least half the time."""
    with rules.rule("preference answers beat chance on easy pairs"):
        pref, right, total = get_interaction("preference"), 0, 0
        for k in range(easy_pairs):
            t = dom.sample_trajectories(dom.random_state(g), n, g)
            order = np.argsort(t.phi @ teacher.domain.check_weights(w_star))
            for pair in ([order[-1], order[0]], [order[0], order[-1]]):
                shown = t.take(pair)
                q = pref.make_query(0, shown)
                choice = teacher.answer(q, _rng(seed + k))
                right += int(int(choice) == (0 if pair[0] == order[-1] else 1))
                total += 1
        _require(right >= total / 2, f"right on {right} of {total} best-versus-worst pairs")
