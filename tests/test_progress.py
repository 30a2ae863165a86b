"""The progress display's time remaining: the expected cost of the remaining steps."""

from __future__ import annotations

import io as stdio
import math

import pytest

from inquire_opt.running.progress import Progress, StepCosts


def test_step_costs_learn_means_and_fall_back_sensibly():
    costs = StepCosts()
    assert costs.expected(("lander", "binary-only")) is None
    costs.observe(("lds", "binary-only"), 4.0)
    costs.observe(("lds", "binary-only"), 6.0)
    costs.observe(("lds", "preferences-only"), 1.0)
    costs.observe(("lander", "preferences-only"), 10.0)
    assert costs.expected(("lds", "binary-only")) == pytest.approx(5.0)
    assert costs.learned(("lds", "binary-only")) and not costs.learned(("lander", "binary-only"))
    # unseen pair, seen group and kind: the two-factor model (lander costs 10x lds)
    assert costs.expected(("lander", "binary-only")) == pytest.approx(50.0, rel=1e-6)
    # unseen kind: the group's mean; unseen group: the kind's mean; nothing in common: all steps
    assert costs.expected(("lander", "demo-only")) == pytest.approx(10.0)
    assert costs.expected(("pizza", "binary-only")) == pytest.approx(5.0)
    assert costs.expected(("pizza", "demo-only")) == pytest.approx((5.0 + 1.0 + 10.0) / 3)
    costs.observe(("pizza", "demo-only"), float("nan"))  # ignored
    assert not costs.learned(("pizza", "demo-only"))


def test_time_left_is_the_expected_cost_of_what_remains_not_the_count():
    stream = stdio.StringIO()
    bar = Progress(1, "steps", stream=stream, interval=0.0)
    # 98 cheap units and 2 expensive ones, 2 at a time
    bar.plan([("pe", "pref")] * 98 + [("lander", "corr")] * 2, parallel=2)
    assert bar.total == 100
    assert math.isnan(bar.remaining_seconds()[0])
    bar.advance(key=("pe", "pref"), seconds=1.0)
    left, sure = bar.remaining_seconds()
    assert not sure  # the lander's cost is not measured yet
    bar.advance(key=("lander", "corr"), seconds=500.0)
    left, sure = bar.remaining_seconds()
    assert sure and left == pytest.approx((97 * 1.0 + 1 * 500.0) / 2)
    assert bar.done == 2 and "2/100" in stream.getvalue().splitlines()[-1]
    # a step without a key (or outside the plan) counts, and changes no estimate
    bar.advance(status="other")
    assert bar.remaining_seconds()[0] == pytest.approx(left)


def test_without_a_plan_the_count_of_steps_is_used():
    bar = Progress(10, "q", stream=stdio.StringIO(), interval=1e9)
    bar.advance()
    left, sure = bar.remaining_seconds()
    assert left >= 0 and not sure


def test_a_campaign_plans_every_step_and_reports_measured_costs(tmp_path):
    from inquire_opt.running.campaign import run_campaign
    from inquire_opt.running.config import CampaignConfig, Condition

    config = CampaignConfig(
        conditions=(Condition("parameter-estimation"), Condition("lds", True)),
        agents=("inquire", "demo-only", "preferences-only"),
        base={
            "n_trajectories": 12,
            "n_weights": 6,
            "n_queries": 3,
            "runs": 2,
            "n_test_states": 2,
            "performance": "samples",
        },
        domain_options={"lds": {"n_starts": 1}},
    )
    seen: dict = {}

    class Recorder(Progress):
        def plan(self, keys, *, parallel=None):
            seen["plan"] = list(keys)
            seen["parallel"] = parallel
            super().plan(seen["plan"], parallel=parallel)

        def advance(self, n=1, status=None, *, key=None, seconds=None):
            seen.setdefault("steps", []).append((key, seconds))
            super().advance(n, status, key=key, seconds=seconds)

    bar = Recorder(1, stream=stdio.StringIO())
    result = run_campaign(config, tmp_path / "c", backend="serial", progress=bar)
    units = {(r["condition"], r["agent"], r["run"]) for r in result.records}
    plan, steps = seen["plan"], seen["steps"]
    assert seen["parallel"] == 1
    assert sorted(map(repr, plan)) == sorted(repr(k) for k, _ in steps)  # every planned step reported once
    assert all(s is not None and s >= 0 for _, s in steps)
    unit_keys = [k for k in plan if k[0] not in ("prepare task", "sample run")]
    assert len(unit_keys) == result.ran_units
    assert sorted(unit_keys) == sorted((c, a) for c, a, _ in units)
    # the first run of every condition comes first: every (condition, agent) is measured early
    unit_steps = [k for k, _ in steps if k[0] not in ("prepare task", "sample run")]
    assert set(unit_steps[:5]) == {(c, a) for c, a, _ in units}
    assert bar.remaining_seconds() == (0.0, True)
