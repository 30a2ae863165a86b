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
answer is replaced by (for the paper's four types)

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

Any registered interaction type takes these options: each type's noise models live with the
type (:meth:`~inquire_opt.core.interactions.InteractionType.noisy_answer`); a type without its
own draws from its own log probabilities at the teacher's beta (Boltzmann) or answers a
uniformly random other choice (error).  ``skip`` (in ``[0, 1]``, default 0, any model): the
probability that the teacher declines a question of the type (the answer is
:data:`~inquire_opt.core.types.SKIP`; the learner then changes no belief).  A type may declare
noise parameters of its own (``demonstration.lower``).

Every random draw of the noise comes from the ``rng`` given to :meth:`NoisyTeacher.answer` (in an
experiment, the unit's teacher stream), after the oracle's own draws, so records stay
identical on any number of workers.  ``stats["noise_TYPE"]`` counts the answers that differ
from the oracle's.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from inquire_opt._validate import MAX_TEACHER_BETA
from inquire_opt.core.domain import Domain
from inquire_opt.core.interactions import INTERACTIONS, InteractionType
from inquire_opt.core.types import SKIP, Query
from inquire_opt.errors import ConfigurationError
from inquire_opt.teachers.oracle import OracleTeacher

__all__ = ["NoisyTeacher", "TypeNoise", "noise_settings", "NOISE_MODELS"]

NOISE_MODELS = ("boltzmann", "error")
#: the noise parameters every type takes and the models that use them
PARAMETERS = {"model": NOISE_MODELS, "beta": ("boltzmann",), "epsilon": ("error",), "skip": NOISE_MODELS}
RANGES = {"beta": (math.inf, 0.0, math.inf), "epsilon": (0.0, 0.0, 1.0), "skip": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class TypeNoise:
    """The noise of one interaction type: its model, that model's parameters, the probability
    of a skip, and the type's own parameters (``extra``, also readable as attributes)."""

    model: str = "boltzmann"
    beta: float = math.inf
    epsilon: float = 0.0
    skip: float = 0.0
    extra: Mapping[str, float] = field(default_factory=dict)

    def __getattr__(self, name: str) -> float:
        extra = self.__dict__.get("extra", {})
        if name in extra:
            return extra[name]
        raise AttributeError(name)

    @property
    def perfect(self) -> bool:
        """Whether the type answers exactly as the oracle (skips aside)."""
        return self.beta == math.inf if self.model == "boltzmann" else self.epsilon == 0.0


def _number(key: str, value: Any, low: float, high: float) -> float:
    if isinstance(value, str) and value.strip().lower() in ("inf", "infinity"):
        value = math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigurationError(f"noisy teacher option {key} must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or not low <= value <= high:
        raise ConfigurationError(f"noisy teacher option {key} must lie in [{low:g}, {high:g}], got {value!r}")
    if key.rpartition(".")[2] == "beta" and math.isfinite(value) and value > MAX_TEACHER_BETA:
        raise ConfigurationError(
            f"noisy teacher option {key} must be at most {MAX_TEACHER_BETA:g} or inf (noise-free), got "
            f"{value!r}: a larger finite beta overflows the answer probabilities"
        )
    return value


def _types() -> dict[str, InteractionType]:
    return {name: INTERACTIONS.get(name) for name in INTERACTIONS}


def _type_name(key: str, name: str, types: Mapping[str, InteractionType]) -> str:
    if name not in types:
        close = difflib.get_close_matches(name, list(types), n=2, cutoff=0.4)
        hint = f" Did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
        raise ConfigurationError(
            f"noisy teacher option {key}: unknown interaction type {name!r}.{hint} Registered types: {', '.join(types)}"
        )
    return name


def _own_parameters(kind: InteractionType) -> dict[str, tuple]:
    """The type's own noise parameters: name -> (default, low, high, models)."""
    out = {}
    for name, spec in dict(kind.noise_parameters).items():
        default, low, high, *models = spec
        out[name] = (float(default), float(low), float(high), tuple(models[0]) if models else ("error",))
    return out


def noise_settings(options: Mapping[str, Any]) -> tuple[dict[str, TypeNoise], dict[str, Any]]:
    """``(type -> TypeNoise, the remaining options)`` from a noisy teacher's options (see the
    module docstring), for every registered interaction type; the remaining options are the
    oracle's.  Raises :class:`ConfigurationError` for a bad value, an unknown type or
    parameter, or a parameter that the type's model does not use."""
    types = _types()
    extras = {name: _own_parameters(kind) for name, kind in types.items()}
    every_extra = {k for own in extras.values() for k in own}
    known = {**PARAMETERS, **{k: ("error",) for k in every_extra}}
    uniform: dict[str, Any] = {}
    per_type: dict[str, dict[str, Any]] = {t: {} for t in types}
    rest: dict[str, Any] = {}
    for key, value in options.items():
        head, dot, tail = str(key).partition(".")
        if dot:
            if tail not in known:
                close = difflib.get_close_matches(tail, list(known), n=2, cutoff=0.5)
                hint = f" Did you mean {' or '.join(repr(f'{head}.{c}') for c in close)}?" if close else ""
                raise ConfigurationError(
                    f"unknown noisy teacher option {key!r}.{hint} Per-type parameters: {', '.join(known)}"
                )
            per_type[_type_name(key, head, types)][tail] = value
        elif key in known and isinstance(value, Mapping):
            for name, v in value.items():
                per_type[_type_name(f"{key}[{name!r}]", str(name), types)][key] = v
        elif key in known:
            if key in RANGES:
                _number(key, value, *RANGES[key][1:])
            uniform[key] = value
        else:
            rest[key] = value
    if "model" in uniform:  # a parameter that no type's model uses would be ignored: refused
        for key in (k for k in uniform if k not in ("model", "skip") and k in PARAMETERS):
            used = [t for t in types if per_type[t].get("model", uniform["model"]) in PARAMETERS[key]]
            if not used:
                raise ConfigurationError(
                    f"noisy teacher: {key} does not apply to the {uniform['model']} model (boltzmann takes beta, "
                    f"error takes epsilon); drop {key} or say model={PARAMETERS[key][0]}"
                )
    if "model" not in uniform and "beta" in uniform and "epsilon" in uniform:
        raise ConfigurationError(
            "noisy teacher: both beta and epsilon given for every type: say which model "
            "(model=boltzmann or model=error, or TYPE.model=...)"
        )
    return {name: _type_noise(name, per_type[name], uniform, extras[name]) for name in types}, rest


def _type_noise(name: str, own: dict, uniform: dict, extra: dict) -> TypeNoise:
    model = own.get("model", uniform.get("model"))
    if model is None:
        uses_epsilon = "epsilon" in own or ("epsilon" in uniform and "beta" not in own)
        model = "error" if uses_epsilon and "beta" not in own else "boltzmann"
    if model not in NOISE_MODELS:
        raise ConfigurationError(
            f"noisy teacher: the model of {name} must be one of {', '.join(NOISE_MODELS)}, got {model!r}"
        )
    models = {**PARAMETERS, **{k: spec[3] for k, spec in extra.items()}}
    foreign = [k for k in own if k not in models]
    if foreign:
        raise ConfigurationError(
            f"noisy teacher: {', '.join(f'{name}.{k}' for k in foreign)} does not apply to "
            f"{name} (its own parameters: {', '.join(extra) or 'none'})"
        )
    ignored = [k for k in own if model not in models[k]]
    if ignored:
        raise ConfigurationError(
            f"noisy teacher: {', '.join(f'{name}.{k}' for k in ignored)} does not apply to the {model} model of {name}"
        )
    values = {k: v for k, v in uniform.items() if k != "model" and k in models and model in models[k]}
    values.update({k: v for k, v in own.items() if k != "model"})
    numbers = {
        k: _number(f"{name}.{k}", values.get(k, default), low, high)
        for k, (default, low, high) in {**RANGES, **{k: s[:3] for k, s in extra.items()}}.items()
    }
    return TypeNoise(
        model=model, beta=numbers.pop("beta"), epsilon=numbers.pop("epsilon"), skip=numbers.pop("skip"), extra=numbers
    )


class NoisyTeacher(OracleTeacher):
    """The oracle with a noise model per interaction type (see the module docstring)."""

    name: ClassVar[str] = "noisy"

    def __init__(self, domain: Domain, w_star: np.ndarray, **options: Any) -> None:
        noise, rest = noise_settings(options)
        super().__init__(domain, w_star, **rest)
        for name, settings in noise.items():
            INTERACTIONS.get(name).check_noise(settings, self)
        self.noise = noise

    def answer(self, query: Query, rng: np.random.Generator) -> Any:
        noise = self.noise.get(query.interaction)
        if noise is not None and noise.skip > 0 and rng.random() < noise.skip:
            self.stats[f"skips_{query.interaction}"] += 1
            return SKIP
        if noise is None or noise.perfect:
            return super().answer(query, rng)  # the oracle's answer, drawing nothing more
        self.stats[query.interaction] += 1
        self.answers += 1
        exact, answer = query.kind.noisy_answer(self, query, rng, noise)
        if not exact:
            self.stats[f"noise_{query.interaction}"] += 1
        return answer
