"""Report figures (matplotlib, PNG): phase portraits of a limit cycle, Poincare eigenvalues against the
unit circle, step-by-step convergence, ground-reaction force and friction use, torque use.

A `Gait` is what the figures read: per step the section-coordinate path and record values, from a
MuJoCo run (`gait_of_run`) or a hybrid-model walk (`gait_of_walk`), so that `bipedsim compare` can
overlay any two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from bipedsim.engines.hybrid import HybridModel, HybridStep
from bipedsim.engines.mujoco.loop import Simulation
from bipedsim.engines.mujoco.records import RunResult
from bipedsim.io.samples import hybrid_step_samples
from bipedsim.model.domains import LEGS
from bipedsim.model.robot import Robot


@dataclass
class Gait:
    """A walk seen on the Poincare section and along its steps.

    Attributes:
        label: what it is, for legends and tables.
        names: section coordinate names (angles first, then their rates).
        paths: per step, the relabeled section coordinates along it (samples, n).
        pre_impact: per step, the section state just before its footstrike (steps, n).
        periods: per step, s.
        min_normal_force, max_friction_ratio: per step (NaN where the engine does not give them).
        peak_torque: per step and actuator, |u| N m (steps, nu).
        friction: the ground's Coulomb coefficient.
        torque_limits: per actuator, the largest |u| allowed (inf: unlimited).
        actuators: their names.
        fell: why the walk ended early, or None.
        fixed_point: the gait's section state, where an analysis found it.
    """

    label: str
    names: tuple[str, ...]
    paths: list[np.ndarray]
    pre_impact: np.ndarray
    periods: np.ndarray
    min_normal_force: np.ndarray
    max_friction_ratio: np.ndarray
    peak_torque: np.ndarray
    friction: float
    torque_limits: np.ndarray
    actuators: tuple[str, ...] = ()
    fell: str | None = None
    fixed_point: np.ndarray | None = None


def run_states(sim: Simulation, result: RunResult) -> tuple[list[tuple[np.ndarray, np.ndarray]], dict, list[np.ndarray]]:
    """Per step of a recorded MuJoCo run (`run(..., record_every=n)`), its relabeled Pinocchio states
    (q, v) as two arrays (samples, nq) and (samples, nv); the trajectory's arrays; and per step the
    mask of its samples in them."""
    samples = result.trajectory.arrays()
    robot = sim.robot
    states = [sim.pin_state(qpos, qvel, stance) for qpos, qvel, stance in
              zip(samples["qpos"], samples["qvel"], samples["stance"])]
    q = np.array([x[0] for x in states]).reshape(-1, robot.nq)
    v = np.array([x[1] for x in states]).reshape(-1, robot.nv)
    # A step's samples: up to its footstrike, with its stance leg (the tick of a footstrike already has
    # the new one; samples after the last footstrike belong to an unfinished step).
    step_of = np.searchsorted([r.time for r in result.steps], samples["time"])
    inside = [(step_of == i) & (samples["stance"] == r.stance) for i, r in enumerate(result.steps)]
    return [(q[rows], v[rows]) for rows in inside], samples, inside


def walk_states(model: HybridModel, steps: list[HybridStep], first: int = 0) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[dict]]:
    """Per step of a hybrid-model walk (`steps`, the walk's from its step `first` on), its relabeled
    states (q, v) resampled (`hybrid_step_samples`), and those samples."""
    samples = [hybrid_step_samples(model, s, first + k) for k, s in enumerate(steps)]
    return [(x["q"], x["v"]) for x in samples], samples


def gait_of_run(sim: Simulation, result: RunResult, label: str) -> Gait:
    """A recorded MuJoCo run (`run(..., record_every=n)`) as a Gait."""
    robot = sim.robot
    states, samples, inside = run_states(sim, result)
    actuators, limits = robot.torque_limits()
    peaks = np.array([np.abs(samples["ctrl"][rows]).max(axis=0, initial=0.0) for rows in inside])
    return Gait(label, robot.section_names, _section_paths(robot, states),
                np.array([r.pre_impact for r in result.steps]), np.array([r.period for r in result.steps]),
                np.array([r.min_normal_force for r in result.steps]), np.array([r.max_friction_ratio for r in result.steps]),
                peaks.reshape(len(result.steps), robot.nu), sim.ground.friction, limits, actuators,
                result.fall_reason if result.fell else None)


def gait_of_walk(model: HybridModel, steps: list[HybridStep], label: str,
                 fell: str | None = None) -> Gait:
    """A hybrid-model walk as a Gait (paths and torques at the integrator's accepted points)."""
    robot = model.robot
    states, samples = walk_states(model, steps)
    actuators, limits = robot.torque_limits()
    return Gait(label, robot.section_names, _section_paths(robot, states),
                np.array([robot.section_coordinates(s.q_minus, s.v_minus) for s in steps]),
                np.array([s.duration for s in steps]), np.array([s.min_normal_force for s in steps]),
                np.array([s.max_friction_ratio for s in steps]),
                np.array([np.abs(x["ctrl"]).max(axis=0) for x in samples]).reshape(len(steps), robot.nu),
                model.ground.friction, limits, actuators, fell)


def _section_paths(robot: Robot, states: list[tuple[np.ndarray, np.ndarray]]) -> list[np.ndarray]:
    n = len(robot.section_names)
    return [np.array([robot.section_coordinates(q, v) for q, v in zip(qs, vs)]).reshape(-1, n) for qs, vs in states]


def sagittal_leg_angles(robot: Robot, q: np.ndarray, v: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """(stance, swing, their rates): each leg's angle in the world's sagittal (x-z) plane, from the
    downward vertical to the line from the hip to its foot (positive = foot ahead), rad and rad/s.
    Robot-independent (any joints, 2D or 3D): the coordinates of the tutorial's Fig. 16. `data`: a
    Pinocchio data of the robot to compute in (default: a new one)."""
    data = data or robot.model.createData()
    pin.computeJointJacobians(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)

    def linear(frame: int) -> tuple[np.ndarray, np.ndarray]:
        J = pin.getFrameJacobian(robot.model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        return data.oMf[frame].translation, J @ v

    hip, hip_rate = linear(robot.hip_frame_id)
    angles = []
    for leg in LEGS:
        foot, foot_rate = linear(robot.legs[leg].frame_id)
        (x, _, z), (dx, _, dz) = foot - hip, foot_rate - hip_rate
        angles.append((math.atan2(x, -z), (-z * dx + x * dz) / (x * x + z * z)))
    return np.array([angles[0][0], angles[1][0], angles[0][1], angles[1][1]])


def sagittal_portraits(curves: list[tuple[str, str, list[tuple[np.ndarray, np.ndarray]]]], robots: list[Robot],
                       path: Path, title: str) -> Path:
    """The stance and swing legs' sagittal angles against their rates (`sagittal_leg_angles`), one
    colour per curve (label, matplotlib line style, per step its relabeled states), overlaid: the
    tutorial's Fig. 16."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), squeeze=False)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (label, style, steps), robot, color in zip(curves, robots, colors * len(curves)):
        data = robot.model.createData()
        for k, (qs, vs) in enumerate(steps):
            a = np.array([sagittal_leg_angles(robot, q, v, data) for q, v in zip(qs, vs)]).reshape(-1, 4)
            for i, ax in enumerate(axes[0]):
                ax.plot(a[:, i], a[:, 2 + i], style, color=color, lw=1, alpha=0.8, label=label if k == 0 else None)
    for ax, leg in zip(axes[0], ("stance", "swing")):
        ax.set_xlabel(f"{leg} leg angle from the vertical, rad")
        ax.set_ylabel(f"{leg} leg angular rate, rad/s")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    return _save(fig, path)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def phase_portraits(gaits: list[Gait], path: Path, title: str, last: int = 10) -> Path:
    """Each section angle against its rate over the last `last` steps of each gait, with the fixed
    point (pre-impact) where known."""
    plt = _pyplot()
    names = gaits[0].names
    n = len(names) // 2
    columns = min(n, 4)
    rows = math.ceil(n / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4 * columns, 3.6 * rows), squeeze=False)
    for i in range(n):
        ax = axes[i // columns][i % columns]
        for g, color in zip(gaits, ("tab:blue", "tab:orange", "tab:green", "tab:red")):
            for k, p in enumerate(g.paths[-last:]):
                if len(p):
                    ax.plot(p[:, i], p[:, n + i], color=color, lw=1, alpha=0.7, label=g.label if k == 0 else None)
            if g.fixed_point is not None:
                ax.plot(g.fixed_point[i], g.fixed_point[n + i], "o", color=color, mec="k",
                        label=f"{g.label}: fixed point")
        ax.set_xlabel(names[i])
        ax.set_ylabel(names[n + i])
        if i == 0:
            ax.legend(fontsize=7)
    for j in range(n, rows * columns):
        axes[j // columns][j % columns].axis("off")
    fig.suptitle(f"{title}: phase portraits, last {last} steps", fontsize=10)
    return _save(fig, path)


def eigenvalue_plot(eigenvalues: np.ndarray, path: Path, title: str) -> Path:
    """The Poincare eigenvalues in the complex plane against the unit circle."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4.8, 4.8))
    angle = np.linspace(0, 2 * math.pi, 361)
    ax.plot(np.cos(angle), np.sin(angle), color="0.5", lw=1)
    ax.plot(eigenvalues.real, eigenvalues.imag, "x", ms=9, mew=2, color="tab:red")
    reach = max(1.1, 1.1 * float(np.abs(eigenvalues).max(initial=0.0)))
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.axhline(0, color="0.85", lw=0.8)
    ax.axvline(0, color="0.85", lw=0.8)
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.set_title(f"{title}: max |eigenvalue| = {np.abs(eigenvalues).max():.4f}", fontsize=9)
    return _save(fig, path)


def convergence_plot(gaits: list[Gait], path: Path, title: str) -> Path:
    """Per step, the max-norm distance of the pre-impact state to the fixed point (or, without one, to
    the last step's) and the step-to-step change, log scale."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for g, color in zip(gaits, ("tab:blue", "tab:orange", "tab:green", "tab:red")):
        if not len(g.pre_impact):
            continue
        reference, what = (g.fixed_point, "fixed point") if g.fixed_point is not None else (g.pre_impact[-1], "last step")
        ax.semilogy(np.abs(g.pre_impact - reference).max(axis=1), color=color, label=f"{g.label}: distance to the {what}")
        change = np.abs(np.diff(g.pre_impact, axis=0)).max(axis=1)
        ax.semilogy(np.arange(1, len(g.pre_impact)), change, "--", color=color, lw=0.8,
                    label=f"{g.label}: change from the step before")
    ax.set_xlabel("step")
    ax.set_ylabel("max-norm distance on the section")
    ax.legend(fontsize=7)
    ax.set_title(f"{title}: convergence on the Poincare section", fontsize=10)
    return _save(fig, path)


def contact_plot(gaits: list[Gait], path: Path, title: str) -> Path:
    """Per step, the smallest stance normal force and the largest friction use |f_t| / (mu f_n)."""
    plt = _pyplot()
    fig, (force_ax, friction_ax) = plt.subplots(1, 2, figsize=(11, 4))
    for g, color in zip(gaits, ("tab:blue", "tab:orange", "tab:green", "tab:red")):
        force_ax.plot(g.min_normal_force, ".", ms=3, color=color, label=g.label)
        friction_ax.plot(g.max_friction_ratio / g.friction, ".", ms=3, color=color, label=g.label)
    force_ax.axhline(0, color="tab:red", lw=1)
    force_ax.set_ylabel("min stance normal force (N)")
    friction_ax.axhline(1, color="tab:red", lw=1, label="friction cone")
    friction_ax.set_ylabel("max friction use |f_t| / (mu f_n)")
    for ax in (force_ax, friction_ax):
        ax.set_xlabel("step")
        ax.legend(fontsize=7)
    fig.suptitle(f"{title}: ground-reaction force per step", fontsize=10)
    return _save(fig, path)


def torque_plot(gaits: list[Gait], path: Path, title: str) -> Path:
    """Per step and actuator, the peak |u| as a fraction of its limit (N m where unlimited)."""
    plt = _pyplot()
    g = gaits[0]
    limited = np.isfinite(g.torque_limits)
    fig, ax = plt.subplots(figsize=(7, 4))
    for a, name in enumerate(g.actuators):
        use = g.peak_torque[:, a] / g.torque_limits[a] if limited[a] else g.peak_torque[:, a]
        ax.plot(use, lw=1, label=name if limited[a] else f"{name} (no limit: N m)")
    if limited.any():
        ax.axhline(1, color="tab:red", lw=1, label="limit")
    ax.set_xlabel("step")
    ax.set_ylabel("peak |u| / limit" if limited.all() else "peak |u| / limit, or N m")
    ax.legend(fontsize=7, ncol=2)
    ax.set_title(f"{title}: torque use per step", fontsize=10)
    return _save(fig, path)


BASIN_COLOURS = {"other attractor": (0.25, 0.45, 0.85), "undecided": (0.7, 0.7, 0.7), "fell": (0.8, 0.2, 0.15)}
"""Cell colours of a basin map; 'gait' cells are green, darker the sooner they reconverged."""


def basin_map(basin: dict, path: Path) -> Path:
    """A basin of attraction (`runner.basin`'s result) as a grid of cells coloured by outcome, with the
    gait marked where it crosses the slice."""
    plt = _pyplot()
    xs, ys = basin["x"]["values"], basin["y"]["values"]
    image = np.ones((len(ys), len(xs), 3))
    slowest = max([p["steps_to_gait"] for p in basin["points"] if p["outcome"] == "gait"] + [1])
    for k, point in enumerate(basin["points"]):
        row, column = divmod(k, len(xs))
        if point["outcome"] == "gait":
            shade = point["steps_to_gait"] / slowest
            image[row, column] = (0.1 + 0.6 * shade, 0.55 + 0.35 * shade, 0.2 + 0.55 * shade)
        else:
            image[row, column] = BASIN_COLOURS[point["outcome"]]
    dx, dy = (xs[1] - xs[0]) / 2, (ys[1] - ys[0]) / 2
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    ax.imshow(image, origin="lower", aspect="auto", extent=(xs[0] - dx, xs[-1] + dx, ys[0] - dy, ys[-1] + dy),
              interpolation="nearest")
    handles = [plt.Rectangle((0, 0), 1, 1, color=(0.1, 0.55, 0.2)),
               plt.Rectangle((0, 0), 1, 1, color=(0.7, 0.9, 0.75))]
    labels = ["gait: reconverged at once", f"gait: after {slowest} steps"]
    for outcome, colour in BASIN_COLOURS.items():
        handles.append(plt.Rectangle((0, 0), 1, 1, color=colour))
        labels.append(f"{outcome} ({basin['counts'][outcome]})")
    handles += ax.plot(*basin["gait_on_slice"], "*", color="gold", mec="k", ms=14)
    labels.append(f"the gait ({basin['initial_section'].replace('_', '-')})")
    ax.legend(handles, labels, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_xlabel(basin["x"]["key"])
    ax.set_ylabel(basin["y"]["key"])
    ax.set_title(f"{basin['scenario']} on {basin['engine']}: {basin['counts']['gait']} of {len(basin['points'])} "
                 f"starts reconverge within {basin['steps']} steps", fontsize=9)
    return _save(fig, path)
