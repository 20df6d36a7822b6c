"""Numerical faults in the loop (a singular matrix in a controller, a non-finite torque, an integrator
blow-up, a failed Newton solve) and interruptions (SIGINT, SIGTERM) end a run as a fall at the step
and time where they happened, and the JSON and the recording of the steps walked so far are whole.

Each fault is injected at the N-th control tick by wrapping a controller class's `torques`."""

import fcntl
import json
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import termios
import time

import numpy as np
import pytest

from bipedsim import runner
from bipedsim.cli import main
from bipedsim.engines.mujoco import Simulation
from bipedsim.engines.mujoco.loop import WARNING_CHECK
from bipedsim.errors import ControllerError
from bipedsim.numerics import newton
from bipedsim.scenario import load_scenario
from controllers.passive import PassiveController
from controllers.shs import SHSController
from controllers.symmetry import SymmetryController
from test_record import _printed

TICK = 1500
"""The control tick at which a fault strikes: step 2 of the compass walkers (1 ms ticks)."""


def _inject(monkeypatch, cls, fault, tick: int = TICK) -> list:
    """Make `cls.torques` call fault(controller, x, torques) instead at its tick-th call; returns a list
    that then holds the fault's ControlInput."""
    torques, calls, struck = cls.torques, [0], []

    def faulty(self, x):
        calls[0] += 1
        if calls[0] != tick:
            return torques(self, x)
        struck.append(x)
        return fault(self, x, torques)

    monkeypatch.setattr(cls, "torques", faulty)
    return struck


def _run(tmp_path, monkeypatch, scenario: str, steps: int = 5, overrides: tuple[str, ...] = ()) -> tuple[int, dict]:
    """`bipedsim run SCENARIO --steps N --json F --record R [--set ...]` in this process: (exit status,
    the JSON); the recording must pass `rerun rrd verify` and log the fall."""
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warnings to MUJOCO_LOG.TXT in the working directory
    out, record = tmp_path / "run.json", tmp_path / "run.rrd"
    status = main(["run", scenario, "--steps", str(steps), "--json", str(out), "--record", str(record), "--quiet",
                   *[arg for o in overrides for arg in ("--set", o)]])
    summary = json.loads(out.read_text())
    assert "/events/fall" in _printed(record)
    return status, summary


def _fell_at(summary: dict, x) -> None:
    """The run fell at the control tick of ControlInput x, with the steps before it kept."""
    assert summary["fell"] and summary["fall_time_s"] == x.t
    assert summary["steps_completed"] == x.step == len(summary["steps"]) > 0
    assert summary["fall_reason"].endswith(f"at t = {x.t:.3f} s")


def test_a_singular_decoupling_matrix_ends_the_run_as_a_fall(tmp_path, monkeypatch):
    def singular(self, x, torques):  # outputs with a zero Jacobian: the decoupling matrix J A is zero
        y, dy, J, drift = self.outputs(x.q, x.v)
        self.outputs = lambda q, v: (y, dy, np.zeros_like(J), drift)
        try:
            return torques(self, x)
        finally:
            del self.outputs

    struck = _inject(monkeypatch, SHSController, singular, tick=1200)  # 2 kHz: step 1
    status, summary = _run(tmp_path, monkeypatch, "atrias8-shs", steps=3)
    assert status == 1
    _fell_at(summary, struck[0])
    assert summary["fall_reason"].startswith("controller failed: SHS controller: singular decoupling matrix")


def test_a_singular_actuation_matrix_ends_the_run_as_a_fall(tmp_path, monkeypatch):
    def singular(self, x, torques):  # no constraint forces: [B J'] has zero columns
        J = self.dynamics.constraint_jacobian(x.q, x.domain.constraints)
        self.dynamics.constraint_jacobian = lambda *args: np.zeros_like(J)
        try:
            return torques(self, x)
        finally:
            del self.dynamics.constraint_jacobian

    struck = _inject(monkeypatch, SymmetryController, singular)
    status, summary = _run(tmp_path, monkeypatch, "compass-symmetry-flat")
    assert status == 1
    _fell_at(summary, struck[0])
    assert summary["fall_reason"].startswith("controller failed: controlled symmetry: singular actuation")


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_a_non_finite_torque_ends_the_run_before_it_reaches_mujoco(tmp_path, monkeypatch, bad):
    def non_finite(self, x, torques):  # on the hip (step 2: the left leg stands, nothing is mirrored)
        u = torques(self, x).copy()
        u[0] = bad
        return u

    struck = _inject(monkeypatch, SymmetryController, non_finite)
    status, summary = _run(tmp_path, monkeypatch, "compass-symmetry-flat")
    assert status == 1
    _fell_at(summary, struck[0])
    # MuJoCo never saw it: it would have zeroed ctrl with mjWARN_BADCTRL.
    assert summary["fall_reason"].startswith(f"non-finite torque from the controller: hip = {bad:g} N m")


def test_a_failed_newton_solve_in_a_controller_ends_the_run_as_a_fall(tmp_path, monkeypatch):
    def unsolvable(self, x, torques):  # x^2 + 1 = 0 has no real root
        newton(lambda z: z**2 + 1, np.full(1, 0.5), tol=1e-12, error=ControllerError,
               what="the controller's Newton solve")

    struck = _inject(monkeypatch, SymmetryController, unsolvable)
    status, summary = _run(tmp_path, monkeypatch, "compass-symmetry-flat")
    assert status == 1
    _fell_at(summary, struck[0])
    assert summary["fall_reason"].startswith("controller failed: the controller's Newton solve did not converge")


