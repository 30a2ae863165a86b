"""The study app's background work in worker processes (inquire_opt.teach.background and
inquire_opt.teach.samples): the same sample sets and animations as in the server's process, so
a session's answers and records are the same byte for byte; urgent jobs first, dropped ones
never run; a worker that dies is a clear error, never a wait, and the lane recovers."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import time

import numpy as np
import pytest

pytest.importorskip("starlette", reason="the teach extra is not installed")

from inquire_opt.running.seeds import rng_for  # noqa: E402
from inquire_opt.teach.background import Background, BackgroundError, PooledAnimations, WorkerPool, domain_blob  # noqa: E402
from inquire_opt.teach.samples import LazySamples, draw_sample_set  # noqa: E402
from inquire_opt.teach.study import study_config  # noqa: E402
from inquire_opt.teach.views import make_view  # noqa: E402
from tests.test_teach_speculation import SMALL, run_session  # noqa: E402


@pytest.fixture(scope="module")
def background():
    work = Background(workers=2)
    yield work
    work.close()


def _env(key: str):
    return os.environ.get(key)


@pytest.mark.parametrize(
    "domain,agent",
    [
        ("lander", "preferences-only"),
        ("lds", "inquire"),
        ("pizza", "binary-only"),
        ("parameter-estimation", "binary-only"),
    ],
)
def test_records_are_the_same_with_the_sample_sets_drawn_in_worker_processes(tmp_path, background, domain, agent):
    threads = run_session(tmp_path, domain, agent, speculate=False)
    processes = run_session(tmp_path, domain, agent, speculate=False, workers=background.samples)
    assert processes[0] == threads[0]  # the answers saved, byte for byte
    assert processes[1] == threads[1]  # the learner's records, byte for byte
    assert len(json.loads(processes[1])) == SMALL["n_queries"] + 1


def test_speculation_hits_with_the_sample_sets_from_the_workers(tmp_path, background):
    """A worker's set is one object for the branch that peeks at it and the run that takes it, so
    the branch's selection is adopted; the records are those of the plain path."""
    plain = run_session(tmp_path, "lander", "preferences-only", speculate=False)
    on = run_session(tmp_path, "lander", "preferences-only", speculate=True, think=0.3, workers=background.samples)
    assert (on[0], on[1]) == (plain[0], plain[1])
    assert on[2]["speculation_hits"] == SMALL["n_queries"]
    assert on[2]["speculation_select_hits"] == SMALL["n_queries"] - 1


def test_a_workers_sample_set_is_the_in_process_draw_and_holds_the_runs_state(background):
    config = study_config("lander", agents=("preferences-only",), **SMALL)
    domain, spare = config.make_domain(), config.make_domain()
    samples = LazySamples(config, domain, spare, 0, 0, workers=background.samples)
    samples.prefetch_next(2)
    first, peeked = samples[0], samples.peek(1)
    assert peeked is samples[1]  # what a branch saw is what the run takes
    for k, got in ((0, first), (1, peeked)):
        expected = draw_sample_set(config.make_domain(), samples.states[k], config.n_trajectories, config.seed, 0, 0, k)
        assert got.state is samples.states[k]
        assert got.phi.tobytes() == expected.phi.tobytes() and got.controls.tobytes() == expected.controls.tobytes()
        assert not got.phi.flags.writeable and not got.controls.flags.writeable


def test_workers_run_with_one_blas_thread_and_at_the_priority_asked_for(background, monkeypatch):
    here = os.nice(0)
    assert background.samples.wait(background.samples.submit(os.nice, 0), "nice") == here
    assert background.pictures.wait(background.pictures.submit(os.nice, 0), "nice") == here
    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    pool = WorkerPool("test", 1, nice=5)
    try:
        assert pool.wait(pool.submit(os.nice, 0), "nice") == min(19, here + 5)
        assert pool.wait(pool.submit(_env, "OPENBLAS_NUM_THREADS"), "env") == "1"
        assert pool.wait(pool.submit(_env, "OMP_NUM_THREADS"), "env") == "1"
    finally:
        pool.shutdown()
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["OMP_NUM_THREADS"] == "3"  # the server's own


