"""Records hold what was asked and learned; run folders resume; the commands agree."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.cli import build_parser, main
from inquire_opt.core.metrics import distance
from inquire_opt.running.experiment import Unit, prepare_run, prepare_task, run_unit
from inquire_opt.running.records import QUERY_FIELDS, RECORD_FIELDS, QueryRecord

SMALL = dict(n_trajectories=30, n_weights=10, n_queries=4, runs=1, n_test_states=2)


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.mark.parametrize(
    "domain,agent", [("parameter-estimation", "inquire"), ("lds", "demo-only"), ("parameter-estimation", "binary-only")]
)
def test_records_hold_the_query_the_answer_and_the_estimates(domain, agent):
    config = io.ExperimentConfig(domain=domain, agents=(agent,), **SMALL).resolve()
    seen: list[QueryRecord] = []
    records, timing = run_unit(config, Unit(agent, 0, 0), on_query=seen.append)
    samples = prepare_run(config, 0, 0)
    w_star = prepare_task(config, 0).w_star
    assert [s.query for s in seen] == [1, 2, 3, 4]
    for k, r in enumerate(records):
        assert set(RECORD_FIELDS) | set(QUERY_FIELDS) <= set(r)
        np.testing.assert_array_equal(r["w_star"], w_star)
        assert r["distance_fit"] == pytest.approx(distance(np.array(r["w_hat"]), w_star))
        assert r["distance_mean"] == pytest.approx(distance(np.array(r["w_mean"]), w_star))
        assert np.linalg.norm(r["w_hat"]) == pytest.approx(1.0)
        if k == 0:
            assert r["n_shown"] == 0 and r["shown"] is None and r["answer"] is None
            continue
        callback = seen[k - 1]
        assert callback.row is r and callback.select_seconds >= 0 and callback.update_seconds >= 0
        assert callback.selection.query.interaction == r["interaction"]
        values = {key[len("value_") :]: v for key, v in r.items() if key.startswith("value_")}
        assert values == callback.selection.values and r["gain"] == values[r["interaction"]]
        phi = samples[k - 1].phi
        if r["interaction"] == "demonstration":  # shows all of T; the answer is a trajectory
            assert r["shown"] is None and r["n_shown"] == len(phi) and len(r["answer_phi"]) == config.make_domain().dim
            np.testing.assert_array_equal(r["answer_phi"], callback.answer.phi)
        else:  # the shown trajectories are rows of the run's sample set T_k
            assert len(r["shown"]) == r["n_shown"] == {"preference": 2}.get(r["interaction"], 1)
            np.testing.assert_array_equal(r["shown_phi"], phi[r["shown"]])
        if r["interaction"] == "binary":
            assert r["answer"] == int(callback.answer) and r["answer_phi"] is None
        if r["interaction"] == "preference":
            assert r["answer"] in (0, 1)
    assert len(timing["query_select_seconds"]) == len(timing["query_update_seconds"]) == 4
    assert timing["update_seconds"] == pytest.approx(sum(timing["query_update_seconds"]))


SMALL_CLI = [
    "-N",
    "20",
    "-M",
    "6",
    "--queries",
    "3",
    "--runs",
    "2",
    "--tests",
    "2",
    "--quiet",
    "--agent",
    "inquire",
    "--agent",
    "binary-only",
]


def test_run_folder_has_conditions_times_and_readable_vectors(tmp_path):
    out = tmp_path / "run"
    assert main(["run", *SMALL_CLI, "--static-state", "--domain", "lds", "--out", str(out)]) == 0
    rows = _rows(out / "records.csv")
    assert {r["condition"] for r in rows} == {"lds_static"}
    assert list(rows[0])[:2] == ["condition", "agent"]
    w = [json.loads(r["w_hat"]) for r in rows]
    dim = io.ExperimentConfig(domain="lds").make_domain().dim
    assert all(len(v) == dim for v in w) and all(len(json.loads(r["w_star"])) == dim for r in rows)
    asked = [r for r in rows if r["query"] != "0" and r["interaction"] != "demonstration"]
    assert asked and all(len(json.loads(r["shown"])) == int(r["n_shown"]) for r in asked)
    times = _rows(out / "times.csv")
    assert len(times) == 2 * 2 * 3 and list(times[0]) == [
        "agent",
        "task",
        "run",
        "query",
        "select_seconds",
        "update_seconds",
    ]
    assert "query_select_seconds" not in _rows(out / "units.csv")[0]


def test_run_resume_ends_with_the_records_of_an_uninterrupted_run(tmp_path, monkeypatch, capsys):
    whole, part = tmp_path / "whole", tmp_path / "part"
    assert main(["run", *SMALL_CLI, "--out", str(whole)]) == 0
    import inquire_opt.cli.commands as commands

    real, calls = commands.run_unit, []

    def stop_at_the_third(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(commands, "run_unit", stop_at_the_third)
    assert main(["run", *SMALL_CLI, "--out", str(part)]) == 130
    assert f"inquire-opt run --resume {part}" in capsys.readouterr().err
    assert len(_rows(part / "units.csv")) == 2
    monkeypatch.setattr(commands, "run_unit", real)
    assert main(["run", "--resume", str(part), "--quiet"]) == 0
    assert (part / "records.csv").read_text() == (whole / "records.csv").read_text()
    assert (part / "auc.md").read_text() == (whole / "auc.md").read_text()
    assert len(_rows(part / "times.csv")) == 4 * 3
    assert json.loads((part / "config.json").read_text())["status"] == "finished"
    # a resume takes the folder's own settings
    assert main(["run", "--resume", str(part), "--runs", "3"]) == 2
    assert "--resume takes the run's own settings" in capsys.readouterr().err


def test_domain_options_from_the_command_line_and_from_a_json_file(tmp_path):
    options = tmp_path / "pe.json"
    options.write_text(json.dumps({"dim": 3}))
    for name, flag in (("pair", "dim=3"), ("file", f"@{options}")):
        out = tmp_path / name
        assert main(["run", *SMALL_CLI, "--domain-option", flag, "--out", str(out)]) == 0
        assert json.loads((out / "config.json").read_text())["domain_options"] == {"dim": 3}
        assert len(json.loads(_rows(out / "records.csv")[0]["w_star"])) == 3
    (tmp_path / "bad.json").write_text("[1, 2]")
    assert main(["run", *SMALL_CLI, "--domain-option", f"@{tmp_path / 'bad.json'}", "--out", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x").exists()


def test_help_states_each_default_once_and_run_and_reproduce_share_the_metric():
    parser = build_parser()
    for command in ("run", "reproduce", "report"):
        sub = parser._subparsers._group_actions[0].choices[command]
        for action in sub._actions:
            text = sub._get_formatter()._expand_help(action) if action.help else ""
            assert text.lower().count("default") <= 1, (command, action.dest, text)
            assert "(default: None)" not in text and "(default: False)" not in text
    run = parser.parse_args(["run"])
    assert run.performance == io.ExperimentConfig().performance == "samples"
    assert io.paper_campaign().base["performance"] == "samples"


def _documented_columns() -> set[str]:
    """The columns named in the first cell of the "Record columns" table (docs/reference/records.rst)."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "reference" / "records.rst").read_text(encoding="utf-8")
    section = text[text.index("Record columns\n---") : text.index("The two estimates\n---")]
    names = set()
    for line in section.splitlines():
        if line.startswith("   * - ``"):
            names |= set(re.findall(r"``([^`]+)``", line[len("   * - ") :]))
    return names


