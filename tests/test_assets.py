"""Object meshes: the OBJ reader, the asset pipeline (license policy, orientation, scale, bytes
rebuilt from the real source package), and the shipped models in real MuJoCo (they rest, collide
through their authored shapes only, hold things inside, render, and load from a card)."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import mujoco
import numpy as np
import pytest

from wallbench.assets.meshes import MESHES, mesh_ids, mesh_model
from wallbench.assets.objects import KINDS, MeshParams, _NoMaterials
from wallbench.engine.spec import find_card, load_task
from wallbench.errors import CardError, ConfigError
from wallbench.tools.obj_reader import ObjError, read_mtl, read_obj

SOURCE = Path("/usr/share/sweethome3d/furniture")

MTL = """newmtl red
Kd 0.9 0.1 0.1
d 0.5
newmtl wood
Kd 0.5 0.4 0.3
map_Kd -s 1 1 1 wood.jpg
"""
OBJ = """mtllib box.mtl
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 0 0 2
vt 0 0
vt 1 0
vt 1 1
vt 0 1
usemtl red
f 1 2 3 4
usemtl wood
f 1/1/1 2/2/1 -1/3/1
"""


# ----------------------------------------------------------------------------- OBJ reader
def test_obj_reader_fans_polygons_and_splits_materials():
    materials = read_mtl(MTL)
    assert materials["red"].rgba == (0.9, 0.1, 0.1, 0.5)
    assert materials["wood"].texture == "wood.jpg"
    red, wood = read_obj(OBJ, materials)
    assert red.material.name == "red" and red.faces.shape == (2, 3) and red.uvs is None
    assert len(red.positions) == 4  # only the corners it uses
    assert wood.uvs is not None and wood.uvs.shape == (3, 2)
    np.testing.assert_array_equal(wood.positions[wood.faces[0]], [[0, 0, 0], [1, 0, 0], [0, 0, 2]])  # -1: the last v


def test_obj_reader_names_the_file_and_line_of_what_it_cannot_read():
    with pytest.raises(ObjError, match=r"mug.obj:3: .*out of range"):
        read_obj("v 0 0 0\nv 1 0 0\nf 1 2 7\n", {}, where="mug.obj")
    with pytest.raises(ObjError, match="material 'glass' is not in the MTL"):
        read_obj("v 0 0 0\nusemtl glass\n", {}, where="mug.obj")


# ----------------------------------------------------------------------------- the pipeline
def _archive(folder: Path, name: str, license_text: str) -> None:
    """A one-model Sweet Home 3D catalogue: a box 1 x 2 x 4 units (x, y up, z front)."""
    corners = [(x, y, z) for x in (0, 1) for y in (0, 4) for z in (0, 2)]
    obj = "mtllib box.mtl\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in corners)
    obj += "usemtl red\n" + "".join(
        f"f {a} {b} {c}\n"
        for a, b, c in (
            (1, 2, 4),
            (1, 4, 3),
            (5, 7, 8),
            (5, 8, 6),
            (1, 5, 6),
            (1, 6, 2),
            (3, 4, 8),
            (3, 8, 7),
            (1, 3, 7),
            (1, 7, 5),
            (2, 6, 8),
            (2, 8, 4),
        )
    )
    props = (
        f"name=Test catalog\nversion=1.0\nlicense={license_text}\n"
        "id#1=Someone#tallbox\nname#1=Tall box\nmodel#1=/mine/box/box.obj\ncreator#1=Some One\n"
        "width#1=10\nheight#1=40\ndepth#1=20\n"
    )
    _write_catalogue(
        folder / name, props, {"mine/box/box.obj": obj, "mine/box/box.mtl": "newmtl red\nKd 0.8 0.2 0.2\n"}
    )


def _write_catalogue(path: Path, props: str, files: dict[str, str]) -> None:
    """A Sweet Home 3D catalogue archive: its properties file and the model files."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        z.writestr("PluginFurnitureCatalog.properties", props)
        for name, text in files.items():
            z.writestr(name, text)
    path.write_bytes(buffer.getvalue())


