import math
import warnings

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.core.types import unit_rows


def _random_sets(rng, d=4, k=6):
    sets = []
    for i in range(k):
        plus = rng.standard_normal((1 if i % 3 else 4, d))  # some items with |c+| > 1 (binary -)
        minus = rng.standard_normal((1 + i % 5, d))
        sets.append((plus, minus))
    return sets


def _direct(sets, w, beta):
    total = 0.0
    for plus, minus in sets:
        num = sum(math.exp(beta * float(p @ w)) for p in plus)
        den = num + sum(math.exp(beta * float(p @ w)) for p in minus)
        total += math.log(num / den)
    return total


def test_log_likelihood_matches_eq_11_directly():
    rng = np.random.default_rng(0)
    sets = _random_sets(rng)
    fs = io.FeedbackSet.from_sets(sets, beta=2.0)
    w = unit_rows(rng.standard_normal((5, 4)))
    got = fs.log_likelihood(w)
    np.testing.assert_allclose(got, [_direct(sets, x, 2.0) for x in w], rtol=1e-12)


def test_single_preference_by_hand():
    fs = io.FeedbackSet.from_sets([([[1.0, 0.0]], [[0.0, 1.0]])], beta=1.0)
    # l(w) = log(e^1 / (e^1 + e^0)) at w = (1, 0)
    assert fs.log_likelihood(np.array([[1.0, 0.0]]))[0] == pytest.approx(1 - math.log(math.e + 1), rel=1e-14)


def test_gradient_matches_central_differences():
    rng = np.random.default_rng(1)
    fs = io.FeedbackSet.from_sets(_random_sets(rng), beta=3.0)
    w = rng.standard_normal((3, 4))
    _, grad = fs.log_likelihood_and_gradient(w)
    h = 1e-6
    numeric = np.zeros_like(w)
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        numeric[:, j] = (fs.log_likelihood(w + e) - fs.log_likelihood(w - e)) / (2 * h)
    np.testing.assert_allclose(grad, numeric, rtol=1e-6, atol=1e-6)


def test_gradient_of_singleton_c_plus_is_eq_13():
    rng = np.random.default_rng(2)
    plus, minus = rng.standard_normal((1, 3)), rng.standard_normal((4, 3))
    beta, w = 2.0, unit_rows(rng.standard_normal((1, 3)))
    fs = io.FeedbackSet.from_sets([(plus, minus)], beta=beta)
    rows = np.vstack([plus, minus])
    soft = np.exp(beta * rows @ w[0])
    soft /= soft.sum()
    eq13 = beta * (plus[0] - soft @ rows)
    np.testing.assert_allclose(fs.log_likelihood_and_gradient(w)[1][0], eq13, rtol=1e-12)


def test_large_beta_and_features_are_stable():
    rng = np.random.default_rng(3)
    sets = [(50 * rng.standard_normal((3, 4)), 50 * rng.standard_normal((200, 4))) for _ in range(5)]
    fs = io.FeedbackSet.from_sets(sets, beta=200.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            ll, g = fs.log_likelihood_and_gradient(unit_rows(rng.standard_normal((7, 4))))
    assert np.all(np.isfinite(ll)) and np.all(np.isfinite(g))
    assert np.all(ll <= 0)


def test_extend_equals_building_at_once():
    rng = np.random.default_rng(4)
    sets = _random_sets(rng)
    w = unit_rows(rng.standard_normal((4, 4)))
    whole = io.FeedbackSet.from_sets(sets, 1.5)
    parts = io.FeedbackSet.from_sets([], 1.5)
    for s in sets:
        parts = parts.extend(io.FeedbackSet.from_sets([s], 1.5))
    np.testing.assert_allclose(parts.log_likelihood(w), whole.log_likelihood(w), rtol=1e-13)
    assert parts.size == len(sets)


def test_bad_feedback_sets_are_rejected():
    with pytest.raises(io.ShapeError, match="non-empty"):
        io.FeedbackSet.from_sets([(np.zeros((0, 2)), np.ones((1, 2)))], 1.0)
    with pytest.raises(io.ShapeError, match="dimension"):
        io.FeedbackSet.from_sets([(np.ones((1, 2)), np.ones((1, 2))), (np.ones((1, 3)), np.ones((1, 3)))], 1.0)
    fs = io.FeedbackSet.from_sets([(np.ones((1, 2)), np.zeros((1, 2)))], 1.0)
    with pytest.raises(io.ShapeError, match="dimension"):
        fs.log_likelihood(np.ones((1, 3)))
    with pytest.raises(io.ConfigurationError, match="non-finite"):
        io.FeedbackSet.from_sets([(np.array([[np.nan, 1.0]]), np.ones((1, 2)))], 1.0)
