"""Re-run units of a published campaign and compare their records with its records.csv.

The check behind every "behaviour unchanged" claim: a refactor that changes no
record gives, for every re-run unit, exactly the published values (floats are
stored by ``repr``, so equal strings mean equal bits).

    python benchmarks/rerun_published.py results/paper lds_changing/dempref/r2 parameter_estimation/inquire-weighted/r4

Prints one line per unit (identical, or the first differing cells) and exits 1
if any unit differs.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time

from inquire_opt._io import csv_text
from inquire_opt.reporting.report import published_units, rerun_unit


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="a campaign folder with campaign.json and records.csv (e.g. results/paper)")
    parser.add_argument("units", nargs="+", help="CONDITION/AGENT/rRUN (task 0) or CONDITION/AGENT/tTASK/rRUN")
    args = parser.parse_args(argv)
    published = published_units(args.folder)
    failed = 0
    for key in args.units:
        parts = key.split("/")
        if len(parts) == 3:
            parts = parts[:2] + ["t0"] + parts[2:]
        condition, agent, task, run = parts[0], parts[1], int(parts[2][1:]), int(parts[3][1:])
        expected = published.get((condition, agent, task, run))
        if expected is None:
            print(f"{key}: not in {args.folder}/records.csv")
            failed += 1
            continue
        t0 = time.perf_counter()
        records = rerun_unit(args.folder, condition, agent, task, run)
        seconds = time.perf_counter() - t0
        # the cells as records.csv writes them (floats by repr, None empty), read back as text
        got = list(csv.DictReader(io.StringIO(csv_text(records, list(expected[0])))))
        diffs = [
            f"query {e['query']} {f}: published {e[f]!r}, now {g.get(f)!r}"
            for e, g in zip(expected, got)
            for f in e
            if f != "condition" and g.get(f) != e[f]
        ]
        if len(got) != len(expected):
            diffs.insert(0, f"{len(got)} records, published {len(expected)}")
        if diffs:
            failed += 1
            print(f"{key}: DIFFERENT ({len(diffs)} cells, {seconds:.0f} s); first: " + "; ".join(diffs[:3]))
        else:
            print(f"{key}: identical ({len(got)} records x {len(expected[0]) - 1} fields, {seconds:.0f} s)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
