"""Measure how the paper's cells and the ``capable`` cells differ on experiment 2's world.

For random teams (half rabbits on the two ground regions, half turtles anywhere) it reports,
per cell definition: the density mass of the robots' accessible domains that no cell owns, and
the relative error of the controller's direction ``2 m_i (p_i - c_i)`` against a central
finite-difference gradient of that definition's own cost ``H``. It also writes the figure of
``docs/cell-definitions.md``.

Run: ``python -m benchmarks.cell_definitions [--teams 20] [--figure docs/figures/cells.png]``
"""

from __future__ import annotations

import argparse

import numpy as np
import shapely

from terracover import load_scenario, make_partitioner


def random_team(world, rng, n):
    rabbits = [d for d in world.domains if d.species == "rabbit"]
    turtle = next(d for d in world.domains if d.species == "turtle")
    species, pts = [], []
    for k in range(n):
        domain = rabbits[k % len(rabbits)] if k < n // 2 else turtle
        xmin, ymin, xmax, ymax = domain.geometry.bounds
        while True:
            p = rng.uniform([xmin, ymin], [xmax, ymax])
            if shapely.contains_xy(domain.geometry, p[0], p[1]):
                break
        species.append("rabbit" if k < n // 2 else "turtle")
        pts.append(p)
    return species, np.array(pts)


def fd_gradient(part_fn, p, access, step=1e-6):
    g = np.zeros_like(p)
    for i in range(len(p)):
        for j in range(2):
            q = p.copy()
            q[i, j] += step
            up = part_fn(q, access).total_cost
            q[i, j] -= 2 * step
            down = part_fn(q, access).total_cost
            g[i, j] = (up - down) / (2 * step)
    return g


def measure(teams: int, size: int, seed: int) -> dict[str, dict[str, list[float]]]:
    world = load_scenario("paper-exp2").world
    rng = np.random.default_rng(seed)
    parts = {d: make_partitioner(world, "exact", d, order=8) for d in ("paper", "capable")}
    out: dict[str, dict[str, list[float]]] = {d: {"unowned": [], "grad_err": []} for d in parts}
    for _ in range(teams):
        species, p = random_team(world, rng, size)
        access = world.locate(species, p)
        for d, fn in parts.items():
            part = fn(p, access)
            fd = fd_gradient(fn, p, access)
            err = np.linalg.norm(part.gradient() - fd) / np.linalg.norm(fd)
            out[d]["unowned"].append(part.unassigned_mass / part.accessible_mass)
            out[d]["grad_err"].append(float(err))
    return out


def figure(path: str) -> None:
    from matplotlib.figure import Figure

    from terracover.viz import plot_partition

    sc = load_scenario("paper-exp2")
    access = sc.locate_team()
    fig = Figure(figsize=(12, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, d in zip(axes, ("paper", "capable"), strict=True):
        part = make_partitioner(sc.world, "exact", d)(sc.positions, access)
        plot_partition(
            part,
            sc.world,
            ax=ax,
            title=f"{d} cells: unowned mass "
            f"{part.unassigned_mass:.3f} of {part.accessible_mass:.3f}",
        )
    fig.savefig(path, dpi=130)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--teams", type=int, default=20)
    ap.add_argument("--size", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--figure", default=None, help="also write the comparison figure here")
    args = ap.parse_args()
    res = measure(args.teams, args.size, args.seed)
    print(f"{args.teams} random paper-exp2 teams of {args.size} (half rabbits), seed {args.seed}")
    print(
        "| cells | unowned mass / accessible mass: median (max) "
        "| gradient error |2m(p-c) - FD| / |FD|: median (max) |"
    )
    print("|---|---|---|")
    for d, r in res.items():
        u, g = np.array(r["unowned"]), np.array(r["grad_err"])
        print(f"| {d} | {np.median(u):.3f} ({u.max():.3f}) | {np.median(g):.2e} ({g.max():.2e}) |")
    if args.figure:
        figure(args.figure)
        print(f"figure: {args.figure}")


if __name__ == "__main__":
    main()
