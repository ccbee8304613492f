"""The communication-graph figure: what it draws is the graph and the r-limited cells."""

from __future__ import annotations

import numpy as np
import pytest

from terracover.errors import ArgumentError
from terracover.scenario.load import load_scenario
from terracover.viz.communication import plot_communication


def test_the_drawn_links_are_the_pairs_within_range() -> None:
    sc = load_scenario("paper-exp2-comm")
    fig = plot_communication(sc)
    ax = fig.axes[0]
    p = sc.positions
    r = sc.communication_radii
    assert r is not None
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    hears = (d <= r[:, None]) & ~np.eye(len(p), dtype=bool)
    mutual = {(i, j) for i, j in zip(*np.nonzero(hears & hears.T), strict=True) if i < j}
    oneway = {(i, j) for i, j in zip(*np.nonzero(hears & ~hears.T), strict=True)}
    drawn = {c.get_gid(): c for c in ax.collections if c.get_gid() in ("links", "oneway")}
    for gid, want in (("links", mutual), ("oneway", oneway)):
        segs = drawn[gid].get_segments() if gid in drawn else []
        got = set()
        for s in segs:
            i = int(np.argmin(np.hypot(*(p - s[0]).T)))
            j = int(np.argmin(np.hypot(*(p - s[1]).T)))
            got.add((min(i, j), max(i, j)) if gid == "links" else (i, j))
        assert got == want, gid
    discs = [a for a in ax.patches + ax.artists if a.get_gid() == "disc"]
    assert sorted(round(2 * c.get_radius(), 9) for c in discs) == sorted(r.tolist())
    links = len(mutual) + len(oneway)
    assert ax.get_title().startswith(f"Communication graph: {links} links")


def test_a_centralised_scenario_has_no_graph_to_draw() -> None:
    with pytest.raises(ArgumentError, match="centralised"):
        plot_communication(load_scenario("paper-exp2"))
