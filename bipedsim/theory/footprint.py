"""Footprints of a walker under the SHS controller beside its SHS ally (Razavi et al. 2017, Figs. 18-19,
Remark 30): the hip's and the COM's paths relative to the stance foot over each step, and the
step-start kinetic energies of MuJoCo walks that start with five different energies (Fig. 18 bottom).

The SHS ally is the walker's zero dynamics under scissor symmetry with the torso upright and the
trivial impact (Examples 19 and 27: `scissor_zero_dynamics`), whose synchronized steps are periodic
orbits, one per energy; its COM footprint is symmetric (mean x 0). The walker itself, leaning its torso
and losing energy at the real impact, is walked in MuJoCo; by Remark 30 its COM spends more time ahead
of the stance foot (mean x > 0). `bipedsim footprint` computes and draws them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np
import pinocchio as pin

from bipedsim.errors import InputError, SimulationError
from bipedsim.theory import shs

if TYPE_CHECKING:
    from bipedsim.runner import Setup

SHS_SPEEDS = (0.6, 0.7, 0.8, 0.9, 1.0)
"""Forward hip speeds at the start of the SHS's five synchronized steps (its periodic orbits), m/s."""

ENERGY_SCALES = (0.8, 0.9, 1.0, 1.05, 1.1)
"""The five MuJoCo walks start from the scenario's initial state with its rates times these (1.0 must be
among them: its walk is the one drawn). For atrias8-shs they stay inside the basin of its limit cycle
along this line, whose edges lie between 0.7 (falls at step 5) and 0.75, and between 1.15 and 1.2
(falls at step 4, torso tilted 1.001 rad), measured over 40 steps after the MuJoCo loop's footstrike
fix (d26e520; before it 1.2 walked and 1.3 fell); models/atrias8/README.md."""

SAMPLES_PER_SHS_STEP = 40
RECORD_EVERY_TICKS = 5
"""Control ticks between the samples of a MuJoCo walk's paths."""


@dataclass
class Footprints:
    """Paths as (n, 2) arrays (x forward in the heading frame, y from the hip out to the stance foot),
    one per step; the MuJoCo walk's are those of the walk from the scenario's own initial state.

    Attributes:
        shs_hip, shs_com: the SHS's synchronized steps, one per speed of SHS_SPEEDS.
        walk_hip, walk_com: every step of the MuJoCo walk (scale 1).
        energies: per scale of ENERGY_SCALES, the kinetic energy per unit mass at each step start, J/kg.
        shs_mean_com_x, walk_mean_com_x: time-mean COM x ahead of the stance foot over the SHS's steps
            and over the walk's last `tail` steps, m.
    """

    shs_hip: list[np.ndarray]
    shs_com: list[np.ndarray]
    walk_hip: list[np.ndarray]
    walk_com: list[np.ndarray]
    energies: list[list[float]]
    shs_mean_com_x: float
    walk_mean_com_x: float
    tail: int

    def summary(self) -> dict:
        listed = lambda paths: [p.tolist() for p in paths]
        return {
            "shs": {"speeds_mps": list(SHS_SPEEDS), "hip": listed(self.shs_hip), "com": listed(self.shs_com),
                    "mean_com_x_m": self.shs_mean_com_x},
            "walk": {"hip": listed(self.walk_hip), "com": listed(self.walk_com), "mean_com_x_m": self.walk_mean_com_x,
                     "mean_over_last_steps": self.tail},
            "step_start_kinetic_energy_J_per_kg": [{"rate_scale": s, "energies": e}
                                                   for s, e in zip(ENERGY_SCALES, self.energies)],
        }


class _StanceFrame:
    """Hip and COM relative to the stance foot of a relabeled configuration (stance = 'left')."""

    def __init__(self, robot):
        self.robot, self.data = robot, robot.model.createData()
        self._heading = robot.role("heading", "bipedsim footprint")

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        model, data = self.robot.model, self.data
        com = pin.centerOfMass(model, data, q)  # also places the joints
        pin.updateFramePlacements(model, data)
        foot = data.oMf[self.robot.legs["left"].frame_id].translation
        hip = data.oMf[self.robot.hip_frame_id].translation
        psi = self._heading.value(q)
        c, s = np.cos(psi), np.sin(psi)
        to_paper = np.array([[c, s], [s, -c]])  # R(-psi), then y flipped: from the hip out to the stance foot
        return to_paper @ (hip - foot)[:2], to_paper @ (com - foot)[:2]


def _shs_orbits(built: Setup, frame: _StanceFrame):
    """Hip and COM paths of the SHS ally's synchronized steps at SHS_SPEEDS."""
    params = built.controller.params
    system, hip_dynamics = shs.scissor_zero_dynamics(built.robot, params["x0"], params["y0"], pitch=0.0)
    hips, coms = [], []
    for speed in SHS_SPEEDS:
        lip_rate = -9.81 * params["x0"] * params["y0"] / speed  # the 3D LIP's synchronized y rate, omega^2 = g / 1 m
        q_dot = system.synchronized_velocity(speed, (2.0 * lip_rate, 0.3 * lip_rate))
        states = system.path(q_dot, SAMPLES_PER_SHS_STEP)
        hips.append(states[:, :2])
        coms.append(np.array([frame(hip_dynamics.state(s[:2], s[2:])[0])[1] for s in states]))
    return hips, coms


