"""The study an ``inquire-opt teach`` command serves, set up in its database before the server
starts: read from ``--config`` (:func:`read_config`, :func:`study_from_file`) or made from the
command's options (:func:`study_config_of`, :func:`study_from_options`), with the participant's
texts (:func:`participant_texts`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from inquire_opt._validate import parse_options
from inquire_opt.core.costs import parse_costs
from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import import_plugins
from inquire_opt.teach.cli_parser import STUDY_DEFAULTS, TEXT_OPTIONS

if TYPE_CHECKING:
    from inquire_opt.running.experiment_config import ExperimentConfig
    from inquire_opt.teach.config import StudySpec
    from inquire_opt.teach.study import Store

__all__ = ["study_config_of", "participant_texts", "read_config", "study_from_file", "study_from_options"]


def study_config_of(args: argparse.Namespace) -> ExperimentConfig:
    """The study's configuration from the command's options (``--terminal``: only the types
    answered at the prompt)."""
    from inquire_opt.core.domain import make_domain
    from inquire_opt.core.interactions import get_interaction
    from inquire_opt.teach.study import study_config

    import_plugins(args.plugins)
    interactions = None
    if args.interactions:
        interactions = tuple(s.strip() for s in args.interactions.split(",") if s.strip())
        for name in interactions:
            get_interaction(name)
    if args.terminal:
        from inquire_opt.teach.terminal import terminal_interactions

        offered = interactions or make_domain(args.domain, **parse_options(args.domain_options, "domain")).interactions
        interactions = terminal_interactions(offered)
        if not interactions:
            raise ConfigurationError(
                f"--terminal answers questions with a finite choice set; none of "
                f"{', '.join(offered)} has one (a trajectory is made in the study app)"
            )
    return study_config(
        args.domain,
        agents=tuple(args.agents or ("inquire",)),
        n_trajectories=args.trajectories,
        n_weights=args.weights,
        n_queries=args.queries,
        n_test_states=args.tests,
        costs=parse_costs(args.costs),
        seed=args.seed,
        static_state=args.static_state,
        interactions=interactions,
        domain_options=parse_options(args.domain_options, "domain"),
        plugins=tuple(args.plugins),
    )


def _read_text(option: str, path: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8").strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigurationError(f"{option}: cannot read {path!r} as UTF-8 text ({exc})") from None


def participant_texts(args: argparse.Namespace, known: dict[str, Any]) -> dict[str, Any]:
    """The study's participant texts: those given now over those it had (a new study: the default
    consent)."""
    from inquire_opt.teach.texts import DEFAULT_CONSENT

    texts: dict[str, Any] = dict(known) if known else {"consent": DEFAULT_CONSENT, "practice": "auto"}
    if args.consent is not None:
        texts["consent"] = "" if args.consent.lower() == "none" else _read_text("--consent", args.consent)
    for key, option in (("instructions", "--instructions"), ("thanks", "--thanks")):
        if getattr(args, key) is not None:
            texts[key] = _read_text(option, getattr(args, key))
    if args.completion_code is not None:
        texts["completion_code"] = args.completion_code
    if args.practice is not None:
        if args.practice not in ("auto", "none"):
            from inquire_opt.core.interactions import get_interaction

            get_interaction(args.practice)  # an unknown type is an error naming the known ones
        texts["practice"] = args.practice
    if args.hide_belief:
        texts["hide_belief"] = True
    return texts


def read_config(args: argparse.Namespace) -> StudySpec:
    """The study of ``--config``, read and checked before the database is touched; study options
    beside it are refused."""
    from inquire_opt.teach.config import read_study_file

    given = [k for k, v in STUDY_DEFAULTS.items() if getattr(args, k) != v]
    given += [k for k in TEXT_OPTIONS if getattr(args, k) is not None]
    given += ["sessions"] if args.sessions is not None else []
    if args.study:
        given.insert(0, "study")
    if given:
        raise ConfigurationError(
            f"--config gives the study; drop --{given[0].replace('_', '-')} (or put it in {args.config})"
        )
    return read_study_file(args.config)


def study_from_file(args: argparse.Namespace, spec: StudySpec, store: Store) -> str:
    """Create (or find, unchanged) the study of ``spec``; refuses a file that changed an existing
    study, naming what changed."""
    from inquire_opt.teach.study import config_changes

    design = {"assignment": spec.assignment, "file": Path(args.config).name}
    exists = spec.name in store.study_names()
    store.create_study(spec.name, spec.config)  # refuses another configuration, naming what changed
    if exists:
        before = {"assignment": store.design(spec.name).get("assignment", "rotate"), "texts": store.texts(spec.name)}
        changed = config_changes(before, {"assignment": spec.assignment, "texts": spec.texts})
        if changed:
            raise ConfigurationError(
                f"study {spec.name!r} exists in {args.db} with other settings ({changed}); "
                "restore the file or give the study another name"
            )
    else:
        store.set_design(spec.name, design)
        store.set_texts(spec.name, spec.texts)
    for _ in range(max(0, spec.sessions - len(store.sessions(spec.name)))):
        store.create_session(spec.name)
    return spec.name


def study_from_options(args: argparse.Namespace, store: Store) -> str | None:
    """The study the options name (created if new, as it was made when it exists and no study
    option is given); None: serve the database's studies as they are."""
    given = [k for k, v in STUDY_DEFAULTS.items() if getattr(args, k) != v]
    names = store.study_names()
    if not args.study and not given and names:
        if args.sessions is None and all(getattr(args, k) is None for k in TEXT_OPTIONS):
            return None  # serve what the database holds
        if len(names) > 1:
            raise ConfigurationError(
                f"{args.db} holds several studies ({', '.join(names)}); name the one to change with --study"
            )
        args.study = names[0]
    if args.study and args.study in names and not given:
        name, config = args.study, store.study(args.study)  # serve it as it was made
    else:
        config = study_config_of(args)
        name = args.study or config.domain.replace(":", "-").replace("/", "-")
    store.create_study(name, config)
    store.set_texts(name, participant_texts(args, store.texts(name)))
    if args.sessions is not None and args.sessions < 0:
        raise ConfigurationError(f"--sessions must be >= 0, got {args.sessions}")
    wanted = 1 if args.sessions is None else args.sessions  # the start command is idempotent: N sessions in all
    for _ in range(max(0, wanted - len(store.sessions(name)))):
        store.create_session(name)
    return name
