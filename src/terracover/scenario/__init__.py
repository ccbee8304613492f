"""Scenario files: reading, validating and writing deployments.

A scenario (YAML, see ``docs/scenarios.md``) gives the arena, the terrains, the species, the
density, the team and every setting of the controller, the filter and the run.
:func:`load_scenario` reads one (a file or a built-in name) into a :class:`Scenario`; every
error names the file, line, column and key path.
"""

from terracover.scenario.keys import SECTIONS, Section, setting_paths
from terracover.scenario.limits import LABEL_PATTERN, LIMITS, NAME_PATTERN
from terracover.scenario.load import builtin_names, dump_scenario, load_scenario, scenario_from_text
from terracover.scenario.model import RobotSpec, Scenario, check_separation, density_to_data
from terracover.scenario.parse import parse_scenario

__all__ = [
    "LABEL_PATTERN",
    "LIMITS",
    "NAME_PATTERN",
    "SECTIONS",
    "RobotSpec",
    "Scenario",
    "Section",
    "builtin_names",
    "check_separation",
    "density_to_data",
    "dump_scenario",
    "load_scenario",
    "parse_scenario",
    "scenario_from_text",
    "setting_paths",
]
