"""Explicit one-step Runge-Kutta formulas on plain float lists (fast for a handful of states).

Each takes ``f(t, x) -> dx`` and returns ``(x_new, n_evals)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

Deriv = Callable[[float, Sequence[float]], list[float]]


def euler(f: Deriv, t: float, x: Sequence[float], h: float) -> tuple[list[float], int]:
    k1 = f(t, x)
    return [xi + h * a for xi, a in zip(x, k1)], 1


def heun(f: Deriv, t: float, x: Sequence[float], h: float) -> tuple[list[float], int]:
    k1 = f(t, x)
    k2 = f(t + h, [xi + h * a for xi, a in zip(x, k1)])
    h2 = 0.5 * h
    return [xi + h2 * (a + b) for xi, a, b in zip(x, k1, k2)], 2


def rk4(f: Deriv, t: float, x: Sequence[float], h: float) -> tuple[list[float], int]:
    h2 = 0.5 * h
    k1 = f(t, x)
    k2 = f(t + h2, [xi + h2 * a for xi, a in zip(x, k1)])
    k3 = f(t + h2, [xi + h2 * b for xi, b in zip(x, k2)])
    k4 = f(t + h, [xi + h * c for xi, c in zip(x, k3)])
    h6 = h / 6.0
    return [
        xi + h6 * (a + 2.0 * (b + c) + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)
    ], 4


#: name -> (step function, order of accuracy)
METHODS: dict[str, tuple[Callable[..., tuple[list[float], int]], int]] = {
    "rk4": (rk4, 4),
    "heun": (heun, 2),
    "euler": (euler, 1),
}
