"""The MuJoCo engine: the walking loop, its step records and events, and the scene it compiles."""

from bipedsim.engines.mujoco.loop import Simulation
from bipedsim.engines.mujoco.records import Event, RunResult, StepRecord, StopRules

__all__ = ["Event", "RunResult", "Simulation", "StepRecord", "StopRules"]
