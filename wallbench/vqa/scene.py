"""The truth of one frame, read from the simulator: which objects each camera sees and how much
of them (MuJoCo's segmentation render, with and without everything in front of the object), their
boxes, colours, states (upright, inverted, lying, held, in or on another object), what the robot
holds, and which rubric stages are done or may come next.

Pixel coordinates are those of the camera's image: x to the right, y down from the top-left
corner; a box is [x1, y1, x2, y2], inclusive.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from wallbench.engine.predicates import PREDICATES
from wallbench.vqa.catalog import ObjectInfo, look_color, object_info

STANDING_CATEGORIES = frozenset(
    {"cup", "jug", "bottle", "can", "carton", "glass", "soap dispenser", "bin", "basket", "bowl"}
)
"""Categories whose upright / inverted / lying state a caption should know."""
SUPPORT_CATEGORIES = frozenset({"plate", "sheet", "board", "card"})
"""Flat objects another may lie on (``on:POOL``)."""
UPRIGHT_COS = math.cos(math.radians(30.0))
"""Body z within 30 degrees of world z: upright (of -z: inverted); otherwise lying."""
_GEOM = int(mujoco.mjtObj.mjOBJ_GEOM)


@dataclass(frozen=True)
class ObjectView:
    """One object as one camera sees it."""

    pool: str
    pixels: int
    """Visible pixels."""
    full_pixels: int
    """Pixels it covers with nothing in front of it (0 when none of it is visible: not rendered then)."""
    robot_pixels: int
    """Of those, pixels the robot covers."""
    box: tuple[int, int, int, int] | None
    """Box of the visible pixels, or None if none."""
    mask: NDArray[np.bool_] = field(repr=False, compare=False)

    @property
    def visible_fraction(self) -> float:
        return self.pixels / self.full_pixels if self.full_pixels else 0.0

    @property
    def centre(self) -> tuple[float, float] | None:
        if self.box is None:
            return None
        return ((self.box[0] + self.box[2]) / 2, (self.box[1] + self.box[3]) / 2)


@dataclass(frozen=True)
class ObjectFacts:
    """What an object is and its state now, independent of the camera."""

    info: ObjectInfo
    color: str
    letter: str | None
    """The character a block shows."""
    text: str | None
    """What is printed on it: a block's character, a sheet's colour word, a card's word."""
    state: tuple[str, ...]
    position: tuple[float, float, float]
    """World position (m)."""
    distance_to_robot: float
    """Horizontal distance from the robot base (m)."""


class _PoolView:
    """The predicates' view of the simulation, with pool objects (not only roles) as entities."""

    def __init__(self, sim: Any) -> None:
        self.data = sim.data
        self.anchors = sim.anchors
        self._objects = sim.layout.objects

    def entity(self, name: str) -> Any:
        return self._objects[name]


