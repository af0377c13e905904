"""The package's own input errors: each names the parameter, the value as given and what is
allowed, so that a user (or the CLI's one-line message) can fix the call without a traceback.

:class:`InputError` is a ``ValueError`` and :class:`InputTypeError` also a ``TypeError``, so
code that catches the built-in kinds keeps working.
"""
from __future__ import annotations

import math
import numbers

__all__ = ["InputError", "InputTypeError", "UnknownNameError", "QualityWarning", "CacheWarning",
           "check_real",
           "check_bool", "distinct_format"]


class InputError(ValueError):
    """A bad input value; the message says what was given and what is allowed.

    The message reads ``parameter=value problem; allowed: allowed``, so that a user (or the
    CLI's one-line message) can fix the call without a traceback.  A ``ValueError``.

    Parameters
    ----------
    parameter : str
        The parameter's name as the caller knows it (``"dt_s"``, ``"timing_ms['hold']"``).
    value : object
        The value as given.
    allowed : str
        What is allowed, in words.
    problem : str, optional
        What is wrong with the value (default "is not allowed").

    Attributes
    ----------
    parameter, value, allowed
        As given.
    """

    def __init__(self, parameter: str, value, allowed: str, problem: str | None = None):
        self.parameter, self.value, self.allowed = parameter, value, allowed
        what = problem or "is not allowed"
        super().__init__(f"{parameter}={value!r} {what}; allowed: {allowed}")


class InputTypeError(InputError, TypeError):
    """A value of the wrong kind (a string where a number belongs, …): an :class:`InputError` and
    a ``TypeError``.
    """


class UnknownNameError(InputError, KeyError):
    """A name that is not one of the allowed ones (a model parameter, timing key, muscle,
    target): an :class:`InputError` and a ``KeyError``, as these were before.
    """

    __str__ = BaseException.__str__  # (KeyError's would quote the message)


def check_real(parameter: str, value, allowed: str = "a finite number", *,
               lo: float | None = None, hi: float | None = None, finite: bool = True) -> float:
    """A real number checked.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the message.
    value : object
        The value as given.
    allowed : str
        What is allowed, in words, for the message.
    lo, hi : float, optional
        Bounds (inclusive).
    finite : bool
        Refuse ±inf too (NaN is always refused).

    Returns
    -------
    float
        ``value`` as a float.

    Raises
    ------
    InputTypeError
        For a value that is not a real number (a string, a bool).
    InputError
        For NaN, an infinity (with ``finite``) or a value outside [lo, hi].
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputTypeError(parameter, value, allowed, f"is a {type(value).__name__}, not a number")
    x = float(value)
    if math.isnan(x) or (finite and math.isinf(x)):
        raise InputError(parameter, value, allowed, "is not a finite number")
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise InputError(parameter, value, allowed, "is out of range")
    return x


def check_bool(parameter: str, value) -> bool:
    """A bool checked.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the message.
    value : object
        The value as given: True or False (a NumPy bool too).

    Returns
    -------
    bool

    Raises
    ------
    InputTypeError
        For anything else, such as the string "no" or the number 1.
    """
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InputTypeError(parameter, value, "True or False",
                         f"is a {type(value).__name__}, not a bool")


def distinct_format(value: float, *limits: float, digits: int = 2) -> list[str]:
    """Numbers formatted so that a value can be told apart from the limits it is compared with.

    Parameters
    ----------
    value : float
        The value.
    *limits : float
        The limits.
    digits : int
        The fewest decimals.

    Returns
    -------
    list of str
        ``value`` and each limit with the fewest decimals (≥ ``digits``) that tell the value
        apart from every limit it differs from (so 17.6457 against 17.6501 is not shown as
        "17.65 is outside [17.65, …]").
    """
    for nd in range(digits, 12):
        texts = [f"{v:.{nd}f}" for v in (value, *limits)]
        if all(texts[0] != t or value == lim for t, lim in zip(texts[1:], limits)):
            return texts
    return [repr(float(v)) for v in (value, *limits)]


class QualityWarning(RuntimeWarning):
    """A result that finished but should not be trusted everywhere (a folded element, Newton
    steps that did not converge); the result's ``ok`` and ``quality()`` say the same."""


class CacheWarning(UserWarning):
    """A damaged entry of a disk cache was deleted and is recomputed (nothing is wrong with the
    result; the message names the file)."""
