"""A robot's domains: the phases of its gait and the transitions between them (tutorial sec. 3, eq. 51).

Declared once in `robot.toml` (`[[domains]]`, schema `DOMAIN_SCHEMA`), on a cycle, all in the
relabeled frame where the stance leg is 'left'; both engines and the controllers use them:

  * contacts and locks: what the domain holds (`bipedsim.model.constraints`), each contact one of a
    leg's declared contact points;
  * guard: what ends the domain: a contact point reaching the ground (`foot_height`), a joint
    reaching a value (`joint`: a knee straightening into its lock) or a held contact's normal force
    vanishing (`lift_off`);
  * impact: the constraints a rigid impact at the guard holds (none: no impact), then relabeling of
    the legs if the domain relabels (one domain does: it closes a step).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from bipedsim.errors import ModelError
from bipedsim.model.constraints import CONTACT_KINDS, Constraint, FrameContact, contact, joint_lock
from bipedsim.model.description import validated
from bipedsim.schema import Field

if TYPE_CHECKING:
    from bipedsim.model.robot import Robot

LEGS = ("left", "right")
"""Leg labels. Controllers and the hybrid model work in the relabeled frame where 'left' is the stance leg."""

GUARDS = ("foot_height", "joint", "lift_off")

_CONTACT_SCHEMA = {
    "leg": Field(str, choices=LEGS, doc="leg of the contact, in the relabeled frame"),
    "point": Field(str, default="", doc="which of the leg's declared contact points (default: its first)"),
    "kind": Field(str, default="point", choices=CONTACT_KINDS, doc="contact type"),
    "support": Field(list, default=[], doc="(L_a, L_b, l_a, l_b) sole extent in m for the ZMP conditions"),
    "sole_depth": Field(float, default=0.0, minimum=0.0,
                        doc="a flat contact whose site is above the contact surface (a spherical foot's "
                            "centre, an ankle in a box foot): the depth of that surface below it in m "
                            "(ground axes, moments about the point below the site); 0: the site is on the sole"),
}
_LOCK_SCHEMA = {
    "joint": Field(str, doc="joint held at rest"),
    "pushes": Field(int, default=0, minimum=-1, maximum=1, doc="sign of the admissible locking torque (0: either)"),
}
DOMAIN_SCHEMA = {
    "name": Field(str, doc="domain name"),
    "contacts": Field(list, item=dict, doc="contacts held in the domain"),
    "locks": Field(list, item=dict, default=[], doc="joints held in the domain"),
    "guard": {
        "kind": Field(str, choices=GUARDS, doc="what ends the domain"),
        "leg": Field(str, default="right", choices=LEGS, doc="foot_height: the leg whose contact point lands"),
        "point": Field(str, default="", doc="foot_height: which of its contact points (default: its first)"),
        "joint": Field(str, default="", doc="joint: the joint that reaches `value`"),
        "value": Field(float, default=0.0, doc="joint: the value, rad or m"),
        "direction": Field(int, default=-1, minimum=-1, maximum=1, doc="joint: +1 increasing, -1 decreasing"),
        "arm_margin": Field(float, default=0.01, minimum=0.0, doc="joint: how far it must first move away"),
        "contact": Field(int, default=0, minimum=0, doc="lift_off: index of the contact that lifts"),
    },
    "impact": {
        "contacts": Field(list, item=dict, default=[], doc="contacts the impact holds (none: no impact)"),
        "locks": Field(list, item=dict, default=[], doc="joints the impact holds"),
    },
    "relabel": Field(bool, default=False, doc="swap the legs after the reset"),
    "next": Field(str, doc="the domain that follows"),
}


def other_leg(leg: str) -> str:
    """'right' for 'left' and 'left' for 'right'."""
    return _OTHER_LEG[leg]


_OTHER_LEG = {"left": "right", "right": "left"}


@dataclass(frozen=True)
class Guard:
    """What ends a domain; see `DOMAIN_SCHEMA`.

    Attributes:
        kind: one of GUARDS.
        leg, point, frame_id: foot_height: the landing contact point and its Pinocchio frame.
        joint, q_index, value, direction, arm_margin: joint: the joint and its q index (relabeled
            frame), the value it reaches, the sign of its rate there, and how far it must first be from
            the value.
        contact: lift_off: index of the lifting contact among the domain's constraints.
    """

    kind: str
    leg: str = ""
    point: str = ""
    frame_id: int = -1
    joint: str = ""
    q_index: int = -1
    value: float = 0.0
    direction: int = -1
    arm_margin: float = 0.0
    contact: int = 0


@dataclass(frozen=True)
class Domain:
    """One continuous phase and the transition that ends it."""

    name: str
    constraints: tuple[Constraint, ...]
    guard: Guard
    impact: tuple[Constraint, ...] | None
    relabel: bool
    next: str

    @property
    def contacts(self) -> tuple[FrameContact, ...]:
        return tuple(c for c in self.constraints if isinstance(c, FrameContact))

    def holds(self, leg: str) -> bool:
        """Whether the domain holds a contact point of `leg` (relabeled frame)."""
        return any(c.leg == leg for c in self.contacts)


def build_domains(robot: Robot, raw_domains: list[dict], source: str) -> dict[str, Domain]:
    """The domains declared in robot.toml, validated (names, joints, contact points, the cycle)."""
    if not raw_domains:
        raise ModelError(f"{source}: key 'domains': the hybrid model needs at least one domain")

    def constraints(entries_contacts, entries_locks, key) -> tuple[Constraint, ...]:
        out: list[Constraint] = []
        for j, raw in enumerate(entries_contacts):
            c = validated(raw, _CONTACT_SCHEMA, source, f"{key}.contacts[{j}].")
            support = tuple(c["support"]) if c["support"] else None
            if support is not None and len(support) != 4:
                raise ModelError(f"{source}: key '{key}.contacts[{j}].support': expected (L_a, L_b, l_a, l_b)")
            robot.contact_point(c["leg"], c["point"] or None, f"{key}.contacts[{j}].point")
            out.append(contact(robot, c["leg"], c["kind"], c["point"] or None, support, c["sole_depth"]))
        for j, raw in enumerate(entries_locks):
            lock = validated(raw, _LOCK_SCHEMA, source, f"{key}.locks[{j}].")
            out.append(joint_lock(robot, lock["joint"], lock["pushes"]))
        return tuple(out)

    domains = {}
    for i, raw in enumerate(raw_domains):
        key = f"domains[{i}]"
        d = validated(raw, DOMAIN_SCHEMA, source, key + ".")
        held = constraints(d["contacts"], d["locks"], key)
        if not any(isinstance(c, FrameContact) for c in held):
            raise ModelError(f"{source}: key '{key}.contacts': a domain needs at least one contact")
        g = d["guard"]
        if g["kind"] == "foot_height":
            point = robot.contact_point(g["leg"], g["point"] or None, f"{key}.guard.point")
            guard = Guard("foot_height", leg=g["leg"], point=point.name, frame_id=point.frame_id)
        elif g["kind"] == "joint":
            guard = Guard("joint", joint=g["joint"], q_index=robot.joint_index(g["joint"], f"{key}.guard.joint")[0],
                          value=g["value"], direction=g["direction"], arm_margin=g["arm_margin"])
        else:
            if g["contact"] >= len(held) or not isinstance(held[g["contact"]], FrameContact):
                raise ModelError(f"{source}: key '{key}.guard.contact': expected the index of one of the domain's contacts")
            guard = Guard("lift_off", contact=g["contact"])
        impact = d["impact"]
        impact_constraints = constraints(impact["contacts"], impact["locks"], key + ".impact") \
            if impact["contacts"] or impact["locks"] else None
        domains[d["name"]] = Domain(d["name"], held, guard, impact_constraints, d["relabel"], d["next"])
    for domain in domains.values():
        if domain.next not in domains:
            raise ModelError(f"{source}: domain '{domain.name}': next domain '{domain.next}' is not declared; "
                             f"domains: {', '.join(domains)}")
    relabeling = [d for d in domains.values() if d.relabel]
    if len(relabeling) != 1:
        raise ModelError(f"{source}: key 'domains': expected exactly one domain with relabel = true, got {len(relabeling)}")
    return domains

