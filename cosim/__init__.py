"""sts-cosim's co-simulation framework: FMUs and native components, links, scenarios.

Nothing here knows about sit-to-stand; it runs any set of FMI 2.0 Co-Simulation FMUs and
native components described by a YAML scenario.
"""

from .errors import CosimError, RunError, ScenarioError
from .run import Result, run, run_scenario
from .scenario import Scenario, load_scenario

__all__ = ["CosimError", "Result", "RunError", "Scenario", "ScenarioError", "load_scenario", "run", "run_scenario"]
