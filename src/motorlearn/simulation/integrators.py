"""Fixed-step integrators of the plant (names and numeric ids used by the kernels).

* ``"rk4"`` (id 0, default): classical fourth-order Runge-Kutta on the state (θ, θ̇), the
  torque held constant over the step (zero-order hold). Global error O(dt⁴).
* ``"semi_implicit_euler"`` (id 1): symplectic Euler, θ̇ₙ₊₁ = θ̇ₙ + dt θ̈(θₙ, θ̇ₙ),
  θₙ₊₁ = θₙ + dt θ̇ₙ₊₁. First order, but bounded energy error on conservative systems;
  cheap (one evaluation of the dynamics per step).
* ``"euler"`` (id 2): explicit Euler, first order, for comparisons only.

Each step of length dt may be split into ``substeps`` equal sub-steps (same torque).
"""

from __future__ import annotations

from motorlearn.constraints import Options

METHODS: dict[str, int] = {"rk4": 0, "semi_implicit_euler": 1, "euler": 2}
"""Integrator name → id passed to :func:`motorlearn.simulation.plant.plant_step`."""

ORDERS: dict[str, int] = {"rk4": 4, "semi_implicit_euler": 1, "euler": 1}
"""Global order of accuracy of each method."""


METHOD_CONSTRAINT = Options(tuple(METHODS))
"""The declared constraint of an integrator name (the plant and the configuration's
``simulation.method`` check against it)."""


def method_id(method: str) -> int:
    """The kernel id of an integrator name; ValueError naming ``method`` if unknown."""
    return METHODS[METHOD_CONSTRAINT.check("method", method)]


__all__ = ["METHODS", "METHOD_CONSTRAINT", "ORDERS", "method_id"]
