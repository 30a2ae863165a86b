"""An agent's options, grouped by what they set: the sizes, the teacher model, the selection,
and the interaction types' learner options.

:class:`~inquire_opt.learning.agents.InquireAgent` takes

- ``sizes=SampleSizes(n_trajectories=N, n_weights=M)``: the sample set T of N trajectories
  drawn per query (Algorithm 2) and the M weight samples of the belief (Eq. 9);
- ``teacher_model=TeacherModel(beta=..., betas=...)``: the learner's model of the teacher,
  its rationality ``beta`` (Eq. 2-8) and, optionally, a beta per interaction type or
  ``"estimate"`` (:mod:`~inquire_opt.learning.rationality`);
- ``selection=SelectionOptions(acquisition=..., gain_precision=..., workspace=...)``: how
  queries are scored (:mod:`inquire_opt.acquisition`) and in what precision;
- ``type_options={...}``: the learner options the interaction types declare
  (:attr:`~inquire_opt.core.interactions.InteractionType.learner_options`, e.g.
  ``{"binary_update": "softmax"}``).

Each option object is frozen and checks its values on construction.  A configuration names
the same options flat (``ExperimentConfig(agent_options={"inquire": {"betas": "estimate"}})``,
an an ``AgentSpec``'s ``options``):
:func:`group_options` folds such a flat mapping into the grouped keywords.  The agent's old
flat keywords (``InquireAgent(domain, types, n_trajectories=200, binary_update="softmax")``)
still work for one release with a ``DeprecationWarning`` that names the grouped form
(:func:`legacy_keywords`).
"""

from __future__ import annotations

import difflib
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from inquire_opt._validate import finite_number, positive_int
from inquire_opt.acquisition.base import Acquisition, get_acquisition
from inquire_opt.acquisition.information_gain import GainWorkspace
from inquire_opt.acquisition.screening import PRECISIONS
from inquire_opt.core.interactions import INTERACTIONS, InteractionType
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.rationality import ESTIMATE

__all__ = [
    "SampleSizes",
    "TeacherModel",
    "SelectionOptions",
    "OPTION_GROUPS",
    "FLAT_OPTIONS",
    "type_option_names",
    "check_type_options",
    "checked_option",
    "group_options",
    "legacy_keywords",
    "resolve_options",
]


@dataclass(frozen=True)
class SampleSizes:
    """How many samples the agent draws: ``n_trajectories`` N, the trajectories of the sample
    set T a query is chosen from (Algorithm 2; a domain may ask for more than 2), and
    ``n_weights`` M, the weight samples of the belief over which the gain is computed (Eq. 9)."""

    n_trajectories: int = 1000
    n_weights: int = 100

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "n_trajectories", positive_int("the number of sampled trajectories N", self.n_trajectories, 2)
        )
        object.__setattr__(self, "n_weights", positive_int("the number of weight samples M", self.n_weights, 1))


@dataclass(frozen=True)
class TeacherModel:
    """The learner's model of the teacher: the rationality ``beta`` of every answer (Eq. 2-8,
    finite, >= 0) and ``betas``, a beta per interaction type (a mapping type -> beta; a type
    not named keeps ``beta``) or ``"estimate"`` (estimated from the answers,
    :mod:`~inquire_opt.learning.rationality`); None: every type at ``beta``."""

    beta: float = 20.0
    betas: Mapping[str, float] | str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "beta", finite_number("beta", self.beta, minimum=0.0))
        betas = self.betas
        if isinstance(betas, Mapping):
            for name, value in betas.items():
                finite_number(f"betas[{name!r}]", value, minimum=0.0)
            object.__setattr__(self, "betas", dict(betas))
        elif betas is not None and betas != ESTIMATE:
            raise ConfigurationError(f"betas must be a mapping type -> beta, {ESTIMATE!r} or None, got {betas!r}")
        if (betas == ESTIMATE or (isinstance(betas, Mapping) and betas)) and self.beta <= 0:
            raise ConfigurationError(f"per-type betas need the learner's beta > 0, got beta={self.beta}")


