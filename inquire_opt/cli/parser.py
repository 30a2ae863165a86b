"""The argument parser of the ``inquire-opt`` command (every option, its default and its help)."""

from __future__ import annotations

import argparse

from inquire_opt.core.costs import PAPER_COSTS
from inquire_opt.core.domain import DOMAINS
from inquire_opt.core.interactions import INTERACTIONS
from inquire_opt.learning.agents import agent_names
from inquire_opt.learning.beliefs import BELIEFS
from inquire_opt.learning.weight_solvers import SOLVERS

__all__ = ["build_parser"]


def _paper_costs_text() -> str:
    return ", ".join(f"{k} {v:g}" for k, v in PAPER_COSTS.items())


class _Help(argparse.HelpFormatter):
    """Adds "(default: X)" to an option's help once: not when the help already names its
    default, nor for a default that says nothing (None, False, an empty list)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if "default" in text.lower() or default in (None, False, [], argparse.SUPPRESS) or not action.option_strings:
            return text
        return f"{text} (default: {default})"


def build_parser() -> argparse.ArgumentParser:
    """The ``inquire-opt`` parser: one sub-parser per command."""
    parser = argparse.ArgumentParser(
        prog="inquire-opt",
        description="INQUIRE: active reward learning that chooses the kind of question and the question "
        "by expected information gain (Fitzgerald et al., CoRL 2022).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_run_parser(sub)
    _add_reproduce_parser(sub)
    _add_report_parser(sub)
    from inquire_opt.cli.robustness_command import add_parser as add_robustness_parser
    from inquire_opt.teach.cli import add_parser as add_teach_parser  # needs no web package until it serves

    add_robustness_parser(sub)

    add_teach_parser(sub)
    return parser


def _add_run_parser(sub) -> None:
    """``inquire-opt run``: one domain condition, its agents, the method's parts and the run folder."""
    run = sub.add_parser(
        "run",
        help="run learning experiments (Algorithm 3) and print the AUC table",
        description="Run Algorithm 3: for every task, agent and run, ask K queries of an oracle teacher, "
        "refit the weights after each, and record distance, performance and cost. Defaults are the "
        "paper's configuration (N=1000, M=100, K=20, 10 runs, 1 task, 10 test states, beta=20).",
        formatter_class=_Help,
    )
    run.add_argument("--domain", default="parameter-estimation", help=f"domain: {', '.join(DOMAINS.names())}")
    run.add_argument(
        "--agent",
        action="append",
        dest="agents",
        metavar="AGENT",
        help=f"agent to run; repeat for several. Known: {', '.join(agent_names())}. "
        "Default: inquire and every single-type agent the domain supports",
    )
    _size_arguments(run)
    _method_arguments(run)
    _asking_arguments(run)
    for what in ("domain", "teacher", "solver", "belief"):
        run.add_argument(
            f"--{what}-option",
            action="append",
            default=[],
            metavar="KEY=VALUE",
            dest=f"{what}_options",
            help=f"an option of the {what} (VALUE read as JSON, else as text); repeat for several. "
            f"@FILE.json reads every option of the {what} from a JSON object",
        )
    _plugin_argument(run)
    run.add_argument("--seed", type=int, default=0, help="root seed; every draw derives from it")
    run.add_argument(
        "--static-state", action="store_true", help="ask every query from one state (domains with a state)"
    )
    run.add_argument(
        "--out", default=None, help="run folder to create (default: runs/DOMAIN-TIMESTAMP); must not hold files"
    )
    run.add_argument(
        "--resume",
        metavar="FOLDER",
        default=None,
        help="continue the run in FOLDER (after Ctrl-C or a crash) with its own settings: only the "
        "learning runs it has not finished are run, and its records end as an uninterrupted run's",
    )
    run.add_argument("--quiet", action="store_true", help="no progress bar")


def _size_arguments(run: argparse.ArgumentParser) -> None:
    """N, M, K, runs, tasks, test states and beta (the paper's defaults)."""
    run.add_argument("-N", "--trajectories", type=int, default=1000, help="N, trajectories sampled per query (>= 2)")
    run.add_argument("-M", "--weights", type=int, default=100, help="M, weight samples in the belief (>= 1)")
    run.add_argument("--queries", type=int, default=20, help="K, queries per run")
    run.add_argument("--runs", type=int, default=10, help="runs per task and agent")
    run.add_argument("--tasks", type=int, default=1, help="tasks (ground-truth weights)")
    run.add_argument("--tests", type=int, default=10, help="test states per task for the performance metric")
    run.add_argument("--beta", type=float, default=20.0, help="rationality beta of the learner's response model")