def _selection(tmp_path: Path, license_id: str) -> Path:
    path = tmp_path / "selection.toml"
    path.write_text(
        f"""[sources.test]
package = "test-package"
folder = "{tmp_path}"
licenses = {{ "Mine.sh3f" = "{license_id}" }}

[models.tall_box]
source = "test"
archive = "Mine.sh3f"
model = "/mine/box/box.obj"
category = "box"
mass = 0.5
triangles = 500
collision = {{ recipe = "box" }}
"""
    )
    return path


def test_pipeline_turns_models_z_up_in_metres_and_writes_manifest_and_attribution(tmp_path):
    from wallbench.tools.asset_pipeline import build

    _archive(tmp_path, "Mine.sh3f", "CC0")
    out = tmp_path / "out"
    (built,) = build(out=out, selection_path=_selection(tmp_path, "CC0-1.0"))
    manifest = json.loads((out / "tall_box" / "manifest.json").read_text())
    # catalogue width 10 cm (x), height 40 cm (y, up), depth 20 cm (z, front): ours x, y, z = 0.1, 0.2, 0.4
    np.testing.assert_allclose(manifest["size"], [0.10, 0.20, 0.40])
    np.testing.assert_allclose(manifest["bounds"], [[-0.05, -0.10, -0.20], [0.05, 0.10, 0.20]])
    assert manifest["author"] == "Some One" and manifest["license"] == "CC0-1.0"
    assert manifest["triangles"] == {"source": 12, "shipped": 12} and built.triangles == 12
    for name, digest in manifest["files"].items():
        import hashlib

        assert hashlib.sha256((out / "tall_box" / name).read_bytes()).hexdigest() == digest
    assert manifest["collision"] == [{"type": "box", "size": [0.05, 0.1, 0.2], "pos": [0.0, 0.0, 0.0]}]
    attribution = (out / "ATTRIBUTION.md").read_text()
    assert "`tall_box` | Tall box | Some One | CC0-1.0" in attribution


def _two_object_archive(folder: Path) -> None:
    """A catalogue model of two OBJ objects: a 1 x 1 x 1 ``cup`` and, beside it, a 3 x 0.2 x 3
    ``saucer``; the whole is 3 units wide, which the catalogue says is 30 cm."""

    def cube(x0, y0, z0, dx, dy, dz, first):
        corners = [(x0 + a * dx, y0 + b * dy, z0 + c * dz) for a in (0, 1) for b in (0, 1) for c in (0, 1)]
        faces = ((1, 2, 4), (1, 4, 3), (5, 7, 8), (5, 8, 6), (1, 5, 6), (1, 6, 2))
        faces += ((3, 4, 8), (3, 8, 7), (1, 3, 7), (1, 7, 5), (2, 6, 8), (2, 8, 4))
        text = "".join(f"v {x} {y} {z}\n" for x, y, z in corners)
        return text + "".join(f"f {a + first} {b + first} {c + first}\n" for a, b, c in faces)

    obj = (
        "mtllib m.mtl\nusemtl white\no cup\n" + cube(1, 0.2, 1, 1, 1, 1, 0) + "o saucer\n" + cube(0, 0, 0, 3, 0.2, 3, 8)
    )
    props = (
        "name=Test catalog\nversion=1.0\nlicense=CC0\n"
        "id#1=Someone#cup\nname#1=Cup\nmodel#1=/mine/cup/cup.obj\ncreator#1=Some One\n"
        "width#1=30\nheight#1=12\ndepth#1=30\n"
    )
    _write_catalogue(
        folder / "Mine.sh3f", props, {"mine/cup/cup.obj": obj, "mine/cup/m.mtl": "newmtl white\nKd 0.9 0.9 0.9\n"}
    )


