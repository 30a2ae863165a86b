"""The agent's grouped options (inquire_opt.learning.agent_options): each object checks its
values, the old flat keywords warn and build the same agent (the same records), and a flat
mapping (a configuration's agent_options, a spec's options) folds into the groups."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.acquisition.information_gain import GainWorkspace
from inquire_opt.learning.agent_options import group_options, legacy_keywords

COSTS = {"demonstration": 20.0, "preference": 10.0, "correction": 15.0, "binary": 5.0}


def _records(agent, domain, *, queries=4, seed=3):
    """What an experiment records of ``agent`` asked by an oracle: per query the type, the
    query's index, its value and score, the belief's samples and estimate after learning."""
    w_star = domain.random_weights(np.random.default_rng(11))
    teacher = io.OracleTeacher(domain, w_star, n_trajectories=agent.n_trajectories)
    rng, teacher_rng = np.random.default_rng(seed), np.random.default_rng(seed + 1)
    belief = agent.reset(rng)
    out = []
    for _ in range(queries):
        state = domain.random_state(rng)
        selection = agent.select(state, rng)
        belief = agent.learn(selection.query, teacher.answer(selection.query, teacher_rng), rng)
        out.append(
            (selection.query.interaction, selection.query.index, selection.value, selection.score, belief.omega.copy())
        )
    return out


def _same_records(a, b):
    assert len(a) == len(b)
    for (kind_a, index_a, value_a, score_a, omega_a), (kind_b, index_b, value_b, score_b, omega_b) in zip(a, b):
        assert (kind_a, index_a, value_a, score_a) == (kind_b, index_b, value_b, score_b)
        assert np.array_equal(omega_a, omega_b)  # bit for bit


def test_old_keywords_warn_and_build_the_same_agent():
    domain = io.make_domain("lds")
    with pytest.warns(DeprecationWarning, match=r"InquireAgent\(n_trajectories=12.*is deprecated") as caught:
        old = io.InquireAgent(
            domain,
            ["preference", "binary", "demonstration"],
            costs=COSTS,
            n_trajectories=12,
            n_weights=6,
            beta=10.0,
            gain_precision="float64",
            binary_update="softmax",
            demonstration_contrast="both",
        )
    message = str(caught[0].message)  # names the grouped form, with the values given
    assert "sizes=SampleSizes(n_trajectories=12, n_weights=6)" in message
    assert "teacher_model=TeacherModel(beta=10.0, betas=None)" in message
    assert "selection=SelectionOptions(acquisition='information-gain', gain_precision='float64'" in message
    assert "type_options={'binary_update': 'softmax', 'demonstration_contrast': 'both'}" in message
    assert caught[0].filename == __file__  # the warning points at the code that built the agent
    new = io.InquireAgent(
        domain,
        ["preference", "binary", "demonstration"],
        costs=COSTS,
        sizes=io.SampleSizes(n_trajectories=12, n_weights=6),
        teacher_model=io.TeacherModel(beta=10.0),
        selection=io.SelectionOptions(gain_precision="float64"),
        type_options={"binary_update": "softmax", "demonstration_contrast": "both"},
    )
    assert (old.sizes, old.teacher_model, old.type_options) == (new.sizes, new.teacher_model, new.type_options)
    assert old.selection_options == new.selection_options and old.workspace.precision == "float64"
    assert [t.update for t in old.types if t.name == "binary"] == ["softmax"]
    _same_records(_records(old, domain), _records(new, domain))


def test_old_keywords_of_make_agent_warn_and_build_the_same_agent():
    domain = io.make_domain("lds")
    with pytest.warns(
        DeprecationWarning, match=r"make_agent\(.*pass sizes=SampleSizes\(n_trajectories=10, n_weights=5\)"
    ):
        old = io.make_agent("inquire-weighted", domain, costs=COSTS, n_trajectories=10, n_weights=5, beta=15.0)
    new = io.make_agent(
        "inquire-weighted",
        domain,
        costs=COSTS,
        sizes=io.SampleSizes(n_trajectories=10, n_weights=5),
        teacher_model=io.TeacherModel(beta=15.0),
    )
    assert old.teacher_model == new.teacher_model == io.TeacherModel(beta=15.0)
    _same_records(_records(old, domain), _records(new, domain))


def test_an_old_keyword_beside_a_grouped_one_is_folded_into_it():
    domain = io.make_domain("lds")
    with pytest.warns(DeprecationWarning, match="pass teacher_model=TeacherModel"):
        agent = io.InquireAgent(domain, ["binary"], sizes=io.SampleSizes(n_trajectories=8, n_weights=4), beta=5.0)
    assert agent.sizes == io.SampleSizes(8, 4) and agent.beta == 5.0
    with pytest.warns(DeprecationWarning):  # a flat field wins over the same field of the object given
        agent = io.InquireAgent(domain, ["binary"], sizes=io.SampleSizes(n_trajectories=8, n_weights=4), n_weights=3)
    assert agent.sizes == io.SampleSizes(8, 3)


def test_dempref_keeps_volume_removal_and_takes_an_old_acquisition_with_a_warning():
    lds = io.make_domain("lds")
    agent = io.DemPrefAgent(lds, sizes=io.SampleSizes(n_trajectories=10, n_weights=5))
    assert agent.acquisition.name == "volume-removal"
    with pytest.warns(DeprecationWarning, match="selection=SelectionOptions\\(acquisition='information-gain'"):
        agent = io.DemPrefAgent(lds, acquisition="information-gain", n_trajectories=10, n_weights=5)
    assert agent.acquisition.name == "information-gain" and agent.n_weights == 5


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: io.SampleSizes(n_trajectories=1), "N must be an integer >= 2, got 1"),
        (lambda: io.SampleSizes(n_trajectories=2.5), "N must be an integer >= 2"),
        (lambda: io.SampleSizes(n_weights=0), "M must be an integer >= 1, got 0"),
        (lambda: io.SampleSizes(n_weights=True), "M must be an integer >= 1, got True"),
        (lambda: io.TeacherModel(beta=-1.0), "beta must be a finite number and >= 0, got -1.0"),
        (lambda: io.TeacherModel(beta=float("nan")), "beta must be a finite number"),
        (lambda: io.TeacherModel(beta="20"), "beta must be a finite number"),
        (lambda: io.TeacherModel(betas="guess"), "betas must be a mapping type -> beta, 'estimate' or None"),
        (lambda: io.TeacherModel(betas={"binary": -2.0}), r"betas\['binary'\] must be a finite number and >= 0"),
        (lambda: io.TeacherModel(beta=0.0, betas="estimate"), "per-type betas need the learner's beta > 0"),
        (lambda: io.SelectionOptions(acquisition="informaton-gain"), "information-gain"),
        (lambda: io.SelectionOptions(gain_precision="float16"), "unknown gain precision 'float16'"),
        (lambda: io.SelectionOptions(workspace="buffers"), "workspace must be a GainWorkspace or None, got str"),
        (
            lambda: io.SelectionOptions(
                gain_precision="float64", workspace=GainWorkspace(precision="float32-screened")
            ),
            "disagrees with the workspace's precision",
        ),
    ],
)
def test_option_objects_refuse_bad_values_with_one_line_errors(make, match):
    with pytest.raises(io.ConfigurationError, match=match) as raised:
        make()
    assert "\n" not in str(raised.value)


def test_option_objects_are_frozen_and_normalise_their_values():
    sizes = io.SampleSizes(n_trajectories=np.int64(30), n_weights=7)
    assert type(sizes.n_trajectories) is int and sizes == io.SampleSizes(30, 7)
    with pytest.raises(dataclasses.FrozenInstanceError):
        sizes.n_weights = 3
    betas = {"binary": 4}
    model = io.TeacherModel(beta=8, betas=betas)
    betas["binary"] = 100  # the model keeps its own copy
    assert model.beta == 8.0 and type(model.beta) is float and model.betas == {"binary": 4}
    workspace = GainWorkspace(precision="float64")
    assert io.SelectionOptions(workspace=workspace).workspace is workspace  # the default precision defers to it


def test_a_wrong_object_for_a_group_is_an_error():
    domain = io.make_domain("lds")
    with pytest.raises(io.ConfigurationError, match="teacher_model must be a TeacherModel, got SampleSizes"):
        io.InquireAgent(domain, ["binary"], teacher_model=io.SampleSizes())
    with pytest.raises(io.ConfigurationError, match="type_options must be a mapping"):
        io.InquireAgent(domain, ["binary"], type_options=["binary_update"])


def test_group_options_folds_flat_names_into_the_groups():
    given = {"sizes": io.SampleSizes(n_trajectories=40, n_weights=9), "states": 4}
    flat = {"n_weights": 12, "betas": "estimate", "gain_precision": "float64", "binary_update": "softmax", "states": 8}
    grouped = group_options(flat, given)
    assert grouped == {
        "sizes": io.SampleSizes(n_trajectories=40, n_weights=12),
        "teacher_model": io.TeacherModel(betas="estimate"),
        "selection": io.SelectionOptions(gain_precision="float64"),
        "type_options": {"binary_update": "softmax"},
        "states": 8,
    }
    assert given["sizes"].n_weights == 9  # given is not changed
    with pytest.raises(io.ConfigurationError, match="sizes must be a SampleSizes, got dict"):
        group_options({"n_weights": 3}, {"sizes": {"n_trajectories": 5}})


def test_an_unknown_old_keyword_is_an_error_before_any_warning():
    with pytest.raises(
        io.ConfigurationError, match="unknown agent option 'n_trajectoris'; did you mean 'n_trajectories'"
    ):
        legacy_keywords("InquireAgent", {"n_trajectoris": 5}, {})


def test_a_spec_and_a_configuration_give_flat_options_to_make_agent():
    domain = io.make_domain("lds")
    # inquire-betas's spec sets betas="estimate" in the caller's teacher model
    agent = io.make_agent(
        "inquire-betas", domain, sizes=io.SampleSizes(10, 5), teacher_model=io.TeacherModel(beta=12.0)
    )
    assert agent.teacher_model == io.TeacherModel(beta=12.0, betas="estimate") and agent.betas.estimating
    # a configuration's agent_options for the agent come last; an agent's own option (states) as well
    agent = io.make_agent(
        "inquire-s4",
        domain,
        sizes=io.SampleSizes(10, 5),
        options={"states": 2, "binary_contrast": "fresh", "gain_precision": "float64"},
    )
    assert agent.n_states == 2 and agent.type_options == {"binary_contrast": "fresh"}
    assert agent.workspace.precision == "float64"
    # the agent's own keyword over the spec's default
    assert io.make_agent("inquire-s4", domain, sizes=io.SampleSizes(10, 5), states=3).n_states == 3


def test_an_experiment_builds_its_agents_in_the_grouped_form():
    config = io.ExperimentConfig(
        domain="lds",
        agents=("inquire", "inquire-betas"),
        n_trajectories=10,
        n_weights=5,
        n_queries=2,
        runs=1,
        n_test_states=1,
        agent_options={"inquire": {"binary_update": "softmax"}},
    ).resolve()
    built = {}

    def keep(agent, rng):
        built[agent.name] = agent

    from inquire_opt.running.experiment import Unit, run_unit

    for name in config.agents:
        run_unit(config, Unit(name, 0, 0), on_agent=keep)  # no DeprecationWarning (pytest turns it into an error)
    assert built["inquire"].sizes == io.SampleSizes(10, 5) and built["inquire"].type_options == {
        "binary_update": "softmax"
    }
    assert built["inquire-betas"].teacher_model.betas == "estimate"
