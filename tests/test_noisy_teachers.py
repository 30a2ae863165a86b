"""Noisy teachers (inquire_opt/teachers/noisy.py) and per-type betas (inquire_opt/learning/rationality.py).

The frequency tests draw many seeded answers to one query from a teacher whose sample sets
T' are held fixed, and compare the answer counts with the noise model's probabilities: a
chi-square statistic against its 1 - 3e-5 quantile (Wilson-Hilferty) for answers with
several outcomes, a 4.5 sigma binomial bound for two outcomes.  A model at another beta or
epsilon than the one configured fails them (checked below for one case).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.cli import main
from inquire_opt.core.interactions import get_interaction
from inquire_opt.core.likelihood import FeedbackSet
from inquire_opt.core.types import Feedback, TrajectorySet
from inquire_opt.errors import ConfigurationError
from inquire_opt.learning.rationality import TypeBetas
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.experiment import run_experiment
from inquire_opt.teachers.noisy import NoisyTeacher, noise_settings
from inquire_opt.teachers.oracle import OracleTeacher, correction_candidates

DRAWS = 3000


class FixedSets(NoisyTeacher):
    """A noisy teacher whose sample sets T' are one fixed set (so one query's answer
    distribution can be counted over many draws)."""

    fixed: TrajectorySet

    def own_samples(self, query, purpose, rng, attempt=0):
        return self.fixed


@pytest.fixture(scope="module")
def setting():
    domain = io.make_domain("parameter-estimation")
    rng = np.random.default_rng(7)
    w_star = domain.random_weights(rng)
    fixed = domain.sample_trajectories(None, 12, rng)
    return domain, w_star, fixed


def _teacher(setting, **options):
    domain, w_star, fixed = setting
    teacher = FixedSets(domain, w_star, n_trajectories=len(fixed), max_rejection_rounds=1, **options)
    teacher.fixed = fixed
    return teacher


def _softmax(x):
    z = np.exp(x - x.max())
    return z / z.sum()


def _sigmoid(x):
    return 1.0 / (1.0 + math.exp(-x))


def _chi_square_ok(counts, p):
    """Pearson's chi-square of ``counts`` against probabilities ``p`` (cells with p > 0; a cell
    with p = 0 must be empty), below the 1 - 3e-5 quantile of its distribution."""
    counts, p = np.asarray(counts, float), np.asarray(p, float)
    assert counts[p == 0].sum() == 0, "answers of probability 0"
    n, keep = counts.sum(), p > 0
    stat = float((((counts[keep] - n * p[keep]) ** 2) / (n * p[keep])).sum())
    k = int(keep.sum()) - 1
    if k == 0:
        return True
    z = 4.0  # one-sided normal quantile of 3e-5
    critical = k * (1 - 2 / (9 * k) + z * math.sqrt(2 / (9 * k))) ** 3
    return stat < critical


def _binomial_ok(hits, n, p):
    return abs(hits - n * p) <= 4.5 * math.sqrt(n * p * (1 - p)) + 1e-9


def _counts(teacher, query, outcomes, key):
    """Answer counts over DRAWS seeded draws, by ``key(answer)`` in ``outcomes``."""
    counts = np.zeros(len(outcomes))
    for seed in range(DRAWS):
        counts[outcomes.index(key(teacher.answer(query, np.random.default_rng(seed))))] += 1
    return counts


def _index_in(fixed):
    rows = [tuple(r) for r in fixed.phi]
    return lambda t: rows.index(tuple(t.phi))


# ------------------------------------------------------------------ answer frequencies, Boltzmann model
def test_boltzmann_demonstration_frequencies_are_the_softmax_over_the_oracles_set(setting):
    domain, w, fixed = setting
    teacher = _teacher(setting, **{"demonstration.beta": 3.0})
    query = get_interaction("demonstration").make_query(
        0, domain.sample_trajectories(None, 5, np.random.default_rng(1))
    )
    counts = _counts(teacher, query, list(range(len(fixed))), _index_in(fixed))
    p = _softmax(3.0 * fixed.phi @ w)
    assert _chi_square_ok(counts, p)
    assert not _chi_square_ok(counts, _softmax(6.0 * fixed.phi @ w))  # the test can tell another beta
    assert teacher.stats["noise_demonstration"] == DRAWS - counts[int(np.argmax(fixed.phi @ w))]


def test_boltzmann_preference_frequencies_are_bradley_terry(setting):
    domain, w, fixed = setting
    teacher = _teacher(setting, **{"preference.beta": 2.0})
    pair = fixed.take([0, 1])
    query = get_interaction("preference").make_query(0, pair)
    counts = _counts(teacher, query, [0, 1], int)
    r = pair.phi @ w
    assert _binomial_ok(counts[1], DRAWS, _sigmoid(2.0 * (r[1] - r[0])))


def test_boltzmann_correction_frequencies_are_the_softmax_over_the_rejection_set(setting):
    domain, w, fixed = setting
    teacher = _teacher(setting, **{"correction.beta": 1.5})
    q = int(np.argsort(fixed.phi @ w)[3])  # a few trajectories are better than q
    query = get_interaction("correction").make_query(q, fixed)
    oracle = OracleTeacher(domain, w, n_trajectories=len(fixed), max_rejection_rounds=1)
    oracle.own_samples = lambda *a, **k: fixed
    candidates, score = correction_candidates(oracle, query, np.random.default_rng(0))
    assert len(candidates) == 8
    counts = np.zeros(len(fixed))
    index = _index_in(fixed)
    for seed in range(DRAWS):
        counts[index(teacher.answer(query, np.random.default_rng(seed)))] += 1
    p = np.zeros(len(fixed))
    p[[index(candidates[i]) for i in range(len(candidates))]] = _softmax(1.5 * score)
    assert _chi_square_ok(counts, p)


def test_boltzmann_binary_frequencies_are_a_noisy_threshold(setting):
    domain, w, fixed = setting
    teacher = _teacher(setting, **{"binary.beta": 4.0})
    for rank in (5, 9):  # below and above the 0.75 quantile of T'
        q = int(np.argsort(fixed.phi @ w)[rank])
        query = get_interaction("binary").make_query(q, fixed)
        counts = _counts(teacher, query, [False, True], bool)
        margin = float(fixed.phi[q] @ w - np.sort(fixed.phi @ w)[math.ceil(0.75 * len(fixed)) - 1])
        assert _binomial_ok(counts[1], DRAWS, _sigmoid(4.0 * margin))


# ------------------------------------------------------------------ answer frequencies, error model
def test_error_model_frequencies_for_all_four_types(setting):
    domain, w, fixed = setting
    eps = 0.3
    teacher = _teacher(setting, model="error", epsilon=eps)
    r = fixed.phi @ w
    order = np.argsort(r)
    index = _index_in(fixed)
    # demonstration: the oracle's best with 1 - eps, else uniform over the lower half of T'
    query = get_interaction("demonstration").make_query(0, fixed)
    counts = _counts(teacher, query, list(range(len(fixed))), index)
    p = np.zeros(len(fixed))
    p[order[: len(fixed) // 2]] = eps / (len(fixed) // 2)
    p[order[-1]] += 1 - eps
    assert _chi_square_ok(counts, p)
    # preference: a random choice with eps, so the better one with 1 - eps / 2
    query = get_interaction("preference").make_query(0, fixed.take([order[2], order[8]]))
    counts = _counts(teacher, query, [0, 1], int)
    assert _binomial_ok(counts[1], DRAWS, 1 - eps / 2)
    # correction: the oracle's with 1 - eps, else a uniform trajectory of T'
    q = int(order[3])
    query = get_interaction("correction").make_query(q, fixed)
    right = index(OracleTeacher.answer(teacher, query, np.random.default_rng(0)))
    counts = _counts(teacher, query, list(range(len(fixed))), index)
    p = np.full(len(fixed), eps / len(fixed))
    p[right] += 1 - eps
    assert _chi_square_ok(counts, p)
    # binary: the oracle's answer flipped with eps
    for rank, truth in ((5, False), (10, True)):
        query = get_interaction("binary").make_query(int(order[rank]), fixed)
        counts = _counts(teacher, query, [False, True], bool)
        assert _binomial_ok(counts[int(not truth)], DRAWS, eps)


# ------------------------------------------------------------------ the limit and the oracle
def test_a_teacher_with_beta_to_infinity_answers_as_the_oracle():
    domain = io.make_domain("parameter-estimation")
    rng = np.random.default_rng(3)
    w = domain.random_weights(rng)
    oracle = OracleTeacher(domain, w, n_trajectories=200)
    sharp = NoisyTeacher(domain, w, n_trajectories=200, beta=1e9)  # finite: answered by the Boltzmann model
    assert not any(n.perfect for n in sharp.noise.values())
    for k in range(30):
        samples = domain.sample_trajectories(None, 20, rng)
        for name in ("demonstration", "preference", "correction", "binary"):
            kind = get_interaction(name)
            query = kind.make_query(k % kind.num_queries(20), samples)
            a = oracle.answer(query, np.random.default_rng(k))
            b = sharp.answer(query, np.random.default_rng(k))
            same = np.array_equal(a.phi, b.phi) if hasattr(a, "phi") else a == b
            assert same, (name, k)
    assert all(sharp.stats[f"noise_{t}"] == 0 for t in sharp.noise)


def _tiny(domain="lds", **kw):
    options = {"pizza": {}, "lds": {"n_starts": 1}}.get(domain, {})
    return ExperimentConfig(
        domain=domain,
        n_trajectories=30,
        n_weights=12,
        n_queries=4,
        runs=2,
        n_test_states=2,
        domain_options=options,
        **kw,
    )


@pytest.mark.parametrize(
    "teacher",
    [
        {"teacher": "noisy"},
        {"teacher": "noisy", "teacher_options": {"beta": "inf", "binary.model": "error", "binary.epsilon": 0}},
        {"teacher": "noisy:model=error,epsilon=0"},
    ],
)
def test_noise_free_options_reproduce_the_oracle_records_exactly(teacher):
    base, _ = run_experiment(_tiny())
    noisy, timings = run_experiment(_tiny(**teacher))
    assert noisy == base
    assert all(t["noise_binary"] == 0 for t in timings)


def test_betas_equal_to_beta_reproduce_the_default_records_exactly():
    agents = ("inquire", "preferences-only")
    base, _ = run_experiment(_tiny("parameter-estimation", agents=agents))
    options = {a: {"betas": {"preference": 20.0}} for a in agents}
    same, _ = run_experiment(_tiny("parameter-estimation", agents=agents, agent_options=options))
    assert same == base


def test_noisy_records_are_seeded_and_differ_from_the_oracles():
    config = _tiny(teacher="noisy:model=error,epsilon=0.5", agents=("inquire", "inquire-betas"))
    a, ta = run_experiment(config)
    b, _ = run_experiment(config)
    assert a == b
    assert sum(t[f"noise_{k}"] for t in ta for k in ("demonstration", "preference", "correction", "binary")) > 0
    assert any("betas" in r for r in a if r["agent"] == "inquire-betas")


# ------------------------------------------------------------------ bad options
@pytest.mark.parametrize(
    "options, message",
    [
        ({"beta": -1}, "beta must lie in"),
        ({"binary.beta": float("nan")}, "binary.beta"),
        ({"epsilon": 1.5}, "epsilon must lie in"),
        ({"preference.epsilon": -0.1}, "preference.epsilon"),
        ({"demo.beta": 2}, "unknown interaction type 'demo'"),
        ({"beta": {"binry": 2}}, "Did you mean 'binary'"),
        ({"binary.gamma": 2}, "unknown noisy teacher option"),
        ({"binary.model": "gaussian"}, "model of binary"),
        ({"binary.model": "boltzmann", "binary.epsilon": 0.2}, "does not apply"),
        ({"beta": 2, "epsilon": 0.1}, "say which model"),
        ({"beta": "high"}, "must be a number"),
    ],
)
def test_bad_noise_options_are_configuration_errors(options, message):
    with pytest.raises(ConfigurationError, match=message):
        noise_settings(options)
    with pytest.raises(ConfigurationError, match=message):
        ExperimentConfig(teacher="noisy", teacher_options=options).resolve()


def test_bad_teacher_options_on_the_cli_write_nothing(tmp_path, capsys):
    for i, teacher in enumerate(["noisy:beta=-2", "noisy:binary.epsilon=2", "noisy:bnary.beta=1"]):
        out = tmp_path / f"run{i}"
        code = main(
            [
                "run",
                "--domain",
                "parameter-estimation",
                "-N",
                "20",
                "-M",
                "5",
                "--queries",
                "2",
                "--runs",
                "1",
                "--teacher",
                teacher,
                "--out",
                str(out),
                "--quiet",
            ]
        )
        assert code != 0
        assert not out.exists()
        assert "noisy teacher" in capsys.readouterr().err
    out = tmp_path / "opt"
    code = main(
        [
            "run",
            "--domain",
            "parameter-estimation",
            "-N",
            "20",
            "-M",
            "5",
            "--queries",
            "2",
            "--runs",
            "1",
            "--teacher",
            "noisy",
            "--teacher-option",
            "epsilon=-1",
            "--out",
            str(out),
            "--quiet",
        ]
    )
    assert code != 0 and not out.exists()


def test_inline_teacher_options_parse_like_teacher_options():
    from inquire_opt.core.teacher import split_teacher

    assert split_teacher("noisy:beta=2,binary.epsilon=0.3") == ("noisy", {"beta": 2, "binary.epsilon": 0.3})
    assert split_teacher('noisy:beta={"binary": 1, "preference": 5}') == (
        "noisy",
        {"beta": {"binary": 1, "preference": 5}},
    )
    assert split_teacher("mylab.teachers:Person") == ("mylab.teachers:Person", {})
    assert split_teacher("oracle") == ("oracle", {})


# ------------------------------------------------------------------ per-type betas in the learner
def test_type_betas_scale_the_gain_and_the_likelihood_exactly():
    domain = io.make_domain("parameter-estimation")
    rng = np.random.default_rng(0)
    samples = domain.sample_trajectories(None, 10, rng)
    omega = io.Belief.uniform(domain.dim, 6, rng).omega
    betas = TypeBetas(20.0, {"binary": 5.0}, ("preference", "binary"))
    r = io.reward_matrix(samples.phi, omega, 20.0)
    assert betas.rewards("preference", r) is r
    np.testing.assert_allclose(betas.rewards("binary", r), io.reward_matrix(samples.phi, omega, 5.0), rtol=1e-12)
    binary = get_interaction("binary")
    f = binary.make_feedback(binary.make_query(3, samples), True, lambda: domain.sample_trajectories(None, 10, rng))
    packed = betas.pack([f], FeedbackSet.from_sets([], 20.0))
    w = omega
    np.testing.assert_allclose(
        packed.log_likelihood(w), FeedbackSet.from_feedback([f], 5.0).log_likelihood(w), rtol=1e-10
    )
    for bad in ({"binary": -1.0}, {"demonstration": 2.0}, "guess"):
        with pytest.raises(ConfigurationError):
            TypeBetas(20.0, bad, ("preference", "binary"))


def test_estimated_beta_drops_for_the_type_whose_answers_conflict():
    domain = io.make_domain("parameter-estimation")
    rng = np.random.default_rng(5)
    w = domain.random_weights(rng)
    pref, binary = get_interaction("preference"), get_interaction("binary")
    feedback = []
    for k in range(12):
        samples = domain.sample_trajectories(None, 20, rng)
        pq = pref.make_query(k, samples)
        r = pq.trajectories.phi @ w
        feedback.append(Feedback(query=pq, answer=int(np.argmax(r))))  # consistent with w*
        bq = binary.make_query(k, samples)
        feedback.append(
            binary.make_feedback(
                bq,
                bool(rng.random() < 0.5),  # coin flips
                lambda: domain.sample_trajectories(None, 20, rng),
            )
        )
    betas = TypeBetas(20.0, "estimate", ("preference", "binary"))
    betas.reset(np.random.default_rng(1), domain.dim)
    packed = FeedbackSet.from_sets([], 20.0)
    for n in range(1, len(feedback) + 1):
        packed = betas.pack(feedback[:n], packed)
    assert betas.of("binary") < betas.of("preference")
    assert betas.of("binary") <= 20.0 / 8
    # the packed likelihood is the one at the estimated betas
    expected = sum(FeedbackSet.from_feedback([f], betas.of(f.interaction)).log_likelihood(w[None]) for f in feedback)
    np.testing.assert_allclose(packed.log_likelihood(w[None]), expected, rtol=1e-9)


# ------------------------------------------------------------------ the robustness study
def test_robustness_study_runs_resumes_and_reports(tmp_path):
    from inquire_opt.reporting.robustness_report import write_robustness_report
    from inquire_opt.running.robustness_campaigns import robustness_study, run_robustness

    study = robustness_study(
        fast=True,
        levels=["perfect", "binary-strong"],
        conditions=["parameter_estimation"],
        agents=["inquire", "inquire-betas", "binary-only"],
    )
    out = tmp_path / "study"
    report = run_robustness(study, out, report=write_robustness_report)
    for name in (
        "auc.csv",
        "auc.md",
        "paired.csv",
        "type_mix.csv",
        "figures/auc_vs_noise.png",
        "figures/type_mix.png",
        "perfect/campaign.json",
        "binary-strong/campaign.json",
        "study.json",
    ):
        assert (out / name).is_file(), name
    assert len(report["rows"]) == 2 * 3  # levels x agents
    assert "Best agent per noise level" in report["markdown"]
    assert [r["level"] for r in report["paired"]] == ["perfect", "binary-strong"]
    assert "paired by run" in report["markdown"]
    again = run_robustness(study, out, resume=True)  # nothing left to run: the same records
    assert again["records"] == report["records"]
    with pytest.raises(ConfigurationError, match="holds files"):
        run_robustness(study, out)
    # the noise-free level is the oracle's
    oracle = {
        n: c
        for n, c in robustness_study(
            fast=True,
            levels=["perfect"],
            conditions=["parameter_estimation"],
            agents=["inquire", "inquire-betas", "binary-only"],
            teacher="oracle",
            teacher_options={},
        ).items()
    }
    plain = run_robustness(oracle, tmp_path / "oracle")
    assert plain["records"]["perfect"] == report["records"]["perfect"]
    with pytest.raises(ConfigurationError, match="unknown noise levels"):
        robustness_study(levels=["nope"])


def test_the_paired_comparison_pairs_runs_and_averages_conditions():
    from inquire_opt.reporting.robustness_report import _paired_markdown, paired_difference

    def rows(agent, condition, run, distances):
        return [
            {"agent": agent, "condition": condition, "task": 0, "run": run, "query": k, "distance": d}
            for k, d in enumerate(distances)
        ]

    # run 0: per-type ahead by 0.3 on pe, behind by 0.1 on lds -> +(-0.3 + 0.1) / 2 = -0.1
    # run 1: equal on both; run 2 has no reference row on lds: its pe difference alone, +0.4
    recs = (
        rows("inquire", "pe", 0, [1.0, 0.5])
        + rows("inquire-betas", "pe", 0, [1.0, 0.2])
        + rows("inquire", "lds", 0, [1.0, 0.3])
        + rows("inquire-betas", "lds", 0, [1.0, 0.4])
        + rows("inquire", "pe", 1, [1.0, 0.5])
        + rows("inquire-betas", "pe", 1, [1.0, 0.5])
        + rows("inquire", "lds", 1, [0.7])
        + rows("inquire-betas", "lds", 1, [0.7])
        + rows("inquire", "pe", 2, [1.0])
        + rows("inquire-betas", "pe", 2, [1.4])
        + rows("inquire-betas", "lds", 2, [9.0])
        + rows("binary-only", "pe", 0, [5.0])
    )
    (row,) = paired_difference({"mild": recs})
    d = np.array([-0.1, 0.0, 0.4])
    assert row["level"] == "mild" and row["runs"] == 3
    assert row["difference"] == pytest.approx(d.mean()) and row["se"] == pytest.approx(d.std(ddof=1) / np.sqrt(3))
    assert (row["ahead"], row["behind"], row["equal"]) == (1, 1, 1)
    assert "| mild | +0.1000 +- 0.1528 | 3 | 1 | 1 | 1 |" in "\n".join(_paired_markdown([row]))
    assert paired_difference({"none": rows("inquire", "pe", 0, [1.0])}) == []


def test_the_robustness_modules_old_paths_warn_and_give_the_renamed_modules_objects():
    import importlib

    from inquire_opt.reporting import robustness_report
    from inquire_opt.running import robustness_campaigns

    for old, new, name in (
        ("inquire_opt.running.robustness", robustness_campaigns, "run_robustness"),
        ("inquire_opt.reporting.robustness", robustness_report, "write_robustness_report"),
    ):
        module = importlib.import_module(old)  # importing the module alone does not warn
        assert module.__all__ == new.__all__
        with pytest.warns(DeprecationWarning, match=f"{old} is renamed {new.__name__}: import {name} from there") as w:
            value = getattr(module, name)
        assert value is getattr(new, name)
        assert w[0].filename == __file__  # the warning points at the caller's line
        with pytest.raises(AttributeError, match="nope"):
            module.nope  # noqa: B018
    with pytest.warns(DeprecationWarning, match="robustness_campaigns"):
        from inquire_opt.running.robustness import NOISE_LEVELS
    assert NOISE_LEVELS is robustness_campaigns.NOISE_LEVELS


@pytest.mark.slow
def test_robustness_command(tmp_path, capsys):
    out = tmp_path / "study"
    argv = [
        "robustness",
        "--fast",
        "--levels",
        "perfect,strong",
        "--conditions",
        "lds_changing",
        "--agents",
        "inquire,inquire-betas",
        "--out",
        str(out),
        "--quiet",
    ]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "Best agent per noise level" in printed and "wall time" in printed
    assert (out / "strong" / "records.csv").is_file() and (out / "figures" / "type_mix.png").is_file()
    assert main(["robustness", "--resume", str(out), "--quiet"]) == 0
    assert main(argv) == 2  # an existing study is not overwritten
    assert main(["robustness", "--fast", "--levels", "nope", "--out", str(tmp_path / "bad"), "--quiet"]) == 2
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("options", [{"beta": 2.0}, {"model": "error", "epsilon": 0.3}])
def test_noisy_teachers_pass_the_teacher_contract(options):
    from inquire_opt.testing import check_teacher

    for name, domain_options in (("parameter-estimation", {}), ("lds", {"n_starts": 1})):
        domain = io.make_domain(name, **domain_options)
        report = check_teacher("noisy", domain, n_trajectories=40, **options)  # a broken rule raises
        for kind in domain.interactions:
            assert f"answers to {kind} queries are deterministic under a seed" in report
        assert "preference answers beat chance on easy pairs" in report


def test_a_lower_beta_for_a_type_lowers_its_value_in_the_type_choice():
    domain = io.make_domain("parameter-estimation")
    rng = np.random.default_rng(4)
    samples = domain.sample_trajectories(None, 40, rng)
    initial = io.Belief.uniform(domain.dim, 20, rng)
    values = {}
    for betas in (None, {"correction": 2.5}):
        agent = io.make_agent(
            "inquire",
            domain,
            sizes=io.SampleSizes(n_trajectories=40, n_weights=20),
            teacher_model=io.TeacherModel(betas=betas),
        )
        agent.reset(np.random.default_rng(0), initial=initial)
        values[str(betas)] = agent.select(None, np.random.default_rng(1), samples=samples).values
    plain, trusting_less = values["None"], values[str({"correction": 2.5})]
    assert trusting_less["preference"] == plain["preference"] and trusting_less["binary"] == plain["binary"]
    assert trusting_less["correction"] < plain["correction"]


def test_noise_options_from_a_json_file(tmp_path):
    import json

    from inquire_opt._validate import parse_options

    path = tmp_path / "noise.json"
    path.write_text(json.dumps({"beta": {"binary": 1.0}, "preference.model": "error", "preference.epsilon": 0.2}))
    options = parse_options([f"@{path}", "correction.beta=4"], "teacher")
    config = ExperimentConfig(teacher="noisy", teacher_options=options, n_trajectories=20).resolve()
    domain = config.make_domain()
    noise = config.make_teacher(domain, domain.random_weights(np.random.default_rng(0))).noise
    assert noise["binary"].beta == 1.0 and noise["correction"].beta == 4.0 and noise["demonstration"].perfect
    assert noise["preference"].model == "error" and noise["preference"].epsilon == 0.2
    path.write_text(json.dumps({"binary.epsilon": 3}))
    with pytest.raises(ConfigurationError, match="binary.epsilon"):
        ExperimentConfig(teacher="noisy", teacher_options=parse_options([f"@{path}"], "teacher")).resolve()
