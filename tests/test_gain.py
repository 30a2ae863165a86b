import math
import tracemalloc
import warnings

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.acquisition import information_gain as G
from inquire_opt.core.types import unit_rows

from . import enumeration

KINDS = ["demonstration", "preference", "correction", "binary"]


def _problem(rng, n=6, m=5, d=3):
    return unit_rows(rng.standard_normal((n, d))), unit_rows(rng.standard_normal((m, d)))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gain_matches_direct_enumeration_of_eq2(kind, seed):
    rng = np.random.default_rng(seed)
    phi, omega = _problem(rng, n=6, m=5, d=3)
    beta = 3.0
    fast = io.information_gain(kind, phi, omega, beta)
    slow = np.array(enumeration.gain(kind, phi.tolist(), omega.tolist(), beta))
    assert fast.shape == slow.shape
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-13)


KERNEL_FUNCS = {"preference": G.preference_gains, "correction": G.correction_gains}


@pytest.mark.parametrize("kind", ["preference", "correction"])
@pytest.mark.parametrize("kernel", ["factored", "stable"])
@pytest.mark.parametrize("beta", [0.5, 20.0, 60.0])
def test_blocked_kernels_match_dense_formula_across_block_sizes(kind, kernel, beta):
    rng = np.random.default_rng(3)
    phi, omega = _problem(rng, n=37, m=11, d=4)
    r = io.reward_matrix(3 * phi, omega, beta)
    dense = G.gain_from_log_probabilities(io.get_interaction(kind).log_probabilities(r))
    for block_bytes in (8, 8 * 37 * 11 * 3, 2**30):  # one row, three rows, everything
        fast = KERNEL_FUNCS[kind](r, G.GainWorkspace(block_bytes=block_bytes), kernel=kernel)
        np.testing.assert_allclose(fast, dense, rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("kind", ["preference", "correction"])
def test_auto_kernel_falls_back_to_stable_for_wide_reward_spreads(kind):
    rng = np.random.default_rng(11)
    phi, omega = _problem(rng, n=20, m=6, d=3)
    wide = io.reward_matrix(50 * phi, omega, 200.0)  # spread ~2e4 >> FACTORED_RANGE
    assert np.ptp(wide, axis=0).max() > G.FACTORED_RANGE
    with pytest.raises(io.ConfigurationError, match="factored kernel"):
        KERNEL_FUNCS[kind](wide, kernel="factored")
    np.testing.assert_array_equal(KERNEL_FUNCS[kind](wide), KERNEL_FUNCS[kind](wide, kernel="stable"))
    with pytest.raises(io.ConfigurationError, match="unknown gain kernel"):
        KERNEL_FUNCS[kind](wide, kernel="fast")


def test_workspace_is_reused_across_calls():
    rng = np.random.default_rng(4)
    phi, omega = _problem(rng, n=50, m=20, d=4)
    ws = G.GainWorkspace(block_bytes=8 * 50 * 20 * 4)
    io.information_gain("correction", phi, omega, 20.0, workspace=ws)
    buffers = {k: v.__array_interface__["data"][0] for k, v in ws._buffers.items()}
    io.information_gain("preference", phi, omega, 20.0, workspace=ws)
    assert {k: v.__array_interface__["data"][0] for k, v in ws._buffers.items() if k in buffers} == buffers


def test_preference_order_is_triu_and_pairs_decode():
    rng = np.random.default_rng(5)
    phi, omega = _problem(rng, n=9, m=6, d=3)
    g = io.information_gain("preference", phi, omega, 5.0)
    i, j = np.triu_indices(9, 1)
    pref = io.get_interaction("preference")
    for k in range(len(g)):
        assert pref.pair(k, 9) == (i[k], j[k])
        # the gain of pair k equals that of the two-trajectory problem (i, j)
        two = io.information_gain("preference", phi[[i[k], j[k]]], omega, 5.0)
        assert two[0] == pytest.approx(g[k], rel=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_gain_is_mutual_information_bounded(kind):
    rng = np.random.default_rng(6)
    phi, omega = _problem(rng, n=12, m=8, d=4)
    g = io.information_gain(kind, phi, omega, 20.0)
    n_choices = {"demonstration": 12, "preference": 2, "correction": 12, "binary": 2}[kind]
    assert np.all(g >= -1e-12)
    assert np.all(g <= min(math.log(8), math.log(n_choices)) + 1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_identical_weight_samples_give_zero_gain(kind):
    """A collapsed belief (all samples equal) learns nothing from any answer."""
    rng = np.random.default_rng(7)
    phi, _ = _problem(rng, n=10, m=1, d=4)
    omega = np.repeat(unit_rows(rng.standard_normal((1, 4))), 6, axis=0)
    np.testing.assert_allclose(io.information_gain(kind, phi, omega, 20.0), 0.0, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_large_beta_and_features_no_overflow_nan_or_warning(kind):
    rng = np.random.default_rng(8)
    phi = 50.0 * rng.standard_normal((40, 4))
    omega = unit_rows(rng.standard_normal((9, 4)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            g = io.information_gain(kind, phi, omega, 200.0)
    assert np.all(np.isfinite(g))
    assert np.all(g >= -1e-9)


@pytest.mark.parametrize("kind", ["preference", "correction"])
def test_paper_scale_gain_memory_well_under_2gb(kind):
    rng = np.random.default_rng(9)
    phi, omega = _problem(rng, n=1000, m=100, d=8)
    tracemalloc.start()
    try:
        io.information_gain(kind, phi, omega, 20.0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 0.5 * 2**30, f"peak {peak / 2**20:.0f} MiB"


def test_bad_input_is_rejected_with_clear_errors():
    rng = np.random.default_rng(10)
    phi, omega = _problem(rng, n=5, m=4, d=3)
    with pytest.raises(io.ShapeError, match="feature dimension"):
        io.information_gain("preference", phi, omega[:, :2], 1.0)
    bad = phi.copy()
    bad[2, 1] = np.nan
    with pytest.raises(io.ConfigurationError, match="non-finite"):
        io.information_gain("correction", bad, omega, 1.0)
    bad[2, 1] = np.inf
    with pytest.raises(io.ConfigurationError, match="non-finite"):
        io.information_gain("binary", bad, omega, 1.0)
    with pytest.raises(io.ConfigurationError, match="N >= 2"):
        io.information_gain("preference", phi[:1], omega, 1.0)
    with pytest.raises(io.ConfigurationError, match="N >= 2"):
        io.information_gain("binary", phi[:1], omega, 1.0)
    with pytest.raises(io.ConfigurationError, match="M >= 1"):
        io.information_gain("binary", phi, omega[:0], 1.0)
    with pytest.raises(io.UnknownNameError, match="Did you mean 'preference'"):
        io.information_gain("preferense", phi, omega, 1.0)
    with pytest.raises(io.ConfigurationError, match="beta"):
        io.information_gain("binary", phi, omega, float("nan"))
