"""The code of an exported Robotarium script (``terracover export robotarium``).

Everything between the ``# >>> script`` and ``# <<< script`` markers below is copied verbatim
into the generated file, after its plain import block and its data (the ``EXPERIMENT`` dict and
the emitted terrain-barrier functions). It must therefore import nothing but numpy, scipy,
shapely (2.0+), the Robotarium's ``rps`` package and the standard library's ``os`` and
``time``, and must run on the Robotarium's Python as well as on the simulator on PyPI.

terracover imports this module too (its tests check the partition and the QP here against
terracover's own), without the simulator; the script imports the simulator plainly.
See ``docs/robotarium.md`` for what the script does and why.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
import shapely
from scipy.special import ndtr

# The generated script imports the simulator plainly (import rps.robotarium as robotarium, ...).
# terracover never imports it (nor matplotlib, which it imports): here they are placeholders,
# so only the partition, the filters and the scaling of this module can be used, not main().
robotarium: Any = None
barrier_certificates: Any = None
transformations: Any = None

# >>> script
# The simulator on PyPI (robotarium-python-simulator 0.0.0) and the current one (GitHub, 2.x)
# name their barrier certificates differently; pick at import time.
CURRENT_API = hasattr(barrier_certificates, "create_si_barrier_certificate_with_boundary")

_INV_SQRT_2PI = 1.0 / np.sqrt(2.0 * np.pi)


# ------------------------------------------------------------------------------ density moments


def _gaussian_terms(density: dict) -> list:
    """Per Gaussian component: weight, means, and its conditional decomposition.

    ``phi(x, y) = N(y; mu_y, s_y^2) N(x; m(y), s^2)`` with ``m(y) = mu_x + beta (y - mu_y)``.
    """
    terms = []
    for weight, mean, cov in density["components"]:
        sxx, sxy, syy = cov[0][0], cov[0][1], cov[1][1]
        det = sxx * syy - sxy * sxy
        terms.append((weight, mean[0], mean[1], np.sqrt(syy), sxy / syy, np.sqrt(det / syy)))
    return terms


def x_primitives(
    density: dict,
    terms: list,
    x: np.ndarray,
    y: np.ndarray,
    ax: np.ndarray,
    ay: np.ndarray,
) -> np.ndarray:
    """``F`` of shape ``(6, *x.shape)`` with ``dF_k/dx = w_k phi``, ``w = 1, x, y, xx, xy, yy``.

    By Green's theorem ``int_V w_k phi dA`` is the boundary integral of ``F_k dy``. ``(ax, ay)``
    is one point per ring: right of a Gaussian's conditional mean, ``F`` is taken to vanish at
    ``x = +inf`` instead of ``-inf``, which keeps cells in the right tail accurate.
    """
    if density["kind"] == "uniform":
        d = x - ax
        d1 = d * (x + ax) * 0.5
        d2 = d * (x * x + x * ax + ax * ax) / 3.0
        return density["value"] * np.stack([d, d1, d * y, d2, d1 * y, d * y * y])
    out = np.zeros((6, *x.shape))
    for weight, mux, muy, sy, beta, s in terms:
        uy = (y - muy) / sy
        ny = weight * np.exp(-0.5 * uy * uy) * (_INV_SQRT_2PI / sy)
        m = mux + beta * (y - muy)
        t = (x - m) / s
        pdf = np.exp(-0.5 * t * t) * _INV_SQRT_2PI
        sign = np.where(ax - (mux + beta * (ay - muy)) > 0.0, -1.0, 1.0)
        cdf = sign * ndtr(sign * t)
        f0 = ny * cdf
        f1 = ny * (m * cdf - s * pdf)
        out[0] += f0
        out[1] += f1
        out[2] += y * f0
        out[3] += ny * ((m * m + s * s) * cdf - s * (m + x) * pdf)
        out[4] += y * f1
        out[5] += y * y * f0
    return out


def _polygons(geoms: np.ndarray) -> tuple:
    """The non-empty polygons in ``geoms`` (parts of collections too) and their row."""
    polys, owner = [np.empty(0, dtype=object)], [np.empty(0, dtype=np.intp)]
    current, index = geoms, np.arange(len(geoms))
    while len(current):
        kind = shapely.get_type_id(current)
        full = ~shapely.is_empty(current)
        solid = full & (kind == 3)
        polys.append(current[solid])
        owner.append(index[solid])
        multi = full & np.isin(kind, (6, 7))  # MultiPolygon, GeometryCollection
        if not multi.any():
            break
        parts, j = shapely.get_parts(current[multi], return_index=True)
        current, index = parts, index[multi][j]
    return np.concatenate(polys), np.concatenate(owner)


def polygon_moments(
    geoms: np.ndarray, density: dict, terms: list, max_edge: float, rule: tuple
) -> np.ndarray:
    """``(k, 6)``: integrals of ``phi`` times ``1, x, y, xx, xy, yy`` over each geometry.

    Green's theorem on every ring of every polygon; each edge is split into sub-edges no longer
    than ``max_edge``, each integrated with the Gauss-Legendre ``rule = (nodes, weights)`` on
    ``[0, 1]``. Lines, points and empty geometries give zeros.
    """
    out = np.zeros((len(geoms), 6))
    polys, owner = _polygons(geoms)
    if len(polys) == 0:
        return out
    rings, ring_poly = shapely.get_rings(polys, return_index=True)
    hole = np.zeros(len(rings), dtype=bool)
    hole[1:] = ring_poly[1:] == ring_poly[:-1]  # get_rings lists each exterior first
    coords, ring_of = shapely.get_coordinates(rings, return_index=True)
    anchor = coords[np.searchsorted(ring_of, np.arange(len(rings)))]
    step = np.diff(coords, axis=0)
    edge = np.flatnonzero((ring_of[1:] == ring_of[:-1]) & (step[:, 1] != 0.0))
    ring = ring_of[edge]
    x0, y0 = coords[edge, 0], coords[edge, 1]
    dx, dy = step[edge, 0], step[edge, 1]
    # A ring integrates to its orientation times the integral over its inside; holes subtract.
    area = np.bincount(ring, (x0 - anchor[ring, 0] + 0.5 * dx) * dy, minlength=len(rings))
    sign = np.where(area < 0.0, -1.0, 1.0) * np.where(hole, -1.0, 1.0)
    n = np.maximum(np.ceil(np.hypot(dx, dy) / max_edge), 1.0).astype(np.intp)
    sub = np.repeat(np.arange(len(edge)), n)
    local = np.arange(len(sub)) - np.repeat(np.cumsum(n) - n, n)
    nodes, weights = rule
    t = (local[:, None] + nodes[None, :]) / n[sub][:, None]
    x = x0[sub][:, None] + t * dx[sub][:, None]
    y = y0[sub][:, None] + t * dy[sub][:, None]
    ring = ring[sub]
    f = x_primitives(density, terms, x, y, anchor[ring, 0:1], anchor[ring, 1:2])
    contrib = (f @ weights) * (dy[sub] * sign[ring] / n[sub])
    where = owner[ring_poly[ring]]
    for k in range(6):
        out[:, k] = np.bincount(where, contrib[k], minlength=len(geoms))
    return out


# ------------------------------------------------------------------------------ Voronoi cells


def _halfplane_cell(sites: np.ndarray, i: int, box: tuple) -> shapely.Geometry:
    """The Voronoi cell of ``sites[i]`` in ``box``: the box clipped by every bisector."""
    xmin, ymin, xmax, ymax = box
    poly = np.array([[xmin, ymin], [xmax, ymin], [xmax, ymax], [xmin, ymax]])
    scale = max(xmax - xmin, ymax - ymin)
    p = sites[i]
    for j in range(len(sites)):
        d = sites[j] - p
        if j == i or np.hypot(d[0], d[1]) < 1e-12:
            continue
        s = (poly - 0.5 * (p + sites[j])) @ d  # keep s <= 0: nearer p than sites[j]
        s[np.abs(s) <= 1e-13 * scale * np.hypot(d[0], d[1])] = 0.0
        if (s <= 0.0).all():
            continue
        nxt, s_nxt = np.roll(poly, -1, axis=0), np.roll(s, -1)
        keep = s <= 0.0
        cross = ((s < 0.0) & (s_nxt > 0.0)) | ((s > 0.0) & (s_nxt < 0.0))
        frac = np.where(cross, s / np.where(cross, s - s_nxt, 1.0), 0.0)
        hit = poly + frac[:, None] * (nxt - poly)
        both = np.concatenate([poly[:, None], hit[:, None]], axis=1).reshape(-1, 2)
        poly = both[np.column_stack([keep, cross]).ravel()]
    return shapely.convex_hull(shapely.multipoints(poly))


def voronoi_cells(sites: np.ndarray, extent: shapely.Geometry) -> np.ndarray:
    """Voronoi cells of ``sites`` ``(n, 2)`` covering the box ``extent``, one per site, in order.

    GEOS's diagram is checked (every vertex of a cell is no farther from its site than from any
    other, and the cells tile the box) and replaced, where wrong, by half-plane clipping: GEOS
    can return overlapping cells for cocircular sites.
    """
    n = len(sites)
    if n == 1:
        return np.array([extent], dtype=object)
    box = extent.bounds
    try:
        cells = shapely.get_parts(
            shapely.voronoi_polygons(shapely.multipoints(sites), extend_to=extent)
        )
        holds = shapely.contains_xy(cells[:, None], sites[None, :, 0], sites[None, :, 1])
        if len(cells) == n and (holds.sum(axis=0) == 1).all() and (holds.sum(axis=1) == 1).all():
            cells = cells[np.argmax(holds, axis=0)]
            if _is_voronoi(cells, sites, extent):
                return cells
    except shapely.errors.GEOSException:
        pass
    return np.array([_halfplane_cell(sites, i, box) for i in range(n)], dtype=object)


def _is_voronoi(cells: np.ndarray, sites: np.ndarray, extent: shapely.Geometry) -> bool:
    if not shapely.is_valid(cells).all():
        return False
    if abs(float(shapely.area(cells).sum()) - extent.area) > 1e-9 * extent.area:
        return False
    coords, owner = shapely.get_coordinates(cells, return_index=True)
    gap = coords[:, None, :] - sites[None, :, :]
    dist = np.hypot(gap[..., 0], gap[..., 1])
    slack = 1e-9 * max(extent.bounds[2] - extent.bounds[0], extent.bounds[3] - extent.bounds[1])
    return bool((dist[np.arange(len(coords)), owner] <= dist.min(axis=1) + slack).all())


# ------------------------------------------------------------------------------ the partition


class Coverage:
    """Mobility-constrained Voronoi cells of the robots and their density moments.

    ``capable`` cells (default): every point goes to the nearest robot among those whose
    accessible domain holds it, i.e. one Voronoi diagram per *piece* (terrain components reached
    by the same robots), clipped to the piece. ``paper`` cells: the team's Voronoi cell of each
    robot clipped to its own accessible domain.
    """

    def __init__(self, experiment: dict) -> None:
        self.density = experiment["density"]
        self.terms = _gaussian_terms(self.density) if self.density["kind"] != "uniform" else []
        self.max_edge = experiment["quadrature"]["max_edge"]
        nodes, weights = np.polynomial.legendre.leggauss(experiment["quadrature"]["order"])
        self.rule = (0.5 * (nodes + 1.0), 0.5 * weights)
        self.definition = experiment["partition"]
        components = [shapely.make_valid(shapely.from_wkt(c[2])) for c in experiment["components"]]
        domains = experiment["domains"]
        robots = experiment["robots"]
        self.n = len(robots)
        reach = np.zeros((self.n, len(components)), dtype=bool)
        for i, robot in enumerate(robots):
            reach[i, list(domains[robot[1]]["components"])] = True
        if self.definition == "capable":
            groups: dict = {}
            for a in range(len(components)):
                who = tuple(np.flatnonzero(reach[:, a]))
                if who:
                    groups.setdefault(who, []).append(a)
            self.pieces = []
            for who, atoms in groups.items():
                piece = shapely.unary_union([components[a] for a in atoms])
                shapely.prepare(piece)
                self.pieces.append((piece, np.array(who, dtype=np.intp)))
        else:
            own = [shapely.unary_union([components[a] for a in d["components"]]) for d in domains]
            self.own = np.array([own[robot[1]] for robot in robots], dtype=object)
        xmin, xmax, ymin, ymax = experiment["arena"]
        pad = max(xmax - xmin, ymax - ymin)
        self.extent = shapely.box(xmin - pad, ymin - pad, xmax + pad, ymax + pad)

    def cells(self, points: np.ndarray) -> tuple:
        """``(fragments, owner)``: pieces of cells and the robot each belongs to."""
        if self.definition == "capable":
            frags, owner = [], []
            for piece, who in self.pieces:
                cells = voronoi_cells(points[who], self.extent)
                inside = shapely.within(cells, piece)
                cells[~inside] = shapely.intersection(cells[~inside], piece)
                frags.append(cells)
                owner.append(who)
            return np.concatenate(frags), np.concatenate(owner)
        cells = shapely.intersection(voronoi_cells(points, self.extent), self.own)
        return cells, np.arange(self.n)

    def __call__(self, points: np.ndarray) -> tuple:
        """Each robot's cell mass ``(n,)``, centroid ``(n, 2)`` and locational cost ``(n,)``.

        A robot whose cell holds no density mass gets its own position as centroid.
        """
        frags, owner = self.cells(points)
        mom = polygon_moments(frags, self.density, self.terms, self.max_edge, self.rule)
        sums = np.stack([np.bincount(owner, mom[:, k], minlength=self.n) for k in range(6)])
        mass, first = sums[0], sums[1:3].T
        empty = mass <= 1e-14 * max(float(mass.sum()), 1e-300)
        centroid = points.copy()
        centroid[~empty] = first[~empty] / mass[~empty, None]
        cost = sums[3] + sums[5] - 2.0 * np.einsum("ij,ij->i", points, first)
        cost = cost + mass * np.einsum("ij,ij->i", points, points)
        return mass, centroid, np.maximum(cost, 0.0)


# ------------------------------------------------------------------------------ terrain barriers


def alpha(kind_and_value: tuple, h: np.ndarray) -> np.ndarray:
    """The class-K function of the barrier condition: ``c h^3`` or ``gamma h``."""
    kind, value = kind_and_value
    return value * h**3 if kind == "cubic" else value * h


class TerrainFilter:
    """Keeps every robot's body on its accessible domain, one QP per robot.

    The robot is steered through its look-ahead point ``q`` (the single-integrator point of the
    si-to-uni mapping). For each constraint ``g >= 0`` of its accessible domain the barrier is

        h(q) = g(q) - r |grad g(q)| - M r^2 / 2,    r = projection distance + body radius + buffer

    where ``M`` bounds the downward curvature of ``g`` (exact for polynomials of degree <= 2):
    ``h(q) >= 0`` implies ``g >= 0`` on the whole disc of radius ``r`` around ``q``, which holds
    the robot's body (within ``projection distance + body radius`` of ``q``). Each constraint
    gives the row ``grad h . u >= max(-alpha(h), -h / dt + dt M_h v^2 / 2)``.
    """

    def __init__(self, experiment: dict) -> None:
        self.alpha = experiment["alpha"]
        self.dt = experiment["time_step"]
        self.vmax = experiment["speed_limit"]
        self.r = experiment["terrain_margin"]
        constraints = experiment["constraints"]
        self.groups = []
        by_domain: dict = {}
        for i, robot in enumerate(experiment["robots"]):
            by_domain.setdefault(robot[1], []).append(i)
        for d, who in sorted(by_domain.items()):
            rows = [constraints[k] for k in experiment["domains"][d]["constraints"]]
            if rows:
                self.groups.append((np.array(who, dtype=np.intp), rows))
        self.width = max((len(rows) for _, rows in self.groups), default=0)
        self.n = len(experiment["robots"])

    def rows(self, points: np.ndarray) -> tuple:
        """``(A, b, h, mask)``: rows ``A[i, k] . u >= b[i, k]``, barrier values, which exist."""
        a = np.zeros((self.n, self.width, 2))
        b = np.zeros((self.n, self.width))
        h = np.full((self.n, self.width), np.inf)
        mask = np.zeros((self.n, self.width), dtype=bool)
        r = self.r
        for who, constraints in self.groups:
            x, y = points[who, 0], points[who, 1]
            for k, c in enumerate(constraints):
                g, gx, gy, gxx, gxy, gyy = c["function"](x, y)
                norm = np.maximum(np.hypot(gx, gy), 1e-12)
                hk = g - r * norm - 0.5 * c["curvature"] * r * r
                # grad |grad g| = Hess g . grad g / |grad g|
                a[who, k, 0] = gx - r * (gxx * gx + gxy * gy) / norm
                a[who, k, 1] = gy - r * (gxy * gx + gyy * gy) / norm
                discrete = -hk / self.dt + 0.5 * self.dt * c["step_curvature"] * self.vmax**2
                b[who, k] = np.maximum(-alpha(self.alpha, hk), discrete)
                h[who, k] = hk
                mask[who, k] = True
        return a, b, h, mask

    def __call__(self, points: np.ndarray, u_hat: np.ndarray) -> tuple:
        """The admissible velocities ``(n, 2)`` nearest ``u_hat``, the rows, and held robots."""
        rows = self.rows(points)
        a, b, _, mask = rows
        u = np.array(u_hat, dtype=float)
        held = np.zeros(self.n, dtype=bool)
        for i in range(self.n):
            live = mask[i]
            best = None
            if np.isfinite(a[i, live]).all() and np.isfinite(b[i, live]).all():
                best = closest_admissible(u_hat[i], a[i, live], b[i, live], self.vmax)
            if best is None:  # infeasible, or g undefined here: standing still keeps h
                u[i] = 0.0
                held[i] = True
            else:
                u[i] = best
        return u, rows, held

    def guard(self, rows: tuple, u_terrain: np.ndarray, u_after: np.ndarray) -> tuple:
        """Re-impose the terrain rows on the velocities the collision certificate returned.

        A robot whose certified velocity breaks one of its rows is slowed along that velocity
        until the rows hold, or, if slowing cannot restore them, given its terrain velocity back.
        Returns the velocities and which robots were corrected.
        """
        a, b, _, mask = rows
        out = np.array(u_after, dtype=float)
        fixed = np.zeros(self.n, dtype=bool)
        for i in range(self.n):
            live = mask[i]
            if not live.any() or not np.isfinite(b[i, live]).all():
                continue
            ai, bi = a[i, live], b[i, live]
            tol = 1e-9 * max(1.0, float(np.abs(bi).max()))
            lhs = ai @ out[i]
            bad = lhs < bi - tol
            if not bad.any():
                continue
            fixed[i] = True
            scale = 0.0
            if (bi[bad] <= 0.0).all():
                scale = float(np.clip((bi[bad] / lhs[bad]).min(), 0.0, 1.0))
            candidate = scale * out[i]
            out[i] = candidate if ((ai @ candidate) >= bi - tol).all() else u_terrain[i]
        return out, fixed


def closest_admissible(
    u_hat: np.ndarray, a: np.ndarray, b: np.ndarray, vmax: float
) -> np.ndarray | None:
    """``argmin |u - u_hat|^2`` subject to ``a u >= b`` (rows) and ``|u| <= vmax``, or ``None``.

    In the plane the optimum has at most two active constraints, so it is one of: ``u_hat``,
    ``u_hat`` scaled onto the speed circle, a projection onto one row's line, a crossing of two
    lines, or a crossing of a line with the circle. All are built and the feasible one nearest
    ``u_hat`` is returned (exact up to rounding; ``None`` if none is feasible).
    """
    speed = float(np.hypot(u_hat[0], u_hat[1]))
    if speed <= vmax and (a @ u_hat >= b).all():
        return u_hat  # the usual case: nothing to correct
    norms = np.hypot(a[:, 0], a[:, 1])
    live = norms > 1e-12
    if (~live & (b > 0.0)).any():
        return None
    a, b = a[live] / norms[live, None], b[live] / norms[live]
    candidates = [u_hat]
    if speed > vmax:
        candidates.append(u_hat * (vmax / speed))
    for k in range(len(b)):
        candidates.append(u_hat + (b[k] - a[k] @ u_hat) * a[k])
        if abs(b[k]) <= vmax:
            foot, half = b[k] * a[k], np.sqrt(vmax * vmax - b[k] * b[k])
            along = np.array([-a[k, 1], a[k, 0]])
            candidates.extend([foot + half * along, foot - half * along])
        for j in range(k):
            pair = a[[j, k]]
            if abs(np.linalg.det(pair)) > 1e-12:
                candidates.append(np.linalg.solve(pair, b[[j, k]]))
    c = np.array(candidates)
    tol = 1e-9 * max(1.0, speed, vmax)
    ok = ((c @ a.T) >= b - tol).all(axis=1) & (np.hypot(c[:, 0], c[:, 1]) <= vmax + tol)
    if not ok.any():
        return None
    cost = np.where(ok, ((c - u_hat) ** 2).sum(axis=1), np.inf)
    return c[int(np.argmin(cost))]


# ------------------------------------------------------------------------------ unicycles


def actuator_limits(r: object) -> tuple:
    """``(v_max, omega_max, wheel_max, wheel_radius, base_length)`` of the Robotarium object."""
    names = (
        "max_linear_velocity",
        "max_angular_velocity",
        "max_wheel_velocity",
        "wheel_radius",
        "base_length",
    )
    return tuple(float(getattr(r, name.upper(), None) or getattr(r, name)) for name in names)


def scale_uniformly(dxu: np.ndarray, limits: tuple) -> np.ndarray:
    """Scale each robot's ``(v, omega)`` by one factor so that no actuator limit is exceeded.

    Clipping ``v`` and ``omega`` (or the two wheels) separately would turn the direction the
    look-ahead point moves in; one factor per robot keeps it (the point's velocity is linear in
    ``(v, omega)``) and only slows the robot. A 0.5 % reserve keeps rounding below the limits.
    """
    vmax, wmax, wheel_max, wheel_radius, base_length = limits
    v, w = dxu[0], dxu[1]
    wheel = (np.abs(v) + 0.5 * base_length * np.abs(w)) / wheel_radius
    need = np.maximum.reduce([np.abs(v) / vmax, np.abs(w) / wmax, wheel / wheel_max])
    return dxu / np.maximum(need / 0.995, 1.0)


def robotarium_api(experiment: dict) -> tuple:
    """``(certificate, si_to_uni, uni_to_si_states)`` for the installed simulator."""
    arena = np.array(experiment["arena"], dtype=float)
    options = {
        "barrier_gain": float(experiment["barrier_gain"]),
        "safety_radius": float(experiment["safety_radius"]),
        "magnitude_limit": float(experiment["speed_limit"]),
        "boundary_points": arena,
    }
    distance = float(experiment["projection_distance"])
    if CURRENT_API:
        certificate = barrier_certificates.create_si_barrier_certificate_with_boundary(**options)
        si_to_uni, uni_to_si_states = transformations.create_si_to_uni_mapping(
            projection_distance=distance
        )
    else:
        make = barrier_certificates.create_single_integrator_barrier_certificate_with_boundary
        certificate = make(**options)
        # No angular-velocity clip here: scale_uniformly limits (v, omega) without turning them.
        si_to_uni, uni_to_si_states = transformations.create_si_to_uni_mapping(
            projection_distance=distance, angular_velocity_limit=1e6
        )
    return certificate, si_to_uni, uni_to_si_states


def draw_terrain(r: object, experiment: dict) -> None:
    """Shade the terrain components on the simulator's figure (projected onto the testbed)."""
    axes = getattr(r, "axes", None) or getattr(r, "_axes_handle", None)
    if axes is None or isinstance(axes, list):
        return
    colours: dict = {}
    palette = ("#c9b37e", "#5b8fc9", "#8fbf7a", "#b07aa1", "#e0a458", "#9c9c9c")
    for _name, terrain, wkt in experiment["components"]:
        colour = colours.setdefault(terrain, palette[len(colours) % len(palette)])
        for poly in shapely.get_parts(shapely.from_wkt(wkt)):
            x, y = poly.exterior.xy
            axes.fill(x, y, color=colour, alpha=0.35, zorder=0, linewidth=0)


