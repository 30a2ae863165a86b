"""Feature functions for gymnasium environments, written as a user would (issue 25).

Each module gives ``features(observations, actions)`` for one environment and the domain
options that go with it (``OPTIONS``); ``python -m examples.learning_curves NAME`` runs the
learning-curve campaign of the docs (docs/gymnasium.rst)."""