def test_an_integrator_blow_up_ends_the_run_where_it_happened(tmp_path, monkeypatch):
    """A huge velocity makes MuJoCo's integrator blow up; MuJoCo's reset to the keyframe (time 0) is off,
    so the fall comes within WARNING_CHECK ticks of the blow-up and the run's clock goes on."""
    sims = []
    run = Simulation.run
    monkeypatch.setattr(Simulation, "run", lambda self, *args, **kw: sims.append(self) or run(self, *args, **kw))

    def blow_up(self, x, torques):
        sims[-1].data.qvel[:] = 1e11
        return torques(self, x)

    struck = _inject(monkeypatch, PassiveController, blow_up)
    status, summary = _run(tmp_path, monkeypatch, "compass3d-divider")
    x = struck[0]
    assert status == 1 and summary["fell"]
    assert summary["fall_reason"].startswith("MuJoCo warning mjWARN_BADQ")
    assert x.t < summary["fall_time_s"] <= x.t + WARNING_CHECK * 1e-3 + 1e-9
    assert abs(summary["sim_time_s"] - summary["fall_time_s"]) < 1e-3
    assert summary["steps_completed"] == x.step == len(summary["steps"]) > 0


def test_the_hybrid_engine_turns_controller_failures_into_falls(monkeypatch):
    torques = SymmetryController.torques

    def fail_in_step_1(self, x):
        if x.step == 1:
            raise np.linalg.LinAlgError("Singular matrix")
        return torques(self, x)

    monkeypatch.setattr(SymmetryController, "torques", fail_in_step_1)
    _, _, walked, reason = runner.hybrid_walk(load_scenario("compass-symmetry-flat"), 3)
    assert len(walked) == 1 and reason.startswith("controller failed: Singular matrix at t = ")

    monkeypatch.setattr(SymmetryController, "torques", lambda self, x: np.full(self.robot.nu, np.nan))
    _, _, walked, reason = runner.hybrid_walk(load_scenario("compass-symmetry-flat"), 3)
    assert walked == [] and reason.startswith("non-finite torque from the controller: hip = nan N m")


def test_sigterm_ends_the_run_as_a_fall_and_restores_the_handler(tmp_path, monkeypatch):
    before = signal.getsignal(signal.SIGTERM)

    def terminate(self, x, torques):
        os.kill(os.getpid(), signal.SIGTERM)
        return torques(self, x)

    struck = _inject(monkeypatch, SymmetryController, terminate)
    status, summary = _run(tmp_path, monkeypatch, "compass-symmetry-flat")
    assert status == 128 + signal.SIGTERM
    assert summary["fell"] and summary["fall_reason"].startswith("interrupted (SIGTERM)")
    assert struck[0].t <= summary["fall_time_s"] <= struck[0].t + WARNING_CHECK * 1e-3 + 1e-9
    assert summary["steps_completed"] == struck[0].step == len(summary["steps"])
    assert signal.getsignal(signal.SIGTERM) is before


def test_ctrl_c_ends_a_run_and_writes_both_files(tmp_path):
    """`bipedsim run` in a process of its own, on a terminal (its progress bar tells how far it walked),
    gets SIGINT after a few steps: exit 130, and the JSON and the recording are whole."""
    out, record = tmp_path / "run.json", tmp_path / "run.rrd"
    terminal, child_side = pty.openpty()
    fcntl.ioctl(child_side, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # a bar needs a width
    process = subprocess.Popen([sys.executable, "-m", "bipedsim.cli", "run", "compass-symmetry-flat", "--steps", "300",
                                "--json", str(out), "--record", str(record)],
                               stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=child_side, cwd=tmp_path)
    os.close(child_side)
    shown, deadline = "", time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            steps = [int(n) for n in re.findall(r"(\d+)/300", shown)]
            if steps and max(steps) >= 3:
                break
            if process.poll() is not None:
                pytest.fail(f"bipedsim run ended (status {process.returncode}) before it was interrupted: {shown[-500:]!r}")
            if select.select([terminal], [], [], 1.0)[0]:
                shown += os.read(terminal, 4096).decode(errors="replace")[-200:]
        else:
            pytest.fail(f"no progress to 3 steps within 120 s: {shown[-500:]!r}")
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=120) == 130
    finally:
        process.kill()
        os.close(terminal)
    summary = json.loads(out.read_text())
    assert summary["fell"] and summary["fall_reason"].startswith("interrupted (SIGINT)")
    assert 3 <= summary["steps_completed"] == len(summary["steps"]) < 300
    assert summary["fall_time_s"] >= summary["steps"][-1]["time_s"]
    assert "/events/fall" in _printed(record)


def test_a_controller_asking_beyond_the_stop_torque_ends_the_run_naming_the_actuators(tmp_path, monkeypatch):
    struck = _inject(monkeypatch, SymmetryController, lambda self, x, torques: torques(self, x) + 500.0)
    status, summary = _run(tmp_path, monkeypatch, "compass-symmetry-flat", 3, ("stop.max_torque_Nm=50",))
    assert status == 1 and struck
    _fell_at(summary, struck[0])
    assert "the controller asked for" in summary["fall_reason"] and "beyond stop.max_torque_Nm = 50" in summary["fall_reason"]
