"""Simulation: scenarios (worlds, robot, LiDAR, people) and the sample 3D room (``sample``)."""

from mapyard.sim.config import ScenarioError
from mapyard.sim.scenario import Scenario, load_scenario
from mapyard.sim.simulator import SimRecord, Simulator

__all__ = ["Scenario", "ScenarioError", "SimRecord", "Simulator", "load_scenario"]