def _method_arguments(run: argparse.ArgumentParser) -> None:
    """Costs, solver, belief sampler, acquisition, performance metric, estimate, teacher and types."""
    run.add_argument(
        "--costs",
        default="paper",
        help=f"interaction costs, each > 1: 'paper' ({_paper_costs_text()}), 'type=value,...' or @FILE.json "
        "(a {type: cost} object, or inquire-opt teach export's costs.json) "
        f"(types: {', '.join(INTERACTIONS.names())}; unnamed types keep the paper's cost). Used by the "
        "cost metric and by the inquire-weighted agent",
    )
    run.add_argument(
        "--solver",
        default="gradient-ascent",
        help=f"weight solver for the estimate w_hat: {', '.join(SOLVERS.names())}",
    )
    run.add_argument(
        "--belief",
        default="restarts",
        help=f"belief sampler for the weight samples: {', '.join(BELIEFS.names())} (restarts: the paper's "
        "early-stopped gradient ascent from M random starts; metropolis: random-walk Metropolis on the sphere)",
    )
    run.add_argument(
        "--acquisition",
        default="information-gain",
        help="how queries are scored: information-gain (Eq. 9), volume-removal (expected volume removed, as in "
        "DemPref) or random; DemPref always uses volume-removal",
    )
    run.add_argument(
        "--performance",
        default="samples",
        choices=("samples", "optimise"),
        help="performance metric, the same default as reproduce: samples (the paper's and its reference "
        "implementation's: the best of a fixed set of N samples per test state under w_hat, scaled between that "
        "set's worst and best under w*; no optimiser per query) or optimise (the domain's optimiser under w_hat, "
        "scaled by the optimised best and worst under w*)",
    )
    run.add_argument(
        "--estimate",
        default="mean",
        choices=("mean", "fit"),
        help="the reported estimate: mean (the paper's mean of the belief samples) or fit (the converged "
        "maximum-likelihood fit); the records hold the distance and performance of both",
    )
    run.add_argument(
        "--teacher",
        default="oracle",
        help="who answers: oracle (Appendix B.2); noisy, the oracle with a noise model per interaction type, "
        "options inline (noisy:beta=5, noisy:model=error,epsilon=0.1, noisy:binary.beta=1) or by --teacher-option; "
        "or a plugin teacher as package.module:Class",
    )
    run.add_argument(
        "--interactions",
        default=None,
        help="comma-separated interaction types of the INQUIRE agents (default: every type the domain offers); "
        "a plugin type as package.module:Class",
    )


def _add_reproduce_parser(sub) -> None:
    """``inquire-opt reproduce``: the paper's evaluation (or the state-choice study) as a campaign."""
    rep = sub.add_parser(
        "reproduce",
        help="run the paper's whole evaluation (Figs. 1-4) as a parallel, resumable campaign",
        description="Run the paper's evaluation: parameter estimation, the linear system, Lunar Lander and pizza "
        "(static and changing state), INQUIRE unweighted and cost-weighted, DemPref and the single-type agents, "
        "at the paper's configuration (N=1000, M=100, K=20, 10 runs, 10 test states). Writes the AUC tables beside "
        "the paper's (where the scale is the paper's) and the figures. --fast runs a smaller campaign of the same shape.",
        formatter_class=_Help,
    )
    rep.add_argument(
        "--fast",
        action="store_true",
        help="a smaller preset of the same shape (N=40, M=20, K=6, 2 runs; about 40 s on 2 cores)",
    )
    rep.add_argument("--out", default=None, help="campaign folder (default: runs/reproduce[-fast]-TIMESTAMP)")
    rep.add_argument(
        "--resume",
        metavar="FOLDER",
        default=None,
        help="resume the campaign in FOLDER: run only its missing units (its own settings are used)",
    )
    rep.add_argument(
        "--rerun-damaged", action="store_true", help="with --resume: move damaged units aside (.damaged), rerun them"
    )
    rep.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    rep.add_argument(
        "--backend",
        default="local",
        choices=("local", "ray", "serial"),
        help="local: joblib worker processes; ray: joblib's Ray backend (RAY_ADDRESS for a cluster); "
        "serial: this process",
    )
    rep.add_argument(
        "--conditions", default=None, help="comma-separated subset of the conditions (e.g. lds_static,lander_changing)"
    )
    rep.add_argument("--agents", default=None, help="comma-separated subset of the agents")
    rep.add_argument("--runs", type=int, default=None, help="runs per condition and agent (default: the preset's)")
    rep.add_argument("--seed", type=int, default=None, help="root seed (default: 0)")
    rep.add_argument("--quiet", action="store_true", help="no progress display")
    rep.add_argument(
        "--study",
        default="paper",
        choices=("paper", "states"),
        help="paper: the paper's evaluation; states: INQUIRE choosing its query state among S = 1, 4, "
        "16 candidates (unweighted and cost-weighted) beside the single-type agents, on the linear "
        "system, the lander and pizza (changing state)",
    )
    rep.add_argument(
        "--optimal-demonstrations",
        action="store_true",
        help="the oracle demonstrates the domain optimiser's trajectory (not the paper's best of its own "
        "sample set), and every agent compares a demonstration also with its own neighbourhood",
    )
    _plugin_argument(rep)


