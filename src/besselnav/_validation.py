"""Checks run once, when a parameter object is built: never inside a hot loop.

Every failure is a :class:`ParameterError` (a :class:`ValueError`) whose message starts with the
parameter's name and states the allowed range, so that the CLI can show it as one line, and whose
``parameter`` lets a scenario file reader name the key it came from instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class ParameterError(ValueError):
    """A parameter outside its allowed range: ``"<parameter>: <requirement>"``."""

    def __init__(self, parameter: str, requirement: str) -> None:
        super().__init__(f"{parameter}: {requirement}")
        self.parameter = parameter
        self.requirement = requirement

    def renamed(self, parameter: str) -> ParameterError:
        """The same error, for a parameter known by another name (e.g. a file's key path)."""
        return ParameterError(parameter, self.requirement)


def finite(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(name, f"must be a finite number, got {value!r}") from None
    if not math.isfinite(number):
        raise ParameterError(name, f"must be a finite number, got {number}")
    return number


def negative(name: str, value: float) -> float:
    number = finite(name, value)
    if not number < 0:
        raise ParameterError(name, f"must be < 0, got {number}")
    return number


def positive(name: str, value: float) -> float:
    number = finite(name, value)
    if not number > 0:
        raise ParameterError(name, f"must be > 0, got {number}")
    return number


def integer_at_least(name: str, value: int, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ParameterError(name, f"must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ParameterError(name, f"must be an integer >= {minimum}, got {value}")
    return value


def finite_pair(name: str, values: Sequence[float]) -> tuple[float, float]:
    if len(values) != 2:
        raise ParameterError(name, f"must be a pair [x, y], got {values!r}")
    return finite(f"{name}[0]", values[0]), finite(f"{name}[1]", values[1])


def non_negative(name: str, value: float) -> float:
    number = finite(name, value)
    if not number >= 0:
        raise ParameterError(name, f"must be >= 0, got {number}")
    return number
