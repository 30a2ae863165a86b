"""Asking only what is worth it (issue 26): the measurements behind docs/asking.rst.

At the paper's size (N = 1000, M = 100, K = 20, 10 test states, beta = 20, the paper's costs),
on the linear system and pizza in the changing-state condition, seed 0, with the cost-weighted
INQUIRE (and the plain one in part b):

(a) the value-stopping rule at three thresholds (``value=0.02``, ``0.01``, ``0.005`` nats per
    unit cost) against the fixed K = 20 run: cost spent and final distance (the stopped runs are
    cut from the fixed run by asking_report.py; ``--settings value=0.01`` runs one directly);
(b) two noisy teachers, otherwise the oracle: the issue's, who skips 60 % of corrections and 30 %
    of demonstrations, and one who skips 60 % of preferences (the type INQUIRE asks most) and
    30 % of binary questions; plain INQUIRE against INQUIRE with the answer model
    (``inquire-answers``), distance against cost spent (skipped questions cost their cost);
(c) batches of B = 5 by greedy top-B and by greedy conditional gain against sequential B = 1,
    by distance after the same number of answers and by wall time.

Every unit's records and timing are appended to ``OUT/DOMAIN/units.jsonl`` as they finish; a
second call continues where the first stopped (units already there are not run again).  Units
go run by run (run 0 of every setting, then run 1, ...), so an interrupted measurement holds
whole runs of every setting.  Run one domain per process::

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_asking.py --domain lds --runs 10
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_asking.py --domain pizza --runs 10
    python benchmarks/asking_report.py          # tables, figures -> results/asking, docs/asking

``--fast`` is a minutes-long version (N = 60, M = 20, K = 8, 2 runs) for checking the script.
``--time-batch`` times one batch of B = 5 at the paper's size by each method (and the
conditional method as it was before its shortlist) and writes ``OUT/batch-timing-DOMAIN.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from inquire_opt._io import jsonable
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import Unit, prepare_run, run_unit

ROOT = Path(__file__).resolve().parents[1]
SKIPPING = "noisy:correction.skip=0.6,demonstration.skip=0.3"
#: the second skipping teacher of part b: it declines the type INQUIRE asks most under the oracle
#: (preference: 18-19 of 20 questions on lds and pizza) 60 % of the time, and the cheapest other
#: type (binary) 30 %, so that the answer model's way out is the dearer types
SKIPPING_FAVOURITE = "noisy:preference.skip=0.6,binary.skip=0.3"
THRESHOLDS = (0.02, 0.01, 0.005)

#: label -> (part, agent, asking, teacher); "fixed" is part a's K = 20 run and part c's B = 1 run.
#: Part a's value-stopped runs are not run here: a value rule draws no random number and changes
#: nothing before it fires, so a value-stopped run is the fixed run's prefix up to the first query
#: whose best value per unit cost is below the threshold (asking_report.py cuts it there; the
#: "value=..." settings run a threshold directly, as the check of that).
SETTINGS = {
    "fixed": ("ac", "inquire-weighted", {}, "oracle"),
    "skips/inquire": ("b", "inquire", {}, SKIPPING),
    "skips/inquire-answers": ("b", "inquire-answers", {}, SKIPPING),
    "skips-favourite/inquire": ("b", "inquire", {}, SKIPPING_FAVOURITE),
    "skips-favourite/inquire-answers": ("b", "inquire-answers", {}, SKIPPING_FAVOURITE),
    "batch5/greedy": ("c", "inquire-weighted", {"batch": 5}, "oracle"),
    "batch5/conditional": ("c", "inquire-weighted", {"batch": 5, "batch_method": "conditional"}, "oracle"),
    **{f"value={t:g}": ("a", "inquire-weighted", {"stop": [f"value={t:g}"]}, "oracle") for t in THRESHOLDS},
}
#: the settings run by default (the value-stopped ones are cut from "fixed"; run them with --settings)
DEFAULT_SETTINGS = [label for label in SETTINGS if not label.startswith("value=")]


def config_for(domain: str, label: str, *, fast: bool, runs: int) -> ExperimentConfig:
    _, agent, asking, teacher = SETTINGS[label]
    size = (
        dict(n_trajectories=60, n_weights=20, n_queries=8, n_test_states=2)
        if fast
        else dict(n_trajectories=1000, n_weights=100, n_queries=20, n_test_states=10)
    )
    return ExperimentConfig(
        domain=domain,
        agents=(agent,),
        runs=runs,
        seed=0,
        static_state=False,
        performance="samples",
        teacher=teacher,
        asking=asking,
        **size,
    ).resolve()


def time_batches(domain_name: str, repeats: int, *, fast: bool = False) -> dict:
    """Seconds per batch of B = 5 at the paper's size (the first batch of run 0: its five query
    states' sample sets, the run's initial belief): greedy, conditional with the shortlist (the
    default), and conditional re-scoring every query of the pool in float64 per scenario
    (``shortlist=None``, the method before the shortlist).  The best of ``repeats`` calls each."""
    import numpy as np

    from inquire_opt.core.types import Belief
    from inquire_opt.learning.agents import SampleSizes, TeacherModel, make_agent
    from inquire_opt.learning.batch import select_batch
    from inquire_opt.running.seeds import rng_for
    from inquire_opt.running.tasks import query_states

    config = config_for(domain_name, "batch5/conditional", fast=fast, runs=1)
    domain = config.make_domain()
    samples = prepare_run(config, 0, 0, domain)[:5]
    states = query_states(config, domain, 0, 0)[:5]
    agent = make_agent(
        "inquire-weighted",
        domain,
        costs=config.costs,
        sizes=SampleSizes(n_trajectories=config.n_trajectories, n_weights=config.n_weights),
        teacher_model=TeacherModel(beta=config.beta),
    )
    agent.reset(
        np.random.default_rng(0), initial=Belief.uniform(domain.dim, config.n_weights, rng_for(config.seed, 5, 0, 0))
    )
    offered = list(zip(states, samples))
    out = {}
    for label, options in (
        ("greedy", {"method": "greedy"}),
        ("conditional", {"method": "conditional"}),
        ("conditional, every query re-scored", {"method": "conditional", "shortlist": None}),
    ):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            chosen = select_batch(agent, offered, 5, np.random.default_rng(1), **options)
            times.append(time.perf_counter() - t0)
        out[label] = {"seconds": min(times), "queries": [(j, s.query.interaction) for j, s in chosen]}
        print(
            f"{domain_name} B = 5, {label}: {min(times):.1f} s per batch (best of {repeats}); "
            f"{', '.join(f'{t} from set {j + 1}' for j, t in out[label]['queries'])}",
            flush=True,
        )
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domain", required=True, choices=("lds", "pizza", "lander"))
    parser.add_argument("--runs", type=int, default=10)
    parser.add_argument("--out", default=str(ROOT / "results" / "asking"))
    parser.add_argument("--fast", action="store_true")
    parser.add_argument(
        "--time-batch",
        action="store_true",
        help="time one batch of B = 5 by each method (and the conditional one before the shortlist)",
    )
    parser.add_argument("--repeats", type=int, default=1, help="--time-batch: calls per method (the best is kept)")
    parser.add_argument("--settings", default=",".join(DEFAULT_SETTINGS), help="comma-separated labels, in this order")
    args = parser.parse_args(argv)
    if args.time_batch:
        measured = time_batches(args.domain, args.repeats, fast=args.fast)
        path = Path(args.out) / f"batch-timing-{args.domain}{'-fast' if args.fast else ''}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(measured, indent=1) + "\n")
        return 0
    labels = [s.strip() for s in args.settings.split(",") if s.strip()]
    unknown = [label for label in labels if label not in SETTINGS]
    if unknown:
        parser.error(f"unknown setting(s) {', '.join(unknown)}; known: {', '.join(SETTINGS)}")
    out = Path(args.out) / (args.domain + ("-fast" if args.fast else ""))
    out.mkdir(parents=True, exist_ok=True)
    path = out / "units.jsonl"
    done = set()
    if path.exists():
        for line in path.read_text().splitlines():
            row = json.loads(line)
            done.add((row["label"], row["run"]))
    configs = {label: config_for(args.domain, label, fast=args.fast, runs=args.runs) for label in labels}
    base = configs[labels[0]]
    domain = base.make_domain()
    belief_sampler = base.make_belief_sampler()
    task_cache: dict = {}
    started = time.perf_counter()
    for run in range(args.runs):
        samples, oracle_sets = None, {}
        for label in labels:
            if (label, run) in done:
                continue
            config = configs[label]
            if samples is None:
                samples = prepare_run(config, 0, run, domain)
            t0 = time.perf_counter()
            records, timing = run_unit(
                config,
                Unit(config.agents[0], 0, run),
                domain=domain,
                task_cache=task_cache,
                run_samples=samples,
                belief_sampler=belief_sampler,
                oracle_samples=oracle_sets,
            )
            wall = time.perf_counter() - t0
            row = {
                "label": label,
                "part": SETTINGS[label][0],
                "run": run,
                "domain": args.domain,
                "wall_seconds": wall,
                "config": config.to_json(),
                "timing": timing,
                "records": records,
            }
            with path.open("a", encoding="utf-8") as fh:
                fh.write(json.dumps(row, default=jsonable) + "\n")
            print(
                f"{args.domain} run {run} {label}: {len(records) - 1} queries, cost "
                f"{records[-1]['cumulative_cost']:g}, distance {records[-1]['distance']:.3f}, {wall:.1f} s "
                f"(total {time.perf_counter() - started:.0f} s)",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    raise SystemExit(main())
