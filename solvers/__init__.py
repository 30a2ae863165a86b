"""Weight solvers, belief samplers and trajectory-optimisation helpers (installed as ``inquire_opt.solvers``).

- **Weight solvers**, the maximum-likelihood fit of ``w`` (Eqs. 11-13): subclasses of
  ``inquire_opt.WeightSolver``, found by name in ``inquire_opt.SOLVERS``.

  - :mod:`~inquire_opt.solvers.gradient_ascent` (``"gradient-ascent"``): projected gradient
    ascent on the sphere, batched over the starts;
  - :mod:`~inquire_opt.solvers.ipopt` (``"ipopt"``): CasADi and IPOPT with the equality
    ``w . w = 1``;
  - :mod:`~inquire_opt.solvers.clarabel` (``"clarabel"``): cvxpy and Clarabel over the ball
    ``||w|| <= 1``, a convex problem.

- **Belief samplers**, the M samples ``Omega`` of the distribution over ``w``: subclasses of
  ``inquire_opt.BeliefSampler``, found by name in ``inquire_opt.BELIEFS``.

  - :mod:`~inquire_opt.solvers.restarts` (``"restarts"``, the paper's): M random starts of
    gradient ascent stopped early;
  - :mod:`~inquire_opt.solvers.metropolis` (``"metropolis"``): random-walk Metropolis on the
    sphere, a posterior sampler.

- **Trajectory-optimisation helpers** for the domains (no plugin, no registry):
  :mod:`~inquire_opt.solvers.trajectory`, the smooth ``bump`` feature, IPOPT's options and an
  interruptible ``nlpsol`` call (the IPOPT weight solver uses it too), and the cross-entropy
  method for simulators without useful gradients.

The core never imports these modules by name: its registries hold lazy ``"module:attr"``
strings, so CasADi and cvxpy load only when a solver or sampler that needs them is used.
"""