def test_every_record_column_is_documented(tmp_path):
    documented = _documented_columns()
    out = tmp_path / "run"
    assert main(["run", *SMALL_CLI, "--agent", "demo-only", "--domain", "lds", "--out", str(out)]) == 0
    columns = list(_rows(out / "records.csv")[0])
    assert [c for c in columns if c not in documented and not c.startswith("value_")] == []
    assert {"value_demonstration", "value_preference", "value_binary"} <= set(columns)
    assert "value_TYPE" in documented and set(RECORD_FIELDS) | set(QUERY_FIELDS) <= documented


def test_the_records_notebook_uses_only_documented_columns():
    import re
    from pathlib import Path

    nb = json.loads((Path(__file__).resolve().parents[1] / "notebooks" / "records.ipynb").read_text())
    code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
    used = set(re.findall(r"""(?:df|one|asked|times)(?:\.loc\[[^\]]*,\s*|\[)\s*"([a-z_]+)"\s*\]""", code))
    used |= {c for group in re.findall(r"""\[\[([^\]]+)\]\]""", code) for c in re.findall(r'"([a-z_]+)"', group)}
    assert {"w_hat", "w_mean", "w_star", "shown", "interaction", "distance_mean"} <= used
    times = {"select_seconds", "update_seconds"}  # times.csv, documented beside the table
    assert sorted(used - _documented_columns() - times) == []


def test_report_draws_chosen_conditions_agents_and_formats(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["run", *SMALL_CLI, "--out", str(run)]) == 0
    out = tmp_path / "report"
    assert main(["report", str(run), "--out", str(out), "--agents", "binary-only", "--formats", "pdf"]) == 0
    assert "figures (pdf)" in capsys.readouterr().out
    names = sorted(p.name for p in (out / "figures").iterdir())
    assert names == ["cost.pdf", "distance.pdf", "estimates.pdf", "performance.pdf"]  # no INQUIRE: no heatmap
    for bad in (["--formats", "gif"], ["--conditions", "lds_static"], ["--agents", "dempref"]):
        assert main(["report", str(run), "--out", str(tmp_path / "bad"), *bad]) == 2
        assert not (tmp_path / "bad" / "auc.md").exists()  # checked before anything is written
    assert "not in the records" in capsys.readouterr().err
