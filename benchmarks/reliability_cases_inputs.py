"""The reliability matrix's cases of bad input: command-line options, the Python API, report and
numerics (none of them issue 29's own cases)."""

from __future__ import annotations

import shutil

import numpy as np
from reliability_harness import (
    ROOT,
    _records_finite,
    _rows,
    _write,
    case,
    clean_refusal,
    cli,
    finished_cli,
    refused_api,
    refused_cli,
)

import inquire_opt as io

# --------------------------------------------------------------------------- cli options (new cases)
C = "cli options"
refused_cli(C, "lds n_segments=0", ["run", "--domain", "lds", "--domain-option", "n_segments=0"], "n_segments")
refused_cli(C, "parameter-estimation dim=1", ["run", "--domain-option", "dim=1"], "dim")
refused_cli(C, "dim=abc", ["run", "--domain-option", "dim=abc"], "dim")
refused_cli(C, "dim=100000", ["run", "--domain-option", "dim=100000"], "dim")
refused_cli(
    C, "radius=true (a bool for a number)", ["run", "--domain", "pizza", "--domain-option", "radius=true"], "radius"
)
refused_cli(C, "on_failure=maybe", ["run", "--domain", "pizza", "--domain-option", "on_failure=maybe"], "on_failure")
refused_cli(
    C,
    "min_toppings > max_toppings",
    ["run", "--domain", "pizza", "--domain-option", "min_toppings=5", "--domain-option", "max_toppings=3"],
    "min_toppings",
)
refused_cli(
    C, "lander n_segments=1000", ["run", "--domain", "lander", "--domain-option", "n_segments=1000"], "n_segments"
)
refused_cli(
    C, "lander simulator=box3d", ["run", "--domain", "lander", "--domain-option", "simulator=box3d"], "simulator"
)
refused_cli(
    C,
    "lds n_segments*hold too long",
    ["run", "--domain", "lds", "--domain-option", "n_segments=500", "--domain-option", "hold=500"],
    "n_segments * hold",
)
refused_cli(C, "belief tune=-1", ["run", "--belief", "metropolis", "--belief-option", "tune=-1"], "tune")
refused_cli(C, "belief draws=[1]", ["run", "--belief", "metropolis", "--belief-option", "draws=[1]"], "draws")
refused_cli(C, "solver tol=0", ["run", "--solver-option", "tol=0"], "tol")
refused_cli(C, "solver nope=1", ["run", "--solver-option", "nope=1"], "nope")
refused_cli(C, "solver step=fast", ["run", "--solver-option", "step=fast"], "step")
refused_cli(C, "teacher alpha=2", ["run", "--teacher-option", "alpha=2"], "alpha")
refused_cli(C, "teacher n_trajectories=abc", ["run", "--teacher-option", "n_trajectories=abc"], "n_trajectories")
refused_cli(C, "teacher option without '='", ["run", "--teacher-option", "alpha"], "KEY=VALUE")
refused_cli(C, "teacher option '=3'", ["run", "--teacher-option", "=3"], "KEY=VALUE")
refused_cli(C, "--queries 0", ["run", "--queries", "0"], "K")
refused_cli(C, "-N 1", ["run", "-N", "1"], "N")
refused_cli(C, "--runs -3", ["run", "--runs", "-3"], "runs")
refused_cli(C, "--seed -1", ["run", "--seed", "-1"], "seed")
refused_cli(C, "--costs binary=1", ["run", "--costs", "binary=1"], "binary")
refused_cli(C, "--costs binary=abc", ["run", "--costs", "binary=abc"], "binary")
refused_cli(C, "--costs nope=3", ["run", "--costs", "nope=3"], "nope")
refused_cli(C, "--costs ','", ["run", "--costs", ","], "costs")
refused_cli(C, "--interactions nope", ["run", "--interactions", "nope"], "nope")
refused_cli(C, "--agent nope", ["run", "--agent", "nope"], "nope")
refused_cli(C, "--stop bogus=1", ["run", "--stop", "bogus=1"], "bogus")
refused_cli(C, "--batch 0", ["run", "--batch", "0"], "batch")
refused_cli(C, "--domain-option @missing", ["run", "--domain-option", "@/nonexistent/options.json"], "cannot read")
refused_cli(C, "--domain-option @directory", ["run", "--domain-option", "@/tmp"], "directory")
refused_cli(C, "--domain-option @list.json", ["run", "--domain-option", "@" + str(ROOT / "list.json")], "JSON object")
refused_cli(C, "--teacher-option @binary", ["run", "--teacher-option", "@" + str(ROOT / "binary.bin")], "UTF-8")
refused_cli(C, "--teacher noisy:model=bogus", ["run", "--teacher", "noisy:model=bogus"], "model")
refused_cli(C, "--teacher noisy:binary.nope=1", ["run", "--teacher", "noisy:binary.nope=1"], "nope")
refused_cli(C, "--teacher noisy:beta=-1", ["run", "--teacher", "noisy:beta=-1"], "beta")
refused_cli(C, "--teacher noisy:skip=2", ["run", "--teacher", "noisy:skip=2"], "skip")
refused_cli(C, "report --agents ','", ["report", str(ROOT / "made"), "--agents", ","], "--agents is empty", tiny=False)
refused_cli(C, "report --out ''", ["report", str(ROOT / "made"), "--out", ""], "--out is empty", tiny=False)
refused_cli(
    C, "reproduce --conditions nope", ["reproduce", "--fast", "--conditions", "nope_static"], "nope", tiny=False
)
refused_cli(C, "reproduce --runs 0", ["reproduce", "--fast", "--runs", "0"], "runs", tiny=False)
refused_cli(C, "reproduce --resume ''", ["reproduce", "--resume", ""], "--resume is empty", tiny=False)
refused_cli(C, "run --resume a missing folder", ["run", "--resume", str(ROOT / "nowhere")], "nowhere", tiny=False)
finished_cli(
    C,
    "a good pizza option set",
    [
        "run",
        "--domain",
        "pizza",
        "--domain-option",
        "radius=12",
        "--domain-option",
        "max_toppings=4",
        "--agent",
        "inquire",
    ],
    _records_finite,
)
finished_cli(
    C,
    "an integer for a float option (radius=12)",
    ["run", "--domain", "pizza", "--domain-option", "spacing=3", "--agent", "preferences-only"],
)

