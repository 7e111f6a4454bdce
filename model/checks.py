"""The two tests every public entry makes of a number it is given (issue 18), in one place:
a finite real number (Python's or numpy's; a bool is not one) and a whole number."""

from __future__ import annotations

import math
import numbers


def finite_number(value) -> bool:
    """A real number, not a bool, neither NaN nor infinite."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def whole_number(value) -> bool:
    """An integer (Python's or numpy's), not a bool."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)
