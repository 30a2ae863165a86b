"""A small version of the study app's load benchmark: participants answering at once on one
real server lose no answer (every acknowledged answer is in the database).

``benchmarks/bench_study_load.py`` runs the full size (20 participants x 5 answers, 1-3 s
of thinking); ``results/teach/load.txt`` keeps its numbers.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_study_load.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_study_load", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_five_participants_at_once_lose_no_answer(tmp_path):
    bench = _bench()
    result = bench.run_load(
        participants=5,
        answers=3,
        think=(0.1, 0.4),
        arrival=0.5,
        n_trajectories=12,
        n_weights=8,
        time_limit=120.0,
        folder=tmp_path,
    )
    print(bench.summary_text(result))
    assert result["errors"] == []
    assert result["acknowledged"] == 15 and result["lost"] == 0
    assert result["answer_ms"]["p95"] < 10_000 and result["next_question_ms"]["median"] < 10_000


def test_the_servers_memory_stays_bounded_under_oversize_and_deep_bodies(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_study_memory", BENCH.with_name("bench_study_memory.py"))
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    result = bench.measure_memory(huge_mib=64, parallel=2, deep=10, folder=tmp_path)
    print(bench.summary_text(result))
    statuses = {w["wave"].split(":")[0]: w["statuses"] for w in result["waves"]}
    assert set(statuses["huge"]) <= {"413", "closed"} and statuses["declared"] == ["413"]
    assert statuses["deep"] == ["400"] and statuses["form"] == ["413"]
    assert result["alive_after"]
    assert max(w["peak_growth_mib"] for w in result["waves"]) < 32
