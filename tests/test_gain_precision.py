"""Float32 screening, float64 decision (inquire_opt.acquisition.screening).

The screened kernels must (1) keep their float32 values within the stated bound of the
float64 gains, so that (2) the float64 best is always among the rescored queries, (3)
the rescored values are the float64 kernel's bit for bit, and hence (4) the argmax and
the maximum, and so every record of an experiment, equal float64 selection's.
"""

from __future__ import annotations

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.acquisition import factored as F
from inquire_opt.acquisition import information_gain as G
from inquire_opt.acquisition import screening as S
from inquire_opt.acquisition.float32 import correction_screen, dense_screen, factor32, preference_screen
from inquire_opt.core.response import binary_log_probabilities
from inquire_opt.core.types import unit_rows

KERNELS = {"correction": G.correction_gains, "preference": G.preference_gains, "binary": G.binary_gains}


def _screen_and_bound(kind: str, r: np.ndarray, ws) -> tuple[np.ndarray, float]:
    """The raw float32 screen of ``kind`` on ``r`` and its stated bound (float32 + float64)."""
    n, m = r.shape
    if kind == "binary":
        return dense_screen(binary_log_probabilities(r)), S.dense_bound(2, m) + S.dense_bound(2, m, float64=True)
    f32 = factor32(*F.factor(r))
    if kind == "correction":
        screen, h, kt = correction_screen(f32, ws)
        bound = S.correction_bound(n, m, f32.spread, h=h, kt=kt) + S.correction_bound(n, m, f32.spread, float64=True)
        assert bound <= S.correction_bound(n, m, f32.spread) + S.correction_bound(n, m, f32.spread, float64=True)
        return screen, bound
    return preference_screen(f32, ws), S.preference_bound(m, f32.spread) + S.preference_bound(
        m, f32.spread, float64=True
    )


def _rewards(rng, n, m, d=4, beta=20.0, scale=1.0, duplicates=0, jitter=0.0):
    phi = scale * unit_rows(rng.standard_normal((n, d)))
    if duplicates:  # exact ties: copies of the first rows, and near-ties: copies moved by `jitter`
        phi[-duplicates:] = phi[:duplicates] + jitter * rng.standard_normal((duplicates, d))
    return G.reward_matrix(phi, unit_rows(rng.standard_normal((m, d))), beta)


def _check_decision(kind, r, block_bytes=G.DEFAULT_BLOCK_BYTES):
    """Screened against float64 on ``r``: bound, candidates, bits; returns the screening record."""
    exact = KERNELS[kind](r, G.GainWorkspace(block_bytes))
    ws = G.GainWorkspace(block_bytes, precision="float32-screened")
    v = KERNELS[kind](r, ws)
    k = int(np.argmax(exact))
    assert int(np.argmax(v)) == k and v[k] == exact[k]  # the decision, bit for bit, first index of ties
    screen, bound = _screen_and_bound(kind, r, G.GainWorkspace(block_bytes))
    assert np.max(np.abs(screen - exact)) <= bound  # the stated bound holds
    rows = S.candidates(screen, bound)
    best = np.flatnonzero(exact == exact.max())
    assert np.isin(best, rows).all()  # every float64 best (ties too) is rescored
    rec = ws.last_screening
    if len(rows) > S.CROWDED * len(v) and kind != "preference":  # too many candidates: the float64 pass ran
        assert rec.rescored == rec.queries == len(v)
        np.testing.assert_array_equal(v, exact)
        return rec
    if rec.rescored == rec.queries:  # preference: crowded by the rows the candidates need
        assert F.pair_rows_cost(r.shape[0], rows) > S.CROWDED
        np.testing.assert_array_equal(v, exact)
        return rec
    assert rec.rescored == len(rows)
    np.testing.assert_array_equal(v[rows], exact[rows])  # rescored values are float64's bit for bit
    others = np.setdiff1d(np.arange(len(v)), rows)
    assert np.all(v[others] < exact.max())  # screening values stay below the best
    np.testing.assert_array_equal(v[others], screen[others])
    return ws.last_screening


ADVERSARIAL = {
    "plain": dict(n=60, m=20),
    "exact duplicates": dict(n=60, m=20, duplicates=30),
    "near-ties 1e-9": dict(n=60, m=20, duplicates=30, jitter=1e-9),
    "near-ties 1e-6": dict(n=50, m=15, duplicates=25, jitter=1e-6),
    "wide spread (beta * reward range ~ 78)": dict(n=40, m=12, beta=39.0),
    "flat (beta 0.01)": dict(n=40, m=12, beta=0.01),
    "large M": dict(n=12, m=3000),
    "large N": dict(n=400, m=8),
    "one sample": dict(n=30, m=1),
    "one sample, wide spread": dict(n=60, m=1, beta=39.0),  # the per-entry terms dominate: 0.2 of the bound
    "two trajectories": dict(n=2, m=9),
}


