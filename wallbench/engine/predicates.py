"""The predicate library: named boolean tests on the simulator state, used by rubric stages.

Each predicate validates its card arguments at load time and, per episode, binds them to model
indices, returning a closure evaluated once per control step. Positions are in the world
frame, metres; angles in degrees in cards. A target (``at``, ``target``) is an anchor, an entity
(its origin) or a named point on an entity, ``ENTITY.POINT`` (a board's ``slot_0``, say).

=================  =========================================================================
predicate          true when
=================  =========================================================================
``near``           ``object`` is within ``tol`` of ``target`` (an entity or anchor), over
                   the ``axes`` ("xy" or "xyz")
``upright``        ``object``'s up axis is within ``tol_deg`` of world +z
``aligned``        ``object``'s handle axis, projected on the floor plane, is within
                   ``tol_deg`` of ``direction``
``on_top``         ``object``'s centre is over ``support``'s footprint (shrunk by
                   ``margin``) and its bottom within ``z_tol`` of the support's top
``grasped``        one gripper (or ``arm``) squeezes ``object`` from opposite sides with
                   ``min_force`` per finger, the object off its support, ``lift`` above its
                   reset height and moving with the gripper (``max_slip``)
``pinched``        both fingers of one gripper (or of ``arm``) touch ``object`` (contact only)
``touching``       ``object`` and ``other`` are in contact
``touching_robot`` any robot geom touches ``object``
``resting``        ``object`` moves slower than ``max_speed`` (m/s)
``lifted``         ``object``'s bottom is ``height`` above the table top
``placed``         one of ``object`` (a name or a list of interchangeable ones; a group bound
                   per episode counts as its members) rests, released, within ``tol`` (xy) of
                   ``at``; with ``heading``, pointing within
                   ``heading_tol_deg`` of it (either way, if ``heading_symmetric``); with
                   ``upright_tol_deg``, upright; with ``z_tol``, its bottom within that of
                   the target's height (on the board, not on another block)
``inside``         every body of ``object`` is within ``container``'s opening (shrunk by
                   ``margin``), above its floor and sunk below its rim (a tall can standing in
                   a shallow bowl is in it)
=================  =========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from wallbench.engine.cardio import TableReader
from wallbench.engine.sim_view import SimView

Check = Callable[[], bool]


@dataclass(frozen=True)
class Arg:
    kind: str  # "entity", "entities", "target", "float", "bool", "choice", "vec3"
    default: Any = None
    choices: tuple[str, ...] = ()


_KIND_WORDS = {
    "entity": "role or entity",
    "entities": "role, entity or group",
    "target": "role, entity, anchor or object point (ENTITY.POINT)",
}


class Predicate:
    args: Mapping[str, Arg] = {}

    def validate(self, reader: TableReader, names: Mapping[str, set[str]]) -> dict[str, Any]:
        """Read this predicate's arguments from a card; ``names`` gives, per argument kind
        (``entity``, ``entities``, ``target``), the names it may use."""
        out: dict[str, Any] = {}
        for name, arg in self.args.items():
            required = arg.default is None
            if arg.kind == "entities" and not required and not reader.has(name):
                out[name] = tuple(arg.default)  # an optional list of names, left out
                continue
            if arg.kind in ("entity", "target", "entities"):
                types = (str, list) if arg.kind == "entities" else str
                value = reader.get(name, types) if required else reader.get(name, types, arg.default)
                values = value if isinstance(value, list) else [value]
                if not values or not all(isinstance(v, str) for v in values):
                    raise reader.error(name, "must be a name or a list of names")
                allowed = names[arg.kind]
                for v in values:
                    if v not in allowed:
                        raise reader.error(
                            name,
                            f"names {v!r}, which is no {_KIND_WORDS[arg.kind]} of this task; "
                            f"known: {', '.join(sorted(allowed))}",
                        )
                if arg.kind == "entities":
                    value = tuple(values)
            elif arg.kind == "float":
                value = reader.get(name, float) if required else reader.get(name, float, arg.default)
            elif arg.kind == "bool":
                value = reader.get(name, bool) if required else reader.get(name, bool, arg.default)
            elif arg.kind == "choice":
                value = reader.choice(name, arg.choices, arg.default)
            elif arg.kind == "vec3":
                value = reader.number_list(name, 3) if required else reader.number_list(name, 3, arg.default)
                if value and not any(value):
                    raise reader.error(name, "must not be the zero vector")
            else:  # pragma: no cover
                raise AssertionError(arg.kind)
            out[name] = value
        reader.done()
        return out

    def bind(self, sim: SimView, args: Mapping[str, Any]) -> Check:
        raise NotImplementedError

    def needs(self, args: Mapping[str, Any]) -> dict[str, tuple[Callable[[Any], bool], str]]:
        """Per argument, what the objects it names must have (checked when the card loads)."""
        return {}


def target_point(sim: SimView, name: str) -> Callable[[], np.ndarray]:
    """A world point, now: an anchor, an entity's origin, or a named point on one (``ENTITY.POINT``)."""
    if name in sim.anchors:
        point = sim.anchors[name]
        return lambda: point
    entity, _, point_name = name.partition(".")
    handle = sim.entity(entity)
    bid, xpos, xmat = handle.body_id, sim.data.xpos, sim.data.xmat
    if point_name:
        local = np.asarray(handle.geometry.point(point_name))
        return lambda: xpos[bid] + xmat[bid].reshape(3, 3) @ local
    return lambda: xpos[bid]


