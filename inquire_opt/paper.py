"""Every fact of the paper (Fitzgerald et al., CoRL 2022) that the code uses, in one place.

- :data:`PAPER_CONFIG`: the evaluation's configuration (Section 4, Appendix A.5);
- :data:`PAPER_COSTS`: the interaction costs of footnote 2;
- :data:`PAPER_AGENTS`: the agents of Section 4, in the order of its tables and figures;
- :data:`PAPER_CONDITIONS`: the domain conditions (domain, static state), in Fig. 4's order;
- :data:`PAPER_AUC`: the AUC table (Fig. 4, Appendix C), with :func:`paper_column` and
  :func:`paper_value` to look a cell up.

This module is a leaf: it holds data and imports nothing of ours.

The AUC table:

Distance and cost: lower is better; performance: higher is better.  The paper's
INQUIRE distance and performance rows come from its unweighted condition, its
cost row from the cost-weighted one.  Demonstrations are not enabled in
parameter estimation, so those cells are absent.
"""

from __future__ import annotations

import re

__all__ = [
    "PAPER_CONFIG",
    "PAPER_COSTS",
    "PAPER_AGENTS",
    "PAPER_CONDITIONS",
    "PAPER_COLUMNS",
    "PAPER_AUC",
    "condition_name",
    "paper_column",
    "paper_value",
]

#: N trajectories per query, M weight samples, K queries, runs, tasks, test states, beta
PAPER_CONFIG: dict = {
    "n_trajectories": 1000,
    "n_weights": 100,
    "n_queries": 20,
    "runs": 10,
    "tasks": 1,
    "n_test_states": 10,
    "beta": 20.0,
}

#: lambda_i of Eq. 10 (footnote 2)
PAPER_COSTS: dict[str, float] = {"demonstration": 20.0, "correction": 15.0, "preference": 10.0, "binary": 5.0}

#: the agents of the paper's evaluation (Section 4), in the order its tables and figures use
PAPER_AGENTS = (
    "inquire",
    "inquire-weighted",
    "dempref",
    "demo-only",
    "preferences-only",
    "corrections-only",
    "binary-only",
)

#: (domain, static state): parameter estimation has no state, the others run both ways;
#: pizza is the paper's fourth domain, without a column in its table
PAPER_CONDITIONS = (
    ("parameter-estimation", False),
    ("lds", True),
    ("lds", False),
    ("lander", True),
    ("lander", False),
    ("pizza", True),
    ("pizza", False),
)


def condition_name(domain: str, static_state: bool) -> str:
    """The name of a domain condition: ``parameter_estimation``, ``lds_static``, ``lander_changing``
    (a domain without a state, such as parameter estimation, has one condition, named after it)."""
    base = re.sub(r"[^0-9A-Za-z]+", "_", domain).strip("_")  # a plugin's "pkg.mod:Name" too
    if domain == "parameter-estimation":
        return base
    return f"{base}_{'static' if static_state else 'changing'}"


#: the paper's table columns (Fig. 4), in its order; the campaign's condition names match them
PAPER_COLUMNS = ("parameter_estimation", "lds_static", "lds_changing", "lander_static", "lander_changing")

PAPER_AUC: dict[tuple[str, str], dict[str, float]] = {
    ("distance", "binary-only"): {
        "parameter_estimation": 7.44,
        "lds_static": 4.87,
        "lds_changing": 4.91,
        "lander_static": 6.61,
        "lander_changing": 6.06,
        "mean": 5.98,
    },
    ("distance", "corrections-only"): {
        "parameter_estimation": 3.01,
        "lds_static": 4.43,
        "lds_changing": 4.01,
        "lander_static": 4.02,
        "lander_changing": 3.80,
        "mean": 3.85,
    },
    ("distance", "demo-only"): {
        "lds_static": 4.26,
        "lds_changing": 2.10,
        "lander_static": 3.35,
        "lander_changing": 1.91,
        "mean": 2.90,
    },
    ("distance", "preferences-only"): {
        "parameter_estimation": 4.30,
        "lds_static": 4.34,
        "lds_changing": 4.45,
        "lander_static": 2.31,
        "lander_changing": 2.34,
        "mean": 3.55,
    },
    ("distance", "inquire"): {
        "parameter_estimation": 2.98,
        "lds_static": 2.46,
        "lds_changing": 2.59,
        "lander_static": 1.62,
        "lander_changing": 1.67,
        "mean": 2.26,
    },
    ("performance", "binary-only"): {
        "parameter_estimation": 15.01,
        "lds_static": 16.54,
        "lds_changing": 16.90,
        "lander_static": 16.99,
        "lander_changing": 17.90,
        "mean": 16.67,
    },
    ("performance", "corrections-only"): {
        "parameter_estimation": 19.14,
        "lds_static": 16.53,
        "lds_changing": 17.19,
        "lander_static": 18.02,
        "lander_changing": 18.33,
        "mean": 17.84,
    },
    ("performance", "demo-only"): {
        "lds_static": 16.76,
        "lds_changing": 18.15,
        "lander_static": 18.61,
        "lander_changing": 19.32,
        "mean": 18.21,
    },
    ("performance", "preferences-only"): {
        "parameter_estimation": 17.74,
        "lds_static": 16.55,
        "lds_changing": 16.74,
        "lander_static": 18.63,
        "lander_changing": 19.05,
        "mean": 17.74,
    },
    ("performance", "inquire"): {
        "parameter_estimation": 19.15,
        "lds_static": 17.81,
        "lds_changing": 17.83,
        "lander_static": 18.86,
        "lander_changing": 19.33,
        "mean": 18.60,
    },
    ("cost", "binary-only"): {
        "parameter_estimation": 64.15,
        "lds_static": 43.18,
        "lds_changing": 43.60,
        "lander_static": 60.65,
        "lander_changing": 53.58,
        "mean": 53.03,
    },
    ("cost", "corrections-only"): {
        "parameter_estimation": 36.39,
        "lds_static": 51.68,
        "lds_changing": 46.02,
        "lander_static": 41.91,
        "lander_changing": 42.57,
        "mean": 43.71,
    },
    ("cost", "demo-only"): {
        "lds_static": 43.99,
        "lds_changing": 27.94,
        "lander_static": 37.09,
        "lander_changing": 26.07,
        "mean": 33.77,
    },
    ("cost", "preferences-only"): {
        "parameter_estimation": 42.41,
        "lds_static": 42.73,
        "lds_changing": 43.92,
        "lander_static": 22.90,
        "lander_changing": 23.18,
        "mean": 35.03,
    },
    ("cost", "inquire"): {
        "parameter_estimation": 37.68,
        "lds_static": 36.39,
        "lds_changing": 35.92,
        "lander_static": 22.98,
        "lander_changing": 23.71,
        "mean": 31.34,
    },
}


def paper_column(domain: str, static_state: bool) -> str | None:
    """The paper's table column for a domain condition, or None if the paper has none."""
    if domain == "parameter-estimation":
        return "parameter_estimation"
    short = {"lds": "lds", "lander": "lander"}.get(domain)
    if short is None:
        return None
    return f"{short}_{'static' if static_state else 'changing'}"


def paper_value(metric: str, agent: str, column: str | None) -> float | None:
    """The paper's AUC for ``metric`` and ``agent`` in ``column``; the cost row of
    INQUIRE is the paper's cost-weighted condition, reported for ``inquire-weighted``."""
    if column is None:
        return None
    if agent == "inquire-weighted":
        if metric != "cost":
            return None
        agent = "inquire"
    elif agent == "inquire" and metric == "cost":
        return None
    return PAPER_AUC.get((metric, agent), {}).get(column)