@pytest.mark.parametrize("case", list(ADVERSARIAL))
@pytest.mark.parametrize("kind", ["correction", "preference", "binary"])
def test_float64_best_is_always_rescored_on_adversarial_inputs(kind, case):
    for seed in range(3):
        _check_decision(kind, _rewards(np.random.default_rng(seed), **ADVERSARIAL[case]))


@pytest.mark.parametrize("kind", ["correction", "preference", "binary"])
def test_decision_equals_float64_over_many_seeds_shapes_and_blocks(kind):
    rng = np.random.default_rng(42)
    for _ in range(60):
        n, m = int(rng.integers(2, 70)), int(rng.integers(1, 50))
        r = _rewards(
            rng,
            n,
            m,
            d=int(rng.integers(1, 9)),
            beta=float(rng.uniform(0.1, 40)),
            duplicates=int(rng.integers(0, n // 2 + 1)),
            jitter=float(rng.choice([0, 1e-12, 1e-7])),
        )
        if np.ptp(r, axis=0).max() <= S.FLOAT32_RANGE:
            _check_decision(kind, r, block_bytes=int(rng.choice([8, 4 * n * m * 3, 2**22])))


@pytest.mark.parametrize("block_bytes", [8, 8 * 37 * 11 * 3, 2**22])
def test_rescoring_any_rows_reproduces_the_whole_float64_pass_bit_for_bit(block_bytes):
    r = _rewards(np.random.default_rng(7), 37, 11)
    u, log_u = F.factor(r)
    ws = G.GainWorkspace(block_bytes)
    whole = F.correction_gains_factored(u, log_u, ws)
    rows = np.sort(np.random.default_rng(1).choice(37, 9, replace=False))
    np.testing.assert_array_equal(F.correction_gains_factored(u, log_u, ws, rows=rows), whole[rows])
    np.testing.assert_array_equal(F.correction_gains_factored(u, log_u, ws, rows=np.arange(37)), whole)
    pairs_whole = F.preference_gains_factored(u, log_u, ws)
    pairs = np.sort(np.random.default_rng(2).choice(len(pairs_whole), 40, replace=False))
    np.testing.assert_array_equal(F.preference_gains_factored(u, log_u, ws, pairs=pairs), pairs_whole[pairs])
    np.testing.assert_array_equal(
        F.preference_gains_factored(u, log_u, ws, pairs=np.arange(len(pairs_whole))), pairs_whole
    )
    log_p = binary_log_probabilities(r)
    np.testing.assert_array_equal(G._dense_gains(log_p[rows]), G._dense_gains(log_p)[rows])


@pytest.mark.parametrize("choices", [2, 3, 7])
def test_dense_formula_screened_decides_as_float64(choices):
    """The fallback of types without a fast kernel: any (Q, C, M) log probabilities,
    near-ties (repeated queries) and peaked ones (logits ranging over hundreds) included."""
    rng = np.random.default_rng(choices)
    for scale in (0.01, 1.0, 30.0, 300.0):
        logits = scale * rng.standard_normal((50, choices, 40))
        logits[25:] = logits[:25] + rng.choice([0.0, 1e-12], size=(25, 1, 1))
        log_p = logits - np.logaddexp.reduce(logits, axis=1, keepdims=True)
        exact = G.gain_from_log_probabilities(log_p)
        ws = G.GainWorkspace(precision="float32-screened")
        v = G.gain_from_log_probabilities(log_p, ws)
        k = int(np.argmax(exact))
        assert int(np.argmax(v)) == k and v[k] == exact[k]
        bound = S.dense_bound(choices, 40) + S.dense_bound(choices, 40, float64=True)
        assert np.max(np.abs(dense_screen(log_p) - exact)) <= bound
        rows = S.candidates(dense_screen(log_p), bound)
        np.testing.assert_array_equal(v[rows], exact[rows])
        assert np.isin(np.flatnonzero(exact == exact.max()), rows).all()


def test_paper_scale_screen_rescoring_few_and_within_bound():
    """N = 1000, M = 100, beta = 20: the measured error is far inside the bound, and the
    margin leaves few queries to rescore (a uniform belief)."""
    rng = np.random.default_rng(3)
    r = _rewards(rng, 1000, 100, d=8)
    rec = _check_decision("correction", r)
    assert rec.fraction < 0.02, rec
    assert rec.margin < 5e-3


@pytest.mark.parametrize("kind", ["correction", "preference", "binary"])
def test_crowded_candidates_run_float64_and_rest_the_screen(kind):
    """A collapsed belief (every sample equal: every gain 0) leaves every query a candidate:
    the float64 pass runs, the next REST calls skip the float32 pass, then it screens again."""
    rng = np.random.default_rng(9)
    phi = unit_rows(rng.standard_normal((30, 4)))
    r = G.reward_matrix(phi, np.repeat(unit_rows(rng.standard_normal((1, 4))), 8, axis=0), 20.0)
    exact = KERNELS[kind](r)
    ws = G.GainWorkspace(precision="float32-screened")
    seen = []
    for _ in range(S.REST + 2):
        np.testing.assert_array_equal(KERNELS[kind](r, ws), exact)
        seen.append(None if ws.last_screening is None else ws.last_screening.rescored)
    queries = len(exact)
    assert seen == [queries] + [None] * S.REST + [queries]


def test_float32_log_and_exp_are_within_the_assumed_four_ulps():
    """The bounds assume numpy's float32 log and exp within 4 ulps (8u relative) on this build."""
    x = np.concatenate([np.exp(np.linspace(-87.0, 0.7, 400_001)), np.linspace(1e-3, 2.0, 400_001)]).astype(np.float32)
    exact = np.log(x.astype(np.float64))
    err = np.abs(np.log(x).astype(np.float64) - exact) / np.abs(exact).clip(1e-300)
    assert np.max(err[exact != 0]) <= S.LOG_RELATIVE * S.U32
    y = np.concatenate([np.linspace(-87.0, 88.0, 400_001), np.linspace(-1.0, 1.0, 400_001)]).astype(np.float32)
    exact = np.exp(y.astype(np.float64))
    assert np.max(np.abs(np.exp(y).astype(np.float64) - exact) / exact) <= S.EXP_RELATIVE * S.U32


@pytest.mark.parametrize("kind", ["correction", "preference"])
def test_float64_where_float32_is_not_safe_or_asked_for(kind):
    rng = np.random.default_rng(11)
    wide = _rewards(rng, 20, 6, scale=3.0, beta=20.0)  # spread ~ 100 > FLOAT32_RANGE, < FACTORED_RANGE
    assert S.FLOAT32_RANGE < np.ptp(wide, axis=0).max() < G.FACTORED_RANGE
    ws = G.GainWorkspace(precision="float32-screened")
    np.testing.assert_array_equal(KERNELS[kind](wide, ws), KERNELS[kind](wide))
    assert ws.last_screening is None
    r = _rewards(rng, 20, 6)
    KERNELS[kind](r, ws)
    assert ws.last_screening is not None
    np.testing.assert_array_equal(KERNELS[kind](r, ws, kernel="stable"), KERNELS[kind](r, kernel="stable"))
    assert ws.last_screening is None  # each call says whether it screened
    plain = G.GainWorkspace(precision="float64")
    np.testing.assert_array_equal(KERNELS[kind](r, plain), KERNELS[kind](r, G.GainWorkspace()))
    with pytest.raises(io.ConfigurationError, match="unknown gain precision 'float16'"):
        G.GainWorkspace(precision="float16")


class _CountingWorkspace(G.GainWorkspace):
    """Counts the screened calls and what they rescored, in ``log`` (shared by the copies
    the experiment makes of its agent options), to show the check is not vacuous."""

    log: list = []

    def __setattr__(self, name, value):
        if name == "last_screening" and value is not None:
            self.log.append(value)
        super().__setattr__(name, value)


FAST_OPTIONS = {"lander": {"pool_size": 40, "cem_iterations": 1, "cem_population": 8}, "lds": {"n_starts": 1}}
AGENTS = ("inquire", "inquire-weighted")  # every kernel, and the type choice with and without costs
TINY = dict(n_trajectories=40, n_weights=12, n_queries=4, runs=2, n_test_states=2, seed=7)


def _records(domain, static, precision, **sizes):
    _CountingWorkspace.log = []
    ws = _CountingWorkspace(precision=precision)
    config = io.ExperimentConfig(
        domain=domain,
        static_state=static,
        agents=AGENTS,
        domain_options=FAST_OPTIONS.get(domain, {}),
        agent_options={a: {"workspace": ws} for a in AGENTS},
        **{**TINY, **sizes},
    )
    return io.run_experiment(config)[0], list(_CountingWorkspace.log)


CONDITIONS = [("parameter-estimation", False), ("lds", True), ("lds", False), ("pizza", True), ("pizza", False)]


@pytest.mark.parametrize("domain,static", CONDITIONS)
def test_records_identical_to_float64_selection_on_the_campaign_conditions(domain, static):
    exact, plain = _records(domain, static, "float64")
    screened, screened_calls = _records(domain, static, "float32-screened")
    assert not plain and screened_calls  # the float32 path ran, and not in the float64 run
    assert sum(c.rescored for c in screened_calls) < sum(c.queries for c in screened_calls) / 4
    assert screened == exact


@pytest.mark.slow
@pytest.mark.parametrize("static", [True, False])
def test_records_identical_on_the_lander(static):
    exact, _ = _records("lander", static, "float64", runs=1)
    screened, screened_calls = _records("lander", static, "float32-screened", runs=1)
    assert screened_calls
    assert screened == exact
