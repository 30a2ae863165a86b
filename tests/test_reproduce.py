"""``inquire-opt reproduce --fast`` end to end, and ``inquire-opt report``."""

from __future__ import annotations

import csv
import json

import pytest
from matplotlib.image import imread

from inquire_opt.cli import main
from inquire_opt.paper import PAPER_AGENTS
from inquire_opt.running.presets import PAPER_CONDITIONS

FIGURES = (
    "distance.png",
    "performance.png",
    "cost.png",
    "interaction_types_inquire.png",
    "interaction_types_inquire-weighted.png",
    "estimates.png",
)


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
    assert [r["interaction"] for r in sorted(dempref, key=lambda r: int(r["query"]))][1:] == ["demonstration"] * 3 + [
        "preference"
    ] * 3


def test_fast_reproduce_tables_compare_like_with_like(fast_run):
    # intended change: the fast preset (K = 6, N = 40, M = 20, 2 runs) is not the paper's scale,
    # so no paper value stands beside its cells, and the table and auc.csv say why
    md = (fast_run / "auc.md").read_text()
    assert "(2.98)" not in md and "K = 6 (paper 20), N = 40 (paper 1000), M = 20 (paper 100), runs = 2" in md
    with open(fast_run / "auc.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    cell = [
        r for r in rows if (r["condition"], r["agent"], r["metric"]) == ("lander_static", "binary-only", "distance")
    ]
    assert len(cell) == 1 and cell[0]["paper"] == "" and float(cell[0]["value"]) > 0
    assert cell[0]["paper_note"].startswith("not the paper's scale: K = 6 (paper 20)")
    pizza = [r for r in rows if r["condition"] == "pizza_static" and r["agent"] == "inquire"]
    assert pizza and all(r["paper_note"] == "no paper value" for r in pizza)


def test_tables_at_the_papers_scale_sit_beside_the_paper():
    from inquire_opt.reporting.tables import auc_rows, format_auc_markdown

    tables = {
        "lander_static": {"binary-only": {"distance": 6.0, "performance": 17.0, "cost": 60.0}},
        "lds_static": {"inquire-weighted": {"distance": 3.0, "performance": 18.0, "cost": 30.0}},
    }
    paper = {"n_queries": 20, "n_trajectories": 1000, "n_weights": 100, "runs": 10}
    scales = {c: {a: paper for a in t} for c, t in tables.items()}
    rows = {(r["condition"], r["agent"], r["metric"]): r for r in auc_rows(tables, scales)}
    assert rows[("lander_static", "binary-only", "distance")]["paper"] == 6.61
    assert rows[("lds_static", "inquire-weighted", "cost")]["paper"] == 36.39
    assert "6.00 (6.61)" in format_auc_markdown(tables, scales=scales)
    fewer = {c: {a: {**paper, "runs": 9} for a in t} for c, t in tables.items()}
    row = [r for r in auc_rows(tables, fewer) if r["metric"] == "distance" and r["agent"] == "binary-only"][0]
    assert row["paper"] is None and row["paper_note"] == "not the paper's scale: runs = 9 (paper 10)"
    assert "(6.61)" not in format_auc_markdown(tables, scales=fewer)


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
    assert (
        main(
            [
                "run",
                "--domain",
                "parameter-estimation",
                "-N",
                "20",
                "-M",
                "8",
                "--queries",
                "3",
                "--runs",
                "2",
                "--tests",
                "2",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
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
