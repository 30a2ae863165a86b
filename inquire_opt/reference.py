"""The paper's AUC table (Fig. 4, Appendix C of Fitzgerald et al., CoRL 2022), as facts to compare with.

Distance and cost: lower is better; performance: higher is better.  The paper's
INQUIRE distance and performance rows come from its unweighted condition, its
cost row from the cost-weighted one.  Demonstrations are not enabled in
parameter estimation, so those cells are absent.
"""

from __future__ import annotations

__all__ = ["PAPER_AUC", "paper_column", "paper_value"]

PAPER_AUC: dict[tuple[str, str], dict[str, float]] = {
    ("distance", "binary-only"): {"parameter_estimation": 7.44, "lds_static": 4.87, "lds_changing": 4.91, "lander_static": 6.61, "lander_changing": 6.06, "mean": 5.98},
    ("distance", "corrections-only"): {"parameter_estimation": 3.01, "lds_static": 4.43, "lds_changing": 4.01, "lander_static": 4.02, "lander_changing": 3.80, "mean": 3.85},
    ("distance", "demo-only"): {"lds_static": 4.26, "lds_changing": 2.10, "lander_static": 3.35, "lander_changing": 1.91, "mean": 2.90},
    ("distance", "preferences-only"): {"parameter_estimation": 4.30, "lds_static": 4.34, "lds_changing": 4.45, "lander_static": 2.31, "lander_changing": 2.34, "mean": 3.55},
    ("distance", "inquire"): {"parameter_estimation": 2.98, "lds_static": 2.46, "lds_changing": 2.59, "lander_static": 1.62, "lander_changing": 1.67, "mean": 2.26},
    ("performance", "binary-only"): {"parameter_estimation": 15.01, "lds_static": 16.54, "lds_changing": 16.90, "lander_static": 16.99, "lander_changing": 17.90, "mean": 16.67},
    ("performance", "corrections-only"): {"parameter_estimation": 19.14, "lds_static": 16.53, "lds_changing": 17.19, "lander_static": 18.02, "lander_changing": 18.33, "mean": 17.84},
    ("performance", "demo-only"): {"lds_static": 16.76, "lds_changing": 18.15, "lander_static": 18.61, "lander_changing": 19.32, "mean": 18.21},
    ("performance", "preferences-only"): {"parameter_estimation": 17.74, "lds_static": 16.55, "lds_changing": 16.74, "lander_static": 18.63, "lander_changing": 19.05, "mean": 17.74},
    ("performance", "inquire"): {"parameter_estimation": 19.15, "lds_static": 17.81, "lds_changing": 17.83, "lander_static": 18.86, "lander_changing": 19.33, "mean": 18.60},
    ("cost", "binary-only"): {"parameter_estimation": 64.15, "lds_static": 43.18, "lds_changing": 43.60, "lander_static": 60.65, "lander_changing": 53.58, "mean": 53.03},
    ("cost", "corrections-only"): {"parameter_estimation": 36.39, "lds_static": 51.68, "lds_changing": 46.02, "lander_static": 41.91, "lander_changing": 42.57, "mean": 43.71},
    ("cost", "demo-only"): {"lds_static": 43.99, "lds_changing": 27.94, "lander_static": 37.09, "lander_changing": 26.07, "mean": 33.77},
    ("cost", "preferences-only"): {"parameter_estimation": 42.41, "lds_static": 42.73, "lds_changing": 43.92, "lander_static": 22.90, "lander_changing": 23.18, "mean": 35.03},
    ("cost", "inquire"): {"parameter_estimation": 37.68, "lds_static": 36.39, "lds_changing": 35.92, "lander_static": 22.98, "lander_changing": 23.71, "mean": 31.34},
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
