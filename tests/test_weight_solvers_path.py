"""The weight-solver interface's old import path, inquire_opt.learning.solvers, still gives
every name of inquire_opt.learning.weight_solvers for one release, with a DeprecationWarning."""

from __future__ import annotations

import importlib

import pytest

from inquire_opt.learning import weight_solvers


@pytest.mark.parametrize("name", weight_solvers.__all__)
def test_the_old_path_gives_the_same_object_with_a_warning(name):
    old = importlib.import_module("inquire_opt.learning.solvers")
    with pytest.warns(DeprecationWarning, match=f"import {name} from inquire_opt.learning.weight_solvers") as caught:
        value = getattr(old, name)
    assert value is getattr(weight_solvers, name)
    assert len(caught) == 1


def test_from_import_warns_at_the_importing_line():
    with pytest.warns(DeprecationWarning, match="inquire_opt.learning.solvers is deprecated") as caught:
        from inquire_opt.learning.solvers import SOLVERS, WeightSolver  # noqa: F401
    assert {w.filename for w in caught} == {__file__}
    assert SOLVERS is weight_solvers.SOLVERS


def test_an_unknown_name_is_an_attribute_error_without_a_warning():
    old = importlib.import_module("inquire_opt.learning.solvers")
    with pytest.raises(AttributeError, match="NoSuchSolver"):
        old.NoSuchSolver  # noqa: B018
    with pytest.raises(AttributeError):
        old.__wrapped__  # noqa: B018  (dunder lookups, as inspect and pickle make, never warn)
