"""Learning curves of INQUIRE against the single-type agents on the example environments.

    PYTHONPATH=. OPENBLAS_NUM_THREADS=1 python -m examples.learning_curves pendulum --workers 2

runs a campaign on the ``gymnasium`` domain with the example's options (``examples/NAME.py``,
``OPTIONS``) into ``results/gymnasium/NAME`` (records, ``auc.md`` and ``figures/``, by the
package's own report) and writes ``summary.md``: each agent's distance AUC, the mean over runs
of the sum of the distance curve over the K + 1 query indices, with its standard error
(std over runs / sqrt(runs)), and the wall time.  ``lander`` runs the adapter and, with
``--compare``, the hand-built ``lander`` domain at the same size and seed.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from inquire_opt.reporting.report import report_campaign
from inquire_opt.running.campaign import run_campaign
from inquire_opt.running.config import CampaignConfig, Condition

AGENTS = ("inquire", "demo-only", "preferences-only", "corrections-only", "binary-only")
#: the size of the docs' figures: a few minutes on 2 cores
SIZE = {
    "n_trajectories": 200,
    "n_weights": 50,
    "n_queries": 10,
    "runs": 8,
    "n_test_states": 5,
    "performance": "samples",
    "seed": 0,
}


def auc_by_agent(records: list[dict]) -> dict[str, tuple[float, float, int]]:
    """agent -> (mean AUC, standard error, runs): a run's AUC sums its distance over K + 1 indices."""
    per: dict[tuple, float] = {}
    for r in records:
        key = (r["condition"], r["agent"], int(r["task"]), int(r["run"]))
        per[key] = per.get(key, 0.0) + float(r["distance"])
    out = {}
    for agent in dict.fromkeys(k[1] for k in per):
        x = np.array([v for k, v in per.items() if k[1] == agent])
        out[agent] = (float(x.mean()), float(x.std(ddof=1) / np.sqrt(len(x))) if len(x) > 1 else float("nan"), len(x))
    return out


def campaign(name: str, domain: str, options: dict, size: dict, agents=AGENTS) -> CampaignConfig:
    return CampaignConfig(
        conditions=(Condition(domain),),
        agents=tuple(agents),
        base=dict(size),
        name=name,
        domain_options={domain: dict(options)} if options else {},
    )


def run(name: str, domain: str, options: dict, out: Path, size: dict, workers: int) -> tuple[dict, float]:
    resume = (Path(out) / "campaign.json").is_file()  # an interrupted campaign continues
    result = run_campaign(
        campaign(name, domain, options, size),
        out,
        resume=resume,
        workers=workers,
        backend="local",
        finish=report_campaign,
    )
    return auc_by_agent(result.records), result.wall_seconds


def table(rows: list[tuple[str, dict, float]]) -> str:
    agents = list(dict.fromkeys(a for _, aucs, _ in rows for a in aucs))
    lines = ["| domain | " + " | ".join(agents) + " | wall s |", "|" + "---|" * (len(agents) + 2)]
    for label, aucs, wall in rows:
        cells = [f"{aucs[a][0]:.3f} ± {aucs[a][1]:.3f}" if a in aucs else "" for a in agents]
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {wall:.0f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("example", choices=["pendulum", "mountain_car", "cartpole", "lander"])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--runs", type=int, default=SIZE["runs"])
    parser.add_argument("--compare", action="store_true", help="lander: also the hand-built lander domain")
    parser.add_argument("--out", default="results/gymnasium")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    size = {**SIZE, "runs": args.runs}
    options = importlib.import_module(f"examples.{args.example}").OPTIONS
    root = Path(args.out) / args.example
    started = time.perf_counter()
    aucs, wall = run(f"gymnasium-{args.example}", "gymnasium", options, root / "adapter", size, args.workers)
    rows = [(f"gymnasium ({options['env']})", aucs, wall)]
    if args.compare:
        built, built_wall = run("lander-hand-built", "lander", {}, root / "hand-built", size, args.workers)
        rows.append(("lander (hand-built)", built, built_wall))
    command = f"PYTHONPATH=. OPENBLAS_NUM_THREADS=1 python -m examples.learning_curves {' '.join(argv)}".strip()
    text = (
        f"Distance AUC (mean over runs ± standard error), {json.dumps(size)}\n\n{table(rows)}\n"
        f"made by: `{command}` ({time.perf_counter() - started:.0f} s)\n"
    )
    (root / "summary.md").write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
