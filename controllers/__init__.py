"""Controller families, registered by the name a scenario's `controller.type` uses."""

from controllers.base import ControlInput, Controller
from controllers.hzd import HZDController
from controllers.passive import PassiveController
from controllers.routhian import RouthianController
from controllers.shs import SHSController
from controllers.symmetry import SymmetryController

CONTROLLERS: dict[str, type[Controller]] = {
    "passive": PassiveController,
    "hzd": HZDController,
    "symmetry": SymmetryController,
    "routhian": RouthianController,
    "shs": SHSController,
}

__all__ = ["CONTROLLERS", "ControlInput", "Controller"]