# --------------------------------------------------------------------------- the Python API (new cases)
A = "python api"
E = io.ExperimentConfig
small = {"n_trajectories": 8, "n_weights": 4, "n_queries": 1, "runs": 1, "n_test_states": 1}
refused_api(A, "n_trajectories=2.5", lambda: E(**{**small, "n_trajectories": 2.5}).resolve(), "N")
refused_api(A, "seed='3'", lambda: E(**small, seed="3").resolve(), "seed")
refused_api(A, "beta='20'", lambda: E(**small, beta="20").resolve(), "beta")
refused_api(A, "beta=-1", lambda: E(**small, beta=-1.0).resolve(), "beta")
refused_api(A, "agents='inquire' (a string)", lambda: E(**small, agents="inquire").resolve(), "agents")
refused_api(A, "interactions='preference'", lambda: E(**small, interactions="preference").resolve(), "interactions")
refused_api(A, "estimate=None", lambda: E(**small, estimate=None).resolve(), "estimate")
refused_api(A, "performance='best'", lambda: E(**small, performance="best").resolve(), "performance")
refused_api(A, "asking=['value=1']", lambda: E(**small, asking=["value=1"]).resolve(), "asking")
refused_api(A, "plugins='mod'", lambda: E(**small, plugins="os.path").resolve(), "plugins")
refused_api(A, "make_domain pizza radius=None", lambda: io.make_domain("pizza", radius=None), "radius")
refused_api(A, "make_domain lds n_starts=2.0", lambda: io.make_domain("lds", n_starts=2.0), "n_starts")
refused_api(
    A,
    "make_teacher noisy beta='x'",
    lambda: io.make_teacher("noisy", io.make_domain("parameter-estimation"), np.eye(8)[0], beta="x"),
    "beta",
)
refused_api(
    A,
    "make_teacher oracle alpha=None",
    lambda: io.make_teacher("oracle", io.make_domain("parameter-estimation"), np.eye(8)[0], alpha=None),
    "alpha",
)
refused_api(
    A,
    "make_teacher w_star wrong shape",
    lambda: io.make_teacher("oracle", io.make_domain("parameter-estimation"), np.ones(3)),
    "shape",
)
refused_api(A, "make_solver step='x'", lambda: io.make_solver("gradient-ascent", step="x"), "step")
refused_api(
    A, "information_gain beta=-1", lambda: io.information_gain("preference", np.eye(4), np.eye(4), -1.0), "beta"
)
refused_api(A, "run_experiment(config=None)", lambda: io.run_experiment(None), "ExperimentConfig")
refused_api(A, "run_experiment(on_query='print')", lambda: io.run_experiment(E(**small), on_query="print"), "on_query")
refused_api(
    A,
    "CampaignConfig of strings",
    lambda: io.CampaignConfig(conditions=("pizza",), agents=("inquire",)).experiments(),
    "",
)
refused_api(A, "CampaignConfig.from_json([])", lambda: io.CampaignConfig.from_json([]), "campaign")
refused_api(
    A,
    "run_campaign workers=0",
    lambda: io.run_campaign(
        io.CampaignConfig(conditions=(io.Condition("parameter-estimation"),), agents=("inquire",), base=small),
        ROOT / "rc",
        workers=0,
    ),
    "workers",
)
refused_api(
    A,
    "run_campaign out=''",
    lambda: io.run_campaign(
        io.CampaignConfig(conditions=(io.Condition("parameter-estimation"),), agents=("inquire",), base=small), ""
    ),
    "out",
)


