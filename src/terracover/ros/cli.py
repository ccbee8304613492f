"""The ``terracover ros2`` and ``terracover ros2-sim`` commands (see docs/ros2.md).

:func:`add_commands` adds both parsers to the main command's subparsers. Nothing here imports
``rclpy``: the scenario, the team and every option are checked first, so that a refusal is
exit 2 with one line (:class:`~terracover.errors.TerracoverError`, mapped by the main command)
before any node or topic exists; only then is the node module imported.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import TYPE_CHECKING, Any

from terracover.errors import ArgumentError, PlacementError

if TYPE_CHECKING:
    from terracover.control.controller import Controller
    from terracover.scenario.model import Scenario

__all__ = ["add_commands", "controller_for", "namespaces"]

#: A ROS 2 namespace: ``/``-separated tokens of letters, digits and underscores.
_NAME = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")


def namespaces(fmt: str, n: int) -> list[str]:
    """Robot ``i``'s namespace ``fmt.format(i=i)`` for ``i < n``, each checked and with a ``/``.

    Raises
    ------
    ArgumentError
        A format that fails, gives an invalid name, or the same name to two robots.

    Examples
    --------
    >>> namespaces("robot_{i}", 2)
    ['/robot_0', '/robot_1']
    >>> namespaces("tb3_{i}", 1)
    ['/tb3_0']
    """
    try:
        names = [fmt.format(i=i) for i in range(n)]
    except (KeyError, IndexError, ValueError, AttributeError) as exc:
        raise ArgumentError(f"--namespace {fmt!r} does not format with i: {exc}") from None
    for name in names:
        if not _NAME.match(name):
            raise ArgumentError(f"--namespace {fmt!r} gives {name!r}, not a valid ROS 2 namespace")
    if n > 1 and len(set(names)) < n:
        raise ArgumentError(f"--namespace {fmt!r} gives two robots one name; use {{i}}")
    return ["/" + name.lstrip("/") for name in names]


def _positive(value: float, flag: str, zero: bool = False) -> float:
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero):
        need = "a finite number >= 0" if zero else "a positive finite number"
        raise ArgumentError(f"{flag} must be {need}, got {value!r}")
    return value


def controller_for(args: argparse.Namespace) -> tuple[Scenario, Controller]:
    """The scenario (its ``dt`` the period ``1 / --rate``) and its Controller, as ``run`` would.

    Raises
    ------
    ScenarioError, ArgumentError, TerracoverError
        What ``terracover run`` refuses, located at the robot's line for a bad start.
    """
    from terracover.cli import _scenario
    from terracover.control.controller import Controller
    from terracover.partition.warmup import compile_kernels, kernel_stages

    rate = _positive(args.rate, "--rate")
    scenario = _scenario(args).with_settings({"dt": 1.0 / rate})
    scenario.locate_team()
    try:
        ctrl = Controller(scenario)
    except PlacementError as exc:
        raise scenario.robot_error(exc) from None
    # Compiled before the first pose arrives, not inside the first tick (first run on a machine).
    limited = scenario.communication_radii is not None
    compile_kernels(kernel_stages(scenario.simulation.backend, ctrl.n, limited=limited))
    return scenario, ctrl


def _import_node(module: str) -> Any:
    import importlib

    try:
        return importlib.import_module(f"terracover.ros.{module}")
    except ImportError as exc:
        raise ArgumentError(
            f"this command needs ROS 2's Python client: pip install 'terracover[ros]' ({exc})"
        ) from None


def cmd_ros2(args: argparse.Namespace) -> int:
    """Run the bridge until SIGINT/SIGTERM; zero commands are sent to every robot on the way out."""
    _positive(args.stale, "--stale")
    scenario, ctrl = controller_for(args)
    names = namespaces(args.namespace, ctrl.n)
    if not args.frame or not _NAME.match(args.frame.strip("/")):
        raise ArgumentError(f"--frame must be a frame id such as map, got {args.frame!r}")
    bridge = _import_node("bridge")
    return int(bridge.run_bridge(scenario, ctrl, names, args))


def cmd_ros2_sim(args: argparse.Namespace) -> int:
    """Run the simulated team until SIGINT/SIGTERM."""
    _positive(args.noise, "--noise", zero=True)
    _positive(args.latency, "--latency", zero=True)
    if not (0.0 <= args.drop < 1.0):
        raise ArgumentError(f"--drop must be a probability in [0, 1), got {args.drop!r}")
    scenario, ctrl = controller_for(args)
    names = namespaces(args.namespace, ctrl.n)
    sim = _import_node("sim")
    return int(sim.run_sim(scenario, ctrl, names, args))


def add_commands(sub: Any) -> None:
    """Add ``ros2`` and ``ros2-sim`` to the main command's subparsers."""

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("scenario", help="scenario file (YAML) or built-in name, e.g. paper-exp2")
        p.add_argument("--team", help="CSV with header species,x,y: the robots' real starts")
        p.add_argument("--rate", type=float, default=30.0, help="loop rate in Hz (default 30)")
        p.add_argument(
            "--namespace",
            default="robot_{i}",
            metavar="FORMAT",
            help="robot i's namespace, FORMAT.format(i=i) (default robot_{i})",
        )
        p.add_argument(
            "--pose-type",
            choices=("odometry", "pose-stamped"),
            default="odometry",
            help="poses on /<ns>/odom (nav_msgs/Odometry, default) or /<ns>/pose (PoseStamped)",
        )
        p.add_argument(
            "--cmd-type",
            choices=("twist", "twist-stamped"),
            default="twist",
            help="commands on /<ns>/cmd_vel as geometry_msgs/Twist (default) or TwistStamped",
        )
        p.add_argument("--frame", default="map", help="the world frame id (default map)")
        p.add_argument(
            "--use-sim-time", action="store_true", help="follow /clock (ROS use_sim_time)"
        )

    p = sub.add_parser("ros2", help="drive a ROS 2 team: poses in, safe cmd_vel out")
    common(p)
    p.add_argument(
        "--stale",
        type=float,
        default=0.5,
        metavar="SECONDS",
        help="a pose older than this holds its robot (default 0.5)",
    )
    p.add_argument(
        "--sync",
        choices=("poses", "timer"),
        default="poses",
        help="tick as soon as every live robot's new pose is in, else at --rate (poses, "
        "default); or at --rate only (timer)",
    )
    p.set_defaults(func=cmd_ros2)

    p = sub.add_parser("ros2-sim", help="a simulated ROS 2 team for ros2 (demos, tests)")
    common(p)
    p.add_argument("--noise", type=float, default=0.0, metavar="STD", help="pose noise (m, rad)")
    p.add_argument("--latency", type=float, default=0.0, metavar="S", help="delay of each pose (s)")
    p.add_argument(
        "--drop", type=float, default=0.0, metavar="P", help="probability a pose is lost"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of noise and drops (default 0)")
    p.add_argument(
        "--cmd-timeout",
        type=float,
        default=0.5,
        metavar="S",
        help="a robot stops when its last command is older than this (default 0.5)",
    )
    p.set_defaults(func=cmd_ros2_sim)
