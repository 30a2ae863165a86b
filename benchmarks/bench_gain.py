"""Query-generation time per interaction type: float32 screening against float64, and
the blocked kernels against a dense reference.

First (``--precision``, on by default), at N = 1000, M = 100 (d = 8, beta = 20): the
float32-screened kernels (``GainWorkspace(precision="float32-screened")``) against the
plain float64 kernels, in interleaved rounds (the order alternating, since this
machine's speed drifts by tens of percent), for three beliefs (uniform; concentrated,
``w + 0.1 noise``; collapsed, ``w + 0.03 noise``): per type and per INQUIRE query (all
four types' gains on one sample set) the median seconds, the ratio of the medians and
the range of the per-round ratios, the fraction of queries rescored in float64, the
margin, the largest error of the screening values, and whether the argmax and the
maximum equal float64's bit for bit.

``--records``: the records-identity check at the paper's size (N = 1000, M = 100, K = 20,
10 test states): every condition of the published campaign, ``--runs`` runs of
``--agents``, once with each precision; whether every record is equal, the selection
seconds of each, and the rescored fractions by query (minutes: about 25 s per run).

Then, for N in {250, 500, 1000, 2000, 4000} and M = 100 (d = 8, beta = 20) this
prints, measured side by side in this one run:

- the fast path (``inquire_opt.information_gain``: blocked kernels, reused
  buffers, the preference tensor's symmetry) -- time and peak memory;
- the dense reference: the same formulas on full (Q, C, M) arrays, as the
  original implementation builds its N x N x M tensors (the library's
  ``log_probabilities`` + ``gain_from_log_probabilities``), where its estimated
  memory fits under ``--dense-limit`` GB; and the ratio of the two;
- the measured throughput of ``numpy.exp`` on this machine (a reused buffer)
  and the floor it implies: ``TRANSCENDENTALS`` exp-equivalents per tensor
  entry (N^2 M entries for corrections, N(N-1)/2 M for preferences), and the
  fast path's ratio to that floor.

Peak memory is measured with ``tracemalloc`` (NumPy reports its allocations
to it) beyond what the inputs already hold, plus the reused block buffers.

    python benchmarks/bench_gain.py [--rounds 7] [--no-precision] [--sizes 250 500 1000 2000 4000] [--dense-limit 12]
    python benchmarks/bench_gain.py --records [--runs 2] [--agents inquire inquire-weighted]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import tracemalloc

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import inquire_opt as io  # noqa: E402
from inquire_opt.acquisition import gains  # noqa: E402
from inquire_opt.acquisition.information_gain import GainWorkspace, binary_gains, gain_from_log_probabilities  # noqa: E402
from inquire_opt.core.types import unit_rows  # noqa: E402

TRANSCENDENTALS = 2  # the kernels need a log (and an exp or a division) per entry
KINDS = ("demonstration", "preference", "correction", "binary")


def exp_seconds_per_element(size: int = 4_000_000, repeats: int = 5) -> float:
    rng = np.random.default_rng(0)
    x = rng.standard_normal(size)
    out = np.empty_like(x)
    np.exp(x, out=out)  # touch the buffer once
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        np.exp(x, out=out)
        best = min(best, time.perf_counter() - t0)
    return best / size


def entries(kind: str, n: int, m: int) -> int:
    return {"demonstration": n * m, "binary": n * m, "preference": n * (n - 1) // 2 * m, "correction": n * n * m}[kind]


def dense_bytes(kind: str, n: int, m: int) -> int:
    """Rough peak of the dense reference: ~4 full float64 tensors of its choice space."""
    return (
        4
        * 8
        * {"demonstration": n * m, "binary": 2 * n * m, "preference": n * (n - 1) * m, "correction": n * n * m}[kind]
    )


def measure(fn):
    tracemalloc.start()
    t0 = time.perf_counter()
    out = fn()
    elapsed = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return out, elapsed, peak


# --------------------------------------------------------------------------- float32 screening


def _beliefs(m: int, rng) -> dict[str, np.ndarray]:
    w = unit_rows(rng.standard_normal((1, 8)))
    return {
        "uniform": unit_rows(rng.standard_normal((m, 8))),
        "concentrated": unit_rows(w + 0.1 * rng.standard_normal((m, 8))),
        "collapsed": unit_rows(w + 0.03 * rng.standard_normal((m, 8))),
    }


def _kernel(kind: str):
    """What an agent's selection runs for ``kind`` with a workspace: the dispatch
    (``acquisition.gains``), but for binary its kernel with the workspace (the
    dispatch passes none to it yet; with float64 both are the same computation)."""
    if kind == "binary":
        return lambda r, ws: binary_gains(r, ws)
    interaction = io.get_interaction(kind)
    return lambda r, ws: gains(interaction, r, ws)


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def precision_table(n: int, m: int, rounds: int) -> None:
    """float32-screened against float64, per type and per INQUIRE query, interleaved rounds."""
    rng = np.random.default_rng(0)
    phi = unit_rows(rng.standard_normal((n, 8)))
    print(
        f"float32-screened against float64 kernels, N = {n}, M = {m}, d = 8, beta = 20; {rounds} interleaved "
        f"rounds (order alternating); ratio = float64 s / screened s (median of each; per-round range)"
    )
    print(
        f"{'belief':<13}{'type':<15}{'f64 s':>8}{'scr s':>8}{'ratio':>7}{'per-round':>13}{'rescored':>10}"
        f"{'of':>8}{'margin':>9}{'max err':>9}{'same':>6}"
    )
    for belief, omega in _beliefs(m, rng).items():
        r = io.reward_matrix(phi, omega, 20.0)
        plain, screened = GainWorkspace(precision="float64"), GainWorkspace(precision="float32-screened")
        times = {kind: {"f64": [], "scr": []} for kind in KINDS}
        facts = {}
        for kind in KINDS:  # warm both workspaces' buffers, as every query after the first finds them
            _kernel(kind)(r, plain), _kernel(kind)(r, screened)
        for k in range(rounds):
            for kind in KINDS:
                kernel = _kernel(kind)
                order = [("f64", plain), ("scr", screened)][:: 1 if k % 2 == 0 else -1]
                out = {}
                for label, ws in order:
                    ws.last_screening = None
                    out[label], seconds = _timed(lambda: kernel(r, ws))
                    times[kind][label].append(seconds)
                info = screened.last_screening
                exact, v = out["f64"], out["scr"]
                best = int(np.argmax(exact))
                same = int(np.argmax(v)) == best and v[best] == exact[best]
                facts.setdefault(kind, []).append((info, float(np.max(np.abs(v - exact))), same))
        total = {lab: [sum(times[kind][lab][k] for kind in KINDS) for k in range(rounds)] for lab in ("f64", "scr")}
        for kind in (*KINDS, "INQUIRE query"):
            t = total if kind == "INQUIRE query" else times[kind]
            per_round = [a / b for a, b in zip(t["f64"], t["scr"])]
            f64, scr = statistics.median(t["f64"]), statistics.median(t["scr"])
            cells = f"{belief:<13}{kind:<15}{f64:8.3f}{scr:8.3f}{f64 / scr:7.2f}{min(per_round):6.2f}-{max(per_round):<6.2f}"
            if kind == "INQUIRE query":
                same = all(s for fs in facts.values() for _, _, s in fs)
                print(f"{cells}{'':>10}{'':>8}{'':>9}{'':>9}{str(same):>6}")
                continue
            info, err, _ = facts[kind][-1]
            same = all(s for _, _, s in facts[kind])
            if info is None:  # this type's kernel has no float32 screen: float64 both ways
                print(f"{cells}{'(f64)':>10}{'':>8}{'':>9}{err:9.1e}{str(same):>6}")
            else:
                print(f"{cells}{info.rescored:>10}{info.queries:>8}{info.margin:9.1e}{err:9.1e}{str(same):>6}")


def records_check(runs: int, agents: tuple[str, ...]) -> None:
    """Every published condition at the paper's size, with both precisions: equal records?"""
    from inquire_opt.paper import PAPER_CONDITIONS

    class Counting(GainWorkspace):
        log: list = []

        def __setattr__(self, name, value):
            if name == "last_screening" and value is not None:
                self.log.append(value)
            super().__setattr__(name, value)

    print(
        f"records identity, N = 1000, M = 100, K = 20, 10 test states, {runs} runs of {', '.join(agents)} per "
        f"condition: float64 against float32-screened selection"
    )
    print(
        f"{'condition':<28}{'records':>8}{'equal':>7}{'f64 sel s':>11}{'scr sel s':>11}{'ratio':>7}"
        f"{'rescored pref':>15}{'rescored corr':>15}{'max corr':>10}"
    )
    all_equal = True
    for domain, static in PAPER_CONDITIONS:
        out = {}
        for precision in ("float64", "float32-screened"):
            Counting.log = []
            ws = Counting(precision=precision)
            config = io.ExperimentConfig(
                domain=domain,
                static_state=static,
                agents=agents,
                runs=runs,
                agent_options={a: {"workspace": ws} for a in agents},
            )
            records, timings = io.run_experiment(config)
            out[precision] = (records, sum(t["select_seconds"] for t in timings), list(Counting.log))
        (exact, t64, _), (screened, tscr, log) = out["float64"], out["float32-screened"]
        equal = exact == screened
        all_equal &= equal
        frac = {k: [s.fraction for s in log if s.kernel == k] for k in ("preference", "correction")}
        name = f"{domain} {'static' if static else 'changing'}"
        print(
            f"{name:<28}{len(exact):>8}{str(equal):>7}{t64:11.1f}{tscr:11.1f}{t64 / tscr:7.2f}"
            f"{np.mean(frac['preference']):15.2e}{np.mean(frac['correction']):15.2e}{max(frac['correction']):10.3f}",
            flush=True,
        )
    print(f"every record equal: {all_equal}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 4000])
    parser.add_argument("--weights", "-M", type=int, default=100)
    parser.add_argument("--dense-limit", type=float, default=12.0, help="GB; larger dense runs are skipped")
    parser.add_argument("--rounds", type=int, default=7, help="interleaved rounds of the precision comparison")
    parser.add_argument("--no-precision", action="store_true", help="skip the float32-screened comparison")
    parser.add_argument("--records", action="store_true", help="only the records-identity check (minutes)")
    parser.add_argument("--runs", type=int, default=2, help="runs per condition of the records check")
    parser.add_argument("--agents", nargs="+", default=["inquire", "inquire-weighted"])
    args = parser.parse_args(argv)
    m = args.weights
    if args.records:
        records_check(args.runs, tuple(args.agents))
        return
    if not args.no_precision:
        precision_table(1000, m, args.rounds)
        print()
    t_exp = exp_seconds_per_element()
    print(
        f"numpy.exp throughput: {1e-9 / t_exp:.2f} G elements/s ({t_exp * 1e9:.2f} ns/element); "
        f"floor = {TRANSCENDENTALS} exp-equivalents per tensor entry"
    )
    print(
        f"{'type':<14}{'N':>6}{'entries':>12}{'fast s':>9}{'fast MB':>9}{'dense s':>9}{'dense MB':>10}"
        f"{'dense/fast':>11}{'floor s':>9}{'fast/floor':>11}{'max rel err':>13}"
    )
    rng = np.random.default_rng(0)
    workspace = GainWorkspace()
    for n in args.sizes:
        phi = unit_rows(rng.standard_normal((n, 8)))
        omega = unit_rows(rng.standard_normal((m, 8)))
        r = io.reward_matrix(phi, omega, 20.0)
        for kind in KINDS:
            interaction = io.get_interaction(kind)
            gains(interaction, r, workspace)  # warm the reused buffers, as every query after the first finds them
            fast, t_fast, peak_fast = measure(lambda: gains(interaction, r, workspace))
            peak_fast += workspace.nbytes  # the reused buffers are part of query generation's memory
            floor = entries(kind, n, m) * TRANSCENDENTALS * t_exp
            if dense_bytes(kind, n, m) <= args.dense_limit * 1e9:
                dense, t_dense, peak_dense = measure(
                    lambda: gain_from_log_probabilities(interaction.log_probabilities(r))
                )
                err = float(np.max(np.abs(fast - dense) / np.maximum(np.abs(dense), 1e-300)))
                dense_cells = f"{t_dense:9.3f}{peak_dense / 2**20:10.0f}{t_dense / t_fast:11.1f}"
                del dense
            else:
                err = float("nan")
                dense_cells = f"{'skip':>9}{f'~{dense_bytes(kind, n, m) / 1e9:.0f}GB':>10}{'':>11}"
            print(
                f"{kind:<14}{n:>6}{entries(kind, n, m):>12.2e}{t_fast:9.3f}{peak_fast / 2**20:9.0f}"
                f"{dense_cells}{floor:9.3f}{t_fast / floor:11.2f}{err:13.1e}",
                flush=True,
            )


if __name__ == "__main__":
    main()
