"""The campaign's cost model: seconds per learning run for every condition and agent at the
paper's configuration, measured on a sample of runs, and the full campaign's predicted wall time.

It runs the units of the first ``--runs`` run(s) of every condition (N = 1000, M = 100,
K = 20, 10 test states, all agents), in this process, one after another, and
measures each unit's CPU time (``time.process_time``: what a unit costs on a
core of its own, however busy the machine is) and wall time, and the CPU time of
preparing each task (test states' sample sets) and each run (the query states'
sample sets).  The run's units are dealt round-robin to ``--workers`` emulated
workers, each with its own cache of the oracle's common sample sets, as a
campaign's worker processes have.  The prediction for the paper's campaign
(``paper_campaign()``: 10 runs) is

    total = sum over (condition, agent) of (mean unit seconds) x (units in the campaign)
            + task preparations + (mean run preparation) x (runs)
    wall  = max(total / workers, the longest unit)

on ``workers`` otherwise idle cores.

    python benchmarks/bench_cost_model.py [--runs 1] [--workers 2] [--conditions lander_static,...]
                                          [--agents inquire,...] [--json model.json]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import defaultdict
from dataclasses import replace

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from inquire_opt.running.config import Condition  # noqa: E402
from inquire_opt.running.experiment import Unit, prepare_run, prepare_task, run_unit  # noqa: E402
from inquire_opt.running.presets import paper_campaign  # noqa: E402


def _clock(seconds: float) -> str:
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}"


def measure(config, sample_runs: int, workers: int, log=print) -> dict:
    """CPU and wall seconds of every sampled unit and preparation (see the module docstring)."""
    model: dict = {
        "units": defaultdict(list),
        "wall": defaultdict(list),
        "prepare_task": {},
        "prepare_run": {},
        "counts": {},
        "paper_runs": {},
    }
    for name, cfg in config.experiments().items():
        cfg = cfg.resolve()
        model["counts"][name] = {a: cfg.tasks * cfg.runs for a in cfg.agents}
        model["paper_runs"][name] = cfg.tasks * cfg.runs
        sample = replace(cfg, runs=min(sample_runs, cfg.runs)).resolve()
        domain, sampler = sample.make_domain(), sample.make_belief_sampler()
        c0 = time.process_time()
        task = prepare_task(sample, 0, domain)
        model["prepare_task"][name] = time.process_time() - c0
        runs = []
        for run in range(sample.runs):
            c0 = time.process_time()
            samples = prepare_run(sample, 0, run, domain)
            runs.append(time.process_time() - c0)
            caches = [{} for _ in range(workers)]  # the oracle's sets, one cache per emulated worker
            for i, agent in enumerate(sample.agents):
                c0, w0 = time.process_time(), time.perf_counter()
                run_unit(
                    sample,
                    Unit(agent, 0, run),
                    domain=domain,
                    task_cache={0: task},
                    run_samples=samples,
                    belief_sampler=sampler,
                    oracle_samples=caches[i % workers],
                )
                cpu, wall = time.process_time() - c0, time.perf_counter() - w0
                model["units"][(name, agent)].append(cpu)
                model["wall"][(name, agent)].append(wall)
                log(f"  {name:<22} {agent:<18} run {run}: {cpu:7.1f} s CPU, {wall:7.1f} s wall", flush=True)
        model["prepare_run"][name] = sum(runs) / len(runs)
        log(
            f"{name}: task preparation {model['prepare_task'][name]:.1f} s, run preparation "
            f"{model['prepare_run'][name]:.1f} s (CPU)",
            flush=True,
        )
    return model


def predict(model: dict, workers: int) -> tuple[dict, float, float]:
    """Predicted seconds per condition (units and preparation), the total and the wall time."""
    per_condition: dict = {}
    longest = 0.0
    for name, counts in model["counts"].items():
        units = sum(counts[a] * (sum(model["units"][(name, a)]) / len(model["units"][(name, a)])) for a in counts)
        prep = model["prepare_task"][name] + model["paper_runs"][name] * model["prepare_run"][name]
        per_condition[name] = (units, prep)
        longest = max([longest] + [max(model["units"][(name, a)]) for a in counts])
    total = sum(u + p for u, p in per_condition.values())
    return per_condition, total, max(total / workers, longest)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1, help="sampled runs per condition (the first ones)")
    parser.add_argument("--workers", type=int, default=2, help="workers of the predicted campaign")
    parser.add_argument("--conditions", default="", help="comma-separated subset (default: all seven)")
    parser.add_argument("--agents", default="", help="comma-separated subset (default: all seven)")
    parser.add_argument("--json", default="", help="write the measured model and prediction here")
    args = parser.parse_args(argv)
    config = paper_campaign()
    if args.conditions:
        wanted = {Condition.parse(c).name for c in args.conditions.split(",") if c.strip()}
        config = replace(config, conditions=tuple(c for c in config.conditions if c.name in wanted))
    if args.agents:
        config = replace(config, agents=tuple(a.strip() for a in args.agents.split(",") if a.strip()))
    t0 = time.perf_counter()
    print(f"sampling {args.runs} run(s) of every condition at the paper's configuration", flush=True)
    model = measure(config, args.runs, args.workers)
    per_condition, total, wall = predict(model, args.workers)
    print(f"\nmeasured in {_clock(time.perf_counter() - t0)} wall\n")
    agents = list(config.agents)
    print("CPU seconds per learning run (mean of the sample):")
    print(f"{'condition':<22}" + "".join(f"{a[:16]:>18}" for a in agents))
    for name in model["counts"]:
        cells = [
            (sum(model["units"][(name, a)]) / len(model["units"][(name, a)])) if (name, a) in model["units"] else None
            for a in agents
        ]
        print(f"{name:<22}" + "".join(f"{c:>18.1f}" if c is not None else f"{'-':>18}" for c in cells))
    print("\npredicted for the paper's campaign (CPU seconds):")
    print(f"{'condition':<22}{'units':>10}{'preparation':>13}{'share':>8}")
    for name, (units, prep) in per_condition.items():
        print(f"{name:<22}{units:>10.0f}{prep:>13.0f}{(units + prep) / total:>8.0%}")
    print(f"total {total:.0f} s of work; predicted wall on {args.workers} idle cores: {_clock(wall)} ({wall:.0f} s)")
    if args.json:
        out = {
            "units": {f"{c}/{a}": v for (c, a), v in model["units"].items()},
            "wall": {f"{c}/{a}": v for (c, a), v in model["wall"].items()},
            "prepare_task": model["prepare_task"],
            "prepare_run": model["prepare_run"],
            "counts": model["counts"],
            "predicted": {"per_condition": per_condition, "total": total, "wall": wall, "workers": args.workers},
        }
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
