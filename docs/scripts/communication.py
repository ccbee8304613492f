"""Limited communication against the centralised partition: the cost gap as r grows.

For each communication radius ``r`` the team of ``paper-exp2`` runs the decentralised
controller (r-limited cells, ``controller.communication_radius: r``) to convergence; its final
configuration is then scored with the *centralised* coverage cost ``H(p)`` (paper, eq. 1), the
same measure the centralised controller minimises. The gap is ``H(p_r) / H(p_central) - 1``.
Beyond twice the arena's diagonal the r-limited cells are the centralised cells, and the gap is
0 (to rounding).

Writes ``communication-gap.png`` (the gap against r) and ``communication-graph.png`` (the
communication graph of the built-in ``paper-exp2-comm`` at its final configuration) into
``--out``, and prints the table of docs/results.md.

Run: ``python docs/scripts/communication.py --out docs/figures``
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import terracover as tc
from terracover.viz.communication import plot_communication
from terracover.viz.drawing import new_figure

RADII = (0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.3, 1.7, 2.2, 3.0, 4.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--base", default="paper-exp2")
    args = ap.parse_args()
    base = tc.load_scenario(args.base)
    a = base.world.arena
    radii = [*RADII, 2.0 * math.hypot(a.width, a.height) * 1.001]
    central = tc.simulate(base)
    judge = tc.Controller(base)  # the centralised partitioner scores every final configuration
    h_central = central.final.total_cost
    rows = []
    for r in radii:
        run = tc.simulate(base.with_settings(communication_radius=r))
        p = run.positions[-1]
        h = judge.partitioner(p, judge.access).total_cost
        rows.append((r, run.steps, run.converged, run.final.total_cost, h, h / h_central - 1.0))
    print(f"centralised: H = {h_central:.6f} after {central.steps} steps")
    print("| r (m) | steps | converged | r-limited cost | centralised H | gap |")
    print("|---|---|---|---|---|---|")
    for r, steps, conv, h_lim, h, gap in rows:
        ok = "yes" if conv else "no"
        print(f"| {r:.3g} | {steps} | {ok} | {h_lim:.4f} | {h:.4f} | {gap:+.2%} |")

    fig, ax = new_figure((5.6, 3.4), dpi=150)
    ax.semilogx([r for r, *_ in rows], [100 * row[-1] for row in rows], "o-", color="0.2")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.axvline(math.hypot(a.width, a.height), color="0.6", lw=0.8, ls=":")
    ax.text(math.hypot(a.width, a.height), ax.get_ylim()[1], " diagonal", va="top", fontsize=8)
    ticks = [0.2, 0.5, 1.0, 2.0, 5.0]
    ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
    ax.set_xticks([], minor=True)
    ax.set_xlabel("communication radius r (m)")
    ax.set_ylabel("centralised cost gap (%)")
    ax.set_title(f"{args.base}: r-limited control vs centralised", fontsize=10)
    args.out.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out / "communication-gap.png")

    comm = tc.load_scenario("paper-exp2-comm")
    run = tc.simulate(comm)
    fig, ax = new_figure((7.2, 5.0), dpi=150)
    plot_communication(comm, run.positions[-1], ax)
    fig.savefig(args.out / "communication-graph.png")
    print(f"paper-exp2-comm: {run.steps} steps, converged {run.converged}")


if __name__ == "__main__":
    main()
