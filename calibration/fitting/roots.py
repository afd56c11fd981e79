"""One root finder for the strength ratios: the Illinois method in ``log x``.

The strength stages look for the ``x`` (a bond's ``c / N+``, an interface's ``c / T`` or
``tan phi``) at which a measured ratio, UCS over tensile strength, meets the lab's. Each
evaluation is a set of virtual tests (seconds to minutes), the ratio is piecewise smooth
in ``x`` (bond cascades jump), and a killed fit must resume without repeating any
evaluation. So the root is found by regula falsi with the Illinois modification (a
bracket that always holds the root, superlinear where the function is smooth), on the
misfit ``log(ratio / goal)`` in ``log x``, stopping on the misfit itself: a ratio within
the tolerance is the goal, however wide the bracket still is. ``scipy.optimize.toms748``
and optimistix's bisection stop on the bracket's width and neither widens a bracket, so
they are not used; callers memoise evaluations (the resume) in their ``misfit``.
"""

from __future__ import annotations

import math

from jaxdem.errors import InvalidParameterError


class RootNotFoundError(RuntimeError):
    """The evaluations ran out before the misfit came within the tolerance."""


def illinois_log_root(misfit, bracket, *, tolerance: float, evaluations: int, widen: bool = False,
                      what: str = "x") -> tuple[float, int]:
    """``(x, evaluations used)`` with ``|misfit(x)| <= tolerance``, ``misfit`` rising with ``x``.

    **Arguments:**

    - `misfit`: ``x -> float`` (e.g. ``log(ratio(x) / goal)``), rising with ``x``.
    - `bracket`: ``(lo, hi)``, positive; both ends are evaluated first.
    - `tolerance`: on ``|misfit|``.
    - `evaluations`: the most calls of ``misfit``, the bracket's ends included.
    - `widen`: where the ends' misfits have one sign, move the bracket by factors of 2
      towards the root (each a call); else raise :class:`InvalidParameterError`.
    - `what`: the name of ``x`` in messages.

    **Returns:** the evaluated ``x`` of the smallest ``|misfit|`` and the calls made.
    Raises :class:`RootNotFoundError` when the evaluations run out first.
    """
    lo, hi = sorted(bracket)
    if not lo > 0:
        raise InvalidParameterError(f"the bracket of {what} must be positive, got {tuple(bracket)}")
    tried = {}

    def f(log_x):
        tried[log_x] = misfit(math.exp(log_x))
        return tried[log_x]

    a, b = math.log(lo), math.log(hi)
    fa, fb = f(a), f(b)
    while fa * fb > 0:
        if not widen:
            raise InvalidParameterError(f"the goal lies outside what {what} in {tuple(bracket)} reaches "
                                        f"(log misfits {fa:+.3g} and {fb:+.3g})")
        if len(tried) >= evaluations:
            break
        if fa > 0:  # both ends above the goal: step down
            (b, fb), a = (a, fa), a - math.log(2.0)
            fa = f(a)
        else:
            (a, fa), b = (b, fb), b + math.log(2.0)
            fb = f(b)

    def best():
        log_x = min(tried, key=lambda k: abs(tried[k]))
        return log_x, abs(tried[log_x])

    while fa * fb <= 0 and best()[1] > tolerance and len(tried) < evaluations:
        c = b - fb * (b - a) / (fb - fa)
        fc = f(c)
        if fc * fb < 0:
            a, fa = b, fb
        else:
            fa *= 0.5  # Illinois: the end that stays counts half
        b, fb = c, fc
    log_x, off = best()
    if off <= tolerance:
        return math.exp(log_x), len(tried)
    raise RootNotFoundError(f"no {what} within {evaluations} evaluations brings the log misfit within {tolerance:g}: "
                            f"tried {sorted(round(math.exp(k), 6) for k in tried)}")
