"""Run every benchmark in this folder, one after another, in one process.

    python benchmarks/run_all.py [--quick]

``--quick`` passes each script its small setting (sizes up to N = 1000 for the
gain benchmark, short solver runs).
"""

from __future__ import annotations

import importlib.util
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

HERE = Path(__file__).resolve().parent
QUICK = {
    "bench_gain": ["--sizes", "250", "500", "1000"],
    "bench_solvers": ["--quick"],
    "bench_domains": ["--quick"],
    "bench_campaign": ["--conditions", "parameter_estimation,lds_static", "--runs", "1"],
    "bench_lander": ["--quick"],
}


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> None:
    quick = "--quick" in (sys.argv[1:] if argv is None else argv)
    for name in ("bench_gain", "bench_solvers", "bench_domains", "bench_campaign", "bench_lander"):
        if not (HERE / f"{name}.py").exists():
            continue
        print(f"\n=== {name} ===", flush=True)
        load(name).main(QUICK[name] if quick else [])


if __name__ == "__main__":
    main()
