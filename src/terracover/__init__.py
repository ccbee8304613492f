"""terracover: heterogeneous multi-robot coverage control on multi-terrain domains.

Implements "Heterogeneous Coverage Control with Mobility-Based Operating Regions": terrains and
accessible domains (Section II), mobility-constrained Voronoi partitions and the coverage
controller (Section III, eq. 1-3), and the control-barrier-function safety filter (Section IV,
eq. 4). The numerics never import matplotlib; plotting lives in :mod:`terracover.viz`.
"""

__version__ = "0.1.0"

from terracover.control import (
    Command,
    Controller,
    ControllerConfig,
    Cubic,
    FilterConfig,
    Linear,
    SafetyFilter,
)
from terracover.dynamics import SingleIntegrator, Unicycle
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
from terracover.expr import parse_expression, parse_inequality
from terracover.partition import Partition, make_partitioner, partition
from terracover.scenario import RobotSpec, Scenario, builtin_names, load_scenario
from terracover.simulate import Result, SimulationConfig, simulate, simulate_world
from terracover.world.arena import Arena
from terracover.world.density import CallableDensity, Gaussian, GaussianMixture, Uniform
from terracover.world.species import Species
from terracover.world.terrain import TerrainSpec
from terracover.world.world import World, build_world

__all__ = [
    "Arena",
    "ArgumentError",
    "CallableDensity",
    "Command",
    "Controller",
    "ControllerConfig",
    "Cubic",
    "ExpressionError",
    "FilterConfig",
    "Gaussian",
    "GaussianMixture",
    "Linear",
    "OutputError",
    "Partition",
    "PartitionError",
    "PlacementError",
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
    "simulate_world",
]
