"""Exceptions raised by the control core."""

from __future__ import annotations

__all__ = [
    'ControlError',
    'InvalidInputError',
    'ParameterError',
    'RankDeficientError',
    'TuningError',
]


class ControlError(Exception):
    """Base class of every error raised by :mod:`pjm_control`."""


class ParameterError(ControlError, ValueError):
    """A parameter is unknown, of the wrong type or outside its bound.

    Attributes:
        key: Name of the offending parameter (``None`` when the whole file is wrong).
        reason: The message without the key.
    """

    def __init__(self, key: str | None, message: str) -> None:
        self.key = key
        self.reason = message
        super().__init__(f'{key}: {message}' if key else message)


class TuningError(ParameterError):
    """A parameter violates a tuning bound of the stability analysis.

    Attributes:
        key: Parameter name.
        value: Offending value.
        bound: Human-readable bound, e.g. ``'<= 2.69'``.
        equation: Paper equation the bound comes from, e.g. ``'(24)'``.
        warning: The text to log when ``allow_unsafe_tuning`` lets the run go on anyway.
    """

    def __init__(self, key: str, value: object, bound: str, equation: str, why: str = '') -> None:
        self.value = value
        self.bound = bound
        self.equation = equation
        text = f'value {value!r} violates {bound} (eq. {equation})'
        if why:
            text += f': {why}'
        self.warning = f'{key}: {text}; running anyway because allow_unsafe_tuning is true'
        text += '; fix the value, or set allow_unsafe_tuning: true to run anyway (logs a warning)'
        super().__init__(key, text)


class RankDeficientError(ControlError, ValueError):
    """J_hat(0) does not have full row rank, criterion (ii) of Corollary 1."""


class InvalidInputError(ControlError, ValueError):
    """A measurement handed to the controller is not finite or has the wrong shape."""
