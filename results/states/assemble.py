"""How results/states was made: the state-selection study's records from its campaign folders,
plus the published paper campaign's lander_changing records of the agents not re-run there
(same seeds and code path: they are asked from the first candidate, the run's own query state).

    python results/states/assemble.py OUT results/paper SOURCE [SOURCE ...]

A SOURCE is a campaign folder (its unit files) or an earlier assembly of this folder (its
records.csv, units.csv, times.csv and campaign_*.json), so later campaigns can be added to it:

    python results/states/assemble.py results/states results/paper results/states NEW_CAMPAIGN ...

Rows are kept once per (condition, agent, task, run, query): the first source that has them wins.
The first assembly used the lds + pizza campaign, the lander campaign (inquire, inquire-s4,
inquire-weighted-s4) and the lds inquire-s16 campaign; the second added pizza inquire-s16,
lander inquire-s16 (3 runs) and lds inquire-weighted-s16 (campaign_4.json onwards).
"""
import json
import sys
from pathlib import Path

from inquire_opt._io import atomic_write_text, csv_text, read_csv
from inquire_opt.reporting.folders import load_configs, load_records
from inquire_opt.reporting.report import write_report

PUBLISHED = ("inquire-weighted", "demo-only", "preferences-only", "corrections-only", "binary-only")


def _source(folder: Path):
    """(records, timings, configs, campaign files) of a campaign folder or an earlier assembly."""
    if (folder / "campaign.json").is_file():
        records, timings, _ = load_records(folder)
        return records, timings, load_configs(folder), [folder / "campaign.json"]
    records, timings = read_csv(folder / "records.csv"), read_csv(folder / "units.csv")
    files = sorted(folder.glob("campaign_*.json"), key=lambda p: int(p.stem.split("_")[1]))
    configs = {}
    for f in files:  # each condition's settings (domain, N, M, ...), as the tables read them
        campaign = json.loads(f.read_text())
        for c in campaign["conditions"]:
            name = f"{c['domain']}_{'static' if c['static_state'] else 'changing'}"
            configs.setdefault(name, {**campaign["base"], **c})
    return records, timings, configs, files


def _key(row, *fields):
    return tuple(str(row.get(f, "")) for f in fields)


def main(argv):
    out, paper = Path(argv[0]), Path(argv[1])
    records, timings, configs, files = [], [], {}, []
    for folder in [Path(p) for p in argv[2:]]:
        r, t, c, f = _source(folder)
        records += r; timings += t; files += f
        for k, v in c.items():
            configs.setdefault(k, v)
    pr, pt, _ = load_records(paper)
    records += [r for r in pr if r["condition"] == "lander_changing" and r["agent"] in PUBLISHED]
    timings += [t for t in pt if t.get("condition") == "lander_changing" and t["agent"] in PUBLISHED]
    seen, kept = set(), []
    for r in records:
        if (k := _key(r, "condition", "agent", "task", "run", "query")) not in seen:
            seen.add(k); kept.append(r)
    seen, kept_t = set(), []
    for t in timings:
        if (k := _key(t, "condition", "agent", "task", "run")) not in seen:
            seen.add(k); kept_t.append(t)
    copies = [f.read_text() for f in files]  # before OUT (possibly a source) is rewritten
    old_times = [row for f in argv[2:] if (Path(f) / "times.csv").is_file() and not (Path(f) / "campaign.json").is_file()
                 for row in read_csv(Path(f) / "times.csv")]  # an assembly's per-query clocks
    out.mkdir(parents=True, exist_ok=True)
    rep = write_report(out, kept, kept_t, n_queries=20, write_records=True, configs=configs)
    new_times = read_csv(out / "times.csv") if (out / "times.csv").is_file() else []
    seen, times = set(), []
    for row in new_times + old_times:
        if (k := _key(row, "condition", "agent", "task", "run", "query")) not in seen:
            seen.add(k); times.append(row)
    if times:
        atomic_write_text(out / "times.csv", csv_text(times, list(times[0])))
    for i, text in enumerate(copies, start=1):
        (out / f"campaign_{i}.json").write_text(text)
    print(rep["markdown"])
    print((out / "states.md").read_text())


if __name__ == "__main__":
    main(sys.argv[1:])
