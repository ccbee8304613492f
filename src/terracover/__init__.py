"""terracover: heterogeneous multi-robot coverage control on multi-terrain domains.

Implements "Heterogeneous Coverage Control with Mobility-Based Operating Regions": terrains and
accessible domains (Section II), mobility-constrained Voronoi partitions and the coverage
controller (Section III, eq. 1-3), and the control-barrier-function safety filter (Section IV,
eq. 4). The numerics never import matplotlib; plotting lives in :mod:`terracover.viz`.

The package's names are imported on first use (PEP 562), so that ``import terracover`` (and the
command line's start, which installs its Ctrl-C handling first) is quick; ``terracover.X``
works as if each were imported here.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from terracover.errors import (
    ArgumentError,
    ExpressionError,
    OutputError,
    PartitionError,
    PlacementError,
    SafetyFilterError,
    ScenarioError,
    StudyError,
    TerracoverError,
    TerrainError,
)

__version__ = "0.1.0"

if TYPE_CHECKING:
    from terracover.control import (
        Command,
        Controller,
        ControllerConfig,
        Cubic,
        FilterConfig,
        Linear,
        SafetyFilter,
    )
    from terracover.dynamics import (
        SingleIntegrator,
        Unicycle,
    )
    from terracover.expr import (
        parse_expression,
        parse_inequality,
    )
    from terracover.mission import (
        EventLog,
        EventsConfig,
    )
    from terracover.partition import (
        Partition,
        make_partitioner,
        partition,
    )
    from terracover.scenario import (
        RobotSpec,
        Scenario,
        builtin_names,
        load_scenario,
    )
    from terracover.simulate import (
        Recorder,
        Result,
        SimulationConfig,
        simulate,
        simulate_to,
        simulate_world,
    )
    from terracover.world.arena import (
        Arena,
    )
    from terracover.world.density import (
        CallableDensity,
        Gaussian,
        GaussianMixture,
        Uniform,
    )
    from terracover.world.raster_density import (
        RasterDensity,
    )
    from terracover.world.species import (
        Species,
    )
    from terracover.world.terrain import (
        TerrainSpec,
    )
    from terracover.world.world import (
        World,
        build_world,
    )

#: Where each lazily imported name lives.
_LAZY = {
    "Command": "terracover.control",
    "Controller": "terracover.control",
    "ControllerConfig": "terracover.control",
    "Cubic": "terracover.control",
    "FilterConfig": "terracover.control",
    "Linear": "terracover.control",
    "SafetyFilter": "terracover.control",
    "SingleIntegrator": "terracover.dynamics",
    "Unicycle": "terracover.dynamics",
    "parse_expression": "terracover.expr",
    "parse_inequality": "terracover.expr",
    "EventLog": "terracover.mission",
    "EventsConfig": "terracover.mission",
    "Partition": "terracover.partition",
    "make_partitioner": "terracover.partition",
    "partition": "terracover.partition",
    "RobotSpec": "terracover.scenario",
    "Scenario": "terracover.scenario",
    "builtin_names": "terracover.scenario",
    "load_scenario": "terracover.scenario",
    "Recorder": "terracover.simulate",
    "Result": "terracover.simulate",
    "SimulationConfig": "terracover.simulate",
    "simulate": "terracover.simulate",
    "simulate_to": "terracover.simulate",
    "simulate_world": "terracover.simulate",
    "Arena": "terracover.world.arena",
    "CallableDensity": "terracover.world.density",
    "Gaussian": "terracover.world.density",
    "GaussianMixture": "terracover.world.density",
    "Uniform": "terracover.world.density",
    "RasterDensity": "terracover.world.raster_density",
    "Species": "terracover.world.species",
    "TerrainSpec": "terracover.world.terrain",
    "World": "terracover.world.world",
    "build_world": "terracover.world.world",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'terracover' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


class _Package(types.ModuleType):
    """Keeps ``terracover.simulate`` and ``terracover.partition`` the functions.

    Importing a submodule sets it as an attribute of its package; for the two submodules named
    like the function they define, the function is kept instead (as eager imports did).
    """

    def __setattr__(self, name: str, value: object) -> None:
        if isinstance(value, types.ModuleType) and _LAZY.get(name) == value.__name__:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__all__ = [
    "Arena",
    "ArgumentError",
    "CallableDensity",
    "Command",
    "Controller",
    "ControllerConfig",
    "Cubic",
    "EventLog",
    "EventsConfig",
    "ExpressionError",
    "FilterConfig",
    "Gaussian",
    "GaussianMixture",
    "Linear",
    "OutputError",
    "Partition",
    "PartitionError",
    "PlacementError",
    "RasterDensity",
    "Recorder",
    "Result",
    "RobotSpec",
    "SafetyFilter",
    "SafetyFilterError",
    "Scenario",
    "ScenarioError",
    "SimulationConfig",
    "SingleIntegrator",
    "Species",
    "StudyError",
    "TerracoverError",
    "TerrainError",
    "TerrainSpec",
    "Unicycle",
    "Uniform",
    "World",
    "__version__",
    "build_world",
    "builtin_names",
    "load_scenario",
    "make_partitioner",
    "parse_expression",
    "parse_inequality",
    "partition",
    "simulate",
    "simulate_to",
    "simulate_world",
]