@dataclass(frozen=True)
class SelectionOptions:
    """How the agent scores queries: ``acquisition``, a name in
    :data:`~inquire_opt.acquisition.ACQUISITIONS` or an
    :class:`~inquire_opt.acquisition.Acquisition` (expected information gain by default);
    ``gain_precision``, ``"float32-screened"`` (screen in single precision, decide in double:
    the same choices) or ``"float64"``; ``workspace``, the
    ``GainWorkspace`` (``inquire_opt.acquisition.information_gain``) of reusable buffers to
    compute in (None: the agent's own, of ``gain_precision``)."""

    acquisition: str | Acquisition = "information-gain"
    gain_precision: str = "float32-screened"
    workspace: GainWorkspace | None = None

    def __post_init__(self) -> None:
        get_acquisition(self.acquisition)  # an unknown name: an error with close matches
        if self.gain_precision not in PRECISIONS:
            raise ConfigurationError(f"unknown gain precision {self.gain_precision!r}; known: {', '.join(PRECISIONS)}")
        workspace = self.workspace
        if workspace is not None and not isinstance(workspace, GainWorkspace):
            raise ConfigurationError(f"workspace must be a GainWorkspace or None, got {type(workspace).__name__}")
        if workspace is not None and self.gain_precision not in (PRECISIONS[0], workspace.precision):
            raise ConfigurationError(
                f"gain_precision={self.gain_precision!r} disagrees with the workspace's precision "
                f"{workspace.precision!r}: give one of them"
            )


#: the agent's keyword of each option object, and its class
OPTION_GROUPS: dict[str, type[Any]] = {
    "sizes": SampleSizes,
    "teacher_model": TeacherModel,
    "selection": SelectionOptions,
}


#: each option object's field, as a flat option name -> the agent's keyword of that object
FLAT_OPTIONS: dict[str, str] = {f.name: group for group, cls in OPTION_GROUPS.items() for f in fields(cls)}


def type_option_names(types: Iterable[InteractionType] = ()) -> list[str]:
    """The learner options ``types`` and every registered interaction type declare, sorted."""
    known = {opt for t in types for opt in t.learner_options}
    known |= {opt for n in INTERACTIONS for opt in INTERACTIONS.get(n).learner_options}
    return sorted(known)


def check_type_options(options: Mapping[str, Any] | None, types: Iterable[InteractionType]) -> dict[str, Any]:
    """``options`` as a dict, or a :class:`ConfigurationError` naming the first option no type
    declares (with close matches).  An option of a registered type the agent does not ask is
    accepted (and ignored by the agent)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise ConfigurationError(f"type_options must be a mapping option -> value, got {type(options).__name__}")
    known = type_option_names(types)
    unknown = sorted(set(options) - set(known))
    if unknown:
        hint = difflib.get_close_matches(unknown[0], known, n=2, cutoff=0.5)
        raise ConfigurationError(
            f"unknown interaction-type option {unknown[0]!r}"
            + (f"; did you mean {' or '.join(map(repr, hint))}?" if hint else "")
            + f" (the interaction types declare: {', '.join(known)})"
        )
    return dict(options)


def checked_option(group: str, value: Any) -> Any:
    """``value`` if it is an instance of the ``group`` keyword's class, else a clear error."""
    cls = OPTION_GROUPS[group]
    if not isinstance(value, cls):
        raise ConfigurationError(f"{group} must be a {cls.__name__}, got {type(value).__name__} {value!r:.60}")
    return value


