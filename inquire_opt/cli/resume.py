"""What a ``--resume`` may be given besides the folder, ``run --resume``'s reading of its folder, and
the hint an interrupted command prints on how to resume.

A resume takes the folder's own settings.  An option given on the command line (whatever
its value, the parser's default too: :func:`explicit_options` tells given from defaulted)
is compared with the folder's setting and refused when it differs, naming both; the
options that steer the process rather than the records (``--quiet``, ``--workers``,
``--backend``, ``--plugin``, ``--trust-folder-plugins``) may always be given.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from inquire_opt._validate import parse_options
from inquire_opt.core.costs import parse_costs, validate_costs
from inquire_opt.core.teacher import split_teacher
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import import_plugins

__all__ = ["explicit_options", "check_resume_options", "resumed_run", "resume_hint", "PROCESS_OPTIONS"]

#: options that steer the process, not the records: a resume may give them
PROCESS_OPTIONS = frozenset(
    {"command", "resume", "quiet", "workers", "backend", "plugins", "trust_folder_plugins", "rerun_damaged", "given"}
)


def explicit_options(argv: Sequence[str] | None) -> set[str]:
    """The destinations of the options given in ``argv`` (not those left at their default)."""
    from inquire_opt.cli.parser import build_parser

    parser = build_parser()
    _suppress_defaults(parser)
    try:
        return set(vars(parser.parse_args(list(sys.argv[1:] if argv is None else argv))))
    except SystemExit:  # pragma: no cover - the first parse accepted the same argv
        return set()


def _suppress_defaults(parser: argparse.ArgumentParser) -> None:
    parser.set_defaults(**{k: argparse.SUPPRESS for k in parser._defaults})
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _suppress_defaults(sub)
        elif action.dest != "help":
            action.default = argparse.SUPPRESS


def _names(value) -> tuple:
    return tuple(value) if value else ()


def _interactions(text) -> tuple:
    return tuple(s.strip() for s in text.split(",") if s.strip()) if text else ()


#: run option (dest) -> (how the user wrote it, the configuration field, the value the option means)
_RUN_OPTIONS: dict[str, tuple[str, str, Callable[[Any], Any]]] = {
    "domain": ("--domain", "domain", str),
    "agents": ("--agent", "agents", _names),
    "trajectories": ("-N", "n_trajectories", int),
    "weights": ("-M", "n_weights", int),
    "queries": ("--queries", "n_queries", int),
    "runs": ("--runs", "runs", int),
    "tasks": ("--tasks", "tasks", int),
    "tests": ("--tests", "n_test_states", int),
    "beta": ("--beta", "beta", float),
    "costs": ("--costs", "costs", lambda v: validate_costs(parse_costs(v))),
    "seed": ("--seed", "seed", int),
    "static_state": ("--static-state", "static_state", bool),
    "solver": ("--solver", "solver", str),
    "belief": ("--belief", "belief", str),
    "acquisition": ("--acquisition", "acquisition", str),
    "performance": ("--performance", "performance", str),
    "estimate": ("--estimate", "estimate", str),
    "teacher": ("--teacher", "teacher", lambda v: split_teacher(v)[0]),
    "interactions": ("--interactions", "interactions", _interactions),
    "domain_options": ("--domain-option", "domain_options", lambda v: parse_options(v, "domain")),
    "teacher_options": ("--teacher-option", "teacher_options", lambda v: parse_options(v, "teacher")),
    "solver_options": ("--solver-option", "solver_options", lambda v: parse_options(v, "solver")),
    "belief_options": ("--belief-option", "belief_options", lambda v: parse_options(v, "belief")),
}
#: run options kept under the configuration's ``asking`` (stopping rules and batches)
_ASKING = {
    "stop": "--stop",
    "batch": "--batch",
    "batch_method": "--batch-method",
    "batch_scenarios": "--batch-scenarios",
}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return set(a) == set(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=0, abs_tol=0) or a == b
    return a == b


def check_resume_options(args: argparse.Namespace, settings: Mapping[str, Any] | None, what: str) -> None:
    """Refuse options given with ``--resume`` that differ from the folder's ``settings`` (a run's
    configuration), or, without ``settings`` (a campaign or a study), any option that is not
    a :data:`PROCESS_OPTIONS` one."""
    given = sorted(set(getattr(args, "given", ())) - PROCESS_OPTIONS)
    if settings is None or "out" in given:
        if given:
            flags = ", ".join("--" + g.replace("_", "-") for g in given)
            raise ConfigurationError(
                f"--resume takes the {what}'s own settings: drop {flags} (give only "
                "--workers/--backend/--quiet/--plugin)"
            )
        return
    differ = []
    for dest in given:
        flag, key, meaning = _RUN_OPTIONS.get(dest, (f"--{dest.replace('_', '-')}", dest, lambda v: v))
        mine = meaning(getattr(args, dest))
        theirs = settings.get(key)
        if dest in _ASKING:  # compared in their canonical form
            from inquire_opt.learning.asking import asking_options

            flag, key = _ASKING[dest], f"asking.{dest}"
            value = getattr(args, dest)
            mine = asking_options({dest: list(value) if dest == "stop" else value})[dest]
            theirs = (settings.get("asking") or {}).get(dest)
        if dest == "teacher_options" and isinstance(args.teacher, str):  # inline options join them
            mine = {**split_teacher(args.teacher)[1], **mine}
        if not _same(mine, theirs):
            differ.append(f"{flag} {getattr(args, dest)!r} (the run has {key} = {theirs!r})")
    if differ:
        raise ConfigurationError(
            f"--resume takes the run's own settings (its config.json), and these differ from "
            f"them: {'; '.join(differ)}; drop them, or start a new run with --out"
        )


def resumed_run(args: argparse.Namespace):
    """``(config, folder, state, earlier wall seconds)`` of ``run --resume FOLDER``: the folder's own
    configuration, verified (:meth:`RunFolder.settings`, :meth:`RunFolder.verify`), the folder
    locked until the run ends."""
    from inquire_opt.running.config import ExperimentConfig
    from inquire_opt.running.store import RunFolder

    folder = RunFolder.open(args.resume)
    try:
        import_plugins(args.plugins)
        trusted = None if args.trust_folder_plugins else tuple(args.plugins)
        settings = folder.settings(plugins=trusted)
        config = ExperimentConfig.from_json(settings).resolve()
        check_resume_options(args, config.to_json(), "run")
        state = folder.verify(config.to_json())
        saved = folder.read_config().get("wall_seconds")
        wall = float(saved) if isinstance(saved, (int, float)) and not isinstance(saved, bool) else 0.0
    except BaseException:
        folder.close()
        raise
    return config, folder, state, wall


def resume_hint(folder: str | Path, marker: str, command: str) -> str:
    """What a stopped ``inquire-opt COMMAND`` (``reproduce``, ``robustness``) left in ``folder``: how to
    continue it once it wrote ``marker`` (its ``campaign.json``, ``study.json``), else that nothing was saved."""
    if (Path(folder) / marker).is_file():
        return f"finished units are saved; continue with: inquire-opt {command} --resume {folder}"
    return "nothing was saved"
