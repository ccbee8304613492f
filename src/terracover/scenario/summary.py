"""The one-screen summary printed by ``terracover check``."""

from __future__ import annotations

from collections import Counter

from terracover.scenario.model import Scenario

__all__ = ["describe"]


def _frame_lines(scenario: Scenario) -> list[str]:
    """A geographic site's frame: where x = y = 0 is, and in which projection."""
    frame = scenario.frame
    if frame is None:
        return []
    lon, lat = frame.origin
    return [f"frame {frame.crs} ({frame.projected}), origin lon {lon:.7g}, lat {lat:.7g}"]


def describe(scenario: Scenario) -> str:
    """Validate the scenario's world and team and describe them in a few lines.

    Raises
    ------
    ScenarioError
        As loading the world or locating the team would, or a robot starting where ``run``
        would refuse it (outside its barriers' safe set: a unicycle's margin, a synthesised
        barrier's band, too close to another robot), located at the robot's entry.
    """
    world = scenario.world
    access = scenario.locate_team()
    _check_starts(scenario)
    a = world.arena
    lines = [
        f"scenario {scenario.name}: valid ({scenario.source})",
        f"arena [{a.xmin:g}, {a.xmax:g}] x [{a.ymin:g}, {a.ymax:g}] m, "
        f"boundary tolerance {world.tolerance:g} m",
        *_frame_lines(scenario),
        "terrains:",
    ]
    for t in world.terrains:
        kind = {"rest": "rest of the arena", "map": "from a map"}.get(
            t.kind, f"{len(t.regions)} region(s)"
        )
        comps = ", ".join(f"{c.name} ({c.area:.4f} m^2)" for c in t.components)
        lines.append(f"  {t.name}: {kind}, area {t.area:.4f} m^2; components: {comps}")
    lines.append("species and their accessible domains:")
    for s in world.species:
        doms = [d for d in world.domains if d.species == s.name]
        parts = []
        for d in doms:
            if d.constraints is None:
                barrier = _synthesised(scenario, d.index)
            elif not d.constraints:
                barrier = "walls only"
            else:
                barrier = "; ".join(c.text for c in d.constraints)
            parts.append(f"{d.name} ({d.area:.4f} m^2; barrier: {barrier})")
        lines.append(f"  {s.name} (terrains {', '.join(s.terrains)}): " + ", ".join(parts))
    counts = Counter(
        zip(scenario.species_of_team, (world.domains[int(k)].name for k in access), strict=True)
    )
    lines.append(f"team: {len(scenario.team)} robots")
    for (sp, dom), k in counts.items():
        lines.append(f"  {k} x {sp} in {dom}")
    sim = scenario.simulation
    f = scenario.filter
    collisions = "on" if f.collisions else "off"
    lines.append(f"dynamics: {scenario.dynamics.kind}; collisions {collisions}")
    lines.append(
        f"simulation: {sim.steps} steps of {sim.dt:g} s, partition {sim.definition}, "
        f"backend {sim.backend}; filter: speed limit {f.speed_limit:g} m/s, combine {f.combine}, "
        f"walls {'on' if f.walls else 'off'}"
    )
    ev = scenario.events
    if ev.enabled:
        drawn = "its own density" if ev.density is not None else "phi"
        lines.append(
            f"events: {ev.rate:g}/s from {drawn} (seed {ev.seed}), radius {ev.radius:g} m, "
            f"dispatch {ev.dispatch}, service {ev.service_time:g} s"
        )
    return "\n".join(lines)


def _check_starts(scenario: Scenario) -> None:
    """The start check of ``terracover run``: the controller's, so that the two agree."""
    from terracover.control.controller import Controller
    from terracover.errors import PlacementError

    try:
        Controller(scenario)
    except PlacementError as exc:
        raise scenario.robot_error(exc) from None


def _synthesised(scenario: Scenario, domain: int) -> str:
    """The synthesised barrier's margin and what it gives up, as the filter would build it."""
    _, rep = scenario.filter.synthesise(scenario.world, domain, scenario.simulation.dt)
    return (
        f"synthesised, margin {rep.margin * 1e3:.2f} mm, smoothing {rep.smoothing * 1e3:.1f} mm, "
        f"area given up {rep.area_lost:.4f} m^2 ({100 * rep.area_lost / rep.area:.2f}%), "
        f"deepest point left outside h >= 0: {rep.deepest_lost * 1e3:.1f} mm inside"
    )