class Near(Predicate):
    args = {
        "object": Arg("entity"),
        "target": Arg("target"),
        "tol": Arg("float"),
        "axes": Arg("choice", "xy", ("xy", "xyz")),
    }

    def bind(self, sim, args):
        obj, target = target_point(sim, args["object"]), target_point(sim, args["target"])
        n = 2 if args["axes"] == "xy" else 3
        tol2 = args["tol"] ** 2

        def check() -> bool:
            diff = obj()[:n] - target()[:n]
            return float(diff @ diff) < tol2

        return check


class Upright(Predicate):
    args = {"object": Arg("entity"), "tol_deg": Arg("float", 15.0)}

    def bind(self, sim, args):
        bid = sim.entity(args["object"]).body_id
        xmat = sim.data.xmat
        cos_tol = math.cos(math.radians(args["tol_deg"]))
        return lambda: float(xmat[bid, 8]) > cos_tol  # R[2, 2]: body z . world z


class Aligned(Predicate):
    args = {"object": Arg("entity"), "direction": Arg("vec3"), "tol_deg": Arg("float", 30.0)}

    def needs(self, args):
        return {"object": (_has_heading, "a heading axis")}

    def bind(self, sim, args):
        handle = sim.entity(args["object"])
        axis = handle.geometry.heading_axis
        if axis is None:
            raise ValueError(f"'aligned' needs an object with a heading; {handle.name!r} ({handle.kind}) has none")
        local = np.asarray(axis)
        target = np.asarray(args["direction"], dtype=np.float64)[:2]
        target = target / np.linalg.norm(target)
        cos_tol = math.cos(math.radians(args["tol_deg"]))
        bid, xmat = handle.body_id, sim.data.xmat

        def check() -> bool:
            world = xmat[bid].reshape(3, 3) @ local
            flat = world[:2]
            norm = math.hypot(flat[0], flat[1])
            return norm > 1e-6 and float(flat @ target) / norm > cos_tol

        return check


def _has_heading(geometry: Any) -> bool:
    return geometry.heading_axis is not None


class OnTop(Predicate):
    args = {
        "object": Arg("entity"),
        "support": Arg("entity"),
        "margin": Arg("float", 0.0),
        "z_tol": Arg("float", 0.015),
    }

    def bind(self, sim, args):
        obj, sup = sim.entity(args["object"]), sim.entity(args["support"])
        xpos, xmat = sim.data.xpos, sim.data.xmat
        height = sup.geometry.top + obj.geometry.half_height
        footprint = sup.geometry.footprint
        margin, z_tol = args["margin"], args["z_tol"]
        ob, sb = obj.body_id, sup.body_id

        def check() -> bool:
            rel = xpos[ob] - xpos[sb]
            local = xmat[sb].reshape(3, 3).T @ rel
            if len(footprint) == 1:
                inside = math.hypot(local[0], local[1]) <= footprint[0] - margin
            else:
                inside = abs(local[0]) <= footprint[0] - margin and abs(local[1]) <= footprint[1] - margin
            return inside and abs(local[2] - height) < z_tol

        return check


