"""A contact sheet of the shipped object meshes: each model resting on a floor, rendered alone
with its name, for the README (``wallbench assets picture --out docs/meshes.png``)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
from PIL import Image, ImageDraw

from wallbench.assets.meshes import mesh_ids
from wallbench.assets.objects import KINDS, MeshParams


def render_model(model_id: str, size: int = 192) -> np.ndarray:
    """``model_id`` at rest on a plain floor, seen from the front-right and above (RGB, uint8)."""
    from wallbench.sim.scene import _Materials

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.visual.global_.offwidth = spec.visual.global_.offheight = size
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], rgba=[0.62, 0.58, 0.52, 1])
    spec.worldbody.add_light(pos=[0.5, -1.0, 2.0], dir=[-0.2, 0.5, -1.0], diffuse=[0.75] * 3, castshadow=False)
    body = spec.worldbody.add_body(name="m")
    geometry = KINDS["mesh"].build(_Materials(spec), body, "m", MeshParams(model=model_id))
    body.pos = [0.0, 0.0, geometry.half_height]
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = [0.0, 0.0, geometry.half_height]
    camera.distance = 2.6 * max(geometry.height, 2 * geometry.yaw_radius)
    camera.elevation, camera.azimuth = -30.0, 60.0
    with mujoco.Renderer(model, size, size) as renderer:
        renderer.update_scene(data, camera)
        return renderer.render()


def mesh_sheet(out: Path, size: int = 192, columns: int = 7) -> Path:
    """Write the contact sheet of every shipped model to ``out`` (PNG)."""
    ids = mesh_ids()
    rows = -(-len(ids) // columns)
    sheet = Image.new("RGB", (columns * size, rows * size), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, model_id in enumerate(ids):
        x, y = (i % columns) * size, (i // columns) * size
        sheet.paste(Image.fromarray(render_model(model_id, size)), (x, y))
        draw.rectangle((x, y, x + size - 1, y + 15), fill=(255, 255, 255))
        draw.text((x + 6, y + 2), model_id, fill=(20, 20, 20))
    out.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out)
    return out
