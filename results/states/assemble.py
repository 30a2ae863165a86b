"""How results/states was made: the state-selection study's records from its two campaign
folders (lds and pizza; the lander's state-choosing agents), plus the published paper
campaign's lander_changing records of the agents not re-run there (same seeds and code path:
they are asked from the first candidate, the run's own query state).

    python results/states/assemble.py results/states STUDY_LDS_PIZZA STUDY_LANDER results/paper
"""
import shutil, sys
from pathlib import Path
from inquire_opt.reporting.folders import load_records, load_configs
from inquire_opt.reporting.report import write_report

out = Path(sys.argv[1]); a, b, paper = (Path(p) for p in sys.argv[2:5])
records, timings = [], []
for folder in (a, b):
    r, t, _ = load_records(folder)
    records += r; timings += t
pr, pt, _ = load_records(paper)
pub = [r for r in pr if r["condition"] == "lander_changing" and r["agent"] in
       ("inquire-weighted", "demo-only", "preferences-only", "corrections-only", "binary-only")]
pubt = [t for t in pt if t.get("condition") == "lander_changing" and t["agent"] in
        ("inquire-weighted", "demo-only", "preferences-only", "corrections-only", "binary-only")]
records += pub; timings += pubt
configs = {**load_configs(a), **load_configs(b)}
out.mkdir(parents=True, exist_ok=True)
rep = write_report(out, records, timings, n_queries=20, write_records=True, configs=configs)
for folder, name in ((a, "campaign_lds_pizza.json"), (b, "campaign_lander.json")):
    shutil.copy(folder / "campaign.json", out / name)
print(rep["markdown"])
print((out / "states.md").read_text())
