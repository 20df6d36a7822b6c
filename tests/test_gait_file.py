"""Gait files: what is written is read back, and every bad file is named by file, key and expectation."""

import json
import re

import numpy as np
import pytest

from bipedsim.errors import InputError
from bipedsim.io.gait_file import FORMAT, GaitFile, available_gaits, gait_path, read_gait, write_gait

GAIT = GaitFile(
    robot="five_link", controller="hzd",
    params={"outputs": ["knee_left", "hip_pitch_left"], "phase_function": "stance_leg_angle", "theta_plus": -0.16,
            "theta_minus": 0.18, "bezier": np.array([[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]), "deadbeat_fraction": 0.5},
    x_minus={"theta_r": -0.02, "dtheta_r": np.float64(0.65)},
    speed_mps=0.41, step_length_m=0.183, period_s=0.447,
    margins={"normal force": 0.87},
    eigenvalues={"hybrid, full state": [1.36, 0.879, 0.752]},
    provenance={"command": "bipedsim optimize fivelink-hzd", "iterations": 12},
)


def test_round_trip(tmp_path):
    path = write_gait(tmp_path / "gaits" / "g.json", GAIT)
    data = json.loads(path.read_text())
    assert data["format"] == FORMAT and data["params"]["bezier"] == [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]
    back = read_gait(path)
    assert back == GaitFile(**{**GAIT.__dict__, "params": {**GAIT.params, "bezier": [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]},
                               "x_minus": {"theta_r": -0.02, "dtheta_r": 0.65}})
    assert write_gait(tmp_path / "again.json", back).read_text() == path.read_text()
    assert not list(path.parent.glob("*.tmp"))  # written through a temporary file, replaced whole


def test_the_optional_keys_default_to_empty(tmp_path):
    data = GAIT.to_json()
    for key in ("margins", "eigenvalues", "provenance"):
        del data[key]
    path = tmp_path / "g.json"
    path.write_text(json.dumps(data))
    gait = read_gait(path)
    assert (gait.margins, gait.eigenvalues, gait.provenance) == ({}, {}, {})


def test_the_shipped_gaits_read():
    assert "eq70" in available_gaits("five_link")
    gait = read_gait(gait_path("five_link", "eq70"))
    assert (gait.robot, gait.controller) == ("five_link", "hzd")
    assert available_gaits("compass") == ()


def changed(key: str, value):
    data = GAIT.to_json()
    if value is DELETE:
        del data[key]
    else:
        data[key] = value
    return json.dumps(data)


DELETE = object()


@pytest.mark.parametrize("text, message", [
    (changed("format", "bipedsim-gait/2"), "key 'format': expected 'bipedsim-gait/1'; got 'bipedsim-gait/2'"),
    (changed("format", DELETE), "key 'format': missing; expected a string (the format tag, 'bipedsim-gait/1')"),
    (changed("robot", DELETE), "key 'robot': missing; expected a string (model folder in models/"),
    (changed("x_minus", DELETE), "key 'x_minus': missing; expected a table of finite numbers"),
    (changed("speed_mps", "fast"), "key 'speed_mps': expected a finite number, got 'fast'"),
    (changed("period_s", 0), "key 'period_s': expected a positive number, got 0"),
    (changed("controller", 3), "key 'controller': expected a string, got 3"),
    (changed("params", [1, 2]), "key 'params': expected a table, got [1, 2]"),
    (changed("x_minus", {"theta_r": "0.1"}), "key 'x_minus.theta_r': expected a finite number, got '0.1'"),
    (changed("margins", {"normal force": None}), "key 'margins.normal force': expected a finite number, got None"),
    (changed("eigenvalues", {"hybrid": 1.36}), "key 'eigenvalues.hybrid': expected a list of finite numbers"),
    (changed("eigenvalues", {"hybrid": [1.36, "x"]}), "key 'eigenvalues.hybrid': expected a list of finite numbers"),
    (changed("speed", 0.4), "key 'speed': unknown key; valid keys here: format, robot, controller, params"),
    (changed("x_minus", {"theta_r": 1}).replace("1}", "NaN}"), "not valid JSON: NaN is not JSON"),
    ("{\"format\": ", "not valid JSON: Expecting value: line 1 column 12"),
    ("[1, 2]", "expected a JSON object with 'format': 'bipedsim-gait/1'; got list"),
])
def test_bad_files_are_named_by_file_and_key(tmp_path, text, message):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(InputError) as error:
        read_gait(path)
    assert str(error.value).startswith(f"{path}: {message}"), str(error.value)


def test_a_missing_or_undecodable_file_is_named(tmp_path):
    with pytest.raises(InputError, match=re.escape(f"{tmp_path / 'none.json'}: cannot be read: No such file")):
        read_gait(tmp_path / "none.json")
    (tmp_path / "latin.json").write_bytes(b'{"robot": "caf\xe9"}')
    with pytest.raises(InputError, match=re.escape(f"{tmp_path / 'latin.json'}: not valid JSON: not UTF-8 text (byte 14)")):
        read_gait(tmp_path / "latin.json")


def test_the_writer_refuses_what_the_reader_would(tmp_path):
    path = tmp_path / "g.json"
    with pytest.raises(InputError, match=re.escape(f"gait for {path}: key 'x_minus.theta_r': expected a finite number, got nan")):
        write_gait(path, GaitFile(**{**GAIT.__dict__, "x_minus": {"theta_r": float("nan")}}))
    with pytest.raises(InputError, match=re.escape(f"gait for {path}: Out of range float values are not JSON compliant")):
        write_gait(path, GaitFile(**{**GAIT.__dict__, "params": {"theta_plus": np.inf}}))
    assert not path.exists() and not list(tmp_path.iterdir())