def _add_report_parser(sub) -> None:
    """``inquire-opt report FOLDER``: tables and figures redrawn from saved records."""
    show = sub.add_parser(
        "report",
        help="redraw the AUC tables and figures of a run or campaign folder from its saved records",
        description="Read the records of FOLDER (a reproduce campaign, finished or not, or a run folder) and "
        "write auc.csv, auc.md and figures/ into it (never its records), or into --out with a copy of the records.",
        formatter_class=_Help,
    )
    show.add_argument("folder", metavar="FOLDER")
    show.add_argument(
        "--out", default=None, help="write the report here instead of into FOLDER (empty, new, or made by report)"
    )
    show.add_argument(
        "--conditions",
        default=None,
        help="comma-separated conditions to draw, in this order (default: all, in the paper's order)",
    )
    show.add_argument(
        "--agents",
        default=None,
        help="comma-separated agents of the curve figures, in this order (default: all, in the paper's order)",
    )
    show.add_argument("--formats", default="png,pdf,svg", help="comma-separated figure formats")
    _plugin_argument(show)


def _asking_arguments(run: argparse.ArgumentParser) -> None:
    """Stopping rules, batches and the answer model (inquire_opt.learning.asking, .answers)."""
    run.add_argument(
        "--stop",
        action="append",
        default=[],
        metavar="RULE",
        help="end a run before K queries; repeat for several (the first that fires ends it): "
        "value=X (best p_i * gain_i / cost_i below X nats per unit cost), kl=X[,patience=P] (KL between "
        "consecutive beliefs below X for P answers, default 3), spread=X[,patience=P], budget=C (total cost)",
    )
    run.add_argument("--batch", type=int, default=1, help="B, questions asked before each update (1: the paper's)")
    run.add_argument(
        "--batch-method",
        default="greedy",
        choices=("greedy", "conditional"),
        help="how a batch is chosen: greedy (the B best queries) or conditional (greedy conditional "
        "gain with sampled answers)",
    )
    run.add_argument(
        "--batch-scenarios", type=int, default=2, help="fantasised answer sets per step of --batch-method conditional"
    )
    run.add_argument(
        "--answer-prior",
        type=float,
        default=None,
        help="inquire-answers agents: the prior mean of every type's answer probability (default 0.9)",
    )
    run.add_argument(
        "--answer-strength",
        type=float,
        default=None,
        help="inquire-answers agents: the prior's strength in pseudo-questions (default 2)",
    )


def _plugin_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plugin",
        action="append",
        default=[],
        dest="plugins",
        metavar="MODULE",
        help="import MODULE first (its import registers domains, interaction types, agents, solvers, beliefs, "
        "acquisitions or teachers by name); repeat for several. Any name option also takes package.module:Name. "
        "A folder read back (--resume, report) imports only the plugin modules named here",
    )
    parser.add_argument(
        "--trust-folder-plugins",
        action="store_true",
        help="with --resume or report: import every plugin module the folder's configuration names (a folder is "
        "data: without this, its modules are imported only when named again with --plugin)",
    )
