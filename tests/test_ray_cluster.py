"""A real Ray cluster: a head and a second node started with ``ray start`` on this machine
(separate processes, one CPU each, loopback only), a campaign through ``RAY_ADDRESS``
whose records equal the serial campaign's, and the cluster stopped afterwards.

The cluster's processes are this test's own: each ``ray start --block`` runs in a
session of its own, and teardown ends exactly those process groups (never
``ray stop``, which would end every Ray process of the user on the machine).
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")

from inquire_opt.running.campaign import run_campaign  # noqa: E402
from inquire_opt.running.config import CampaignConfig, Condition  # noqa: E402

pytestmark = pytest.mark.slow

BASE = {"n_trajectories": 12, "n_weights": 6, "n_queries": 3, "runs": 2, "n_test_states": 2, "performance": "samples"}


def tiny() -> CampaignConfig:
    return CampaignConfig(
        conditions=(Condition("parameter-estimation"), Condition("lds", True), Condition("lander", False)),
        agents=("inquire", "demo-only", "binary-only", "corrections-only"),
        base=BASE,
        domain_options={"lds": {"n_starts": 1}, "lander": {"pool_size": 12, "cem_iterations": 1, "cem_population": 4}},
    )


def _free_ports(n: int) -> list[int]:
    socks, ports = [], []
    for _ in range(n):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        socks.append(s)
        ports.append(s.getsockname()[1])
    for s in socks:
        s.close()
    return ports


def _worker_port_base(taken: list[int], rng: random.Random) -> int:
    """The first of 200 worker ports (100 per node) that holds none of ``taken``.  Ray refuses
    to start when a worker port is also one of its other ports, and ``_free_ports`` hands out
    ephemeral ports (32768-60999 on Linux), so the range is taken from below them."""
    while True:
        base = rng.randrange(10000, 32000, 200)
        if not any(base <= p < base + 200 for p in taken):
            return base


def _node_args(ports: list[int], worker_base: int) -> list[str]:
    manager, objects, agent, agent_grpc, runtime_env, metrics = ports
    return [
        "--node-ip-address=127.0.0.1",
        "--num-cpus=1",
        "--num-gpus=0",
        "--block",
        "--disable-usage-stats",
        f"--node-manager-port={manager}",
        f"--object-manager-port={objects}",
        f"--dashboard-agent-listen-port={agent}",
        f"--dashboard-agent-grpc-port={agent_grpc}",
        f"--runtime-env-agent-port={runtime_env}",
        f"--metrics-export-port={metrics}",
        f"--min-worker-port={worker_base}",
        f"--max-worker-port={worker_base + 99}",
        f"--object-store-memory={200 * 1024 * 1024}",
    ]


class Cluster:
    """Two Ray nodes of this test, and how to end them."""

    def __init__(self) -> None:
        ray_cli = shutil.which("ray", path=os.path.dirname(sys.executable)) or shutil.which("ray")
        if ray_cli is None:
            pytest.skip("the ray command is not installed")
        self.temp = tempfile.mkdtemp(prefix="rayiq", dir="/tmp")  # short: Ray's socket paths have a length limit
        gcs, *ports = _free_ports(13)
        base = _worker_port_base([gcs, *ports], random.Random(os.getpid()))
        self.address = f"127.0.0.1:{gcs}"
        self.env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "OPENBLAS_NUM_THREADS": "1"}
        self.env.pop("RAY_ADDRESS", None)
        self.logs = [open(Path(self.temp) / f"node{i}.log", "w") for i in range(2)]
        self.procs: list[subprocess.Popen] = []
        try:
            self._start_nodes(ray_cli, gcs, ports, base)
        except BaseException:
            self.stop()
            raise

    def _start_nodes(self, ray_cli: str, gcs: int, ports: list[int], base: int) -> None:
        head = [
            ray_cli,
            "start",
            "--head",
            f"--port={gcs}",
            "--include-dashboard=false",
            f"--temp-dir={self.temp}",
            *_node_args(ports[:6], base),
        ]
        self._start(head, 0)
        self._wait_for_nodes(1)
        worker = [ray_cli, "start", f"--address={self.address}", *_node_args(ports[6:], base + 100)]
        self._start(worker, 1)
        self._wait_for_nodes(2)

    def _start(self, cmd: list[str], i: int) -> None:
        self.procs.append(
            subprocess.Popen(cmd, env=self.env, stdout=self.logs[i], stderr=subprocess.STDOUT, start_new_session=True)
        )

    def _wait_for_nodes(self, n: int, timeout: float = 90.0) -> None:
        probe = textwrap.dedent(f"""
            import ray
            ray.init(address={self.address!r}, log_to_driver=False)
            print(sum(1 for node in ray.nodes() if node["Alive"]))
        """)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for p in self.procs:
                if p.poll() is not None:
                    raise RuntimeError(f"ray start exited with {p.returncode}: {self.log()}")
            try:
                out = subprocess.run(
                    [sys.executable, "-c", probe], env=self.env, capture_output=True, text=True, timeout=30
                )
            except subprocess.TimeoutExpired:
                continue
            if out.returncode == 0 and out.stdout.strip() and int(out.stdout.split()[-1]) >= n:
                return
            time.sleep(1.0)
        raise RuntimeError(f"the cluster did not reach {n} nodes: {self.log()}")

    def log(self) -> str:
        return " | ".join((Path(self.temp) / f"node{i}.log").read_text()[-1500:] for i in range(len(self.procs)))

    def stop(self) -> None:
        """SIGTERM to each node's own process group (worker node first), SIGKILL what remains."""
        for p in reversed(self.procs):
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
        for p in reversed(self.procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                pass
        time.sleep(1.0)
        for p in self.procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)
        deadline = time.monotonic() + 30.0
        while self.alive_groups() and time.monotonic() < deadline:  # SIGKILLed processes take a moment to go
            time.sleep(0.5)
        for f in self.logs:
            f.close()
        shutil.rmtree(self.temp, ignore_errors=True)

    def alive_groups(self) -> list[int]:
        """The nodes' process groups that still have a live (not zombie) process."""
        groups = {p.pid for p in self.procs}
        alive = set()
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:  # the process is gone
                continue
            if fields[0] != "Z" and int(fields[2]) in groups:  # state, ppid, pgrp
                alive.add(int(fields[2]))
        return sorted(alive)


