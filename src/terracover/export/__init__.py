"""Exports of scenarios to other platforms: :func:`export_robotarium` writes a Robotarium script.

See ``docs/robotarium.md``.
"""

from terracover.export.robotarium import (
    RobotariumExport,
    RobotariumOptions,
    export_robotarium,
    write_robotarium,
)

__all__ = ["RobotariumExport", "RobotariumOptions", "export_robotarium", "write_robotarium"]
