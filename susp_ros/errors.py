"""One error hierarchy for the whole package, in one module (every layer imports it; it imports nothing).

Every error names the offending parameter, value or file so that a user can
fix the input without reading a traceback.  Each class also derives from the
built-in exception a caller would expect (``ValueError`` for bad input,
``OSError`` for a bad file, ``RuntimeError`` for a graph that does not answer).
"""
from __future__ import annotations

__all__ = [
    "SuspError",
    "ConfigError",
    "ParameterError",
    "RoadFileError",
    "DesignError",
    "LQRDesignError",
    "BagError",
    "EvaluationError",
    "TrialLogError",
    "GraphError",
    "NetnsError",
]


class SuspError(Exception):
    """Base class of every error raised by susp_ros."""


class ConfigError(SuspError, ValueError):
    """A configuration file or mapping is malformed (unknown key, bad type)."""


class ParameterError(SuspError, ValueError):
    """A physical or control parameter is non-finite, non-physical or out of range."""


class RoadFileError(SuspError, ValueError):
    """A measured road profile file cannot be read; the message names file and line."""


class DesignError(SuspError, ValueError):
    """A design vector is malformed or outside the enforced bounds."""


class LQRDesignError(SuspError, ArithmeticError):
    """The Riccati equation has no stabilising solution for this candidate."""


class BagError(SuspError, OSError):
    """An MCAP bag is missing, truncated or not an MCAP file; the message names it."""


class EvaluationError(SuspError, RuntimeError):
    """A batch of candidates could not be evaluated (e.g. an evaluator node died or timed out).

    An :data:`~susp_ros.optim.problem.EvaluateFn` raises it for a whole batch;
    the runner retries the batch and stops with this error once its retries
    are used up.
    """


class TrialLogError(ConfigError):
    """A trial log is unreadable, corrupt, foreign or does not match the run being resumed.

    The message names the file and, where it applies, the line.  When it is
    raised the file has not been modified.
    """


class GraphError(SuspError, RuntimeError):
    """The node graph could not be started or did not answer."""


class NetnsError(SuspError, RuntimeError):
    """Network namespaces cannot be created here (not root, no ``ip netns``)."""
