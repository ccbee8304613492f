"""How close the arcs' quadrature rule comes to a fine rule, over random arcs.

The r-limited cells integrate circular arcs (:func:`terracover.partition.arcs.cap_moments`) on
the rule the partition takes: Gauss-Legendre of 4 points on sub-arcs of at most ``pi / 8``,
or of 8 on ``pi / 2``, and at most ``min(5 cm, 0.2 length scales)`` long. Each draw is the
one ``tests/partition/test_arcs.py`` makes (a correlated Gaussian of standard deviations about
``sigma``, a circle near it of radius 5 mm to 3 m, an arc of up to 12 rad either way) and is
compared with 4 points on 1 mm sub-arcs; the error is scaled by the integrand's size along the
arc, as the test does. Printed: the worst scaled error in mass or first moment, and how many
draws exceed a few bounds. This is accuracy, not speed: it does not depend on the load.

Run: ``python -m benchmarks.arcs [--draws 3000] [--seed 1]``
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

from terracover.partition.arcs import Caps, cap_moments
from terracover.world.density import Gaussian

BOUNDS = (1e-13, 1e-12, 2e-12)


def scaled_error(rng: np.random.Generator) -> float:
    """One random arc's error on the partition's rule over its integrand's size."""
    radius, sigma = rng.uniform(0.005, 3.0), rng.uniform(0.05, 1.0)
    rho, sweep = rng.uniform(-0.9, 0.9), rng.uniform(-12.0, 12.0)
    sx, sy = sigma * rng.uniform(0.5, 2.0, 2)
    density = Gaussian(rng.uniform(-1, 1, 2), [[sx * sx, rho * sx * sy], [rho * sx * sy, sy * sy]])
    c = rng.uniform(-1.5, 1.5, (1, 2))
    t0 = rng.uniform(0.0, 2.0 * np.pi)
    on = c + radius * np.array([[np.cos(t0), np.sin(t0)]])
    arc = Caps(on, on, np.array([0]), np.array([False]), np.array([sweep]), c + 0.3)
    r, z = np.array([radius]), np.array([0])
    got = cap_moments(arc, c, r, z, 1, density, min(0.05, 0.2 * density.length_scale), 4)
    want = cap_moments(arc, c, r, z, 1, density, 1e-3, 4)
    peak = 1.0 / (np.sqrt(2.0 * np.pi) * min(sx, sy))
    size = abs(sweep) * radius * peak * (1.0 + np.abs(c).max() + radius) ** 2
    err = max(abs(got.mass[0] - want.mass[0]), np.abs(got.first[0] - want.first[0]).max())
    return float(err / size)


def main(argv: Sequence[str] | None = None) -> dict[str, float]:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--draws", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    errors = np.array([scaled_error(rng) for _ in range(args.draws)])
    out = {"draws": float(args.draws), "worst": float(errors.max())}
    print(f"{args.draws:,} random arcs (seed {args.seed}): worst error {out['worst']:.2e} of size")
    for bound in BOUNDS:
        out[f"over {bound:g}"] = float((errors > bound).sum())
        print(f"  over {bound:g}: {int(out[f'over {bound:g}'])}")
    return out


if __name__ == "__main__":
    main()
