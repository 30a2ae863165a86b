"""The robustness study's campaigns: how each agent holds up when the teacher errs.

Teacher noise levels x agents x domains, as one campaign per noise level on the campaign
runner (:func:`inquire_opt.running.campaign.run_campaign`: parallel, resumable, its own
tables and figures), in ``OUT/LEVEL/``; :mod:`inquire_opt.reporting.robustness_report` then draws
the study's own figures and tables in ``OUT/``.

The noise is the error-rate model of :class:`~inquire_opt.teachers.noisy.NoisyTeacher`
(``epsilon``, a probability of a wrong answer per type), chosen over the Boltzmann model
for the study because it means the same on every domain: a Boltzmann ``beta`` acts on
rewards, whose scale differs by orders of magnitude between the domains (unit vectors in
parameter estimation, tens of units on pizza).  ``perfect`` is the noisy teacher without
noise, whose records are the oracle's.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from inquire_opt._io import atomic_write_text
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import CampaignConfig, Condition

__all__ = ["NoiseLevel", "NOISE_LEVELS", "STUDY_AGENTS", "STUDY_CONDITIONS", "robustness_study", "run_robustness"]


@dataclass(frozen=True)
class NoiseLevel:
    """A teacher noise level: its name, what it means, and the noisy teacher's options."""

    name: str
    description: str
    options: Mapping[str, Any]


#: the study's noise levels, in the order of its tables
NOISE_LEVELS: tuple[NoiseLevel, ...] = (
    NoiseLevel("perfect", "no noise (the oracle's answers)", {}),
    NoiseLevel("mild", "every type errs with probability 0.1", {"model": "error", "epsilon": 0.1}),
    NoiseLevel("strong", "every type errs with probability 0.3", {"model": "error", "epsilon": 0.3}),
    NoiseLevel(
        "binary-strong", "binary answers err with probability 0.4, the others are perfect", {"binary.epsilon": 0.4}
    ),
    NoiseLevel(
        "preference-strong", "preferences err with probability 0.4, the others are perfect", {"preference.epsilon": 0.4}
    ),
    NoiseLevel(
        "correction-strong", "corrections err with probability 0.4, the others are perfect", {"correction.epsilon": 0.4}
    ),
)

#: INQUIRE with one beta and with per-type betas, DemPref and the single-type agents
STUDY_AGENTS = (
    "inquire",
    "inquire-betas",
    "dempref",
    "demo-only",
    "preferences-only",
    "corrections-only",
    "binary-only",
)
STUDY_CONDITIONS: tuple[Condition, ...] = (Condition("parameter-estimation"), Condition("lds"), Condition("pizza"))

#: the study's size: N, M, K, runs, test states
SIZE = {"n_trajectories": 200, "n_weights": 50, "n_queries": 10, "runs": 5, "tasks": 1, "n_test_states": 5}
FAST_SIZE = {"n_trajectories": 30, "n_weights": 10, "n_queries": 4, "runs": 2, "tasks": 1, "n_test_states": 2}


def robustness_study(
    *,
    fast: bool = False,
    levels: Sequence[str] | None = None,
    agents: Sequence[str] | None = None,
    conditions: Sequence[str] | None = None,
    **overrides: Any,
) -> dict[str, CampaignConfig]:
    """Noise level name -> its campaign.  ``fast``: a tiny size for tests; ``levels``,
    ``agents``, ``conditions``: subsets; ``overrides``: campaign settings (runs, seed, ...)."""
    known = {level.name: level for level in NOISE_LEVELS}
    chosen = list(levels) if levels else list(known)
    unknown = [name for name in chosen if name not in known]
    if unknown:
        raise ConfigurationError(f"unknown noise levels {unknown}; known: {', '.join(known)}")
    conds = STUDY_CONDITIONS
    if conditions:
        wanted = [Condition.parse(c) for c in conditions]
        have = {c.name: c for c in STUDY_CONDITIONS}
        missing = [c.name for c in wanted if c.name not in have]
        if missing:
            raise ConfigurationError(f"unknown conditions {missing}; known: {', '.join(have)}")
        conds = tuple(have[c.name] for c in wanted)
    base = {
        **(FAST_SIZE if fast else SIZE),
        "beta": 20.0,
        "seed": 0,
        "performance": "samples",
        "agent_options": {"dempref": {"n_demonstrations": 3}},
        "teacher": "noisy",
    }
    base.update(overrides)
    domain_options = {"lds": {"n_starts": 1}}
    return {
        name: CampaignConfig(
            conds,
            tuple(agents or STUDY_AGENTS),
            {**base, "teacher_options": dict(known[name].options)},
            name=f"robustness-{name}",
            domain_options=domain_options,
        )
        for name in chosen
    }


def run_robustness(
    study: Mapping[str, CampaignConfig],
    out: str | os.PathLike,
    *,
    resume: bool = False,
    workers: int = 1,
    backend: str = "local",
    progress: Callable[[str], None] | None = None,
    finish: Callable | None = None,
    report: Callable | None = None,
) -> dict:
    """Run (or resume) every level's campaign into ``OUT/LEVEL`` (``finish``: each campaign's
    report, as :func:`run_campaign` takes it) and, with ``report(OUT, records by level,
    descriptions)`` (e.g. :func:`inquire_opt.reporting.robustness_report.write_robustness_report`),
    the study's report into ``OUT``.  Returns that report (``{}`` without one) with
    ``"wall_seconds"``, the wall time of each level, and ``"records"`` by level."""
    from inquire_opt.running.campaign import run_campaign

    root = Path(out)
    for config in study.values():
        config.experiments()  # every check before anything is written
    if root.exists() and any(root.iterdir()) and not resume:
        raise ConfigurationError(f"{str(root)!r} holds files: choose a new folder, or resume it (--resume)")
    root.mkdir(parents=True, exist_ok=True)
    meta_path = root / "study.json"
    meta = json.loads(meta_path.read_text()) if resume and meta_path.is_file() else {}
    if resume and meta.get("levels") and list(meta["levels"]) != list(study):
        raise ConfigurationError(f"{str(root)!r} is a study of levels {list(meta['levels'])}, not {list(study)}")
    walls = dict(meta.get("wall_seconds", {}))

    def write_meta() -> None:  # before the first level too: a study stopped in its first level resumes
        atomic_write_text(
            meta_path,
            json.dumps(
                {"levels": list(study), "wall_seconds": walls, "campaigns": {n: c.to_json() for n, c in study.items()}},
                indent=1,
            )
            + "\n",
        )

    write_meta()
    records = {}
    for name, config in study.items():
        folder = root / name
        again = resume and (folder / "campaign.json").is_file()
        t0 = time.perf_counter()
        result = run_campaign(config, folder, resume=again, workers=workers, backend=backend, finish=finish)
        walls[name] = (walls.get(name, 0.0) if again else 0.0) + time.perf_counter() - t0
        records[name] = result.records
        if progress is not None:
            progress(f"{name}: {result.ran_units} learning runs in {walls[name]:.1f} s")
        write_meta()
    descriptions = {level.name: level.description for level in NOISE_LEVELS}
    out_report = dict(report(root, records, descriptions)) if report is not None else {}
    out_report.update(wall_seconds=walls, records=records)
    return out_report
