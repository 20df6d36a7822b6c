"""bipedsim: hybrid-systems walking controllers on MuJoCo, with Pinocchio dynamics of the same robot source."""

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
"""The source tree: `models/` and `scenarios/` live beside the package (install it editable)."""

MODELS_DIR = ROOT / "models"
SCENARIOS_DIR = ROOT / "scenarios"