class FrameReader:
    """Reads the truth of the current frame of one env (its simulation as it stands)."""

    def __init__(self, env: Any, height: int, width: int) -> None:
        self.env = env
        self.sim = env.sim
        self.height, self.width = height, width
        self.renderer = mujoco.Renderer(self.sim.model, height=height, width=width)
        self.renderer.enable_segmentation_rendering()
        self._option = mujoco.MjvOption()
        self._robot_geoms = np.flatnonzero(self.sim.robot_body_mask[self.sim.model.geom_bodyid])

    def close(self) -> None:
        self.renderer.close()

    # ------------------------------------------------------------------ per camera
    def _segment(self, camera: int) -> NDArray[np.int32]:
        self.renderer.update_scene(self.sim.data, camera=camera, scene_option=self._option)
        seg = self.renderer.render()
        return np.where(seg[..., 1] == _GEOM, seg[..., 0], -1)

    def _alone(self, camera: int, geoms: NDArray[np.int32]) -> NDArray[np.bool_]:
        """The pixels the geoms cover with every other geom taken out of the scene."""
        self.renderer.update_scene(self.sim.data, camera=camera, scene_option=self._option)
        scene = self.renderer.scene
        keep = set(int(g) for g in geoms)
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if not (g.objtype == _GEOM and g.objid in keep):
                g.pos[:] = (0.0, 0.0, -1.0e4)  # far below the floor, out of every view
        seg = self.renderer.render()
        return (seg[..., 1] == _GEOM) & np.isin(seg[..., 0], geoms)

    def views(self, camera: int) -> dict[str, ObjectView]:
        """Every object in play as ``camera`` sees it (those it does not see at all have 0 pixels)."""
        seg = self._segment(camera)
        robot = np.isin(seg, self._robot_geoms)
        out = {}
        for handle in self.sim.active:
            mask = np.isin(seg, handle.geom_ids)
            pixels = int(mask.sum())
            full_pixels = robot_pixels = 0
            if pixels:  # an object out of sight is asked about nowhere: its unoccluded size is not needed
                full = self._alone(camera, handle.geom_ids)
                full_pixels = int(full.sum())
                robot_pixels = int((full & robot).sum())
            box = None
            if pixels:
                ys, xs = np.nonzero(mask)
                box = (int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max()))
            out[handle.name] = ObjectView(handle.name, pixels, max(full_pixels, pixels), robot_pixels, box, mask)
        return out

    # ------------------------------------------------------------------ camera-free facts
    def facts(self) -> dict[str, ObjectFacts]:
        sim, episode = self.sim, self.env.episode
        view = _PoolView(sim)
        base_xy = np.asarray(sim.base_pose()[:2])
        handles = {h.name: h for h in sim.active}
        infos = {name: object_info(name) for name in handles}
        containers = [n for n, h in handles.items() if h.geometry.interior is not None]
        supports = [n for n in handles if infos[n].category in SUPPORT_CATEGORIES]
        held_by = self.held()
        out = {}
        for name, handle in handles.items():
            info = infos[name]
            look = episode.looks.get(name)
            color = look_color(look) if info.color == "look" else info.color
            letter = text = None
            if look and look.startswith("block:"):
                letter = text = look.partition("/")[2] or None
            elif look and look.startswith(("word:", "picture:")):
                text = look.partition(":")[2] or None
            state: list[str] = []
            if info.category in STANDING_CATEGORIES:
                z = float(sim.data.xmat[handle.body_id, 8])
                state.append("upright" if z > UPRIGHT_COS else "inverted" if z < -UPRIGHT_COS else "lying")
            if name in held_by.values():
                state.append("held")
            for other in containers:
                if (
                    other != name
                    and PREDICATES["inside"].bind(view, {"object": name, "container": other, "margin": 0.0})()
                ):
                    state.append(f"in:{other}")
            for other in supports:
                if (
                    other != name
                    and PREDICATES["on_top"].bind(
                        view, {"object": name, "support": other, "margin": 0.0, "z_tol": 0.02}
                    )()
                ):
                    state.append(f"on:{other}")
            pos = sim.data.xpos[handle.body_id]
            out[name] = ObjectFacts(
                info,
                color or "",
                letter,
                text,
                tuple(state),
                tuple(float(v) for v in pos),
                float(np.hypot(*(pos[:2] - base_xy))),
            )
        return out

    def held(self) -> dict[str, str]:
        """Side -> the pool object that gripper holds (both fingers touching it)."""
        out = {}
        for handle in self.sim.active:
            side = self.sim.grasping_side(handle.body_ids)
            if side is not None:
                out[side] = handle.name
        return out


class _Words(dict):
    """Placeholder values; a stage that does not apply this episode may name one there is none of."""

    def __missing__(self, key: str) -> str:
        return "{" + key + "}"


def stage_status(env: Any, stages: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per rubric stage: name, subtask text (placeholders filled), applicable, reached, and
    available (applicable, not reached, every stage it must come after reached)."""
    specs = env.spec_task.rubric
    words = env.episode.words
    reached = {spec.name: bool(rec["reached"]) for spec, rec in zip(specs, stages)}
    out = []
    for spec, rec in zip(specs, stages):
        applicable = bool(rec["applicable"])
        out.append(
            {
                "name": spec.name,
                "subtask": spec.subtask.format_map(_Words(words)),
                "applicable": applicable,
                "reached": reached[spec.name],
                "available": applicable and not reached[spec.name] and all(reached.get(a, False) for a in spec.after),
            }
        )
    return out
