"""Densities that move: Gaussian means and weights along piecewise-linear paths in time.

A :class:`MovingDensity` is a mixture whose components each follow a path of
:class:`Waypoint` s ``(time, mean, weight)``: between two waypoints the mean and the weight are
interpolated linearly in time, before the first and after the last they are held. Its
covariances do not change. :meth:`MovingDensity.at` gives the ordinary static
:class:`~terracover.world.density.GaussianMixture` ``phi(t)`` at a time, which is all the
partitions and the compiled kernels ever see; evaluated as a :class:`Density` itself it is
``phi(0)`` (so a world built with it is the world at the start).

A "schedule of densities" is written with the same waypoints: two waypoints close in time with
the same mean and different weights fade a component up or down (weights stay positive, so a
weight of 1e-6 beside weights of 1 stands for one that is gone).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from terracover.errors import ArgumentError
from terracover.world.density import Anchor, Density, Gaussian, GaussianMixture

__all__ = ["MovingComponent", "MovingDensity", "Waypoint"]


@dataclass(frozen=True, eq=False)
class Waypoint:
    """Where a moving Gaussian is at ``time`` (s): its ``mean`` (m) and ``weight``."""

    time: float
    mean: tuple[float, float]
    weight: float = 1.0

    def __post_init__(self) -> None:
        if not np.isfinite(self.time):
            raise ArgumentError(f"waypoint time must be finite, got {self.time!r}")
        if not (np.isfinite(self.weight) and self.weight > 0):
            raise ArgumentError(f"waypoint weight must be positive, got {self.weight!r}")
        if len(self.mean) != 2 or not np.all(np.isfinite(self.mean)):
            raise ArgumentError(f"waypoint mean must be a finite [x, y], got {self.mean!r}")


@dataclass(frozen=True, eq=False)
class MovingComponent:
    """One Gaussian of fixed ``covariance`` along a path of waypoints (times increasing)."""

    covariance: NDArray[np.float64]
    path: tuple[Waypoint, ...]
    _times: NDArray[np.float64] = field(init=False, repr=False)
    _means: NDArray[np.float64] = field(init=False, repr=False)
    _weights: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.path:
            raise ArgumentError("a moving component needs at least one waypoint")
        times = np.array([w.time for w in self.path], dtype=float)
        if np.any(np.diff(times) <= 0):
            raise ArgumentError(f"waypoint times must increase, got {times.tolist()}")
        Gaussian(self.path[0].mean, self.covariance)  # the covariance is checked once, here
        object.__setattr__(self, "covariance", np.array(self.covariance, dtype=float))
        object.__setattr__(self, "_times", times)
        object.__setattr__(self, "_means", np.array([w.mean for w in self.path], dtype=float))
        object.__setattr__(self, "_weights", np.array([w.weight for w in self.path], dtype=float))

    @property
    def end(self) -> float:
        """The last waypoint's time (s): the component is still from then on."""
        return float(self._times[-1])

    def state(self, time: float) -> tuple[NDArray[np.float64], float]:
        """``(mean, weight)`` at ``time``: linear between waypoints, held outside them.

        Examples
        --------
        >>> c = MovingComponent(np.eye(2) * 0.1, (Waypoint(0.0, (0.0, 0.0)),
        ...                                       Waypoint(10.0, (1.0, 0.0), 3.0)))
        >>> mean, weight = c.state(5.0)
        >>> mean.tolist(), weight
        ([0.5, 0.0], 2.0)
        >>> c.state(-1.0)[0].tolist(), c.state(99.0)[1]
        ([0.0, 0.0], 3.0)
        """
        t = self._times
        mean = np.array([np.interp(time, t, self._means[:, k]) for k in range(2)])
        return mean, float(np.interp(time, t, self._weights))

    def speed(self) -> float:
        """The largest speed (m/s) of the mean along the path (0 for one waypoint)."""
        if len(self.path) < 2:
            return 0.0
        step = np.linalg.norm(np.diff(self._means, axis=0), axis=1)
        return float(np.max(step / np.diff(self._times)))


@dataclass(frozen=True, eq=False)
class MovingDensity(Density):
    """A Gaussian mixture whose means and weights move along piecewise-linear paths.

    Parameters
    ----------
    components : tuple of MovingComponent

    Examples
    --------
    >>> path = (Waypoint(0.0, (-0.5, 0.0)), Waypoint(20.0, (0.5, 0.0)))
    >>> phi = MovingDensity((MovingComponent(np.eye(2) * 0.1, path),))
    >>> phi.at(10.0).components[0].mean.tolist()
    [0.0, 0.0]
    >>> phi.at(30.0) is phi.at(40.0)  # still after the last waypoint: one density
    True
    >>> bool(np.isclose(phi([[-0.5, 0.0]])[0], phi.at(0.0)([[-0.5, 0.0]])[0]))
    True
    """

    components: tuple[MovingComponent, ...]
    _cache: dict[str, Any] = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        if not self.components:
            raise ArgumentError("a moving density needs at least one component")
        for j, c in enumerate(self.components):
            if not isinstance(c, MovingComponent):
                raise ArgumentError(f"component {j} must be a MovingComponent, got {c!r}")

    @property
    def settles(self) -> float:
        """The time (s) after which nothing moves: the last waypoint's."""
        return max(c.end for c in self.components)

    @property
    def speed(self) -> float:
        """The largest speed (m/s) of any mean."""
        return max(c.speed() for c in self.components)

    def at(self, time: float) -> GaussianMixture:
        """``phi(time)``: the static mixture of the components' states at ``time`` (s).

        Times from the last waypoint on give one and the same object, and so do times up to
        the first, so that a controller sees that nothing changes there.
        """
        time = float(time)
        if not np.isfinite(time):
            raise ArgumentError(f"time must be finite, got {time!r}")
        start = min(c._times[0] for c in self.components)
        key = "end" if time >= self.settles else "start" if time <= start else None
        if key is not None and key in self._cache:
            out: GaussianMixture = self._cache[key]
            return out
        states = [c.state(time) for c in self.components]
        out = GaussianMixture(
            [w for _, w in states],
            tuple(
                Gaussian(m, c.covariance) for (m, _), c in zip(states, self.components, strict=True)
            ),
        )
        if key is not None:
            self._cache[key] = out
        return out

    @property
    def length_scale(self) -> float:
        return self.at(0.0).length_scale

    def _evaluate(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.at(0.0)._evaluate(points)

    def kernel_terms(self) -> NDArray[np.float64]:
        return self.at(0.0).kernel_terms()

    def x_primitives(
        self, x: ArrayLike, y: ArrayLike, *, anchor: Anchor | None = None
    ) -> NDArray[np.float64]:
        return self.at(0.0).x_primitives(x, y, anchor=anchor)
