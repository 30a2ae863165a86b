"""Noisy simulated teachers: the oracle's answers, corrupted by a model of human error.

:class:`NoisyTeacher` (registered as ``"noisy"``) answers every interaction type by its
own noise model with its own parameters, on top of the oracle's sample sets (so a
noise-free type answers exactly as :class:`~inquire_opt.teachers.oracle.OracleTeacher`,
bit for bit, and draws nothing):

``model="boltzmann"`` (Boltzmann rationality, the learner's own kind of response model,
Eq. 2-8, at the teacher's ``beta`` of the type):

- demonstration: a draw from ``softmax(beta * phi(t) . w*)`` over the oracle's set (its
  own sample set T' of Eq. 68, or the query's T with ``demonstration="query"``);
- preference: Bradley-Terry, ``P(choose j) = sigmoid(beta * (r_j - r_i))``;
- correction: a draw from ``softmax(beta * s(c))`` over the rejection-sampled set of
  trajectories better than q (Eq. 69), with ``s`` the oracle's own objective, the log ratio
  of reward gain to ``exp(distance)`` (Eq. 71), so ``beta -> inf`` is the oracle's argmax;
- binary: a noisy threshold, ``P(good) = sigmoid(beta * (r_q - r_alpha))`` with ``r_alpha``
  the alpha quantile of the rewards of the oracle's fresh set (Eq. 72; the smallest reward
  that at least a fraction alpha of the set does not exceed, the oracle's own threshold).

``model="error"`` (an error rate ``epsilon`` of the type): with probability ``epsilon`` the
answer is replaced by

- preference: a uniformly random choice of the two shown;
- correction: a uniformly random trajectory of the oracle's first rejection batch T'
  (better or worse than q: an arbitrary "correction");
- binary: the flipped answer;
- demonstration: a uniform draw from the lower ``lower`` fraction (by reward under ``w*``,
  default the lower half) of the oracle's set.

Options (``make_teacher("noisy", domain, w_star, **options)``, ``--teacher-option KEY=VALUE``,
``--teacher noisy:KEY=VALUE,...`` or ``@FILE.json``): ``model``, ``beta``, ``epsilon`` and
``lower`` apply to every type; ``TYPE.KEY`` (``binary.beta=2``) to one type and wins; a
mapping ``beta={"binary": 2}`` is the same as the per-type keys.  When no model is given, a
type whose only noise parameter is ``epsilon`` uses the error model, any other the
Boltzmann model.  ``beta`` lies in ``[0, inf]`` (inf, the default: noise-free; 0: uniformly
random), ``epsilon`` in ``[0, 1]`` (0, the default: noise-free).  Every other option is the
oracle's (``n_trajectories``, ``alpha``, ...).  Bad options raise
:class:`~inquire_opt.errors.ConfigurationError`.

A type without a noise model here (a plugin's) gets the oracle's answer.

Every random draw of the noise comes from the ``rng`` given to :meth:`NoisyTeacher.answer` (in an
experiment, the unit's teacher stream), after the oracle's own draws, so records stay
identical on any number of workers.  ``stats["noise_TYPE"]`` counts the answers that differ
from the oracle's.
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from typing import Any, Callable, ClassVar, Mapping

import numpy as np

from inquire_opt.core.domain import Domain
from inquire_opt.core.types import Query, Trajectory, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.teachers import oracle as _oracle
from inquire_opt.teachers.oracle import OracleTeacher, correction_candidates

__all__ = ["NoisyTeacher", "TypeNoise", "noise_settings", "NOISE_MODELS", "NOISY_TYPES"]

NOISE_MODELS = ("boltzmann", "error")
#: the interaction types with a noise model
NOISY_TYPES = ("demonstration", "preference", "correction", "binary")
#: the noise parameters and the models that use them
PARAMETERS = {"model": NOISE_MODELS, "beta": ("boltzmann",), "epsilon": ("error",), "lower": ("error",)}


@dataclass(frozen=True)
class TypeNoise:
    """The noise of one interaction type: its model and that model's parameters."""

    model: str = "boltzmann"
    beta: float = math.inf
    epsilon: float = 0.0
    lower: float = 0.5

    @property
    def perfect(self) -> bool:
        """Whether the type answers exactly as the oracle."""
        return self.beta == math.inf if self.model == "boltzmann" else self.epsilon == 0.0


