"""People and the gymnasium adapter: the view (frames as an animation, or the observations over
time; features as bars; sliders over the segments), a study session through every interaction
type in the app, and the pages in Chromium (Pendulum-v1 with the example's features; the
screenshots go to the test's folder or ``$INQUIRE_SCREENSHOTS``, docs/teach/ holds one)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

from inquire_opt.domains.gymnasium import GymnasiumDomain  # noqa: E402
from inquire_opt.teach.answers import AnswerError  # noqa: E402
from inquire_opt.teach.study import Store, study_config  # noqa: E402
from inquire_opt.teach.views import FramesView, make_view  # noqa: E402
from tests.test_gymnasium import HERE, ToyBox, ToyDiscrete, toy_features  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SINGLE = ("preferences-only", "binary-only", "corrections-only", "demo-only")


def _domain(cls):
    return GymnasiumDomain(env=cls, features=toy_features, horizon=60, segments=6, pool_size=10, cem_iterations=1)


def test_the_view_animates_frames_and_plots_observations_without_them():
    box, disc = make_view(_domain(ToyBox)), make_view(_domain(ToyDiscrete))
    assert isinstance(box, FramesView) and isinstance(disc, FramesView)
    assert box.feature_names == ["near 0", "slow", "little force", "moves right"]
    t = box.domain.sample_trajectories(3, 2, np.random.default_rng(0))[0]
    data, _ = box.animation(t.state, t.controls)
    assert data[:4] == b"RIFF" and data[8:12] == b"WEBP"
    html = box.picture(t, None)
    assert '<img class="frames"' in html and "data:image/webp;base64," in html and 'class="bars"' in html
    assert box.picture(t, lambda traj: "/media/x.webp").count('src="/media/x.webp"') == 1
    td = disc.domain.sample_trajectories(3, 2, np.random.default_rng(0))[0]
    html = disc.picture(td, None)
    assert 'class="series"' in html and "<img" not in html and html.count("<polyline") == 2  # x and v
    assert disc.describe(td).startswith(("lasts 2.0 s", "ends early, lasts")) and "step" not in disc.describe(td)


def test_the_editors_build_trajectories_and_refuse_bad_controls():
    """Continuous controls get the curve editor (6 handles over the 6 parts), discrete ones sliders."""
    box, disc = make_view(_domain(ToyBox)), make_view(_domain(ToyDiscrete))
    spec = box.editor_spec(0)
    assert {k: spec[k] for k in ("kind", "segments", "channels", "low", "high", "knots")} == {
        "kind": "curve",
        "segments": 6,
        "channels": ["action 1"],
        "low": -1.0,
        "high": 1.0,
        "knots": 6,
    }
    assert disc.editor_spec(0)["kind"] == "sliders"
    assert disc.editor_spec(0)["high"] == 2.0 and disc.editor_spec(0)["step"] == 1
    u = np.linspace(-1, 1, 6)[:, None]
    made = box.make(4, u.tolist())
    np.testing.assert_array_equal(made.phi, box.domain.trajectories(4, u[None]).phi[0])
    for bad, view, match in (
        ([[0.0]] * 5, box, "shape"),
        ([[2.0]] * 6, box, r"\[-1, 1\]"),
        ([["a"]] * 6, box, "numbers"),
        ([[0.5]] * 6, disc, "integers"),
    ):
        with pytest.raises(AnswerError, match=match) as err:
            view.make(4, bad)
        assert err.value.status == 422
    assert disc.make(4, [[2.0]] * 6).controls.max() == 2.0


@pytest.mark.filterwarnings("ignore:Using `httpx`")  # starlette 1.x test client: httpx is deprecated there
@pytest.mark.parametrize("env", ["InquireToyBox-v0", "InquireToyDiscrete-v0"])
def test_a_study_session_asks_every_type_of_question(tmp_path, env):
    """Box actions with frames (an animation by URL), discrete ones without (observations over time)."""
    from starlette.testclient import TestClient

    from inquire_opt.teach.app import create_app

    config = study_config(
        "gymnasium",
        agents=SINGLE,
        n_trajectories=10,
        n_weights=6,
        n_queries=1,
        n_test_states=1,
        domain_options={
            "env": f"{HERE}:{env}",
            "features": f"{HERE}:toy_features",
            "pool_size": 10,
            "cem_iterations": 1,
        },
    )
    store = Store(tmp_path / "s.sqlite")
    store.create_study("gym", config)
    tokens = [store.create_session("gym").token for _ in SINGLE]
    seen = []
    with TestClient(create_app(store)) as client:
        for token in tokens:
            page = client.get(f"/s/{token}").text
            kind = page.split('data-interaction="')[1].split('"')[0]
            seen.append(kind)
            assert 'class="bars"' in page
            if env == "InquireToyBox-v0":  # the animation, by URL
                media = page.split('src="/s/')[1].split('"')[0]
                got = client.get("/s/" + media)
                assert got.status_code == 200 and got.headers["content-type"] == "image/webp"
            else:
                assert "/media/" not in page and 'class="series"' in page
            good, bad = ([[0.5]] * 3, [[3.0]] * 3) if env == "InquireToyBox-v0" else ([[2.0]] * 3, [[0.5]] * 3)
            if kind in ("correction", "demonstration"):
                editor = 'class="curve"' if env == "InquireToyBox-v0" else 'class="sliders vertical"'
                assert editor in page and ("seed" not in page.lower())
                preview = client.post(f"/s/{token}/preview", json={"query": 1, "controls": good})
                assert preview.status_code == 200 and "lasts" in preview.json()["summary"]
                refused = client.post(f"/s/{token}/answer", json={"query": 1, "controls": bad})
                assert refused.status_code == 422 and (
                    "[-1, 1]" in refused.json()["error"] or "integers" in refused.json()["error"]
                )
                body = {"query": 1, "controls": good}
            else:
                body = {"query": 1, "choice": 1} if kind == "preference" else {"query": 1, "good": True}
            assert client.post(f"/s/{token}/answer", json=body).status_code == 200
            assert 'id="finished"' in client.get(f"/s/{token}").text
    assert sorted(seen) == ["binary", "correction", "demonstration", "preference"]


CHROMIUM = os.environ.get("INQUIRE_CHROMIUM", "/usr/bin/chromium")


@pytest.mark.slow  # 40-60 s on 2 shared cores (the whole study's gymnasium case covers the same and more)
@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"browser tests need Chromium at {CHROMIUM}")
def test_pendulum_pages_in_chromium(tmp_path):
    """Every interaction type on Pendulum-v1 (the example's features), answered as a person
    would in Chromium; the pages show the episode's animation and the features as bars."""
    sync_api = pytest.importorskip("playwright.sync_api", reason="browser tests need the playwright package")
    from tests.test_teach_browser import Server, _answer, _wait_query

    shots = Path(os.environ.get("INQUIRE_SCREENSHOTS") or tmp_path / "screenshots")
    shots.mkdir(parents=True, exist_ok=True)
    options = [
        "--domain-option",
        "env=Pendulum-v1",
        "--domain-option",
        "features=examples.pendulum:features",
        "--domain-option",
        "horizon=100",
        "--domain-option",
        "segments=5",
        "--domain-option",
        "pool_size=10",
        "--domain-option",
        "cem_iterations=1",
    ]
    agents = [a for name in SINGLE for a in ("--agent", name)]
    os.environ.setdefault("PYTHONPATH", str(ROOT))  # the server imports examples.pendulum from the repository
    server = Server(
        tmp_path / "t.sqlite",
        "--study",
        "gym-pendulum",
        "--domain",
        "gymnasium",
        *options,
        "-N",
        "12",
        "-M",
        "8",
        "--tests",
        "1",
        "--queries",
        "1",
        *agents,
        "--sessions",
        "4",
    )
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox", "--disable-gpu"])
            page = browser.new_page(viewport={"width": 1200, "height": 900})
            seen = []
            for _run, link in sorted(server.links.items()):
                page.goto(link)
                _, kind, _ = _wait_query(page, 1)
                seen.append(kind)
                assert page.locator("#belief > svg.bars rect.bar").count() == 4  # the learned weights
                page.wait_for_function(
                    "[...document.querySelectorAll('img.frames')].every(i => i.complete && i.naturalWidth > 0)",
                    timeout=60_000,
                )
                _answer(page, "gymnasium", kind, shots)
                assert _wait_query(page) is None
            browser.close()
        assert sorted(seen) == ["binary", "correction", "demonstration", "preference"]
        assert (shots / "gymnasium-preference.png").stat().st_size > 10_000
    finally:
        server.stop()
