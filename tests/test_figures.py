"""Figures from campaign records: files written, heatmap fractions, cost step curves."""

from __future__ import annotations

import csv
import io

import matplotlib.image
import numpy as np
import pytest

from inquire_opt.errors import ConfigurationError
from inquire_opt.reporting import curves as evaluation
from inquire_opt.reporting.curves import cost_curve, metric_curves
from inquire_opt.reporting.figures import plot_metric_curves, write_figures
from inquire_opt.reporting.heatmaps import interaction_fractions
from inquire_opt.reporting.ordering import order_conditions
from inquire_opt.reporting.style import agent_color

COST = {"demonstration": 20, "preference": 10, "correction": 15, "binary": 5}

# (condition, agent) -> one interaction sequence per run (K = 4)
SEQUENCES = {
    ("parameter_estimation", "inquire"): [
        ["correction", "correction", "preference", "preference"],
        ["correction", "preference", "preference", "preference"],
    ],
    ("parameter_estimation", "inquire-weighted"): [
        ["binary", "binary", "correction", "preference"],
        ["binary", "correction", "correction", "binary"],
    ],
    ("parameter_estimation", "preferences-only"): [["preference"] * 4, ["preference"] * 4],
    ("lds_changing", "inquire"): [
        ["demonstration", "preference", "preference", "preference"],
        ["demonstration", "demonstration", "preference", "binary"],
    ],
    ("lds_changing", "inquire-weighted"): [
        ["binary", "binary", "binary", "preference"],
        ["demonstration", "binary", "preference", "preference"],
    ],
    ("lds_changing", "preferences-only"): [["preference"] * 4, ["preference"] * 4],
}

# distance by run and query index 0..4
DISTANCES = [[0.5, 0.4, 0.3, 0.2, 0.1], [0.6, 0.5, 0.4, 0.3, 0.2]]


def make_records() -> list[dict]:
    records = []
    for (condition, agent), runs in SEQUENCES.items():
        shift = 0.05 if condition == "lds_changing" else 0.0
        for run, seq in enumerate(runs):
            cumulative = 0.0
            for q, interaction in enumerate([""] + seq):
                cost = float(COST[interaction]) if interaction else 0.0
                cumulative += cost
                d = DISTANCES[run][q] + shift
                records.append(
                    {
                        "condition": condition,
                        "agent": agent,
                        "task": 0,
                        "run": run,
                        "query": q,
                        "interaction": interaction,
                        "gain": 0.1 * q,
                        "cost": cost,
                        "cumulative_cost": cumulative,
                        "distance": d,
                        "performance": 1.0 - d,
                        "estimate_status": "ok",
                    }
                )
    return records


def as_csv(records: list[dict]) -> list[dict]:
    """Round trip through the csv module: every value comes back as a string."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(records[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(records)
    return list(csv.DictReader(io.StringIO(buf.getvalue())))


def only(records, condition, agent):
    return [r for r in records if r["condition"] == condition and r["agent"] == agent]


def check_png(path):
    data = path.read_bytes()
    assert len(data) > 1000
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    image = matplotlib.image.imread(path)
    assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100
    rgb = np.round(image[..., :3] * 255).astype(np.uint32)
    packed = (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]
    assert np.unique(packed).size > 10, "image is (nearly) one flat colour"


def test_estimate_figure_draws_both_estimates(tmp_path):
    """Records that carry the distance of both estimates get estimates.png: the fit's
    dashed line beside the mean's solid one, per agent and condition."""
    records = [
        {**r, "distance_mean": r["distance"], "distance_fit": 0.5 * float(r["distance"])} for r in make_records()
    ]
    paths = write_figures(records, tmp_path / "figs")
    assert paths[-3].name == "estimates.png"
    check_png(paths[-3])
    from inquire_opt.reporting.figures import plot_estimate_curves

    one = plot_estimate_curves(records, tmp_path / "one.png", conditions=["lds_changing"], agents=["inquire"])
    check_png(one)


@pytest.mark.parametrize("stringly", [False, True], ids=["python-values", "csv-strings"])
def test_write_figures_writes_five_valid_pngs_with_pdf_and_svg(tmp_path, stringly):
    # intended change: one heatmap figure per INQUIRE agent (was both in interaction_types.png),
    # and every figure also as PDF and SVG
    records = make_records()
    if stringly:
        records = as_csv(records)
    folder = tmp_path / "figs"
    paths = write_figures(records, folder)
    stems = ["distance", "performance", "cost", "interaction_types_inquire", "interaction_types_inquire-weighted"]
    assert [p.name for p in paths] == [f"{s}.{fmt}" for s in stems for fmt in ("png", "pdf", "svg")]
    for p in paths[::3]:
        assert p.parent == folder
        check_png(p)
    assert sorted(p.name for p in folder.iterdir()) == sorted(p.name for p in paths), "temp files left behind"


def test_interaction_fractions_exact():
    records = make_records()
    types, frac = interaction_fractions(records, "inquire", "parameter_estimation")
    # demonstrations never occur in parameter_estimation, so no demonstration row
    assert types == ("preference", "correction", "binary")
    np.testing.assert_array_equal(frac, [[0, 0.5, 1, 1], [1, 0.5, 0, 0], [0, 0, 0, 0]])

    types, frac = interaction_fractions(records, "inquire-weighted", "lds_changing")
    assert types == ("demonstration", "preference", "binary")
    np.testing.assert_array_equal(frac, [[0.5, 0, 0, 0], [0, 0, 0.5, 1], [0.5, 1, 0.5, 0]])
    np.testing.assert_array_equal(frac.sum(axis=0), np.ones(4))

    with pytest.raises(ConfigurationError, match="dempref"):
        interaction_fractions(records, "dempref", "lds_changing")


