"""The library's error tree: every error inquire-opt raises on purpose derives from
:class:`InquireError`, so callers can catch the library's own failures in one place."""

from __future__ import annotations

__all__ = ["InquireError", "ConfigurationError", "UnknownNameError", "ShapeError", "SolverError", "PluginError"]


class InquireError(Exception):
    """Root of all errors raised by inquire-opt."""


class ConfigurationError(InquireError, ValueError):
    """An option or input value is invalid (bad cost, N < 2, non-finite features, ...)."""


class ShapeError(ConfigurationError):
    """Array shapes disagree (for example feature dimension vs weight dimension)."""


class UnknownNameError(ConfigurationError, KeyError):
    """A registry lookup failed; the message lists close matches and all known names."""

    def __str__(self) -> str:  # KeyError would otherwise repr() the message
        return str(self.args[0]) if self.args else ""


class SolverError(InquireError, RuntimeError):
    """A weight solver or belief sampler failed; the message names the solver and what to try."""


class PluginError(InquireError, RuntimeError):
    """A plugin (a domain, a teacher, a solver, a plugin module) broke its contract while it was
    used: the message names the plugin, the method and what was wrong, in one line."""
