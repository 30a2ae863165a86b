"""Learning-quality probe: how the oracle's demonstrations and the reported estimate shape
INQUIRE's learning curve, beside the single-type agents (the probe table of the
learning-quality issue).

For each oracle (``samples``: the paper's best of its own T', Eq. 68; ``optimal``: the
domain optimiser's trajectory) one experiment runs; every record carries the distance
of both estimates (the paper's mean of the belief samples and the converged
maximum-likelihood fit), so one run gives both rows.  Prints the distance AUC
(sum over query indices 0..K of the mean curve; lower is better) per agent.

    python benchmarks/learning_probe.py --domain lds --static          # paper scale: N=1000, M=100, K=20, 10 runs
    python benchmarks/learning_probe.py --domain lds -N 200 -M 50 --queries 12 --runs 5
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import inquire_opt as io  # noqa: E402
from inquire_opt.reporting.curves import metric_curves  # noqa: E402


def _value(text: str):
    """The value a command-line text stands for: JSON when it parses (numbers, true/false,
    lists), else the text itself."""
    try:
        return json.loads(text)
    except ValueError:
        return text


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--domain", default="lds")
    p.add_argument("--static", action="store_true", help="the static-state condition")
    p.add_argument("-N", type=int, default=1000)
    p.add_argument("-M", type=int, default=100)
    p.add_argument("--queries", type=int, default=20)
    p.add_argument("--runs", type=int, default=10)
    p.add_argument("--tests", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--agents", default="inquire,preferences-only,demo-only")
    p.add_argument("--oracles", default="samples,optimal")
    p.add_argument("--beta", type=float, default=20.0, help="the learner's rationality (the paper's 20)")
    p.add_argument(
        "--agent-option",
        action="append",
        default=[],
        metavar="AGENT:KEY=VALUE",
        help="an option of one agent, e.g. inquire:demonstration_contrast=both",
    )
    p.add_argument("--domain-option", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument(
        "--teacher-option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="an oracle option besides demonstration, e.g. resample=state",
    )
    p.add_argument("--belief", default="restarts", help="the belief sampler (restarts: the paper's)")
    p.add_argument("--belief-option", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--curves", action="store_true", help="also print the mean distance curve per agent")
    args = p.parse_args(argv)
    agents = tuple(a for a in args.agents.split(",") if a)
    domain_options = {
        k: float(v) if v.replace(".", "", 1).isdigit() else v
        for k, _, v in (o.partition("=") for o in args.domain_option)
    }
    belief_options = {k: _value(v) for k, _, v in (o.partition("=") for o in args.belief_option)}
    teacher_options = {k: _value(v) for k, _, v in (o.partition("=") for o in args.teacher_option)}
    agent_options: dict = {}
    for option in args.agent_option:
        agent, _, rest = option.partition(":")
        key, _, value = rest.partition("=")
        agent_options.setdefault(agent, {})[key] = _value(value)
    rows = []
    for oracle in args.oracles.split(","):
        config = io.ExperimentConfig(
            domain=args.domain,
            agents=agents,
            n_trajectories=args.N,
            n_weights=args.M,
            n_queries=args.queries,
            runs=args.runs,
            n_test_states=args.tests,
            seed=args.seed,
            static_state=args.static,
            performance="samples",
            beta=args.beta,
            agent_options=agent_options,
            teacher_options={"demonstration": oracle, **teacher_options},
            domain_options=domain_options,
            belief=args.belief,
            belief_options=belief_options,
        )
        t0 = time.perf_counter()
        records, _ = io.run_experiment(config)
        seconds = time.perf_counter() - t0
        records = [{"condition": "probe", **r} for r in records]
        for estimate in ("mean", "fit"):
            curves = metric_curves(records, f"distance_{estimate}")
            aucs = {agent: float(curves[("probe", agent)][0].sum()) for agent in agents}
            rows.append((oracle, estimate, aucs, seconds))
            if args.curves and estimate == "mean":
                for agent in agents:
                    types = [r["interaction"][:4] for r in records if r["agent"] == agent and r["run"] == 0]
                    print(
                        f"{oracle} {agent:18s}",
                        " ".join(f"{v:.3f}" for v in curves[("probe", agent)][0]),
                        "| run 0:",
                        " ".join(t or "-" for t in types),
                    )
    cond = f"{args.domain} {'static' if args.static else 'changing'}"
    print(
        f"distance AUC on {cond}, beta={args.beta:g}, belief {args.belief} {belief_options or ''}, "
        f"teacher {teacher_options or ''}, "
        f"{agent_options or ''} N={args.N}, M={args.M}, "
        f"K={args.queries}, {args.runs} runs (lower is better)"
    )
    print("| oracle | estimate | " + " | ".join(agents) + " | seconds |")
    print("|---|---|" + "---:|" * (len(agents) + 1))
    for oracle, estimate, aucs, seconds in rows:
        print(f"| {oracle} | {estimate} | " + " | ".join(f"{aucs[a]:.2f}" for a in agents) + f" | {seconds:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