class Grasped(Predicate):
    """A grasp, not a touch: the fingers of one gripper squeeze the object from opposite sides,
    each pressing with at least ``min_force`` (N) and their forces at least ``opposed_deg`` apart;
    the object is off its support (touching nothing but the robot), ``lift`` (m) above where it
    lay at reset, and moves with the gripper (its speed differs from what the TCP's motion would
    give it by under ``max_slip`` m/s). A closed-finger push, a pinch on the table and a brush of
    both fingers all fail it; the stage's ``hold_steps`` says for how long it must hold.

    With ``first_of`` (entities or groups the object is one of), it never holds once another of
    them has been grasped in this episode: the right object must be the first one picked up, so
    picking up everything in turn earns nothing."""

    args = {
        "object": Arg("entity"),
        "arm": Arg("choice", "any", ("any", "left", "right")),
        "min_force": Arg("float", 1.0),
        "opposed_deg": Arg("float", 120.0),
        "lift": Arg("float", 0.03),
        "max_slip": Arg("float", 0.05),
        "first_of": Arg("entities", ()),
    }

    def bind(self, sim, args):
        own = self._bind_one(sim, args, sim.entity(args["object"]))
        target = sim.entity(args["object"]).name
        others = [self._bind_one(sim, args, h) for n in args["first_of"] for h in sim.entities(n) if h.name != target]
        if not others:
            return own
        spoiled = False

        def check() -> bool:
            nonlocal spoiled
            if not spoiled and any(other() for other in others):
                spoiled = True
            return not spoiled and own()

        return check

    @staticmethod
    def _bind_one(sim, args, handle) -> Check:
        bodies, bid = handle.body_ids, handle.body_id
        sides = list(sim.robot.arms) if args["arm"] == "any" else [args["arm"]]
        xpos, qvel, tcp_xpos = sim.data.xpos, sim.data.qvel, sim.data.site_xpos
        min_force, max_slip = args["min_force"], args["max_slip"]
        cos_opposed = math.cos(math.radians(args["opposed_deg"]))
        floor_z = float(xpos[bid, 2]) + args["lift"]  # bound at reset: where the object lies now
        dof = handle.dof_adr

        def squeezes(side: str) -> bool:
            a, b = sim.finger_forces(bodies, side)
            na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
            return na >= min_force and nb >= min_force and float(a @ b) <= cos_opposed * na * nb

        def moves_with(side: str) -> bool:
            if dof < 0:
                return False
            omega, v_tcp = sim.tcp_velocity(side)
            expected = v_tcp + np.cross(omega, xpos[bid] - tcp_xpos[sim.robot.arms[side].tcp_site])
            return float(np.linalg.norm(qvel[dof : dof + 3] - expected)) < max_slip

        def check() -> bool:
            if float(xpos[bid, 2]) < floor_z or sim.supported(bodies):
                return False
            return any(squeezes(side) and moves_with(side) for side in sides)

        return check


class Pinched(Predicate):
    """Both fingers of one gripper (or of ``arm``) touch ``object``: contact only, not a grasp
    (see ``grasped``). For conditions such as "the plate is not being held"."""

    args = {"object": Arg("entity"), "arm": Arg("choice", "any", ("any", "left", "right"))}

    def bind(self, sim, args):
        bodies = sim.entity(args["object"]).body_ids
        arm = args["arm"]
        if arm == "any":
            return lambda: sim.grasping_side(bodies) is not None
        return lambda: sim.grasping_side(bodies) == arm


class Touching(Predicate):
    args = {"object": Arg("entity"), "other": Arg("entity")}

    def bind(self, sim, args):
        a, b = sim.entity(args["object"]).body_ids, sim.entity(args["other"]).body_ids
        return lambda: sim.in_contact(a, b)


class TouchingRobot(Predicate):
    args = {"object": Arg("entity")}

    def bind(self, sim, args):
        bodies = sim.entity(args["object"]).body_ids
        return lambda: sim.touches_robot(bodies)


class Resting(Predicate):
    args = {"object": Arg("entity"), "max_speed": Arg("float", 0.03)}

    def bind(self, sim, args):
        handle = sim.entity(args["object"])
        limit = args["max_speed"]
        return lambda: sim.object_speed(handle) < limit


