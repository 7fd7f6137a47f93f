"""The exceptions of grp_model: one base class, :class:`GrpError`, and a subclass per kind.

Errors of bad input (configs, shapes, NaN) are also :class:`ValueError`, so code that already
catches ``ValueError`` keeps working. Wrong Python types raise :class:`TypeError` and missing
files :class:`OSError`, as usual in Python.
"""

from __future__ import annotations

__all__ = [
    "GrpError",
    "InputError",
    "ConfigError",
    "ShapeError",
    "NonFiniteError",
    "ModelFileError",
    "SimulationError",
    "TrainingError",
    "McapError",
]


class GrpError(Exception):
    """Base class of every error raised by grp_model."""


class InputError(GrpError, ValueError):
    """A value given by the caller is invalid (see the subclasses)."""


class ConfigError(InputError):
    """A configuration value or argument is out of its domain, or a config has an unknown key.

    The message names the field and its valid range.
    """


class ShapeError(InputError):
    """An array has the wrong shape; the message gives the expected and the actual shape."""


class NonFiniteError(InputError):
    """A value that must be finite is NaN or infinite (an input, a controller's torque, or a
    model output driven outside the model's domain)."""


class ModelFileError(GrpError, ValueError):
    """A model file cannot be read: not JSON, wrong format or version, wrong shapes, non-finite
    weights, or a content-hash mismatch (the file was edited or corrupted)."""


class SimulationError(GrpError):
    """A simulation failed (a controller reported an error)."""


class TrainingError(GrpError):
    """A learner diverged (exponent overflow or a non-finite value); the message names the
    episode, sample and layer and suggests what to change."""


class McapError(GrpError):
    """An MCAP log is damaged or breaks the project's conventions.

    ``kind`` is one of ``"empty"``, ``"not_mcap"``, ``"truncated"``, ``"crc"``, ``"corrupt"``,
    ``"index"``, ``"content"``, or ``None`` when the damage was found while reading messages.
    """

    kind: str | None = None