def test_interaction_fractions_from_csv_strings_match():
    records = make_records()
    for key in SEQUENCES:
        t1, f1 = interaction_fractions(records, key[1], key[0])
        t2, f2 = interaction_fractions(as_csv(records), key[1], key[0])
        assert t1 == t2
        np.testing.assert_array_equal(f1, f2)


def test_cost_curve_hand_computed():
    records = only(make_records(), "parameter_estimation", "inquire-weighted")
    # run 0: binary, binary, correction, preference -> cumulative 0, 5, 10, 25, 35
    # run 1: binary, correction, correction, binary -> cumulative 0, 5, 20, 35, 40
    d, e = DISTANCES
    expected = np.empty(51)
    for lo, hi, i, j in [
        (0, 5, 0, 0),
        (5, 10, 1, 1),
        (10, 20, 2, 1),
        (20, 25, 2, 2),
        (25, 35, 3, 2),
        (35, 40, 4, 3),
        (40, 51, 4, 4),
    ]:
        expected[lo:hi] = (d[i] + e[j]) / 2
    np.testing.assert_allclose(cost_curve(records, 50), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(cost_curve(as_csv(records), 50), expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("key", list(SEQUENCES), ids=lambda k: "/".join(k))
def test_cost_curve_sum_is_cost_auc(key):
    records = only(make_records(), *key)
    curve = cost_curve(records)
    assert curve.shape == (evaluation.COST_AUC_MAX + 1,)
    assert curve.sum() == pytest.approx(evaluation.cost_auc(records)[key[1]], abs=1e-9)


def test_cost_curve_needs_one_agent_and_condition():
    with pytest.raises(ConfigurationError, match="one \\(condition, agent\\)"):
        cost_curve(make_records())


def test_metric_curves_mean_and_std():
    curves = metric_curves(as_csv(make_records()), "distance")
    mean, std = curves[("lds_changing", "inquire")]
    np.testing.assert_allclose(mean, np.mean(DISTANCES, axis=0) + 0.05)
    np.testing.assert_allclose(std, np.full(5, 0.05))


@pytest.mark.parametrize("empty", [[], None])
def test_empty_records_raise(tmp_path, empty):
    with pytest.raises(ConfigurationError, match="no records"):
        write_figures(empty, tmp_path / "figs")
    with pytest.raises(ConfigurationError, match="no records"):
        cost_curve(empty)
    with pytest.raises(ConfigurationError, match="no records"):
        interaction_fractions(empty, "inquire", "lds_changing")
    assert not (tmp_path / "figs").exists()


def test_missing_key_raises(tmp_path):
    records = make_records()
    del records[3]["cumulative_cost"]
    with pytest.raises(ConfigurationError, match="record 3 lacks key.*cumulative_cost"):
        write_figures(records, tmp_path)
    with pytest.raises(ConfigurationError, match="lacks key.*distance"):
        plot_metric_curves(
            [{k: v for k, v in r.items() if k != "distance"} for r in records], "distance", tmp_path / "x.png"
        )
    assert not list(tmp_path.iterdir())


def test_unknown_condition_or_agent_raises(tmp_path):
    with pytest.raises(ConfigurationError, match="lander_static"):
        plot_metric_curves(make_records(), "distance", tmp_path / "d.png", conditions=["lander_static"])
    with pytest.raises(ConfigurationError, match="dempref"):
        plot_metric_curves(make_records(), "distance", tmp_path / "d.png", agents=["inquire", "dempref"])


def test_condition_order_and_fixed_colours():
    shuffled = [
        "pizza_static",
        "lds_static",
        "lander_changing",
        "parameter_estimation",
        "pizza_changing",
        "lds_changing",
        "lander_static",
    ]
    assert order_conditions(shuffled) == [
        "parameter_estimation",
        "lds_changing",
        "lds_static",
        "lander_changing",
        "lander_static",
        "pizza_changing",
        "pizza_static",
    ]
    known = [
        "inquire",
        "inquire-weighted",
        "dempref",
        "demo-only",
        "preferences-only",
        "corrections-only",
        "binary-only",
    ]
    assert len({agent_color(a) for a in known}) == len(known)
    assert agent_color("my-agent") == agent_color("my-agent")
    assert agent_color("my-agent").startswith("#")


def test_tables_order_conditions_as_the_paper_columns():
    from inquire_opt.paper import PAPER_COLUMNS

    shuffled = [
        "pizza_changing",
        "lander_changing",
        "lds_static",
        "pizza_static",
        "parameter_estimation",
        "lander_static",
        "lds_changing",
    ]
    assert order_conditions(shuffled, static_first=True) == list(PAPER_COLUMNS) + ["pizza_static", "pizza_changing"]


def test_campaign_and_figure_curves_agree():
    from inquire_opt.reporting.tables import auc_by_condition

    records = make_records()
    tables = auc_by_condition(as_csv(records))
    assert list(tables) == ["parameter_estimation", "lds_changing"]
    for condition, agent in SEQUENCES:
        row = tables[condition][agent]
        assert row["cost"] == pytest.approx(cost_curve(only(records, condition, agent)).sum(), abs=1e-12)
        mean, _ = metric_curves(records, "distance")[(condition, agent)]
        assert row["distance"] == pytest.approx(mean.sum(), abs=1e-12)


def test_auc_table_needs_one_condition():
    with pytest.raises(ConfigurationError, match="one condition"):
        evaluation.auc_table(make_records())
    assert evaluation.auc_table([]) == {}
