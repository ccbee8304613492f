"""Fixtures of the scenario tests (the shared inputs are in ``scenario_cases.py``)."""

from __future__ import annotations

import pytest
from scenario_cases import BASE, load_checked

from terracover.scenario import Scenario


@pytest.fixture(scope="session")
def base_scenario() -> Scenario:
    return load_checked(BASE)