def test_the_workers_animation_is_the_views_own():
    config = study_config("lander", agents=("preferences-only",), **SMALL)
    domain = config.make_domain()
    blob = domain_blob(domain)
    local, pooled_view = make_view(domain), make_view(config.make_domain())
    pool = WorkerPool("picture", 2)
    try:
        pooled = PooledAnimations(pooled_view, pool, blob).install()
        traj = domain.sample_trajectories(domain.random_state(rng_for(0, 99)), 2, rng_for(0, 98))
        futures = [pooled_view.animation_ahead(traj[i].state, traj[i].controls) for i in range(2)]  # in parallel
        assert all(f is pooled.ahead(traj[i].state, traj[i].controls) for i, f in enumerate(futures))  # once each
        for i in range(2):
            data, outcome = pooled_view.animation(traj[i].state, traj[i].controls)
            assert (data, outcome) == local.animation(traj[i].state, traj[i].controls)
            assert data[:4] == b"RIFF" and data[8:12] == b"WEBP"
    finally:
        pool.shutdown()


def test_urgent_jobs_go_first_and_a_dropped_job_never_runs():
    pool = WorkerPool("test", 1)
    try:
        pool.wait(pool.submit(os.getpid), "start")
        blocker = pool.submit(time.sleep, 0.5)
        later = pool.submit(time.monotonic)
        dropped = pool.submit(time.monotonic, cancelled=lambda: True)
        kept = pool.submit(time.monotonic, cancelled=lambda: True)
        pool.hurry(kept)  # awaited now: kept, and urgent
        first = pool.submit(time.monotonic, urgent=True)
        blocker.result(30)
        t_later, t_first, t_kept = (f.result(30) for f in (later, first, kept))  # (pool.wait would hurry them)
        assert t_kept < t_first < t_later  # hurried (moved to the front), then urgent, then the ordinary
        assert dropped.cancelled()
    finally:
        pool.shutdown()
    with pytest.raises(BackgroundError, match="shut down"):
        pool.submit(os.getpid)


def _started(pool: WorkerPool, n: int) -> list[int]:
    """The pids of the pool's ``n`` workers, once they are all up."""
    pool.wait(pool.submit(os.getpid), "start")
    end = time.monotonic() + 60
    while len(pool.pids) < n and time.monotonic() < end:
        time.sleep(0.02)
    return list(pool.pids)


def test_a_worker_that_dies_fails_its_jobs_with_a_clear_error_and_the_lane_starts_afresh():
    pool = WorkerPool("test", 2)
    try:
        pids = _started(pool, 2)
        running = [pool.submit(time.sleep, 60) for _ in range(2)]  # one per worker
        queued = [pool.submit(os.getpid) for _ in range(2)]  # waiting in the lane's queue
        time.sleep(0.3)
        for pid in pids:
            os.kill(pid, signal.SIGKILL)
        t0 = time.monotonic()
        for f in running:
            with pytest.raises(BackgroundError, match="worker process stopped") as died:
                pool.wait(f, "a test job", timeout=30)
            assert "answers are saved" in str(died.value)
        assert time.monotonic() - t0 < 10
        assert not {pool.wait(f, "after", timeout=60) for f in queued} & set(pids)  # run by new workers
        assert pool.started == 2
    finally:
        pool.shutdown()


