"""``inquire-opt robustness``: the robustness study (teacher noise x agents x domains) as campaigns."""

from __future__ import annotations

import argparse
import sys
from datetime import datetime
from pathlib import Path

__all__ = ["add_parser", "robustness_command"]


def add_parser(sub) -> argparse.ArgumentParser:
    from inquire_opt.running.robustness import NOISE_LEVELS, SIZE, STUDY_AGENTS

    size = ", ".join(f"{k}={v}" for k, v in SIZE.items())
    p = sub.add_parser(
        "robustness",
        help="the robustness study: every agent under teacher noise (an error-rate teacher), per domain",
        description="Run one campaign per teacher noise level (" + ", ".join(lv.name for lv in NOISE_LEVELS)
        + f") over parameter estimation, the linear system and pizza with the agents {', '.join(STUDY_AGENTS)}, "
        f"at {size}; each level in OUT/LEVEL (a campaign folder like reproduce's), then the study's figures and "
        "tables (distance AUC against noise, INQUIRE's type mix) in OUT.",
    )
    p.add_argument("--out", default=None, help="study folder (default: runs/robustness-TIMESTAMP)")
    p.add_argument("--resume", metavar="FOLDER", default=None, help="resume the study in FOLDER (its own settings)")
    p.add_argument("--fast", action="store_true", help="a tiny size (N=30, M=10, K=4, 2 runs), for a smoke test")
    p.add_argument("--levels", default=None, help="comma-separated subset of the noise levels")
    p.add_argument("--conditions", default=None, help="comma-separated subset of the conditions")
    p.add_argument("--agents", default=None, help="comma-separated subset of the agents")
    p.add_argument("--runs", type=int, default=None, help="runs per level, condition and agent (default: 5)")
    p.add_argument("--workers", type=int, default=1, help="worker processes")
    p.add_argument("--backend", default="local", choices=("local", "ray", "serial"))
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    return p


def robustness_command(args: argparse.Namespace) -> int:
    import json

    from inquire_opt.errors import ConfigurationError
    from inquire_opt.reporting.report import report_campaign
    from inquire_opt.reporting.robustness import write_robustness_report
    from inquire_opt.running.config import CampaignConfig
    from inquire_opt.running.robustness import robustness_study, run_robustness

    def names(text):
        return [n.strip() for n in text.split(",") if n.strip()] if text else None

    if args.resume:
        if any((args.out, args.fast, args.levels, args.conditions, args.agents, args.runs is not None)):
            raise ConfigurationError("--resume takes the study's own settings: give only --workers/--backend/--quiet")
        out = Path(args.resume)
        meta = out / "study.json"
        if not meta.is_file():
            raise ConfigurationError(f"{str(out)!r} is not a robustness study (no study.json)")
        study = {n: CampaignConfig.from_json(c) for n, c in json.loads(meta.read_text())["campaigns"].items()}
    else:
        overrides = {} if args.runs is None else {"runs": args.runs}
        study = robustness_study(fast=args.fast, levels=names(args.levels), agents=names(args.agents),
                                 conditions=names(args.conditions), **overrides)
        out = Path(args.out or Path("runs") / f"robustness-{datetime.now():%Y%m%d-%H%M%S}")
    say = None if args.quiet else (lambda text: print(text, file=sys.stderr))
    report = run_robustness(study, out, resume=bool(args.resume), workers=args.workers, backend=args.backend,
                            progress=say, finish=report_campaign, report=write_robustness_report)
    print(report["markdown"], end="")
    print(f"wall time: {sum(report['wall_seconds'].values()):.1f} s ({args.workers} worker(s)); "
          f"figures: {', '.join(str(p) for p in report['figures'])}")
    return 0
