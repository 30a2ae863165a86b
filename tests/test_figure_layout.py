"""Figures fit for a paper: nothing clipped at 1, 2 and 7 panels, readable names, n and the
band's definition in the caption, PDF and SVG beside PNG, chosen subsets and order."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.text import Text

from inquire_opt.errors import ConfigurationError
from inquire_opt.paper import PAPER_CONDITIONS, condition_name
from inquire_opt.reporting import figures, heatmaps
from inquire_opt.reporting.figures import write_figures
from inquire_opt.reporting.style import CONDITION_LABELS, condition_label

CONDITIONS = [condition_name(d, s) for d, s in PAPER_CONDITIONS]
AGENTS = ("inquire", "inquire-weighted", "dempref", "demo-only", "preferences-only", "corrections-only", "binary-only")
TYPES = ("demonstration", "preference", "correction", "binary")
COST = {"demonstration": 20.0, "preference": 10.0, "correction": 15.0, "binary": 5.0}


def records(conditions, agents=AGENTS, runs=3, k=5) -> list[dict]:
    rng = np.random.default_rng(0)
    out = []
    for cond in conditions:
        for agent in agents:
            for run in range(runs):
                cumulative = 0.0
                for q in range(k + 1):
                    t = "" if q == 0 else TYPES[int(rng.integers(1 if cond == "parameter_estimation" else 0, 4))]
                    cumulative += COST.get(t, 0.0)
                    d = float(0.5 * 0.8**q + 0.05 * rng.random())
                    out.append(
                        {
                            "condition": cond,
                            "agent": agent,
                            "task": 0,
                            "run": run,
                            "query": q,
                            "interaction": t,
                            "cost": COST.get(t, 0.0),
                            "cumulative_cost": cumulative,
                            "distance": d,
                            "performance": 1 - d,
                            "distance_mean": d,
                            "distance_fit": d * 1.1,
                        }
                    )
    return out


@pytest.fixture
def drawn(monkeypatch):
    """Every figure saved, with its caption (the suptitle text)."""
    figs = []
    real = figures.save

    def keep(fig, path, also=()):
        figs.append(fig)
        return real(fig, path, also)

    monkeypatch.setattr(figures, "save", keep)
    monkeypatch.setattr(heatmaps, "save", keep)
    return figs


def texts_outside(fig) -> list[str]:
    """What is drawn outside the figure: every visible axes with its drawn tick labels, titles
    and axis labels (its tight box), the legends, the colour bar, the title and caption."""
    renderer = fig.canvas.get_renderer()
    width, height = fig.bbox.width, fig.bbox.height
    artists = [ax for ax in fig.axes if ax.get_visible()] + list(fig.legends) + list(fig.texts)
    if fig._suptitle is not None:
        artists.append(fig._suptitle)
    bad = []
    for a in artists:
        box = a.get_tightbbox(renderer) if not isinstance(a, Text) else a.get_window_extent(renderer)
        if box is None:
            continue
        if box.x0 < -0.5 or box.y0 < -0.5 or box.x1 > width + 0.5 or box.y1 > height + 0.5:
            what = a.get_text() if isinstance(a, Text) else getattr(a, "get_title", lambda: type(a).__name__)()
            bad.append(f"{what!r} at {tuple(round(v) for v in box.extents)} in {width:.0f}x{height:.0f}")
    return bad


@pytest.mark.parametrize("n_panels", [1, 2, 7])
def test_no_text_is_clipped(n_panels, drawn, tmp_path):
    conds = CONDITIONS[:n_panels]
    paths = write_figures(records(conds), tmp_path, formats=("png",))
    assert len(drawn) == 6  # distance, performance, cost, two heatmaps, estimates
    assert {p.name for p in paths} == {
        "distance.png",
        "performance.png",
        "cost.png",
        "estimates.png",
        "interaction_types_inquire.png",
        "interaction_types_inquire-weighted.png",
    }
    for fig in drawn:
        assert texts_outside(fig) == [], fig._suptitle.get_text()


def test_a_single_panel_heatmap_keeps_its_title_and_every_type_label(drawn, tmp_path):
    heatmaps.plot_interaction_heatmaps(records(["lds_changing"]), tmp_path / "one.png", agents=("inquire",))
    fig = drawn[-1]
    assert "Interaction type INQUIRE asks" in fig._suptitle.get_text()
    labels = [t.get_text() for ax in fig.axes for t in ax.get_yticklabels()]
    assert set(TYPES) <= set(labels)
    assert texts_outside(fig) == []


def test_captions_state_n_and_the_band(drawn, tmp_path):
    recs = records(CONDITIONS[:2], runs=3)
    write_figures(recs, tmp_path / "std", formats=("png",))
    caption = drawn[0]._suptitle.get_text().replace("\n", " ")
    assert "n = 3 learning runs" in caption and "sample standard deviation" in caption
    write_figures(recs, tmp_path / "sem", formats=("png",), band="sem")
    assert "standard error of the mean" in drawn[6]._suptitle.get_text().replace("\n", " ")
    with pytest.raises(ConfigurationError, match="band"):
        write_figures(recs, tmp_path / "x", band="population")


def test_the_band_is_the_sample_standard_deviation():
    from inquire_opt.reporting.curves import mean_std

    x = np.array([[0.5, 1.0], [0.6, 3.0]])
    _, std, n = mean_std(x, ddof=1)
    np.testing.assert_allclose(std, [np.std([0.5, 0.6], ddof=1), np.std([1.0, 3.0], ddof=1)])
    assert np.isnan(mean_std(x[:1], ddof=1)[1]).all()  # one run: no band, not a zero-width one


def test_panels_show_readable_names_and_heatmap_rows_agree(drawn, tmp_path):
    write_figures(records(CONDITIONS), tmp_path, formats=("png",))
    titles = [ax.get_title() for ax in drawn[0].axes if ax.get_visible() and ax.get_title()]
    assert titles == [
        CONDITION_LABELS[c]
        for c in [
            "parameter_estimation",
            "lds_changing",
            "lds_static",
            "lander_changing",
            "lander_static",
            "pizza_changing",
            "pizza_static",
        ]
    ]
    assert not any("_" in t for t in titles)
    heat = drawn[3]
    rows = [tuple(t.get_text() for t in ax.get_yticklabels()) for ax in heat.axes if ax.get_images()]
    assert len(rows) == 7 and len(set(rows)) == 1 and rows[0] == TYPES
    # parameter estimation asks no demonstration: its row is masked (grey), not a zero
    first = [ax for ax in heat.axes if ax.get_title() == "Parameter estimation"][0]
    assert first.get_images()[0].get_array().mask[0].all()
    assert condition_label("my_plugin_changing") == "my plugin changing"


def test_pdf_and_svg_beside_png_and_subsets_in_order(drawn, tmp_path):
    recs = records(CONDITIONS[:3])
    paths = write_figures(
        recs, tmp_path, conditions=["lds_static", "parameter_estimation"], agents=["preferences-only", "inquire"]
    )
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(p.name for p in paths)
    for stem in ("distance", "performance", "cost", "interaction_types_inquire", "estimates"):
        for fmt, magic in (("png", b"\x89PNG"), ("pdf", b"%PDF"), ("svg", b"<?xml")):
            assert (tmp_path / f"{stem}.{fmt}").read_bytes()[:5].startswith(magic), (stem, fmt)
    assert not (tmp_path / "interaction_types_inquire-weighted.png").exists()  # not among the agents asked for
    titles = [ax.get_title() for ax in drawn[0].axes if ax.get_visible()]
    assert titles == ["Linear system, static state", "Parameter estimation"]
    legend = [t.get_text() for t in drawn[0].legends[0].get_texts()]
    assert legend == ["preferences only", "INQUIRE"]
    with pytest.raises(ConfigurationError, match="formats"):
        write_figures(recs, tmp_path / "bad", formats=("jpg",))
