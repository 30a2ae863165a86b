"""check_interaction: the contract of an InteractionType plugin, with the gains checked against enumeration."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np

from inquire_opt.acquisition.information_gain import GainWorkspace, gains
from inquire_opt.core.domain import make_domain
from inquire_opt.core.interactions import INTERACTIONS, FeedbackContext, InteractionType, get_interaction
from inquire_opt.core.response import reward_matrix
from inquire_opt.core.types import SKIP, Query
from inquire_opt.registry import load_entry_point
from inquire_opt.teachers.oracle import OracleTeacher
from inquire_opt.testing._base import CheckReport, _require, _rng, _Rules, _unit
from inquire_opt.testing.enumeration import PAPER_KINDS, _paper_probabilities, enumerated_gain

__all__ = ["check_interaction"]


def check_interaction(
    interaction: Any,
    *,
    n: int = 6,
    m: int = 5,
    d: int = 3,
    seed: int = 0,
    beta: float = 3.0,
    answer: Callable[[Any, np.random.Generator], Any] | None = None,
    domain: Any = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    prob_tol: float = 1e-12,
    hooks: bool = True,
) -> CheckReport:
    """Check an :class:`~inquire_opt.core.interactions.InteractionType` (instance or name)
    on N = ``n`` samples of ``domain`` (default: parameter estimation in dimension
    ``d``) and M = ``m`` random unit weights.

    Rules: ``log_probabilities`` is finite of shape (Q, C, M) with Q = num_queries(n);
    each (q, w) is a distribution (logsumexp over C = 0 within ``prob_tol``), also at
    large rewards (5x features, beta 20); a built-in type's probabilities follow the
    paper's model (Eq. 3-8); ``make_query`` gives, for every index, a valid query of
    this type showing trajectories from the samples; the implication of an answer
    (from ``answer(query, rng)``, or the oracle when it can answer the type) gives c+
    and c- of dimension d; ``gains`` agree with the loop enumeration of Eq. 9 from
    the dense probabilities (``rtol``), at both reward scales, and lie in
    [0, min(log M, log C)].

    With ``hooks`` (the default) every hook of the type is exercised too: ``default_cost``
    exceeds 1; the noisy teacher answers by both noise models and skips (answers its
    implication accepts); and for a type a person answers by text: one label per choice,
    ``parse_text`` of a choice's number gives that choice's answer, and ``choice_of_answer``
    inverts ``answer_of_choice``; ``describe_answer`` gives words and ``answer_columns`` the
    ``answer`` and ``answer_phi`` columns; the widget reference names a widget.
    """
    rules = _Rules("check_interaction", interaction)
    kind = _interaction_type(rules, interaction)
    g = _rng(seed)
    dom, samples, omega, big_phi = _problem(domain, d, n, m, g)
    n_q = _num_queries(rules, kind, n)
    tolerances = (rtol, atol, prob_tol)
    for label, r in (
        ("", reward_matrix(samples.phi, omega, beta)),
        (" at large rewards", reward_matrix(big_phi, omega, 20.0)),
    ):
        _check_probabilities(rules, kind, r, n_q, m, label, tolerances)
    if kind.name in PAPER_KINDS:
        _check_paper_model(rules, kind, samples.phi, omega, beta, rtol=rtol, atol=atol)
    queries = _check_queries(rules, kind, samples, n_q)
    _check_implication(rules, kind, dom, queries, answer, g, n)
    if hooks:
        _check_hooks(rules, kind, dom, samples, queries, g, n)
    return rules.done()


def _interaction_type(rules: _Rules, interaction: Any) -> InteractionType:
    """The type checked: ``interaction`` itself, or the registered type of that name."""
    with rules.rule("the interaction type can be found"):
        kind = get_interaction(interaction) if isinstance(interaction, str) else interaction
        _require(isinstance(kind, InteractionType), f"{kind!r} is not an InteractionType")
    return kind


def _num_queries(rules: _Rules, kind: InteractionType, n: int) -> int:
    """Q, the number of queries the type offers on ``n`` samples: a positive integer."""
    with rules.rule("num_queries(n) is a positive integer"):
        n_q = kind.num_queries(n)
        _require(isinstance(n_q, (int, np.integer)) and n_q >= 1, f"num_queries({n}) = {n_q!r}")
    return int(n_q)


def _check_paper_model(
    rules: _Rules, kind: InteractionType, phi: np.ndarray, omega: np.ndarray, beta: float, *, rtol: float, atol: float
) -> None:
    """A built-in type's choice probabilities are the paper's (Eq. 3-8), computed independently
    from the features ``phi`` (N, d) and weights ``omega`` (M, d)."""
    with rules.rule("log_probabilities follow the paper's model (Eq. 3-8)"):
        r = reward_matrix(phi, omega, beta)
        want = _paper_probabilities(kind.name, phi, omega, beta)
        got = np.exp(kind.log_probabilities(r))
        _require(
            got.shape == want.shape and np.allclose(got, want, rtol=rtol, atol=atol),
            f"largest difference {np.max(np.abs(got - want)) if got.shape == want.shape else got.shape}",
        )


def _problem(domain: Any, d: int, n: int, m: int, g: np.random.Generator) -> tuple:
    """The domain (default: parameter estimation in dimension ``d``), N samples from a random state
    of it, M random unit weights and N features at five times the scale (large rewards)."""
    dom = make_domain("parameter-estimation", dim=d) if domain is None else make_domain(domain)
    d = dom.dim
    state = dom.random_state(g)
    samples = dom.sample_trajectories(state, n, g)
    omega = _unit(g, m, d)
    big_phi = 5.0 * g.standard_normal((n, d))
    return dom, samples, omega, big_phi


def _check_probabilities(
    rules: _Rules,
    kind: InteractionType,
    r: np.ndarray,
    n_q: int,
    m: int,
    label: str,
    tolerances: tuple[float, float, float],
) -> None:
    """On one reward matrix: the shape, finiteness and normalisation of ``log_probabilities``, and the
    gains against the enumeration of Eq. 9 and their bounds."""
    rtol, atol, prob_tol = tolerances
    with rules.rule("log_probabilities has shape (Q, C, M) with Q = num_queries(n)" + label):
        log_p = np.asarray(kind.log_probabilities(r), dtype=float)
        _require(
            log_p.ndim == 3 and log_p.shape[0] == n_q and log_p.shape[2] == m and log_p.shape[1] >= 1,
            f"shape {log_p.shape}, expected ({n_q}, C, {m})",
        )
    with rules.rule("log_probabilities are finite" + label):
        _require(np.all(np.isfinite(log_p)), f"{np.sum(~np.isfinite(log_p))} non-finite entries")
    with rules.rule("each (q, w) is a distribution over the choices" + label):
        top = log_p.max(axis=1)
        lse = top + np.log(np.exp(log_p - top[:, None, :]).sum(axis=1))
        worst = float(np.max(np.abs(lse)))
        _require(worst <= prob_tol, f"logsumexp over C is {worst:.3g} away from 0")
    with rules.rule("gains match the enumeration of Eq. 9 from the dense probabilities" + label):
        fast = np.asarray(gains(kind, r, GainWorkspace()), dtype=float)
        slow = enumerated_gain(np.exp(log_p))
        _require(fast.shape == slow.shape, f"gains have shape {fast.shape}, expected {slow.shape}")
        bad = ~np.isclose(fast, slow, rtol=rtol, atol=atol)
        _require(
            not bad.any(),
            f"{bad.sum()} of {len(slow)} gains differ, first at query {np.argmax(bad)}: "
            f"{fast[np.argmax(bad)]!r} vs enumeration {slow[np.argmax(bad)]!r}",
        )
    with rules.rule("0 <= gain <= min(log M, log C)" + label):
        bound = min(math.log(m), math.log(log_p.shape[1]))
        _require(
            np.all(fast >= -1e-12) and np.all(fast <= bound + 1e-9),
            f"gains in [{fast.min():.6g}, {fast.max():.6g}], bound {bound:.6g}",
        )


def _check_queries(rules: _Rules, kind: InteractionType, samples, n_q: int) -> list[Query]:
    """``make_query`` for every index: a valid query of this type showing trajectories of the samples."""
    rows = {tuple(row) for row in samples.phi.tolist()}
    queries = []
    with rules.rule("make_query gives a valid query from the samples for every index"):
        for index in range(n_q):
            q = kind.make_query(index, samples)
            _require(isinstance(q, Query), f"make_query({index}) gave {type(q).__name__}")
            _require(
                q.kind is kind or q.interaction == kind.name, f"make_query({index}) gave a {q.interaction!r} query"
            )
            kind.validate_query(q)
            shown = [tuple(row) for row in q.trajectories.phi.tolist()]
            _require(all(s in rows for s in shown), f"make_query({index}) shows trajectories not in the samples")
            queries.append(q)
    return queries


def _check_implication(rules: _Rules, kind: InteractionType, dom, queries: list[Query], answer, g, n: int) -> None:
    """An answer (``answer``, else the oracle's when it can answer the type) implies c+ and c- of dimension d."""
    d = dom.dim
    if answer is None:
        oracle = OracleTeacher(dom, dom.random_weights(g), n_trajectories=max(n, 20))
        if oracle.can_answer(kind.name):
            answer = oracle.answer
    if answer is None:
        rules.skip(
            "the implication of an answer gives c+ and c- of dimension d",
            f"no answer: pass answer=... or OracleTeacher.register_answer({kind.name!r}, ...)",
        )
        return
    with rules.rule("the implication of an answer gives c+ and c- of dimension d"):
        for q in {id(x): x for x in (queries[0], queries[len(queries) // 2], queries[-1])}.values():
            reply = answer(q, g)
            made = kind.make_feedback(q, reply, _context(dom, q, n, g))
            for name, c in ((name, c) for fb in _items(made) for name, c in zip(("c+", "c-"), kind.implication(fb))):
                c = np.asarray(c, dtype=float)
                _require(
                    c.ndim == 2 and c.shape[0] >= 1 and c.shape[1] == d,
                    f"{name} of the answer {reply!r} to query {q.index!r} has shape {c.shape}, expected (k, {d})",
                )


def _check_hooks(rules: _Rules, kind: InteractionType, dom, samples, queries, g, n: int) -> None:
    from inquire_opt.teachers.noisy import NoisyTeacher, TypeNoise

    picked = list({id(x): x for x in (queries[0], queries[len(queries) // 2], queries[-1])}.values())
    with rules.rule("default_cost is a number > 1"):
        _require(isinstance(kind.default_cost, (int, float)) and kind.default_cost > 1, f"{kind.default_cost!r}")
    w = dom.random_weights(g)
    oracle = OracleTeacher(dom, w, n_trajectories=max(n, 20))
    extra = {k: spec[0] for k, spec in dict(kind.noise_parameters).items()}
    for label, noise in (
        ("Boltzmann", TypeNoise("boltzmann", beta=2.0, extra=extra)),
        ("error", TypeNoise("error", epsilon=1.0, extra=extra)),
    ):
        with rules.rule(f"noisy_answer answers what the implication accepts ({label})"):
            for q in picked:
                exact, reply = kind.noisy_answer(oracle, q, g, noise)
                _require(
                    isinstance(exact, (bool, np.bool_)), f"noisy_answer's first value is {exact!r:.40}, not a bool"
                )
                for fb in _items(kind.make_feedback(q, reply, _context(dom, q, n, g))):
                    kind.implication(fb)
    if kind.name in INTERACTIONS and INTERACTIONS.get(kind.name) is kind:
        with rules.rule("the noisy teacher skips with skip=1"):
            teacher = NoisyTeacher(dom, w, n_trajectories=max(n, 20), **{f"{kind.name}.skip": 1.0})
            reply = teacher.answer(picked[0], g)
            _require(reply is SKIP, f"skip=1 answered {reply!r:.60}, not SKIP")
    for q in picked:
        if kind.answers_in_terminal:
            with rules.rule("a person's choices: labels, text answers and answer_of_choice agree"):
                labels, count = kind.choice_labels(q), kind.n_choices(q)
                _require(
                    len(labels) == count and all(isinstance(x, str) and x for x in labels),
                    f"{len(labels)} labels for {count} choices: {labels!r:.80}",
                )
                for c in range(count):
                    a = kind.answer_of_choice(q, c)
                    _require(kind.choice_of_answer(q, a) == c, f"choice_of_answer(answer_of_choice({c})) != {c}")
                    typed = kind.parse_text(str(c + 1), q)
                    _require(typed == a, f"parse_text({str(c + 1)!r}) gave {typed!r}, answer_of_choice({c}) {a!r}")
        with rules.rule("describe_answer gives words and answer_columns the record columns"):
            a = OracleTeacher(dom, w, n_trajectories=max(n, 20)).answer(q, g)
            words = kind.describe_answer(q, a)
            _require(isinstance(words, str) and words, f"describe_answer gave {words!r:.60}")
            cols = kind.answer_columns(q, a)
            _require({"answer", "answer_phi"} <= set(cols), f"answer_columns gave {sorted(cols)}")
            json.dumps(cols)
    with rules.rule("the widget reference names a study-app widget"):
        ref = kind.widget
        widget = load_entry_point(ref) if isinstance(ref, str) else ref
        _require(
            all(hasattr(widget, a) for a in ("template", "script", "needs_editor")), f"{ref!r} names {widget!r:.60}"
        )


def _context(dom: Any, query: Query, n: int, g: np.random.Generator) -> FeedbackContext:
    """What the learner gives ``make_feedback`` for an answer to ``query``: N fresh samples from its
    state on demand, the domain and the generator (as the agents build it)."""
    return FeedbackContext(partial(dom.sample_trajectories, query.state, n, g), dom, g)


def _items(made) -> list:
    """The feedback items of a ``make_feedback`` result (one item, or a list of terms)."""
    return list(made) if isinstance(made, (list, tuple)) else [made]
