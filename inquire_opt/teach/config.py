"""A study configuration file: ``inquire-opt teach --config study.toml``.

The file makes a study reproducible: the domain, the agent (or the agents and how sessions
are assigned to them, between subjects), the sizes, costs, seed, the number of sessions and
the participant's texts.  Starting the server again with the same file serves the same
study (no session is added); a file that changed an existing study is refused, naming what
changed (``sessions`` may grow: new participants get the next runs).  Unknown keys are
refused, listing the known ones.  Example::

    name = "pilot"                 # default: the file's name without .toml
    domain = "pizza"
    agents = ["inquire", "preferences-only"]
    assignment = "balanced"        # or "rotate"; between subjects, seeded by `seed`
    sessions = 12
    queries = 10                   # K
    trajectories = 200             # N
    weights = 50                   # M
    seed = 7
    costs = "paper"                # or a table: costs = {preference = 10, binary = 5}

    [texts]
    consent_file = "consent.txt"   # relative to this file; or consent = "...", "" for none
    instructions = "Place the topping where you would."
    completion_code = "C0DE42"
    hide_belief = true
    practice = "none"              # default "auto": one practice question of the agent's kind
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import ExperimentConfig

__all__ = ["STUDY_KEYS", "TEXT_FILE_KEYS", "StudySpec", "read_study_file"]

#: the top-level keys of a study file and what each must be
STUDY_KEYS: dict[str, type | tuple[type, ...]] = {
    "name": str,
    "domain": str,
    "agent": str,
    "agents": list,
    "assignment": str,
    "sessions": int,
    "queries": int,
    "trajectories": int,
    "weights": int,
    "tests": int,
    "seed": int,
    "costs": (str, dict),
    "interactions": list,
    "static_state": bool,
    "domain_options": dict,
    "plugins": list,
    "texts": dict,
}
#: the keys of the ``[texts]`` table
TEXT_FILE_KEYS: dict[str, type | tuple[type, ...]] = {
    "consent": str,
    "consent_file": str,
    "instructions": str,
    "instructions_file": str,
    "thanks": str,
    "thanks_file": str,
    "completion_code": str,
    "hide_belief": bool,
    "practice": str,
}


@dataclass(frozen=True)
class StudySpec:
    """A study file, read and checked: its name, experiment, assignment, sessions and texts."""

    name: str
    config: ExperimentConfig
    assignment: str
    sessions: int
    texts: dict = field(default_factory=dict)
    source: str = ""


def _check_keys(table: dict, known: dict, where: str) -> None:
    for key, value in table.items():
        if key not in known:
            raise ConfigurationError(f"{where}: unknown key {key!r}; known keys: {', '.join(known)}")
        want = known[key]
        if isinstance(value, bool) and want is int or not isinstance(value, want):
            names = " or ".join(t.__name__ for t in (want if isinstance(want, tuple) else (want,)))
            raise ConfigurationError(f"{where}: {key} must be {names.replace('dict', 'a table')}, got {value!r:.60}")


def _texts(table: dict, folder: Path, where: str) -> dict:
    _check_keys(table, TEXT_FILE_KEYS, f"{where} [texts]")
    texts: dict[str, Any] = {}
    for key in ("consent", "instructions", "thanks"):
        if key in table and f"{key}_file" in table:
            raise ConfigurationError(f"{where} [texts]: give {key} or {key}_file, not both")
        if f"{key}_file" in table:
            path = folder / table[f"{key}_file"]
            try:
                texts[key] = path.read_text(encoding="utf-8").strip()
            except (OSError, UnicodeDecodeError) as exc:
                raise ConfigurationError(f"{where} [texts]: cannot read {key}_file {str(path)!r} ({exc})") from None
        elif key in table:
            texts[key] = table[key].strip()
    if "consent" not in texts:  # as the command line: a short statement of what is recorded
        from inquire_opt.teach.texts import DEFAULT_CONSENT

        texts["consent"] = DEFAULT_CONSENT
    elif texts["consent"].lower() == "none":
        texts["consent"] = ""
    practice = table.get("practice", "auto")  # as the command line: a practice question of the agent's kind
    if practice not in ("auto", "none"):
        from inquire_opt.core.interactions import get_interaction

        get_interaction(practice)  # an unknown type is an error naming the known ones
    texts["practice"] = practice
    if table.get("completion_code"):
        texts["completion_code"] = table["completion_code"]
    if table.get("hide_belief"):
        texts["hide_belief"] = True
    return texts


def read_study_file(path: str | Path) -> StudySpec:
    """The study of the TOML file ``path``; a :class:`ConfigurationError` names what is wrong."""
    from inquire_opt.core.costs import parse_costs
    from inquire_opt.teach.study import ASSIGNMENTS, study_config

    path = Path(path)
    where = str(path)
    try:
        text = path.read_text(encoding="utf-8")
        table = tomllib.loads(text)
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigurationError(f"--config: cannot read {where!r} ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigurationError(f"--config: {where} is not valid TOML ({exc})") from None
    _check_keys(table, STUDY_KEYS, where)
    if "domain" not in table:
        raise ConfigurationError(f'{where}: the study\'s domain is missing (domain = "pizza", "lds", ...)')
    if ("agent" in table) == ("agents" in table):
        raise ConfigurationError(
            f'{where}: give agent = "NAME" or agents = ["A", "B"] (between subjects), one of the two'
        )
    agents = [table["agent"]] if "agent" in table else table["agents"]
    if not agents or not all(isinstance(a, str) for a in agents) or len(set(agents)) != len(agents):
        raise ConfigurationError(f"{where}: agents must be distinct agent names, got {agents!r}")
    assignment = table.get("assignment", "balanced")
    if assignment not in ASSIGNMENTS:
        raise ConfigurationError(f"{where}: assignment must be one of {', '.join(ASSIGNMENTS)}, got {assignment!r}")
    for key in ("sessions", "queries", "trajectories", "weights", "tests"):
        if key in table and table[key] < (0 if key == "sessions" else 1):
            raise ConfigurationError(f"{where}: {key} must be >= {0 if key == 'sessions' else 1}, got {table[key]}")
    for key in ("interactions", "plugins"):
        if not all(isinstance(x, str) for x in table.get(key, [])):
            raise ConfigurationError(f"{where}: {key} must be a list of names, got {table[key]!r:.60}")
    name = table.get("name", path.stem)
    config = study_config(
        table["domain"],
        agents=tuple(agents),
        n_trajectories=table.get("trajectories", 1000),
        n_weights=table.get("weights", 100),
        n_queries=table.get("queries", 20),
        n_test_states=table.get("tests", 3),
        costs=parse_costs(table.get("costs", "paper")),
        seed=table.get("seed", 0),
        static_state=table.get("static_state", False),
        interactions=tuple(table["interactions"]) if "interactions" in table else None,
        domain_options=table.get("domain_options", {}),
        plugins=tuple(table.get("plugins", ())),
    )
    texts = _texts(table.get("texts", {}), path.parent, where)
    return StudySpec(name, config, assignment, int(table.get("sessions", 1)), texts, text)
