"""Does offering weak preferences and rankings help INQUIRE?  Learning curves at the paper's size.

The runs (the paper's configuration: N = 1000, M = 100, K = 20, 10 runs, 10 test states,
changing state, seed 0), each a plain ``inquire-opt run``::

    ALL=demonstration,preference,correction,binary,weak-preference,ranking
    inquire-opt run --domain lds   --agent inquire --seed 0 --interactions $ALL --out results/new-types/lds-six
    inquire-opt run --domain pizza --agent inquire --seed 0 --interactions $ALL --out results/new-types/pizza-six
    inquire-opt run --domain lds   --agent inquire --seed 0 --out results/new-types/lds-four
    inquire-opt run --domain pizza --agent inquire --seed 0 --out results/new-types/pizza-four

then ``python benchmarks/new_types_probe.py results/new-types`` writes ``summary.md`` (the
distance AUC of each, the paired difference per run, the kinds asked, the wall time) and
``curves.png`` there.  Both offers share the seed, so each run has the same task, states and
first belief in both, and the difference is paired.
"""

from __future__ import annotations

import argparse
import collections
import csv
import math
from pathlib import Path

import numpy as np


def _runs(folder: Path) -> dict[int, np.ndarray]:
    by_run: dict[int, list[tuple[int, float]]] = collections.defaultdict(list)
    with open(folder / "records.csv", newline="") as fh:
        for r in csv.DictReader(fh):
            by_run[int(r["run"])].append((int(r["query"]), float(r["distance"])))
    return {run: np.array([d for _, d in sorted(v)]) for run, v in sorted(by_run.items())}


def _kinds(folder: Path) -> collections.Counter:
    with open(folder / "records.csv", newline="") as fh:
        return collections.Counter(r["interaction"] for r in csv.DictReader(fh) if int(r["query"]) > 0)


def _seconds(folder: Path) -> float:
    with open(folder / "units.csv", newline="") as fh:
        return sum(float(u["seconds"]) for u in csv.DictReader(fh))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, help="the folder holding DOMAIN-four and DOMAIN-six run folders")
    args = parser.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = [
        "| domain | offered | distance AUC (mean +- SE, 10 runs) | paired difference | final distance | "
        "kinds asked | CPU seconds |",
        "|---|---|---:|---:|---:|---|---:|",
    ]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), sharey=True)
    for ax, domain in zip(axes, ("lds", "pizza")):
        curves = {}
        for offer, label in (("four", "the paper's four"), ("six", "+ weak preference, ranking")):
            folder = args.folder / f"{domain}-{offer}"
            runs = _runs(folder)
            curves[offer] = np.array(list(runs.values()))
            aucs = curves[offer].sum(axis=1)
            se = aucs.std(ddof=1) / math.sqrt(len(aucs))
            diff = ""
            if offer == "six":
                d = aucs - curves["four"].sum(axis=1)
                diff = f"{d.mean():+.3f} +- {d.std(ddof=1) / math.sqrt(len(d)):.3f}"
            kinds = ", ".join(f"{k} {n}" for k, n in _kinds(folder).most_common())
            lines.append(
                f"| {domain} | {label} | {aucs.mean():.3f} +- {se:.3f} | {diff} | "
                f"{curves[offer][:, -1].mean():.3f} | {kinds} | {_seconds(folder):.0f} |"
            )
            mean = curves[offer].mean(axis=0)
            band = curves[offer].std(axis=0, ddof=1) / math.sqrt(len(curves[offer]))
            q = np.arange(len(mean))
            ax.plot(q, mean, label=label)
            ax.fill_between(q, mean - band, mean + band, alpha=0.2)
        ax.set_title(f"{domain}, changing state")
        ax.set_xlabel("queries")
    axes[0].set_ylabel("distance to w* (mean, +- SE)")
    axes[1].legend(frameon=False)
    fig.tight_layout()
    fig.savefig(args.folder / "curves.png", dpi=120)
    (args.folder / "summary.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
