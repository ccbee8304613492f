"""Control: the coverage input (eq. 3), the safety filter (eq. 4) and the online controller.

:class:`Controller` is the loop body everything that closes a loop calls: poses in, safe
commands (:class:`Command`) out. The parts it is built from are here too, for use on their own.
"""

from terracover.control.alpha import Alpha, Cubic, Linear
from terracover.control.controller import Command, Controller
from terracover.control.coverage import ControllerConfig, coverage_input, gains
from terracover.control.filter import FilterConfig, FilterOutput, SafetyFilter

__all__ = [
    "Alpha",
    "Command",
    "Controller",
    "ControllerConfig",
    "Cubic",
    "FilterConfig",
    "FilterOutput",
    "Linear",
    "SafetyFilter",
    "coverage_input",
    "gains",
]