CAMPAIGN = textwrap.dedent("""
    import json, sys, time
    import ray
    from inquire_opt.running.campaign import run_campaign
    from tests.test_ray_cluster import tiny

    ray.init(address="auto", log_to_driver=False)  # RAY_ADDRESS
    nodes = [n for n in ray.nodes() if n["Alive"]]
    t0 = time.perf_counter()
    result = run_campaign(tiny(), sys.argv[1], backend="ray", workers=1)

    @ray.remote(num_cpus=1, scheduling_strategy="SPREAD")
    def where():  # both nodes run this code base
        import inquire_opt.running.campaign  # noqa: F401
        time.sleep(0.5)
        return ray.get_runtime_context().get_node_id()

    used = sorted(set(ray.get([where.remote() for _ in range(4)])))
    print(json.dumps({"nodes": len(nodes), "cpus": ray.cluster_resources().get("CPU"), "used": len(used),
                      "status": result.status, "seconds": time.perf_counter() - t0}))
""")


def test_a_campaign_on_a_two_node_ray_cluster_equals_the_serial_one(tmp_path):
    serial = run_campaign(tiny(), tmp_path / "serial", backend="serial")
    t0 = time.perf_counter()
    cluster = Cluster()
    started = time.perf_counter() - t0
    try:
        env = {**cluster.env, "RAY_ADDRESS": cluster.address, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
        out = subprocess.run(
            [sys.executable, "-c", CAMPAIGN, str(tmp_path / "ray")],
            env=env,
            capture_output=True,
            text=True,
            timeout=600,
        )
        assert out.returncode == 0, out.stderr[-3000:]
        info = json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        cluster.stop()
    assert cluster.alive_groups() == []  # the cluster is gone
    assert info["nodes"] == 2 and info["cpus"] == 2 and info["used"] == 2, info
    assert info["status"] == "finished"
    from inquire_opt.running.store import CampaignFolder

    folder = CampaignFolder(tmp_path / "ray")
    config = folder.config()
    records, _ = folder.collect(config.experiments(), config.fingerprint())
    assert records == serial.records
    print(f"ray cluster: started in {started:.1f} s, campaign {info['seconds']:.1f} s")


def test_the_worker_ports_never_hold_the_nodes_other_ports():
    """The cluster test once failed because a node's agent port (43939, ephemeral) fell inside
    the worker range 43900-43999 it had drawn; the range now comes from below the ephemeral ports."""
    rng = random.Random(0)
    for _ in range(200):
        taken = _free_ports(13) + [10000 + 200 * rng.randrange(110) + rng.randrange(200)]  # one in the low range too
        base = _worker_port_base(taken, rng)
        assert 10000 <= base and base + 200 <= 32000
        assert not any(base <= p < base + 200 for p in taken)
