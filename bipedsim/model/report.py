"""What a user needs to know about a robot, as data: `bipedsim model NAME [--json FILE]`."""

from __future__ import annotations

from bipedsim.model.check import engine_discrepancy
from bipedsim.model.domains import Domain
from bipedsim.model.robot import Robot


def _guard(domain: Domain) -> dict:
    g = domain.guard
    if g.kind == "foot_height":
        return {"kind": g.kind, "contact_point": f"{g.leg} {g.point}"}
    if g.kind == "joint":
        return {"kind": g.kind, "joint": g.joint, "value": g.value, "direction": g.direction}
    return {"kind": g.kind, "contact": domain.constraints[g.contact].label}


def describe(robot: Robot, states: int = 50) -> dict:
    """The robot's source, sizes, mass, contact points, domains, section, roles, actuator limits and the
    measured MuJoCo <-> Pinocchio discrepancy (`engine_discrepancy` at `states` random states)."""
    discrepancy = engine_discrepancy(robot, states)
    return {
        "name": robot.name,
        "description": robot.description["description"],
        "source": robot.source.kind,
        "source_file": str(robot.source.path),
        "nq": robot.nq,
        "nv": robot.nv,
        "nu": robot.nu,
        "mass_kg": robot.mass,
        "contact_points": [{"leg": c.leg, "name": c.name, "site": c.site, "geom": c.geom, "sensor": c.sensor}
                           for leg in robot.legs.values() for c in leg.contacts],
        "domains": [{"name": d.name, "holds": [c.label for c in d.constraints], "guard": _guard(d),
                     "impact": None if d.impact is None else [c.label for c in d.impact],
                     "relabel": d.relabel, "next": d.next} for d in robot.domains.values()],
        "section": dict(zip(robot.section_names, [c.name for c in robot.section] * 2)),
        "roles": {**{role: c.name for role, c in robot.roles.items()},
                  **{f"{leg}.{role}": c.name for leg, roles in robot.leg_roles.items() for role, c in roles.items()}},
        "scuffing_exemption": robot.scuffing_exemption,
        "actuator_limits": robot.actuator_limits(),
        "discrepancy": discrepancy,
        "max_discrepancy": max(discrepancy.values()),
        "discrepancy_states": states,
    }
