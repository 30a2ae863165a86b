"""The shipped examples (examples/): each feature function with its environment passes the
shipped checker, by the CLI's spelling of the options (``features=examples.NAME:features``),
and the lander's features through the adapter equal the hand-built lander domain's."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from inquire_opt.core.domain import make_domain
from inquire_opt.testing import check_domain

#: the lander's rollouts cost ~10 ms: the checker runs it with a smaller budget (the others at the defaults)
BUDGET = {"pool_size": 60, "cem_iterations": 3, "cem_population": 24}


@pytest.mark.parametrize(
    "name",
    [
        "pendulum",
        pytest.param("mountain_car", marks=pytest.mark.slow),
        "cartpole",
        pytest.param("lander", marks=pytest.mark.slow),
    ],
)  # ~20 s: its rollouts cost ~10 ms
def test_every_example_passes_check_domain(name):
    options = importlib.import_module(f"examples.{name}").OPTIONS
    domain = make_domain("gymnasium", **options, **(BUDGET if name == "lander" else {}))
    report = check_domain(domain, n=8, seed=0)
    assert "optimal_trajectory is deterministic under a seed" in report
    assert domain.feature_names == list(importlib.import_module(f"examples.{name}").feature_names)


def test_the_lander_example_gives_the_hand_built_lander_features():
    """The same seeds and controls, the same features: the adapter steps gymnasium's
    LunarLanderContinuous-v3, the hand-built domain its bit-for-bit fast simulator."""
    from examples.lander import OPTIONS

    adapter = make_domain("gymnasium", **OPTIONS, **BUDGET)
    built = make_domain("lander")
    g = np.random.default_rng(3)
    for state in (built.random_state(g), built.random_state(g)):
        u = g.uniform(-1, 1, (6, 10, 2))
        np.testing.assert_allclose(
            adapter.rollout_features(state, u), built.rollout_features(state, u), rtol=0, atol=1e-12
        )
    np.testing.assert_allclose(adapter.random_weights(g), built.random_weights(g))


def test_the_tutorials_20_lines_pass_the_checker():
    """docs/gymnasium.rst's environment (examples/reach.py), by gymnasium's module:EnvId."""
    domain = make_domain("gymnasium", env="examples.reach:Reach-v0", features="examples.reach:features")
    assert (domain.horizon, domain.segments, domain.dim) == (50, 2, 3)
    check_domain(domain, n=8, seed=1)


def test_the_tutorials_code_runs_as_written(tmp_path):
    """docs/gymnasium.rst's Python block and its command line, in fresh processes from the repository."""
    import os
    import re
    import subprocess
    import sys
    import textwrap
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "docs" / "gymnasium.rst").read_text()
    blocks = [
        textwrap.dedent(m.group(1))
        for m in re.finditer(r"^\.\. code-block:: python\n\n((?:(?:   .*)?\n)+)", text, flags=re.M)
    ]
    assert len(blocks) == 1
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(root)}
    code = (
        blocks[0]
        + "\nimport numpy as np\nprint(domain.sample_trajectories(3, 5, np.random.default_rng(0)).phi.shape)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=str(root), env=env, timeout=120
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "(5, 3)" in proc.stdout
    command = re.search(
        r"\$ PYTHONPATH=\. (inquire-opt run --domain gymnasium .*?--runs 2)\n", text.replace("\\\n", " ")
    )
    args = command.group(1).split()[1:] + ["--out", str(tmp_path / "run"), "--quiet"]
    proc = subprocess.run(
        [sys.executable, "-m", "inquire_opt.cli", *args],
        capture_output=True,
        text=True,
        cwd=str(root),
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "AUC on gymnasium" in proc.stdout