def group_options(flat: Mapping[str, Any], given: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The agent keywords ``given`` with the flat options ``flat`` folded in: a field of an
    option object (``n_trajectories``, ``beta``, ``gain_precision``, ...) replaces that field of
    the keyword's object (``given``'s, or the default), an interaction type's learner option
    joins ``type_options``, and any other name (an agent class's own option, e.g. ``states``)
    is a keyword of its own.  A flat option wins over ``given``."""
    out = dict(given or {})
    by_field = FLAT_OPTIONS
    type_names = set(type_option_names())
    picked: dict[str, dict[str, Any]] = {}
    for name, value in flat.items():
        if name in by_field:
            picked.setdefault(by_field[name], {})[name] = value
        elif name in type_names:
            out["type_options"] = {**(out.get("type_options") or {}), name: value}
        else:
            out[name] = value
    for group, values in picked.items():
        base = out.get(group)
        base = OPTION_GROUPS[group]() if base is None else checked_option(group, base)
        out[group] = replace(base, **values)
    return out


def _new_form(grouped: Mapping[str, Any], names: Iterable[str]) -> str:
    """The keywords of ``grouped`` that the flat ``names`` went into, as source text."""
    by_field = FLAT_OPTIONS
    type_names = set(type_option_names())
    shown = dict.fromkeys(by_field[n] if n in by_field else "type_options" if n in type_names else n for n in names)
    return ", ".join(f"{k}={grouped[k]!r}" for k in shown)


def legacy_keywords(
    owner: str, keywords: Mapping[str, Any], given: Mapping[str, Any], *, stacklevel: int = 3
) -> dict[str, Any]:
    """The old flat ``keywords`` of ``owner`` (``"InquireAgent"``, ``"make_agent"``) folded
    into the grouped ``given`` (:func:`group_options`), with a ``DeprecationWarning``
    that names the grouped form.  A keyword that is neither a field of an option object nor a
    type's learner option is an error with close matches (the warning is not given then)."""
    by_field = FLAT_OPTIONS
    type_names = type_option_names()
    unknown = sorted(set(keywords) - set(by_field) - set(type_names))
    if unknown:
        allowed = [*OPTION_GROUPS, "type_options", "costs", "belief_sampler", "name"]
        hint = difflib.get_close_matches(unknown[0], [*allowed, *by_field, *type_names], n=2, cutoff=0.5)
        raise ConfigurationError(
            f"unknown agent option {unknown[0]!r}"
            + (f"; did you mean {' or '.join(map(repr, hint))}?" if hint else "")
            + f" ({owner} takes {', '.join(allowed)}; the interaction types' options go in type_options: "
            f"{', '.join(type_names)})"
        )
    grouped = group_options(keywords, given)
    old = ", ".join(f"{k}={v!r}" for k, v in keywords.items())
    warnings.warn(
        f"{owner}({old}) is deprecated and will be removed in the next release; "
        f"pass {_new_form(grouped, keywords)} (inquire_opt.learning.agent_options)",
        DeprecationWarning,
        stacklevel=stacklevel,
    )
    return grouped


def resolve_options(
    sizes: SampleSizes | None,
    teacher_model: TeacherModel | None,
    selection: SelectionOptions | None,
    type_options: Mapping[str, Any] | None,
    deprecated: Mapping[str, Any],
) -> tuple[SampleSizes, TeacherModel, SelectionOptions, Mapping[str, Any] | None]:
    """An agent constructor's option objects: each given one checked, a missing one the
    default, with the ``deprecated`` flat keywords folded in (:func:`legacy_keywords`; the
    warning points at the code that built the agent)."""
    given: dict[str, Any] = {"sizes": sizes, "teacher_model": teacher_model, "selection": selection}
    given["type_options"] = type_options
    if deprecated:
        given = legacy_keywords("InquireAgent", deprecated, given, stacklevel=4)

    def checked(group: str) -> Any:
        value = given.get(group)
        return checked_option(group, OPTION_GROUPS[group]() if value is None else value)

    return checked("sizes"), checked("teacher_model"), checked("selection"), given.get("type_options")
