import numpy as np
import pytest

import inquire_opt as io
from inquire_opt.registry import Registry


def test_data_types_are_immutable_and_copied():
    phi = np.array([[1.0, 0.0], [0.0, 1.0]])
    ts = io.TrajectorySet(phi=phi)
    phi[0, 0] = 5.0
    assert ts.phi[0, 0] == 1.0
    with pytest.raises(ValueError):
        ts.phi[0, 0] = 2.0
    with pytest.raises(AttributeError):
        ts.phi = phi
    t = ts[1]
    assert isinstance(t, io.Trajectory) and t.reward([0.0, 2.0]) == 2.0


def test_data_types_validate_on_construction():
    with pytest.raises(io.ConfigurationError, match="non-finite"):
        io.Trajectory(phi=[0.0, np.nan])
    with pytest.raises(io.ShapeError):
        io.TrajectorySet(phi=np.zeros(3))
    with pytest.raises(io.ShapeError, match="rows"):
        io.TrajectorySet(phi=np.zeros((3, 2)), controls=np.zeros((2, 4)))
    with pytest.raises(io.ShapeError, match="disagree"):
        io.Belief(omega=np.ones((3, 2)), w_hat=np.ones(3))
    with pytest.raises(io.ConfigurationError, match="zero"):
        io.Belief(omega=np.zeros((3, 2)), w_hat=np.ones(2))


def test_belief_is_normalised():
    b = io.Belief(omega=[[3.0, 4.0]], w_hat=[0.0, 2.0])
    np.testing.assert_allclose(b.omega, [[0.6, 0.8]])
    np.testing.assert_allclose(b.w_hat, [0.0, 1.0])


def test_registry_is_lazy_and_suggests_close_names():
    r = Registry("thing")
    r.register("pi", "math:pi")
    r.register("tau", "math:tau")
    assert r.get("pi") == pytest.approx(3.14159, rel=1e-5)
    with pytest.raises(io.UnknownNameError, match="Did you mean 'pi'") as err:
        r.get("po")
    assert "Known: pi, tau" in str(err.value)
    with pytest.raises(ValueError, match="already registered"):
        r.register("pi", "math:e")


def test_core_import_does_not_import_backends():
    import subprocess
    import sys

    code = "import sys, inquire_opt; print(any(m in sys.modules for m in ('casadi', 'cvxpy', 'gymnasium', 'control', 'domains', 'solvers')))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