class Lifted(Predicate):
    args = {"object": Arg("entity"), "height": Arg("float", 0.05)}

    def bind(self, sim, args):
        handle = sim.entity(args["object"])
        threshold = sim.layout.table_top_z + handle.geometry.half_height + args["height"]
        xpos, bid = sim.data.xpos, handle.body_id
        return lambda: float(xpos[bid, 2]) > threshold


class Placed(Predicate):
    args = {
        "object": Arg("entities"),
        "at": Arg("target"),
        "tol": Arg("float", 0.04),
        "heading": Arg("vec3", ()),
        "heading_tol_deg": Arg("float", 25.0),
        "heading_symmetric": Arg("bool", False),
        "upright_tol_deg": Arg("float", -1.0),
        "max_speed": Arg("float", 0.03),
        "z_tol": Arg("float", -1.0),
    }

    def needs(self, args):
        return {"object": (_has_heading, "a heading axis")} if len(args["heading"]) else {}

    def bind(self, sim, args):
        target = target_point(sim, args["at"])
        handles = [h for name in args["object"] for h in sim.entities(name)]
        xpos, xmat = sim.data.xpos, sim.data.xmat
        tol2 = args["tol"] ** 2
        heading = np.asarray(args["heading"], dtype=np.float64)[:2] if len(args["heading"]) else None
        if heading is not None:
            heading = heading / np.linalg.norm(heading)
            for h in handles:
                if h.geometry.heading_axis is None:
                    raise ValueError(f"'placed' with a heading needs objects with one; {h.name!r} has none")
        cos_heading = math.cos(math.radians(args["heading_tol_deg"]))
        symmetric = args["heading_symmetric"]
        cos_up = math.cos(math.radians(args["upright_tol_deg"])) if args["upright_tol_deg"] >= 0 else None
        limit = args["max_speed"]
        z_tol = args["z_tol"]

        def one(h, point) -> bool:
            diff = xpos[h.body_id, :2] - point[:2]
            if float(diff @ diff) >= tol2:
                return False
            if z_tol >= 0 and abs(xpos[h.body_id, 2] - h.geometry.half_height - point[2]) > z_tol:
                return False
            mat = xmat[h.body_id].reshape(3, 3)
            if cos_up is not None and mat[2, 2] < cos_up:
                return False
            if heading is not None:
                world = (mat @ np.asarray(h.geometry.heading_axis))[:2]
                norm = math.hypot(world[0], world[1])
                cos = float(world @ heading) / norm if norm > 1e-6 else -1.0
                if (abs(cos) if symmetric else cos) < cos_heading:
                    return False
            return sim.object_speed(h) < limit and not sim.touches_robot(h.body_ids)

        def check() -> bool:
            point = target()  # once per step, whichever candidates it is tried against
            return any(one(h, point) for h in handles)

        return check


class Inside(Predicate):
    args = {"object": Arg("entity"), "container": Arg("entity"), "margin": Arg("float", 0.0)}

    def needs(self, args):
        return {"container": (lambda g: g.interior is not None, "an opening (a container)")}

    def bind(self, sim, args):
        obj, box = sim.entity(args["object"]), sim.entity(args["container"])
        if box.geometry.interior is None:
            raise ValueError(f"'inside' needs a container; {box.name!r} ({box.kind}) is none")
        hx, hy, height = box.geometry.interior
        margin = args["margin"]
        xpos, xmat = sim.data.xpos, sim.data.xmat
        bodies = obj.body_ids

        rise = obj.geometry.half_height  # body origin above the object's bottom
        base = box.geometry.half_height  # the container's origin above its bottom

        def check() -> bool:
            local = (xpos[bodies] - xpos[box.body_id]) @ xmat[box.body_id].reshape(3, 3)
            above_bottom = local[:, 2] + base
            return bool(
                np.all(np.abs(local[:, 0]) <= hx - margin)
                and np.all(np.abs(local[:, 1]) <= hy - margin)
                and np.all(above_bottom - rise < height)
                and np.all(above_bottom >= 0.0)
            )

        return check


PREDICATES: dict[str, Predicate] = {
    "near": Near(),
    "upright": Upright(),
    "aligned": Aligned(),
    "on_top": OnTop(),
    "grasped": Grasped(),
    "pinched": Pinched(),
    "touching": Touching(),
    "touching_robot": TouchingRobot(),
    "resting": Resting(),
    "lifted": Lifted(),
    "placed": Placed(),
    "inside": Inside(),
}