@pytest.mark.parametrize("leave_out", ['drop = ["saucer"]', 'keep = ["cup"]'])
def test_pipeline_leaves_out_objects_of_a_model_at_the_catalogues_scale(tmp_path, leave_out):
    from wallbench.tools.asset_pipeline import build

    _two_object_archive(tmp_path)
    selection = _selection(tmp_path, "CC0-1.0").read_text().replace("/mine/box/box.obj", "/mine/cup/cup.obj")
    selection = selection.replace("triangles = 500", f"triangles = 500\n{leave_out}")
    (tmp_path / "selection.toml").write_text(selection)
    build(out=tmp_path / "out", selection_path=tmp_path / "selection.toml")
    manifest = json.loads((tmp_path / "out" / "tall_box" / "manifest.json").read_text())
    np.testing.assert_allclose(manifest["size"], [0.10, 0.10, 0.10])  # the cup alone, 10 cm a side
    np.testing.assert_allclose(manifest["bounds"], [[-0.05, -0.05, -0.05], [0.05, 0.05, 0.05]])
    assert manifest["triangles"]["source"] == 12


def test_pipeline_refuses_to_keep_an_object_the_model_has_not(tmp_path):
    from wallbench.tools.asset_pipeline import build

    _two_object_archive(tmp_path)
    selection = _selection(tmp_path, "CC0-1.0").read_text().replace("/mine/box/box.obj", "/mine/cup/cup.obj")
    (tmp_path / "selection.toml").write_text(selection.replace("triangles = 500", 'triangles = 500\nkeep = ["mug"]'))
    with pytest.raises(
        ConfigError, match=r"keep names \['mug'\], which mine/cup/cup.obj has not \(it has \['cup', 'saucer'\]\)"
    ):
        build(out=tmp_path / "out", selection_path=tmp_path / "selection.toml")


@pytest.mark.parametrize("license_id", ["CC-BY-NC-4.0", "CC-BY-NC-SA-4.0", "proprietary", ""])
def test_pipeline_refuses_models_whose_license_is_not_open(tmp_path, license_id):
    from wallbench.tools.asset_pipeline import build

    _archive(tmp_path, "Mine.sh3f", "whatever")
    with pytest.raises(ConfigError, match="is not allowed .*non-commercial, no-derivatives and proprietary"):
        build(out=tmp_path / "out", selection_path=_selection(tmp_path, license_id))
    assert not (tmp_path / "out" / "tall_box").exists()


def test_shipped_attribution_lists_every_model_with_author_and_license():
    text = (MESHES / "ATTRIBUTION.md").read_text()
    ids = mesh_ids()
    assert len(ids) >= 10
    for model_id in ids:
        m = mesh_model(model_id)
        assert f"| `{model_id}` | {m.name} | {m.author} | {m.license} |" in text
        assert m.license in ("CC0-1.0", "CC-BY-3.0", "CC-BY-3.0-US", "CC-BY-4.0")


@pytest.mark.skipif(not SOURCE.is_dir(), reason="needs Debian's sweethome3d-furniture (CI installs it)")
def test_pipeline_rebuilds_the_shipped_models_byte_for_byte_from_the_debian_package():
    pytest.importorskip("fast_simplification", reason="pip install 'wallbench[assets]'")
    pytest.importorskip("scipy")
    from wallbench.tools.asset_pipeline import check, load_selection

    archives = {}
    for model_id, m in load_selection()["models"].items():
        archives.setdefault(m["archive"], model_id)
    assert len(archives) >= 4  # one model of each source archive, simplified ones among them
    assert check(sorted(archives.values()) + ["fork"]) == []


# ----------------------------------------------------------------------------- shipped models in MuJoCo
def _scene(models: dict[str, tuple[float, float]]) -> tuple[mujoco.MjModel, mujoco.MjData, dict]:
    from wallbench.sim.scene import _Materials

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    spec.worldbody.add_light(pos=[0, -1, 3], dir=[0, 0.3, -1])
    mats = _Materials(spec)
    geometry = {}
    for name, pos in models.items():
        body = spec.worldbody.add_body(name=name, pos=[pos[0], pos[1], 0.5])
        body.add_freejoint()
        model_id = name.split("__")[0]
        geometry[name] = KINDS["mesh"].build(mats, body, name, MeshParams(model=model_id))
        body.pos = [pos[0], pos[1], geometry[name].half_height + 0.002]  # set down, not dropped
    model = spec.compile()
    return model, mujoco.MjData(model), geometry