def test_a_session_whose_sample_worker_dies_fails_with_the_workers_error(tmp_path):
    """The session shows the failure (no wait without end); its answers stay saved."""
    from inquire_opt.teach.answers import learner_answer
    from inquire_opt.teach.session import SessionRunner, StudyShared
    from inquire_opt.teach.study import Store

    config = study_config("lander", agents=("preferences-only",), **{**SMALL, "n_trajectories": 800})
    store = Store(tmp_path / "s.sqlite")
    store.create_study("s", config)
    session = store.create_session("s")
    pool = WorkerPool("sample-set", 1)
    pids = _started(pool, 1)
    runner = SessionRunner(
        StudyShared("s", config),
        session,
        store,
        lambda a, q, d: learner_answer(a, q, make_view(d)),
        workers=pool,
        ahead=1,  # nothing queued behind the first set
    ).start()
    try:
        end = time.monotonic() + 30
        while runner.phase != "trying out 800 ways to do the task" and time.monotonic() < end:
            time.sleep(0.01)
        os.kill(pids[0], signal.SIGKILL)  # while it draws the first set (800 rollouts: seconds)
        assert runner.wait_ready(30)
        assert runner.phase == "failed" and runner.pending is None
        assert "BackgroundError" in runner.error and "worker process stopped" in runner.error
    finally:
        runner.stop()
        pool.shutdown()
        store.close()


def test_the_app_keeps_the_in_process_path_as_an_option_and_stops_its_workers_with_it(tmp_path):
    from inquire_opt.teach.app import TeachApp, create_app
    from inquire_opt.teach.study import Store

    store = Store(tmp_path / "s.sqlite")
    with pytest.raises(ValueError, match="processes, threads"):
        TeachApp(store, background="elsewhere")
    assert TeachApp(store, background="threads").background is None
    app = create_app(store)
    teach = app.state.teach

    async def serve() -> list[int]:  # the app's start and end, as uvicorn runs them
        async with app.router.lifespan_context(app):
            return teach.background.samples.pids + teach.background.pictures.pids  # started with the app

    pids = asyncio.run(serve())
    assert len(pids) == 2 * teach.background.samples.workers
    assert teach.background.samples._closed and teach.background.pictures._closed
    end = time.monotonic() + 10
    while any(map(_running, pids)) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(map(_running, pids)), f"workers {pids} still run after the app stopped"
    store.close()


def test_the_crop_boxs_stream_keeps_its_value():
    from inquire_opt.teach.frames_view import CROP_STREAM

    assert tuple(int(k) for k in CROP_STREAM) == (7, 0xC0)
    assert np.array_equal(
        rng_for(0, *CROP_STREAM).random(4),
        np.random.default_rng(np.random.SeedSequence(0, spawn_key=(7, 0xC0))).random(4),
    )


@pytest.mark.parametrize("when", ["starting", "running"])
def test_workers_end_when_the_server_is_killed(when):
    """A server killed mid-session (SIGKILL: no clean-up) leaves no worker behind."""
    import subprocess
    import sys

    code = (  # the server is killed while its workers are starting, or once they run a job
        "import os, sys, time\n"
        "from inquire_opt.teach.background import WorkerPool\n"
        "pool = WorkerPool('test', 2).start()\n"
        "if sys.argv[1] == 'running':\n"
        "    pool.wait(pool.submit(os.getpid), 'start')\n"
        "    pool.submit(time.sleep, 60)\n"
        "print(*pool.pids, flush=True)\n"
        "time.sleep(60)\n"
    )
    server = subprocess.Popen([sys.executable, "-c", code, when], stdout=subprocess.PIPE, text=True, env=os.environ)
    try:
        pids = [int(x) for x in server.stdout.readline().split()]
        assert len(pids) == 2
    finally:
        server.kill()
        server.wait()
        server.stdout.close()
    end = time.monotonic() + 15
    while any(map(_running, pids)) and time.monotonic() < end:
        time.sleep(0.1)
    assert not any(map(_running, pids)), f"workers {pids} outlived their server"


def _running(pid: int) -> bool:
    """Whether process ``pid`` runs (not gone, not a zombie waiting to be reaped)."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (FileNotFoundError, ProcessLookupError):  # gone before the open, or between the open and the read
        return False