def _walk(built: Setup, frame: _StanceFrame, scale: float, steps: int, record: bool):
    """A MuJoCo walk from the initial state with its rates scaled: (step-start K per kg, hip and COM
    paths per step when `record`)."""
    q, v, pre_impact = built.initial_state()
    sim = built.simulation()
    result = sim.run(q, v * scale, steps, pre_impact=pre_impact, record_every=RECORD_EVERY_TICKS if record else 0)
    hybrid = built.hybrid()
    energies = [hybrid.dynamics.kinetic_energy_per_kg(*hybrid.state(s.post_impact, hybrid.first_domain))
                for s in result.steps if np.isfinite(s.post_impact).all()]
    if result.fell:
        raise SimulationError(f"{built.scenario.name}: the walk with rates x {scale:g} fell at step "
                              f"{len(result.steps)}: {result.fall_reason}; footprints need {steps} steps")
    if not record:
        return energies, [], []
    samples = result.trajectory.arrays()
    step_of = np.searchsorted([s.time for s in result.steps], samples["time"])
    hips, coms = [], []
    for i, s in enumerate(result.steps):
        pairs = [frame(sim.pin_state(qpos, np.zeros(sim.model.nv), s.stance)[0])
                 for qpos in samples["qpos"][step_of == i]]
        hips.append(np.array([h for h, _ in pairs]))
        coms.append(np.array([c for _, c in pairs]))
    return energies, hips, coms


def footprints(built: Setup, steps: int, tail: int = 10, progress: Callable[[], None] | None = None) -> Footprints:
    """The SHS ally's orbits and the MuJoCo walks of the scenario (controller `shs`, swing `placement`);
    `progress` is called after the orbits and after each walk."""
    if built.scenario.controller != "shs":
        raise InputError(f"{built.scenario.name}: key 'controller.type': footprints compare a walker with its "
                         f"SHS ally; expected 'shs', got '{built.scenario.controller}'")
    if steps <= tail:
        raise InputError(f"--steps {steps}: expected more than the {tail} steps the mean COM is taken over")
    frame = _StanceFrame(built.robot)
    tick = progress or (lambda: None)
    shs_hip, shs_com = _shs_orbits(built, frame)
    tick()
    energies, walk_hip, walk_com = [], [], []
    for scale in ENERGY_SCALES:
        e, hips, coms = _walk(built, frame, scale, steps, record=scale == 1.0)
        energies.append(e)
        tick()
        walk_hip, walk_com = (hips, coms) if hips else (walk_hip, walk_com)
    mean_x = lambda paths: float(np.mean(np.concatenate([p[:, 0] for p in paths])))
    return Footprints(shs_hip, shs_com, walk_hip, walk_com, energies, mean_x(shs_com), mean_x(walk_com[-tail:]), tail)


def draw(result: Footprints, path: Path, title: str) -> None:
    """Figs. 18-19 in one figure: hip paths, step-start kinetic energies, COM paths (any format
    matplotlib writes, by the file's extension)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (hip_ax, energy_ax, com_ax) = plt.subplots(1, 3, figsize=(15, 4.5))
    last = len(result.walk_hip) - 1
    for ax, shs_paths, walk_paths in ((hip_ax, result.shs_hip, result.walk_hip), (com_ax, result.shs_com, result.walk_com)):
        for i, p in enumerate(shs_paths):
            ax.plot(p[:, 0], p[:, 1], "--", color="0.6", label="SHS (5 energies)" if i == 0 else None)
        for i in range(min(5, last)):
            ax.plot(walk_paths[i][:, 0], walk_paths[i][:, 1], color="tab:orange", alpha=0.4,
                    label="MuJoCo, first steps" if i == 0 else None)
        ax.plot(walk_paths[last][:, 0], walk_paths[last][:, 1], color="tab:blue", lw=2, label=f"MuJoCo, step {last}")
        ax.set_xlabel("x ahead of the stance foot (m)")
        ax.set_ylabel("y from the hip to the stance foot (m)")
        ax.legend(fontsize=8)
    hip_ax.set_title("hip path (Fig. 18 top)")
    com_ax.set_title(f"COM path (Fig. 19): mean x SHS {1000 * result.shs_mean_com_x:.1f} mm, "
                     f"MuJoCo {1000 * result.walk_mean_com_x:.1f} mm", fontsize=9)
    for scale, e in zip(ENERGY_SCALES, result.energies):
        energy_ax.plot(e, marker=".", label=f"rates x {scale:g}")
    energy_ax.set_xlabel("step")
    energy_ax.set_ylabel("kinetic energy at step start (J/kg)")
    energy_ax.set_title("MuJoCo walks from five energies (Fig. 18 bottom)")
    energy_ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