# ------------------------------------------------------------------------------ main loop


def main(experiment: dict) -> None:
    """Run the coverage experiment on the Robotarium (or its simulator).

    Environment: ``TERRACOVER_HEADLESS=1`` runs without a figure and as fast as possible;
    ``TERRACOVER_FAST=1`` draws the figure but skips the real-time wait and the current
    simulator's initialization phase;
    ``TERRACOVER_POSES=path.npy`` saves the poses seen, an array ``(3, N, iterations + 1)``.
    """
    headless = os.environ.get("TERRACOVER_HEADLESS", "") not in ("", "0")
    fast = headless or os.environ.get("TERRACOVER_FAST", "") not in ("", "0")
    robots = experiment["robots"]
    n = len(robots)
    gains = np.array([robot[5] for robot in robots], dtype=float)
    start = np.array([[robot[2] for robot in robots], [robot[3] for robot in robots]])
    start = np.vstack([start, [[robot[4] for robot in robots]]])
    kwargs = {
        "number_of_robots": n,
        "show_figure": not headless,
        "sim_in_real_time": not fast,
        "initial_conditions": start.copy(),  # the simulator on PyPI keeps (and moves) this array
    }
    if CURRENT_API and fast:
        kwargs["skip_initialization"] = True
    r = robotarium.Robotarium(**kwargs)
    if not headless:
        draw_terrain(r, experiment)
    certificate, si_to_uni, uni_to_si_states = robotarium_api(experiment)
    limits = actuator_limits(r)
    coverage = Coverage(experiment)
    terrain = TerrainFilter(experiment)
    ids = np.arange(n)

    poses = []
    costs = []
    worst_h = np.inf
    guarded = held = 0
    busy = []
    for _ in range(experiment["iterations"]):
        x = np.array(r.get_poses(), dtype=float)  # a copy: the PyPI simulator hands out its own
        poses.append(x)
        tic = time.perf_counter()
        points = np.asarray(uni_to_si_states(x), dtype=float)  # look-ahead points, 2 x N
        _, centroid, cost = coverage(points.T)
        costs.append(float(cost.sum()))
        u_hat = -gains[:, None] * (points.T - centroid)  # paper eq. (3)
        u, rows, stopped = terrain(points.T, u_hat)  # terrain barriers first ...
        dxi = certificate(np.array(u.T), points)  # ... then collisions and the arena boundary
        dxi, fixed = terrain.guard(rows, u, np.asarray(dxi, dtype=float).T)
        dxu = scale_uniformly(np.asarray(si_to_uni(np.array(dxi.T), x), dtype=float), limits)
        busy.append(time.perf_counter() - tic)
        if rows[3].any():
            worst_h = min(worst_h, float(np.min(rows[2][rows[3]])))
        guarded += int(fixed.sum())
        held += int(stopped.sum())
        r.set_velocities(ids, dxu)
        r.step()
    poses.append(np.array(r.get_poses(), dtype=float))

    path = os.environ.get("TERRACOVER_POSES")
    if path:
        np.save(path, np.stack(poses, axis=2))
    steps = experiment["iterations"]
    print(f"terracover: {experiment['scenario']}, {n} robots, {steps} iterations")
    if costs:
        print(f"terracover: locational cost {costs[0]:.6g} -> {costs[-1]:.6g}")
        print(
            f"terracover: control step {1e3 * np.mean(busy):.1f} ms mean, "
            f"{1e3 * np.max(busy):.1f} ms max at iteration {int(np.argmax(busy))} (the "
            "Robotarium steps every 33 ms)"
        )
    print(
        f"terracover: smallest terrain barrier value {worst_h:.4g} (>= 0: every body on its "
        f"terrain); {guarded} terrain re-impositions after the collision certificate; "
        f"{held} infeasible terrain QPs (robot held)"
    )
    end = getattr(r, "call_at_scripts_end", None) or r.debug
    end()


# <<< script
