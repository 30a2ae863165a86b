"""inquire-opt: active reward learning across interaction types (INQUIRE, CoRL 2022).

The public API is small:

- :func:`information_gain` -- the expected gain of every query of one type;
- :class:`InquireAgent`, :class:`DemPrefAgent`, :func:`make_agent` -- agents (INQUIRE,
  single-type, DemPref), scoring queries by an acquisition function (``ACQUISITIONS``:
  information gain, volume removal, random), with their options grouped in
  :class:`SampleSizes`, :class:`TeacherModel` and :class:`SelectionOptions`;
- :class:`OracleTeacher` -- the oracle of Appendix B.2;
- :class:`ExperimentConfig`, :func:`run_experiment`, :func:`auc_table` -- Algorithm 3;
- :class:`CampaignConfig`, :func:`run_campaign`, :func:`paper_campaign` -- the paper's
  evaluation over conditions, agents, tasks and runs, parallel and resumable;
- the data types :class:`Trajectory`, :class:`TrajectorySet`, :class:`Query`,
  :class:`Feedback`, :class:`Belief`, and :class:`FeedbackSet` for the likelihood;
- :func:`load_records`, :func:`write_report`, :func:`report_folder`, :func:`report_campaign`
  -- reading a run or campaign folder back and writing its tables and figures;
  :class:`QueryRecord` -- what ``on_query`` receives after every query;
- the registries ``INTERACTIONS``, ``DOMAINS``, ``SOLVERS``, ``BELIEFS``.
"""

from __future__ import annotations

import numpy as np

from inquire_opt.acquisition import ACQUISITIONS, Acquisition, GainWorkspace, get_acquisition
from inquire_opt.acquisition.information_gain import gains as _gains
from inquire_opt.core.costs import parse_costs
from inquire_opt.core.domain import DOMAINS, Domain, make_domain
from inquire_opt.core.interactions import INTERACTIONS, InteractionType, get_interaction, register_interaction
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.response import reward_matrix
from inquire_opt.core.teacher import TEACHERS, Teacher, make_teacher
from inquire_opt.core.types import SKIP, Belief, Feedback, Query, Trajectory, TrajectorySet
from inquire_opt.errors import ConfigurationError, InquireError, ShapeError, SolverError, UnknownNameError
from inquire_opt.learning.agents import (
    DemPrefAgent,
    InquireAgent,
    SampleSizes,
    SelectionOptions,
    TeacherModel,
    agent_names,
    make_agent,
)
from inquire_opt.learning.beliefs import BELIEFS, BeliefSampler, make_belief_sampler
from inquire_opt.learning.weight_solvers import SOLVERS, SolverResult, SolverStatus, WeightSolver, make_solver
from inquire_opt.paper import PAPER_COSTS
from inquire_opt.reporting.curves import auc_table
from inquire_opt.reporting.report import load_records, report_campaign, report_folder, write_report
from inquire_opt.running.campaign import run_campaign
from inquire_opt.running.config import CampaignConfig, Condition, ExperimentConfig
from inquire_opt.running.experiment import run_experiment
from inquire_opt.running.presets import fast_campaign, paper_campaign
from inquire_opt.running.records import QueryRecord
from inquire_opt.teachers.oracle import OracleTeacher

__version__ = "0.1.0"

__all__ = [
    "information_gain",
    "SKIP",
    "InquireAgent",
    "DemPrefAgent",
    "make_agent",
    "SampleSizes",
    "TeacherModel",
    "SelectionOptions",
    "Acquisition",
    "ACQUISITIONS",
    "get_acquisition",
    "CampaignConfig",
    "Condition",
    "run_campaign",
    "paper_campaign",
    "fast_campaign",
    "agent_names",
    "OracleTeacher",
    "Teacher",
    "TEACHERS",
    "make_teacher",
    "ExperimentConfig",
    "run_experiment",
    "QueryRecord",
    "auc_table",
    "load_records",
    "write_report",
    "report_folder",
    "report_campaign",
    "Trajectory",
    "TrajectorySet",
    "Query",
    "Feedback",
    "Belief",
    "FeedbackSet",
    "InteractionType",
    "get_interaction",
    "register_interaction",
    "INTERACTIONS",
    "Domain",
    "DOMAINS",
    "make_domain",
    "WeightSolver",
    "SolverResult",
    "SolverStatus",
    "SOLVERS",
    "make_solver",
    "BeliefSampler",
    "BELIEFS",
    "make_belief_sampler",
    "GainWorkspace",
    "reward_matrix",
    "PAPER_COSTS",
    "parse_costs",
    "InquireError",
    "ConfigurationError",
    "ShapeError",
    "UnknownNameError",
    "SolverError",
]


def information_gain(
    interaction: str, phi: np.ndarray, omega: np.ndarray, beta: float, *, workspace: GainWorkspace | None = None
) -> np.ndarray:
    """Expected information gain (Eq. 9, divided by M) of every query of one type.

    ``phi`` (N, d) are the features of the N sampled trajectories, ``omega``
    (M, d) the weight samples.  The result has one entry per query, in the
    order the type documents (``get_interaction(name).query_order``):
    demonstration 1 query; preference the pairs i < j in
    ``numpy.triu_indices(N, 1)`` order; correction and binary q = 0..N-1.
    """
    if not isinstance(interaction, str):
        raise ConfigurationError(
            f"information_gain takes one interaction type by name (e.g. 'preference'), "
            f"got {type(interaction).__name__} {interaction!r:.60}"
        )
    kind = get_interaction(interaction)
    return _gains(kind, reward_matrix(phi, omega, beta), workspace)


def _seal() -> None:
    from inquire_opt.registry import seal_builtins

    seal_builtins()  # everything registered by now is inquire-opt's own; later registrations are plugins


_seal()