def test_every_shipped_model_rests_upright_with_its_mass_and_collides_only_through_its_authored_geoms():
    ids = mesh_ids()
    model, data, geometry = _scene({m: ((i % 5) * 0.6, (i // 5) * 0.6) for i, m in enumerate(ids)})
    for _ in range(int(3.0 / model.opt.timestep)):  # a tall light bottle set down rocks for about 2 s
        mujoco.mj_step(model, data)
    for model_id in ids:
        body = model.body(model_id).id
        assert model.body_subtreemass[body] == pytest.approx(mesh_model(model_id).mass)
        up = data.xmat[body].reshape(3, 3)[2, 2]
        assert up > 0.98, (model_id, up)
        assert data.xpos[body][2] == pytest.approx(geometry[model_id].half_height, abs=0.004), model_id
        assert np.linalg.norm(data.cvel[body]) < 1e-3, model_id
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == body]
        visual = [g for g in geoms if model.geom(g).name.startswith(f"{model_id}_visual")]
        assert visual and all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in visual)
        assert all(model.geom_group[g] == 3 for g in geoms if g not in visual)  # collision geoms: not drawn
        vertices = np.concatenate([_vertices(p.file) for p in mesh_model(model_id).parts])
        np.testing.assert_allclose(vertices.max(axis=0) - vertices.min(axis=0), mesh_model(model_id).size, atol=2e-6)
    assert data.ncon >= len(ids)  # resting on the floor through the collision geoms (visual ones have none)


@pytest.mark.parametrize(
    "container", ["mug_white", "teacup_flowers", "dustbin", "bullet_bin", "park_bin", "recycling_bin", "clothes_basket"]
)
def test_containers_hold_what_is_dropped_into_them(container):
    from wallbench.sim.scene import _Materials

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    body = spec.worldbody.add_body(name="c", pos=[0, 0, 0.0])
    body.add_freejoint()
    g = KINDS["mesh"].build(_Materials(spec), body, "c", MeshParams(model=container))
    body.pos = [0, 0, g.half_height]
    ball = spec.worldbody.add_body(name="ball", pos=[0, 0, g.height + 0.05])
    ball.add_freejoint()
    radius = min(0.02, g.interior[0] / 3)
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], mass=0.02)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(int(1.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    inside = data.xpos[model.body("ball").id] - data.xpos[model.body("c").id]
    assert np.hypot(inside[0], inside[1]) < g.interior[0], inside  # within the walls
    assert inside[2] < 0.0, inside  # below the container's mid-height: it fell in, not onto a lid


def test_the_mugs_heading_points_at_its_handle():
    m = mesh_model("mug_white")
    vertices = np.concatenate([_vertices(p.file) for p in m.parts])
    heading = np.array(m.handle)
    radius = next(g for g in m.collision if g.type == "cylinder").size[0]
    beyond = vertices[np.hypot(vertices[:, 0], vertices[:, 1]) > radius * 1.1]
    assert len(beyond) > 20  # the handle's vertices
    assert (beyond[:, :2] @ heading[:2] > 0).all()  # all on the heading side
    g = KINDS["mesh"].build(_NoMaterials(), mujoco.MjSpec().worldbody.add_body(), "m", MeshParams(model="mug_white"))
    assert g.heading_axis == m.handle and g.footprint == (radius,)


def _vertices(path: Path) -> np.ndarray:
    rows = [line.split()[1:4] for line in path.read_text().splitlines() if line.startswith("v ")]
    return np.asarray(rows, dtype=float)


def test_shipped_models_render_with_their_textures():
    from wallbench.sim.scene import _Materials

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.worldbody.add_light(pos=[0, -1, 3], dir=[0, 0.3, -1])
    body = spec.worldbody.add_body(name="box", pos=[0, 0, 0])
    KINDS["mesh"].build(_Materials(spec), body, "box", MeshParams(model="cardboard_box"))
    spec.worldbody.add_camera(name="cam", pos=[0, -0.8, 0.3], xyaxes=[1, 0, 0, 0, 0.35, 0.94])
    model = spec.compile()
    assert model.ntex >= 1 and model.nmesh >= 1
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, 96, 96) as renderer:
        renderer.update_scene(data, "cam")
        image = renderer.render()
    centre = image[32:64, 32:64].reshape(-1, 3)
    assert centre.mean() > 40 and centre.std(axis=0).max() > 3  # the box is there, and textured (not flat)


# ----------------------------------------------------------------------------- cards
CARD = find_card("PickPlaceCup").read_text()
MUG = """[objects.mug_white]
kind = "mesh"
model = "mug_white"
"""


def test_a_card_with_mesh_objects_runs_episodes_that_render_them():
    from wallbench.env import WallbenchEnv

    spec = load_task(find_card("PickPlaceCup"))
    assert spec.objects["mug_white"].kind == "mesh"
    env = WallbenchEnv(spec, obs_mode="rgb", image_size=64)
    try:
        for seed in range(3):
            obs, _ = env.reset(seed=seed)
            for _ in range(3):
                obs, *_ = env.step(env.action_space.sample() * 0)
            body = env.sim.bindings["cup"].body_id
            assert env.sim.data.xmat[body][8] > 0.9 or env.sim.data.xmat[body][8] < -0.9  # upright or inverted
            assert all(image.std() > 0 for image in obs["images"].values())
    finally:
        env.close()


def test_a_card_naming_an_unknown_mesh_is_refused_at_load_time(tmp_path):
    assert MUG in CARD, "test fixture out of date"
    path = tmp_path / "mesh_card.toml"
    path.write_text(CARD.replace(MUG, MUG.replace('"mug_white"', '"teapot"')))
    with pytest.raises(CardError, match=r"objects\.mug_white.*no mesh model 'teapot'; models: .*mug_white"):
        load_task(path)


def test_a_mesh_scales_to_the_size_a_card_gives_visual_collision_mass_and_geometry_alike():
    from wallbench.sim.scene import _Materials

    model = mesh_model("dustbin")
    size = (0.32, 0.32, 0.55)
    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    body = spec.worldbody.add_body(name="bin", pos=[0, 0, 0.3])
    body.add_freejoint()
    g = KINDS["mesh"].build(_Materials(spec), body, "bin", MeshParams(model="dustbin", size=size))
    compiled = spec.compile()
    data = mujoco.MjData(compiled)
    mujoco.mj_forward(compiled, data)
    visual = [i for i in range(compiled.ngeom) if compiled.geom(i).name.startswith("bin_visual")]
    points = []
    for i in visual:  # MuJoCo stores a mesh in its inertia frame: back to the world's (the body is unrotated)
        m = compiled.geom_dataid[i]
        local = compiled.mesh_vert[compiled.mesh_vertadr[m] : compiled.mesh_vertadr[m] + compiled.mesh_vertnum[m]]
        points.append(data.geom_xpos[i] + local @ data.geom_xmat[i].reshape(3, 3).T)
    points = np.concatenate(points)
    np.testing.assert_allclose(points.max(axis=0) - points.min(axis=0), size, rtol=1e-4)
    assert g.height == pytest.approx(0.55) and g.footprint[0] == pytest.approx(0.16, abs=1e-3)
    ratio = np.prod(np.array(size) / np.array(model.size))
    assert compiled.body_subtreemass[compiled.body("bin").id] == pytest.approx(model.mass * ratio)


@pytest.mark.parametrize("model_id", ["mug_white", "yogurt_bottle", "plate_bread"])
def test_a_round_model_refuses_a_size_that_squashes_it(tmp_path, model_id):
    assert MUG in CARD, "test fixture out of date"
    path = tmp_path / "mesh_card.toml"
    squashed = f'[objects.mug_white]\nkind = "mesh"\nmodel = "{model_id}"\nsize = [0.1, 0.05, 0.1]\n'
    path.write_text(CARD.replace(MUG, squashed))
    with pytest.raises(CardError, match=r"objects\.mug_white.*is round: its size must keep its x:y proportion"):
        load_task(path)


def test_round_hulls_are_handled_as_cylinders_and_others_as_boxes():
    def geometry(model_id: str):
        return KINDS["mesh"].build(
            _NoMaterials(), mujoco.MjSpec().worldbody.add_body(), "m", MeshParams(model=model_id)
        )

    bottle, carton, bread = geometry("yogurt_bottle"), geometry("milk_carton"), geometry("bread")
    assert bottle.grasp_as == "cylinder" and len(bottle.footprint) == 1
    assert bottle.footprint[0] == pytest.approx(min(mesh_model("yogurt_bottle").size[:2]) / 2)
    assert carton.grasp_as == "box" and bread.grasp_as == "box" and len(bread.footprint) == 2
    assert geometry("dustbin").grasp_as is None  # a container is nobody's to grasp


def test_what_is_set_on_a_mesh_plate_rests_in_its_well_at_the_plates_top():
    """The plate recipe's floor reaches up to the well's surface: a cup set on the plate rests at
    the height the geometry's ``top`` gives (what on_top and the experts read), not on a hull's lid."""
    from wallbench.sim.scene import _Materials

    spec = mujoco.MjSpec()
    spec.compiler.degree = False
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1])
    mats = _Materials(spec)
    plate = spec.worldbody.add_body(name="plate")
    plate.add_freejoint()
    g = KINDS["mesh"].build(mats, plate, "plate", MeshParams(model="plate_bread"))
    plate.pos = [0, 0, g.half_height]
    assert -g.half_height < g.top < g.half_height  # the well's floor lies below the rim
    block = spec.worldbody.add_body(name="block", pos=[0, 0, g.half_height + g.top + 0.02 + 0.005])
    block.add_freejoint()
    block.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.03, 0.03, 0.02], mass=0.2)
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(int(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    rise = data.xpos[model.body("block").id][2] - data.xpos[model.body("plate").id][2]
    assert rise == pytest.approx(g.top + 0.02, abs=0.002)


def test_the_pick_place_cup_expert_solves_the_task_with_mesh_cups_and_plates():
    # the pipeline turns a handle to +x, the convention the experts and rubrics read
    from wallbench.env import WallbenchEnv
    from wallbench.evaluation.reference import ExpertPolicy
    from wallbench.seeding import episode_seed

    spec = load_task(find_card("PickPlaceCup"))
    for split, index in (("id", 0), ("ood", 1)):
        env = WallbenchEnv(spec, split=split, obs_mode="state", control_mode="ee_pose")
        expert = ExpertPolicy()
        expert.bind_env(env)
        obs, info = env.reset(seed=episode_seed("PickPlaceCup", split, index))
        assert spec.objects[env.sim.bindings["cup"].name].kind == "mesh"
        expert.reset(info)
        for _ in range(spec.max_episode_steps):
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            if terminated or truncated:
                break
        env.close()
        assert info["success"], (split, index, info["progress"])


def test_a_mesh_bowl_wears_the_colour_its_episode_gives_and_stands_on_the_table():
    from wallbench.env import WallbenchEnv

    env = WallbenchEnv("InstructionPickPlace", obs_mode="state")
    bowls = 0
    try:
        for seed in range(3):
            env.reset(seed=seed)
            m, d = env.sim.model, env.sim.data
            for role in ("container_0", "container_1", "container_2"):
                handle = env.sim.bindings[role]
                if env.spec_task.objects[handle.name].kind != "mesh":
                    continue
                look = env.episode.looks[handle.name]
                assert look.startswith("color:")
                slot = env.sim.layout.slots[handle.name]
                assert (m.geom_matid[slot.geom_ids] == slot.materials[look]).all()
                bottom = d.xpos[handle.body_id][2] - handle.geometry.half_height
                assert bottom == pytest.approx(env.sim.layout.table_top_z, abs=0.005)
                bowls += 1
    finally:
        env.close()
    assert bowls >= 3
