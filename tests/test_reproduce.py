"""``inquire-opt reproduce --fast`` end to end, and ``inquire-opt report``."""

from __future__ import annotations

import csv
import json

import pytest
from matplotlib.image import imread

from inquire_opt.paper import PAPER_AGENTS
from inquire_opt.running.presets import PAPER_CONDITIONS
from inquire_opt.cli import main

FIGURES = ("distance.png", "performance.png", "cost.png", "interaction_types.png", "estimates.png")


@pytest.fixture(scope="module")
def fast_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "fast"
    code = main(["reproduce", "--fast", "--out", str(out), "--workers", "2", "--quiet"])
    assert code == 0
    return out


def test_fast_reproduce_writes_every_figure(fast_run):
    for name in FIGURES:
        path = fast_run / "figures" / name
        data = path.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n", name
        image = imread(path)
        assert image.shape[0] > 200 and image.shape[1] > 200
        assert image.std() > 0.01, f"{name} is a flat image"


def test_fast_reproduce_has_the_paper_shape(fast_run):
    meta = json.loads((fast_run / "campaign.json").read_text())
    assert meta["status"] == "finished" and meta["total_units"] > 0
    with open(fast_run / "records.csv", newline="") as fh:
        records = list(csv.DictReader(fh))
    conditions = {r["condition"] for r in records}
    assert conditions == {c.name for c in PAPER_CONDITIONS}
    agents = {r["agent"] for r in records}
    assert agents == set(PAPER_AGENTS)
    # demonstrations do not exist in parameter estimation
    assert not any(r["agent"] in ("demo-only", "dempref") for r in records if r["condition"] == "parameter_estimation")
    assert len(records) == meta["total_units"] * (6 + 1)
    # DemPref asks its 3 demonstrations, then preferences only
    dempref = [r for r in records if r["agent"] == "dempref" and r["condition"] == "lds_changing" and r["run"] == "0"]
    assert [r["interaction"] for r in sorted(dempref, key=lambda r: int(r["query"]))][1:] == ["demonstration"] * 3 + ["preference"] * 3


def test_fast_reproduce_tables_sit_beside_the_paper(fast_run):
    md = (fast_run / "auc.md").read_text()
    assert "(2.98)" in md  # INQUIRE's distance AUC on parameter estimation in the paper
    with open(fast_run / "auc.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    cell = [r for r in rows if (r["condition"], r["agent"], r["metric"]) == ("lander_static", "binary-only", "distance")]
    assert len(cell) == 1 and float(cell[0]["paper"]) == 6.61 and float(cell[0]["value"]) > 0
    weighted = [r for r in rows if r["agent"] == "inquire-weighted" and r["metric"] == "cost" and r["condition"] == "lds_static"]
    assert float(weighted[0]["paper"]) == 36.39


def test_report_redraws_the_same_tables(fast_run, tmp_path, capsys):
    out = tmp_path / "again"
    assert main(["report", str(fast_run), "--out", str(out)]) == 0
    assert (out / "auc.md").read_text() == (fast_run / "auc.md").read_text()
    assert (out / "records.csv").read_text() == (fast_run / "records.csv").read_text()
    for name in FIGURES:
        assert (out / "figures" / name).stat().st_size > 10_000
    assert "distance AUC" in capsys.readouterr().out


def test_report_reads_a_run_folder(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "--domain", "parameter-estimation", "-N", "20", "-M", "8", "--queries", "3", "--runs", "2",
                 "--tests", "2", "--out", str(out), "--quiet"]) == 0
    assert main(["report", str(out)]) == 0
    assert (out / "figures" / "distance.png").stat().st_size > 10_000
    assert "parameter_estimation" in (out / "auc.md").read_text()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["reproduce", "--fast", "--conditions", "lds_sideways"], "unknown conditions"),
        (["reproduce", "--fast", "--agents", "inquirer"], "inquirer"),
        (["reproduce", "--fast", "--workers", "0"], "workers"),
        (["reproduce", "--resume", "nowhere", "--fast"], "--resume"),
        (["report", "nowhere"], "neither a campaign folder"),
    ],
)
def test_bad_reproduce_options_exit_2_and_write_nothing(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def test_resume_of_a_finished_campaign_runs_nothing(fast_run, capsys):
    assert main(["reproduce", "--resume", str(fast_run), "--workers", "1", "--quiet"]) == 0
    assert "0 learning runs" in capsys.readouterr().out


def test_report_reads_published_results_without_unit_files(fast_run, tmp_path):
    import shutil

    published = tmp_path / "published"
    published.mkdir()
    for name in ("campaign.json", "records.csv", "units.csv"):
        shutil.copy(fast_run / name, published / name)
    assert main(["report", str(published)]) == 0
    assert (published / "auc.md").read_text() == (fast_run / "auc.md").read_text()