def _number(key: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, str) and value.strip().lower() in ("inf", "infinity"):
        value = math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigurationError(f"noisy teacher option {key} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or not low <= value <= high:
        raise ConfigurationError(f"noisy teacher option {key} must lie in [{low:g}, {high:g}], got {value!r}")
    return value


def _type_name(key: str, name: str) -> str:
    if name not in NOISY_TYPES:
        close = difflib.get_close_matches(name, NOISY_TYPES, n=2, cutoff=0.4)
        hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ConfigurationError(f"noisy teacher option {key}: unknown interaction type {name!r}.{hint} "
                                 f"Types with a noise model: {', '.join(NOISY_TYPES)}")
    return name


def noise_settings(options: Mapping[str, Any]) -> tuple[dict[str, TypeNoise], dict[str, Any]]:
    """``(type -> TypeNoise, the remaining options)`` from a noisy teacher's options (see the
    module docstring); the remaining options are the oracle's.  Raises
    :class:`ConfigurationError` for a bad value, an unknown type or parameter, or a
    parameter that the type's model does not use."""
    uniform: dict[str, Any] = {}
    per_type: dict[str, dict[str, Any]] = {t: {} for t in NOISY_TYPES}
    rest: dict[str, Any] = {}
    for key, value in options.items():
        head, dot, tail = str(key).partition(".")
        if dot:
            if tail not in PARAMETERS:
                close = difflib.get_close_matches(tail, PARAMETERS, n=2, cutoff=0.5)
                hint = f" Did you mean {' or '.join(repr(f'{head}.{c}') for c in close)}?" if close else ""
                raise ConfigurationError(f"unknown noisy teacher option {key!r}.{hint} Per-type parameters: "
                                         f"{', '.join(PARAMETERS)}")
            per_type[_type_name(key, head)][tail] = value
        elif key in PARAMETERS and isinstance(value, Mapping):
            for name, v in value.items():
                per_type[_type_name(f"{key}[{name!r}]", str(name))][key] = v
        elif key in PARAMETERS:
            if key != "model":
                low, high = (0.0, math.inf) if key == "beta" else (0.0, 1.0)
                _number(key, value, low, high)
            uniform[key] = value
        else:
            rest[key] = value
    if "model" not in uniform and "beta" in uniform and "epsilon" in uniform:
        raise ConfigurationError("noisy teacher: both beta and epsilon given for every type: say which model "
                                 "(model=boltzmann or model=error, or TYPE.model=...)")
    out = {}
    for name in NOISY_TYPES:
        own = per_type[name]
        model = own.get("model", uniform.get("model"))
        if model is None:
            uses_epsilon = "epsilon" in own or ("epsilon" in uniform and "beta" not in own)
            model = "error" if uses_epsilon and "beta" not in own else "boltzmann"
        if model not in NOISE_MODELS:
            raise ConfigurationError(f"noisy teacher: the model of {name} must be one of {', '.join(NOISE_MODELS)}, "
                                     f"got {model!r}")
        ignored = [k for k in own if model not in PARAMETERS[k]]
        if ignored:
            raise ConfigurationError(f"noisy teacher: {', '.join(f'{name}.{k}' for k in ignored)} does not apply to "
                                     f"the {model} model of {name}")
        values = {k: v for k, v in uniform.items() if k != "model" and model in PARAMETERS[k]}
        values.update({k: v for k, v in own.items() if k != "model"})
        if "lower" in values and name != "demonstration":
            if "lower" in own:
                raise ConfigurationError(f"noisy teacher: {name}.lower applies to demonstrations only")
            values.pop("lower")
        noise = TypeNoise(
            model=model,
            beta=_number(f"{name}.beta", values.get("beta", math.inf), 0.0, math.inf),
            epsilon=_number(f"{name}.epsilon", values.get("epsilon", 0.0), 0.0, 1.0),
            lower=_number(f"{name}.lower", values.get("lower", 0.5), 0.0, 1.0),
        )
        if name == "demonstration" and noise.model == "error" and noise.lower == 0.0 and noise.epsilon > 0:
            raise ConfigurationError("noisy teacher: demonstration.lower must be > 0 (the fraction to draw from)")
        out[name] = noise
    return out, rest


def _sigmoid(x: float) -> float:
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


def _softmax_draw(values: np.ndarray, beta: float, rng: np.random.Generator) -> int:
    """An index drawn with probabilities ``softmax(beta * values)`` (uniform at beta = 0)."""
    z = beta * np.asarray(values, dtype=float)
    z -= z.max()
    p = np.exp(z)
    return int(rng.choice(len(p), p=p / p.sum()))


class NoisyTeacher(OracleTeacher):
    """The oracle with a noise model per interaction type (see the module docstring)."""

    name: ClassVar[str] = "noisy"

    def __init__(self, domain: Domain, w_star: np.ndarray, **options: Any) -> None:
        noise, rest = noise_settings(options)
        super().__init__(domain, w_star, **rest)
        demo = noise["demonstration"]
        if self.demonstration == "optimal" and demo.model == "boltzmann" and not demo.perfect:
            raise ConfigurationError("noisy teacher: a Boltzmann demonstration draws from a sample set; with "
                                     "demonstration=optimal use the error model (demonstration.model=error)")
        self.noise = noise

    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        noise = self.noise.get(query.interaction)
        if noise is None or noise.perfect:
            return super().answer(query, rng)  # the oracle's answer, drawing nothing more
        self.stats[query.interaction] += 1
        self.answers += 1
        exact, answer = NOISY_ANSWERS[noise.model][query.interaction](self, query, rng, noise)
        if not exact:
            self.stats[f"noise_{query.interaction}"] += 1
        return answer

    def _demonstration_set(self, query: Query, rng: np.random.Generator) -> TrajectorySet:
        if self.demonstration == "query":
            return query.trajectories
        return self.own_samples(query, "demonstration", rng)


# ------------------------------------------------------------------ the answers: (same as the oracle's?, answer)
def _boltzmann_demonstration(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise):
    own = teacher._demonstration_set(query, rng)
    rewards = own.phi @ teacher.w_star
    k = _softmax_draw(rewards, noise.beta, rng)
    return k == int(np.argmax(rewards)), own[k]


def _boltzmann_preference(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise):
    r = query.trajectories.phi @ teacher.w_star
    choice = int(rng.random() < _sigmoid(noise.beta * float(r[1] - r[0])))
    return choice == int(np.argmax(r)), choice


def _boltzmann_correction(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise):
    found = correction_candidates(teacher, query, rng)
    if found is None:
        return True, query.trajectories[0]
    candidates, score = found
    k = _softmax_draw(score, noise.beta, rng)
    return k == int(np.argmax(score)), candidates[k]


def _threshold(teacher: NoisyTeacher, query: Query, rng) -> tuple[bool, float]:
    """The oracle's binary answer (Eq. 72) and the query's reward margin over the alpha quantile."""
    rewards = teacher.own_samples(query, "binary", rng).phi @ teacher.w_star
    r_q = float(query.trajectories.phi[0] @ teacher.w_star)
    # the alpha quantile as the oracle's rule has it: the smallest reward r with mean(rewards <= r) >= alpha
    r_alpha = float(np.quantile(rewards, teacher.alpha, method="inverted_cdf"))
    return bool(np.mean(rewards <= r_q) >= teacher.alpha), r_q - r_alpha


def _boltzmann_binary(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise):
    exact, margin = _threshold(teacher, query, rng)
    good = bool(rng.random() < _sigmoid(noise.beta * margin))
    return good == exact, good


def _erring(oracle_answer: Callable, wrong: Callable):
    """An error-model answer: the oracle's, replaced by ``wrong(...)`` with probability epsilon."""

    def answer(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise):
        right = oracle_answer(teacher, query, rng)
        if rng.random() >= noise.epsilon:
            return True, right
        other = wrong(teacher, query, rng, noise, right)
        return _same_answer(other, right), other

    return answer


def _same_answer(a: Any, b: Any) -> bool:
    if isinstance(a, Trajectory) and isinstance(b, Trajectory):
        return bool(np.array_equal(a.phi, b.phi))
    return a == b


def _low_demonstration(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise, right):
    own = teacher._demonstration_set(query, rng)  # T' (also for demonstration="optimal"), or T
    order = np.argsort(own.phi @ teacher.w_star, kind="stable")
    low = order[: max(1, int(math.ceil(noise.lower * len(order))))]
    return own[int(low[rng.integers(len(low))])]


def _random_correction(teacher: NoisyTeacher, query: Query, rng, noise: TypeNoise, right):
    batch = teacher.own_samples(query, "correction", rng, 0)
    return batch[int(rng.integers(len(batch)))]


NOISY_ANSWERS: dict[str, dict[str, Callable]] = {
    "boltzmann": {
        "demonstration": _boltzmann_demonstration,
        "preference": _boltzmann_preference,
        "correction": _boltzmann_correction,
        "binary": _boltzmann_binary,
    },
    "error": {
        "demonstration": _erring(_oracle.demonstration, _low_demonstration),
        "preference": _erring(_oracle.preference, lambda t, q, rng, n, right: int(rng.integers(2))),
        "correction": _erring(_oracle.correction, _random_correction),
        "binary": _erring(_oracle.binary, lambda t, q, rng, n, right: not right),
    },
}
