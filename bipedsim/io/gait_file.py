"""Gait files: a periodic gait that a gait optimiser found, as JSON that a scenario loads.

A gait is a controller's parameters together with the pre-impact state x⁻ of the periodic orbit they
produce on the Poincaré section (the footstrike), and what was measured of it::

    {"format": "bipedsim-gait/1", "robot": "five_link", "controller": "hzd",
     "params": {...the controller's parameters...},
     "x_minus": {...section coordinate name: value (rad, rad/s)...},
     "speed_mps": 0.41, "step_length_m": 0.183, "period_s": 0.447,
     "margins": {...admissibility condition: margin...},              (optional)
     "eigenvalues": {...label: [magnitude, ...]...},                  (optional)
     "provenance": {...how it was made: command, commit, date...}}    (optional)

Files live in `models/<robot>/gaits/<name>.json` (`gait_path`), where a scenario's `controller.gait =
"<name>"` finds them. Neither the writer nor the reader knows any controller or robot: the scenario
checks the parameters against its controller and the coordinates against its robot. Reading validates
the file's shape, and every error names the file, the key and what was expected.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from bipedsim import MODELS_DIR
from bipedsim.errors import InputError
from bipedsim.schema import Field, read_text, validate

FORMAT = "bipedsim-gait/1"
"""The format tag of the files this module reads and writes."""
GAITS_DIR = "gaits"
"""A model folder's subfolder of gait files."""

SCHEMA = {
    "format": Field(str, choices=(FORMAT,), doc=f"the format tag, {FORMAT!r}"),
    "robot": Field(str, doc="model folder in models/ the gait is for"),
    "controller": Field(str, doc="controller family whose parameters `params` are"),
    "params": Field(dict, item=object, doc="the controller's parameters"),
    "x_minus": Field(dict, doc="the orbit's pre-impact state, by section coordinate name, rad and rad/s"),
    "speed_mps": Field(float, minimum=0.0, doc="mean forward speed over a step, m/s"),
    "step_length_m": Field(float, minimum=0.0, doc="step length, m"),
    "period_s": Field(float, positive=True, doc="step period, s"),
    "margins": Field(dict, default={}, doc="admissibility margins by condition (positive: it holds)"),
    "eigenvalues": Field(dict, default={}, item=object,
                         doc="Poincare eigenvalue magnitudes by label (e.g. 'hybrid, full state'), lists of numbers"),
    "provenance": Field(dict, default={}, item=object, doc="how the gait was made (command, commit, date, ...)"),
}


@dataclass(frozen=True)
class GaitFile:
    """A periodic gait: a controller's parameters and the orbit's pre-impact state. Keys and units: `SCHEMA`."""

    robot: str
    controller: str
    params: Mapping[str, Any]
    x_minus: Mapping[str, float]
    speed_mps: float
    step_length_m: float
    period_s: float
    margins: Mapping[str, float] = field(default_factory=dict)
    eigenvalues: Mapping[str, list[float]] = field(default_factory=dict)
    provenance: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The file's JSON object (numpy arrays and numbers made plain)."""
        return {"format": FORMAT, "robot": self.robot, "controller": self.controller,
                "params": _plain(self.params), "x_minus": _plain(self.x_minus),
                "speed_mps": _plain(self.speed_mps), "step_length_m": _plain(self.step_length_m),
                "period_s": _plain(self.period_s), "margins": _plain(self.margins),
                "eigenvalues": _plain(self.eigenvalues), "provenance": _plain(self.provenance)}

    @classmethod
    def from_json(cls, data: Any, source: str) -> GaitFile:
        """A gait from a file's JSON object, validated (`source` names the file in messages).

        Raises:
            InputError: a wrong format tag, a missing or unknown key, a value of the wrong type.
        """
        if not isinstance(data, dict):
            raise InputError(f"{source}: expected a JSON object with 'format': {FORMAT!r}; got {type(data).__name__}")
        if "format" in data and data["format"] != FORMAT:  # before the other keys: another format has others
            raise InputError(f"{source}: key 'format': expected {FORMAT!r}; got {data['format']!r}")
        values = validate(data, SCHEMA, source)
        for label, magnitudes in values["eigenvalues"].items():
            if not (isinstance(magnitudes, list) and all(_finite(x) for x in magnitudes)):
                raise InputError(f"{source}: key 'eigenvalues.{label}': expected a list of finite numbers "
                                 f"(eigenvalue magnitudes); got {magnitudes!r:.80}")
        values["eigenvalues"] = {k: [float(x) for x in v] for k, v in values["eigenvalues"].items()}
        del values["format"]
        return cls(**values)


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _plain(value: Any) -> Any:
    """`value` with numpy arrays as lists, numpy scalars as Python numbers, tuples as lists, mappings as dicts."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_gait(path: str | Path, gait: GaitFile) -> Path:
    """Write `gait` to `path` (its folder made if need be), whole or not at all; return the path.

    The file is validated as `read_gait` reads it before anything is written.

    Raises:
        InputError: the gait does not make a valid file (a non-finite number, a wrong type: the
            message names the key), or the file cannot be written.
    """
    path = Path(path)
    data = gait.to_json()
    GaitFile.from_json(data, f"gait for {path}")
    try:
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    except ValueError as exc:  # a non-finite number in params or provenance, which the schema leaves free
        raise InputError(f"gait for {path}: {exc} (JSON has no NaN or infinity)") from exc
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(handle, "w") as out:
            out.write(text)
        os.replace(temporary, path)
    except OSError as exc:
        raise InputError(f"{path}: cannot be written: {exc.strerror or exc}") from exc
    return path


def read_gait(path: str | Path) -> GaitFile:
    """The gait of a file, validated.

    Raises:
        InputError: the file is missing or unreadable, not JSON, of another format, or a key is
            missing, unknown or of the wrong type; the message names the file and the key.
    """
    path = Path(path)
    text = read_text(path, "JSON")
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except ValueError as exc:  # JSONDecodeError
        raise InputError(f"{path}: not valid JSON: {exc}") from exc
    return GaitFile.from_json(data, str(path))


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not JSON (a gait's numbers are finite)")


def gait_path(robot: str, name: str) -> Path:
    """Where the gait `name` of robot `robot` lives: models/<robot>/gaits/<name>.json."""
    return MODELS_DIR / robot / GAITS_DIR / f"{name}.json"


def available_gaits(robot: str) -> tuple[str, ...]:
    """Names of the gait files of robot `robot`'s model folder."""
    return tuple(sorted(p.stem for p in (MODELS_DIR / robot / GAITS_DIR).glob("*.json")))
