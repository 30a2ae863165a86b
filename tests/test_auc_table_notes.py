"""The AUC tables say what they show: the paper's values only where they stand beside a cell
(the heading says so only then), none beside another teacher's runs, why a mean cell is blank,
and how short runs enter the cost AUC."""

from __future__ import annotations

from inquire_opt.reporting.tables import auc_rows, auc_scales, format_auc_markdown, format_auc_table, paper_mismatch

PAPER = {"n_queries": 20, "n_trajectories": 1000, "n_weights": 100, "runs": 10}
TABLES = {"lander_static": {"binary-only": {"distance": 6.0, "performance": 17.0, "cost": 60.0}}}


def _scales(**extra):
    return {c: {a: {**PAPER, **extra} for a in t} for c, t in TABLES.items()}


def test_the_heading_names_the_papers_values_only_when_some_are_shown():
    shown = format_auc_markdown(TABLES, scales=_scales())
    assert "(6.61)" in shown and "the paper's Fig. 4 value in parentheses" in shown
    small = format_auc_markdown(TABLES, scales=_scales(n_queries=6))
    assert "(6.61)" not in small
    assert "in parentheses" not in small  # nothing is in parentheses, so the heading does not say so
    assert "K = 6 (paper 20)" in small  # and the sentence under the table says why


def test_another_teacher_gets_no_paper_value_and_the_note_says_why():
    assert paper_mismatch({**PAPER, "teacher": "oracle"}) == ""
    assert paper_mismatch({**PAPER}) == ""  # a configuration that does not name its teacher: as before
    why = paper_mismatch({**PAPER, "teacher": "noisy:model=error,epsilon=0.3"})
    assert why == "teacher = noisy (paper: the perfect oracle)"
    rows = auc_rows(TABLES, _scales(teacher="noisy:beta=2"))
    assert all(r["paper"] is None and "teacher = noisy" in r["paper_note"] for r in rows)
    md = format_auc_table(TABLES["lander_static"], "lander", True, _scales(teacher="noisy")["lander_static"])
    assert "6.61" not in md and "perfect oracle" in md


def test_auc_scales_read_the_teacher_from_the_configuration():
    records = [{"condition": "c", "agent": "a", "task": 0, "run": 0, "query": k, "distance": 0.5} for k in range(3)]
    scale = auc_scales(records, {"c": {"n_trajectories": 10, "n_weights": 5, "teacher": "noisy"}})["c"]["a"]
    assert scale == {"n_queries": 2, "n_trajectories": 10, "n_weights": 5, "runs": 1, "teacher": "noisy"}
    assert auc_scales(records)["c"]["a"]["teacher"] is None


def test_the_notes_under_a_campaign_table_explain_blank_means_and_the_cost_budget():
    columns = ("parameter_estimation", "lds_static", "lds_changing", "lander_static", "lander_changing")
    tables = {
        c: {
            "inquire": {"distance": 2.0, "performance": 19.0, "cost": 30.0},
            "inquire-weighted": {"distance": 2.5, "performance": 19.0, "cost": 28.0},
        }
        for c in columns
    }
    scales = {c: {a: PAPER for a in t} for c, t in tables.items()}
    md = format_auc_markdown(tables, scales=scales)
    weighted_distance = [
        line for line in md.split("**performance AUC**")[0].splitlines() if line.startswith("| inquire-weighted |")
    ]
    assert weighted_distance[0].rstrip().endswith("|  |")  # the paper has no distance for it: the mean is blank
    assert "mean: over the paper's columns, for each metric and agent the paper reports" in md
    assert "a run that spent less held at its last distance" in md
