"""How results/states was made: the state-selection study's records from its two campaign
folders (lds and pizza; the lander's state-choosing agents), plus the published paper
campaign's lander_changing records of the agents not re-run there (same seeds and code path:
they are asked from the first candidate, the run's own query state).

    python results/states/assemble.py results/states results/paper STUDY_FOLDER [STUDY_FOLDER ...]
"""
import shutil, sys
from pathlib import Path
from inquire_opt.reporting.folders import load_records, load_configs
from inquire_opt.reporting.report import write_report

out, paper = Path(sys.argv[1]), Path(sys.argv[2])
studies = [Path(p) for p in sys.argv[3:]]
records, timings = [], []
for folder in studies:
    r, t, _ = load_records(folder)
    records += r; timings += t
pr, pt, _ = load_records(paper)
pub = [r for r in pr if r["condition"] == "lander_changing" and r["agent"] in
       ("inquire-weighted", "demo-only", "preferences-only", "corrections-only", "binary-only")]
pubt = [t for t in pt if t.get("condition") == "lander_changing" and t["agent"] in
        ("inquire-weighted", "demo-only", "preferences-only", "corrections-only", "binary-only")]
records += pub; timings += pubt
configs = {}
for folder in studies:
    configs.update(load_configs(folder))
out.mkdir(parents=True, exist_ok=True)
rep = write_report(out, records, timings, n_queries=20, write_records=True, configs=configs)
for i, folder in enumerate(studies, start=1):
    shutil.copy(folder / "campaign.json", out / f"campaign_{i}.json")
print(rep["markdown"])
print((out / "states.md").read_text())