def _agent():
    agent = io.make_agent(
        "inquire", io.make_domain("parameter-estimation"), sizes=io.SampleSizes(n_trajectories=8, n_weights=4)
    )
    agent.reset(np.random.default_rng(0))
    return agent


refused_api(A, "agent.select rng=np.random (the module)", lambda: _agent().select(None, np.random), "Generator")
refused_api(
    A,
    "agent.learn a string answer",
    lambda: (lambda a: a.learn(a.select(None, np.random.default_rng(1)).query, "left", np.random.default_rng(2)))(
        _agent()
    ),
    "",
)
refused_api(
    A,
    "agent.select samples=list",
    lambda: _agent().select(None, np.random.default_rng(0), samples=[1, 2]),
    "TrajectorySet",
)
refused_api(
    A,
    "make_agent costs={'binary': 0.5}",
    lambda: io.make_agent("inquire-weighted", io.make_domain("pizza"), costs={"binary": 0.5}),
    "binary",
)


# --------------------------------------------------------------------------- report (new cases)
Q = "report"
refused_cli(Q, "report of an empty folder", ["report", str(ROOT / "empty")], "", tiny=False)
refused_cli(Q, "report of a file", ["report", str(ROOT / "list.json")], "", tiny=False)
refused_cli(
    Q,
    "report --conditions nope",
    ["report", str(ROOT / "made"), "--conditions", "nope", "--out", str(ROOT / "rep-cond")],
    "nope",
    tiny=False,
)
refused_cli(
    Q,
    "report --formats png,bmpx",
    ["report", str(ROOT / "made"), "--formats", "png,bmpx", "--out", str(ROOT / "rep-fmt")],
    "bmpx",
    tiny=False,
)
refused_cli(
    Q,
    "report --out a foreign non-empty folder",
    ["report", str(ROOT / "made"), "--out", str(ROOT / "foreign")],
    "",
    tiny=False,
)


@case(Q, "report of a folder with a NaN performance (caught by the checksum)")
def _report_nan(tmp):
    r = tmp / "r"
    shutil.copytree(ROOT / "made", r)
    rows = _rows(r / "records.csv")
    rows[1]["performance"] = "nan"
    _write(r / "records.csv", rows)
    return clean_refusal(*cli(["report", str(r), "--formats", "png"]), "checksum")


@case(Q, "report of a good folder into a new folder")
def _report_good(tmp):
    code, err, tb = cli(["report", str(ROOT / "made"), "--formats", "png", "--out", str(tmp / "rep")])
    ok = code == 0 and not tb and (tmp / "rep" / "auc.csv").is_file()
    return ok, "written" if ok else (tb or err).strip()[-160:]


# --------------------------------------------------------------------------- numerics (new cases)
N = "numerics"
refused_cli(N, "--beta 1e7", ["run", "--beta", "1e7"], "beta")
refused_cli(N, "--beta inf", ["run", "--beta", "inf"], "beta")
refused_cli(N, "noisy:binary.beta=1e200", ["run", "--teacher", "noisy:binary.beta=1e200"], "beta")
refused_cli(N, "noisy:epsilon=nan", ["run", "--teacher", "noisy:epsilon=nan"], "epsilon")
refused_cli(
    N,
    "noisy:model=boltzmann,demonstration.lower=0.2",
    ["run", "--teacher", "noisy:model=boltzmann,demonstration.lower=0.2"],
    "lower",
)
refused_cli(N, "--costs preference=inf", ["run", "--costs", "preference=inf"], "preference")
refused_cli(N, "lds x0_high=1e300", ["run", "--domain", "lds", "--domain-option", "x0_high=1e300"], "x0_high")
refused_cli(N, "pizza spacing=1e-30", ["run", "--domain", "pizza", "--domain-option", "spacing=1e-30"], "spacing")
finished_cli(N, "--beta 0 (a uniform learner)", ["run", "--beta", "0", "--agent", "inquire"], _records_finite)
finished_cli(N, "--beta 1e-300", ["run", "--beta", "1e-300", "--agent", "inquire"], _records_finite)
finished_cli(N, "--beta 1e6 (the largest)", ["run", "--beta", "1e6", "--agent", "preferences-only"], _records_finite)
finished_cli(
    N, "noisy:epsilon=1 (always wrong)", ["run", "--teacher", "noisy:epsilon=1", "--agent", "inquire"], _records_finite
)
finished_cli(
    N, "noisy:skip=1 (never answers)", ["run", "--teacher", "noisy:skip=1", "--agent", "inquire"], _records_finite
)
finished_cli(
    N, "noisy:beta=1e100 (the largest)", ["run", "--teacher", "noisy:beta=1e100", "--agent", "inquire"], _records_finite
)
finished_cli(
    N,
    "--costs binary=1.0000001",
    ["run", "--costs", "binary=1.0000001", "--agent", "inquire-weighted"],
    _records_finite,
)
finished_cli(
    N,
    "pizza radius=10000 (the largest)",
    ["run", "--domain", "pizza", "--domain-option", "radius=10000", "--agent", "preferences-only"],
    _records_finite,
)
