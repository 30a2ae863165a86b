"""A campaign on 1 worker against 2 (and Ray), side by side in one run, and the cost of sharing.

It runs one small campaign (the fast preset's shape on the conditions given)
three ways -- ``serial`` in this process, ``local`` with 2 loky worker
processes, and ``ray`` with 2 CPUs when Ray is installed -- and prints each
wall time, the speed-up over serial, and whether the records are identical
(they must be).  It also times one run's agents with the run's sample sets
prepared once and shared (what a campaign does) against each agent sampling
its own, the saving that ``prepare_run`` buys.

    python benchmarks/bench_campaign.py [--conditions lds_static,pizza_changing] [--runs 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from inquire_opt.running.campaign import run_campaign  # noqa: E402
from inquire_opt.running.config import Condition  # noqa: E402
from inquire_opt.running.experiment import Unit, prepare_run, prepare_task, run_unit  # noqa: E402
from inquire_opt.running.presets import fast_campaign  # noqa: E402


def campaign_backends(config, workers: int) -> None:
    rows = []
    reference = None
    try:
        import ray
    except ImportError:
        ray = None
        print("ray: not installed, skipped")
    for backend in ("serial", "local") + (("ray",) if ray is not None else ()):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            result = run_campaign(
                config, Path(tmp) / "c", backend=backend, workers=1 if backend == "serial" else workers
            )
            wall = time.perf_counter() - t0
        if backend == "ray":
            ray.shutdown()
        reference = reference if reference is not None else result.records
        rows.append((backend, wall, result.records == reference, len(result.timings)))
    serial = rows[0][1]
    print(f"{'backend':8s} {'workers':>7s} {'units':>5s} {'wall s':>8s} {'speed-up':>8s} same records")
    for backend, wall, same, units in rows:
        n = 1 if backend == "serial" else workers
        print(f"{backend:8s} {n:7d} {units:5d} {wall:8.1f} {serial / wall:8.2f} {same}")


def sharing(config) -> None:
    experiments = config.experiments()
    for cond, cfg in experiments.items():
        domain = cfg.make_domain()
        sampler = cfg.make_belief_sampler()
        task = {0: prepare_task(cfg, 0, domain)}
        t0 = time.perf_counter()
        samples = prepare_run(cfg, 0, 0, domain)
        for agent in cfg.agents:
            run_unit(
                cfg, Unit(agent, 0, 0), domain=domain, task_cache=task, run_samples=samples, belief_sampler=sampler
            )
        shared = time.perf_counter() - t0
        t0 = time.perf_counter()
        for agent in cfg.agents:
            run_unit(cfg, Unit(agent, 0, 0), domain=domain, task_cache=task, belief_sampler=sampler)  # samples its own
        own = time.perf_counter() - t0
        print(
            f"{cond}: {len(cfg.agents)} agents of one run, sample sets shared {shared:.1f} s, "
            f"each agent sampling its own {own:.1f} s, ratio {own / shared:.2f}"
        )


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--conditions", default="parameter_estimation,lds_static,lander_changing,pizza_changing")
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    config = fast_campaign(runs=args.runs)
    wanted = [Condition.parse(c) for c in args.conditions.split(",")]
    config = replace(config, conditions=tuple(wanted))
    campaign_backends(config, args.workers)
    sharing(config)


if __name__ == "__main__":
    main()
