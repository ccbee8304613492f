"""Robot dynamics: the paper's single integrators and the Robotarium's unicycles.

Both expose the point the controller steers: the robot itself for a single integrator, a
look-ahead point at ``lookahead`` metres in front of the wheel axle for a unicycle (the
near-identity diffeomorphism, under which that point is a single integrator).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from terracover.settings import setting, validate

__all__ = ["ROBOTARIUM_UNICYCLE", "SingleIntegrator", "Unicycle"]


@dataclass(frozen=True)
class SingleIntegrator:
    """``dp_i/dt = u_i``, integrated by one forward-Euler step (paper, Section III).

    The state is the ``(n, 2)`` positions.

    Examples
    --------
    >>> SingleIntegrator().step(np.zeros((1, 2)), np.array([[1.0, 0.0]]), 0.5).tolist()
    [[0.5, 0.0]]
    """

    #: The variant's name in a scenario file (``dynamics.kind``).
    kind: ClassVar[str] = "single-integrator"

    def point(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """The steered point of each robot, ``(n, 2)``."""
        return state

    def step(
        self, state: NDArray[np.float64], u: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]:
        """State after one step of length ``dt`` under point velocities ``u`` ``(n, 2)``."""
        return state + dt * u


@dataclass(frozen=True)
class Unicycle:
    """Differential-drive robots ``(x, y, theta)``: ``dx = v cos theta``, ``dy = v sin theta``,
    ``dtheta = omega``, integrated exactly (along a circular arc) over each step.

    The controller steers the look-ahead point ``z = (x, y) + l (cos theta, sin theta)``:
    ``v = u . e``, ``omega = u . e_perp / l``. Commands over the limits are scaled *uniformly*
    (``s (v, omega)`` with one ``s <= 1``), which keeps the direction of the look-ahead point's
    motion; clipping ``v`` and ``omega`` separately, as the Robotarium does, turns it.

    Defaults are the Robotarium's GRITSbot: projection distance 0.05 m, body radius 0.055 m,
    0.2 m/s, and the angular speed its wheels allow at that linear speed (3.63 rad/s).

    Examples
    --------
    >>> uni = Unicycle()
    >>> pose = np.array([[0.0, 0.0, 0.0]])
    >>> uni.point(pose).round(3).tolist()
    [[0.05, 0.0]]
    >>> uni.commands(pose, np.array([[0.1, 0.0]])).round(3).tolist()
    [[0.1, 0.0]]
    """

    kind: ClassVar[str] = "unicycle"

    lookahead: float = setting(
        0.05, "Look-ahead (projection) distance.", unit="m", positive=True, maximum=1.0
    )
    body_radius: float = setting(
        0.055, "Radius of the robot's body.", unit="m", positive=True, maximum=1.0
    )
    max_linear: float = setting(0.2, "Largest linear speed.", unit="m/s", positive=True)
    max_angular: float = setting(
        2.0 * 0.2 / 0.11, "Largest angular speed.", unit="rad/s", positive=True
    )

    def __post_init__(self) -> None:
        validate(self)

    @property
    def margin(self) -> float:
        """How far the look-ahead point must stay inside a region for the whole body to be in it."""
        return self.lookahead + self.body_radius

    def point(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        theta = state[:, 2]
        return state[:, :2] + self.lookahead * np.column_stack([np.cos(theta), np.sin(theta)])

    def commands(self, state: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(v, omega)`` per robot, ``(n, 2)``, scaled uniformly to the limits."""
        c, s = np.cos(state[:, 2]), np.sin(state[:, 2])
        v = c * u[:, 0] + s * u[:, 1]
        w = (-s * u[:, 0] + c * u[:, 1]) / self.lookahead
        with np.errstate(divide="ignore"):
            scale = np.minimum.reduce(
                [np.ones(len(v)), self.max_linear / np.abs(v), self.max_angular / np.abs(w)]
            )
        return np.column_stack([scale * v, scale * w])

    def step(
        self, state: NDArray[np.float64], u: NDArray[np.float64], dt: float
    ) -> NDArray[np.float64]:
        vw = self.commands(state, u)
        v, w = vw[:, 0], vw[:, 1]
        x, y, th = state[:, 0], state[:, 1], state[:, 2]
        th1 = th + w * dt
        straight = np.abs(w * dt) < 1e-9
        w_safe = np.where(straight, 1.0, w)
        # The exact arc; on (nearly) straight steps its limit, the Euler step.
        dx = np.where(straight, v * dt * np.cos(th), v / w_safe * (np.sin(th1) - np.sin(th)))
        dy = np.where(straight, v * dt * np.sin(th), -v / w_safe * (np.cos(th1) - np.cos(th)))
        th1 = (th1 + np.pi) % (2 * np.pi) - np.pi
        return np.column_stack([x + dx, y + dy, th1])


ROBOTARIUM_UNICYCLE = Unicycle()
