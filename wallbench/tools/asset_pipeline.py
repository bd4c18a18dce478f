"""The asset pipeline: openly licensed furniture-catalogue models → MuJoCo-ready meshes.

``wallbench assets build`` reads the models chosen in ``wallbench/assets/mesh_sources.toml``
from their source package (today Debian's ``sweethome3d-furniture``: Sweet Home 3D catalogues,
zip archives of OBJ + MTL + JPEG/PNG with a properties file giving each model's name, creator and
size), and for each writes a folder under ``wallbench/assets/meshes/``:

* ``partK.obj`` — one mesh per material, turned Z-up (Sweet Home 3D is Y-up, front towards +z:
  ``(x, y, z) → (x, -z, y)``), scaled to the catalogue's size in metres (or the size the
  selection gives), centred on its bounding box, simplified to the selection's triangle budget
  (quadric decimation, texture coordinates carried along); ``partK.png`` its texture, at most
  :data:`MAX_TEXTURE` pixels a side;
* ``collision.obj`` — for the ``hull`` recipe, the convex hull MuJoCo collides with;
* ``manifest.json`` — where it came from (package and version, archive and its sha256, model path,
  catalogue id), license and author, triangle counts, size, mass, the collision geoms the recipe
  authored, and the sha256 of every file written.

``ATTRIBUTION.md`` lists every model's author and license, as CC-BY requires. A model whose
license is not one of :data:`ALLOWED_LICENSES` (non-commercial, no-derivatives, proprietary or
unknown) is refused. Builds are deterministic: the same sources and library versions give the same
bytes (``wallbench assets check`` rebuilds into a scratch folder and compares).

Collision recipes (authored in the selection; the object's frame, metres, z up, origin at the
bounding-box centre): ``box`` (the bounding box; thin items such as cutlery), ``hull`` (the
convex hull, for solid items: bottles, cartons, bread, plates), ``round_container`` (a ring of
wall boxes and a bottom disc, so things fit inside: mugs, cups, round bins; ``handle = "x"`` or
``"y"`` names the axis a handle lies on: its side is found from the vertices, the model is
turned so that the handle points along +x as every cup's does, and a box covers it) and
``box_container`` (four walls and a bottom: square bins, baskets, cardboard boxes).
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import math
import re
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from wallbench.errors import ConfigError
from wallbench.tools.obj_reader import Part, read_mtl, read_obj

ASSETS = Path(__file__).resolve().parent.parent / "assets"
SELECTION = ASSETS / "mesh_sources.toml"
OUTPUT = ASSETS / "meshes"
MAX_TEXTURE = 512
"""Largest texture side written (pixels); a 224² camera never sees more of an object."""
ALLOWED_LICENSES = ("CC0-1.0", "CC-BY-3.0", "CC-BY-3.0-US", "CC-BY-4.0")
"""Licenses the pipeline accepts (SPDX ids): public domain or attribution only."""
Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
"""Sweet Home 3D (Y-up, front +z) to wallbench (Z-up, front -y)."""


@dataclass(frozen=True)
class Built:
    model: str
    folder: Path
    triangles: int
    source_triangles: int


# ----------------------------------------------------------------------------- selection
def load_selection(path: Path = SELECTION) -> dict[str, Any]:
    """The selection file: ``[sources.NAME]`` and ``[models.ID]`` tables, checked."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the asset selection ({exc})") from None
    sources, models = data.get("sources", {}), data.get("models", {})
    for model_id, m in models.items():
        where = f"{path} [models.{model_id}]"
        if not re.fullmatch(r"[a-z0-9_]+", model_id):
            raise ConfigError(f"{where}: model ids are lowercase letters, digits and underscores")
        for key in ("source", "archive", "model", "category", "mass", "triangles", "collision"):
            if key not in m:
                raise ConfigError(f"{where}: missing {key!r}")
        if m["source"] not in sources:
            raise ConfigError(f"{where}: unknown source {m['source']!r}; sources: {', '.join(sources)}")
        if not (isinstance(m["mass"], int | float) and m["mass"] > 0 and math.isfinite(m["mass"])):
            raise ConfigError(f"{where}: mass must be a positive number of kg, got {m['mass']!r}")
        if not (isinstance(m["triangles"], int) and m["triangles"] >= 12):
            raise ConfigError(f"{where}: triangles must be a whole number >= 12, got {m['triangles']!r}")
        recipe = m["collision"].get("recipe")
        if recipe not in RECIPES:
            raise ConfigError(f"{where}: collision recipe {recipe!r} unknown; recipes: {', '.join(RECIPES)}")
    return data


# ----------------------------------------------------------------------------- source catalogues
def read_catalogue(archive: zipfile.ZipFile) -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    """A Sweet Home 3D catalogue's header (name, version, license …) and its entries by model path."""
    text = archive.read("PluginFurnitureCatalog.properties").decode("latin-1")
    header: dict[str, str] = {}
    entries: dict[int, dict[str, str]] = {}
    for line in text.splitlines():
        if not line or line.startswith("#") or "=" not in line:
            continue
        key, _, value = line.partition("=")
        key, _, number = key.partition("#")
        if number.isdigit():
            entries.setdefault(int(number), {})[key] = value.strip()
        else:
            header[key] = value.strip()
    return header, {e["model"]: e for e in entries.values() if "model" in e}


@functools.cache
def package_version(package: str) -> str | None:
    """The installed Debian package's version, or None (not a Debian system, not installed)."""
    try:
        out = subprocess.run(["dpkg-query", "-W", "-f=${Version}", package], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    version = out.stdout.strip() if out.returncode == 0 else ""
    return version or None


def tool_versions() -> dict[str, str]:
    """The libraries whose output the shipped bytes depend on (a rebuild with others may differ)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("numpy", "scipy", "fast-simplification", "pillow"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "absent"
    return out


# ----------------------------------------------------------------------------- geometry
def _model_rotation(entry: dict[str, str]) -> NDArray[np.float64]:
    values = entry.get("modelRotation")
    if not values:
        return np.eye(3)
    return np.array([float(v) for v in values.split()], dtype=np.float64).reshape(3, 3)


def place(
    parts: list[Part], entry: dict[str, str], size: list[float] | None, whole: list[Part] | None = None
) -> tuple[list[Part], NDArray]:
    """Rotate as the catalogue says, scale the bounding box to its size (cm → m, or to ``size``
    in metres, our axes), turn Z-up and centre on the bounding box. Returns the parts and the size.

    ``whole``: the whole model when ``parts`` leave some of it out (a saucer): its box is the one
    the catalogue's size gives, and the kept parts are centred on their own box. A ``size`` is
    always the kept parts' own."""
    rotation = _model_rotation(entry)
    rotated = [p.positions @ rotation.T for p in parts]
    every = np.concatenate(rotated)
    low, high = every.min(axis=0), every.max(axis=0)
    extent = np.maximum(high - low, 1e-9)
    if size is not None:  # ours is (x, y, z) Z-up: theirs is (x, z, y)
        scale = np.array([size[0], size[2], size[1]], dtype=np.float64) / extent
    else:
        reference = np.concatenate([p.positions @ rotation.T for p in whole]) if whole else every
        catalogue = np.array([float(entry["width"]), float(entry["height"]), float(entry["depth"])]) / 100.0
        scale = catalogue / np.maximum(reference.max(axis=0) - reference.min(axis=0), 1e-9)
    centre = (low + high) / 2
    out = []
    for part, points in zip(parts, rotated):
        placed = ((points - centre) * scale) @ Z_UP.T
        out.append(Part(part.material, placed, part.uvs, part.faces))
    return out, np.abs(Z_UP @ (extent * scale))


def simplify(part: Part, target: int) -> Part:
    """``part`` decimated to about ``target`` triangles (fast-simplification's quadric decimation
    after welding equal positions; each kept vertex keeps the texture coordinate of one of the
    vertices collapsed into it). Parts already within the target are returned as they are."""
    if len(part.faces) <= target:
        return part
    try:
        import fast_simplification
    except ImportError:
        raise ConfigError("building assets needs fast-simplification: pip install 'wallbench[assets]'") from None
    rounded = np.round(part.positions, 7)
    welded, first, inverse = np.unique(rounded, axis=0, return_index=True, return_inverse=True)
    faces = inverse.reshape(-1)[part.faces]
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])]
    reduction = 1.0 - target / len(faces)
    _, _, collapses = fast_simplification.simplify(
        welded, faces.astype(np.int64), target_reduction=reduction, return_collapses=True
    )
    points, triangles, mapping = fast_simplification.replay_simplification(welded, faces.astype(np.int64), collapses)
    uvs = None
    if part.uvs is not None:  # each new vertex: the coordinate of the first welded vertex mapped to it
        mapping = np.asarray(mapping)
        new_ids, firsts = np.unique(mapping, return_index=True)
        keep = new_ids >= 0  # vertices no triangle used map to -1
        uvs = np.zeros((len(points), 2))
        uvs[new_ids[keep]] = part.uvs[first][firsts[keep]]
    return Part(part.material, np.asarray(points, dtype=np.float64), uvs, np.asarray(triangles, dtype=np.int64))


def two_sided(part: Part) -> Part:
    """``part`` with every triangle also facing the other way, on vertex copies of its own (so that
    each side keeps its own normals): a shell without thickness then shows from both sides."""
    n = len(part.positions)
    return Part(
        part.material,
        np.concatenate([part.positions, part.positions]),
        None if part.uvs is None else np.concatenate([part.uvs, part.uvs]),
        np.concatenate([part.faces, part.faces[:, ::-1] + n]),
    )


def budget(parts: list[Part], triangles: int) -> list[int]:
    """Per part, its share of ``triangles`` (by its own count; at least 12 each)."""
    total = sum(len(p.faces) for p in parts)
    if total <= triangles:
        return [len(p.faces) for p in parts]
    return [max(12, round(triangles * len(p.faces) / total)) for p in parts]


# ----------------------------------------------------------------------------- collision recipes
def _box(half: Iterable[float], pos: Iterable[float]) -> dict[str, Any]:
    return {"type": "box", "size": [round(float(v), 6) for v in half], "pos": [round(float(v), 6) for v in pos]}


def recipe_box(points: NDArray, size: NDArray, spec: dict[str, Any]) -> list[dict[str, Any]]:
    """The bounding box (optionally ``inset`` metres on every side), at least ``min_height`` tall
    (raised from the model's bottom: a 3 mm knife collides as a box a gripper's pads can close on)."""
    inset, min_height = float(spec["inset"]), float(spec["min_height"])
    half = np.maximum(size / 2 - inset, 1e-4)
    lift = 0.0
    if 2 * half[2] < min_height:
        lift = min_height / 2 - half[2]
        half[2] = min_height / 2
    return [_box(half, (0, 0, lift))]


def recipe_ellipsoid(points: NDArray, size: NDArray, spec: dict[str, Any]) -> list[dict[str, Any]]:
    """The ellipsoid inscribed in the bounding box: a round fruit that, set down, stays as it lies
    (a hull of a scanned apple rests on a facet, not where a sampler put it)."""
    return [{"type": "ellipsoid", "size": [round(float(v), 6) for v in size / 2], "pos": [0.0, 0.0, 0.0]}]


def recipe_hull(points: NDArray, size: NDArray, spec: dict[str, Any]) -> list[dict[str, Any]]:
    """The convex hull of the visual mesh (``collision.obj``); MuJoCo keeps at most
    ``max_vertices`` of its vertices (``maxhullvert``)."""
    return [{"type": "mesh", "file": "collision.obj", "max_vertices": int(spec["max_vertices"])}]


def body_axis(points: NDArray, spec: dict[str, Any]) -> tuple[NDArray, float]:
    """A round container's vertical axis (x, y) and radius (m). With ``handle = "x"`` or ``"y"``
    the body is a cylinder as wide as the other axis' extent, at the end of the handle axis where
    the mesh's mid-height vertices fit it best (the handle is at the other end): found, not given."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    middle = (lo + hi) / 2
    band = points[np.abs(points[:, 2] - middle[2]) < 0.2 * (hi[2] - lo[2])]  # the wall, not a flared rim
    if spec.get("handle") is None:
        return middle[:2].copy(), float(min(hi[0] - lo[0], hi[1] - lo[1]) / 2)
    axis = {"x": 0, "y": 1}[spec["handle"]]
    radius = float((band[:, 1 - axis].max() - band[:, 1 - axis].min()) / 2)

    def candidate(sign: float) -> NDArray:  # the handle at the +sign end, the body at the other
        c = middle[:2].copy()
        c[axis] = (lo[axis] + radius) if sign > 0 else (hi[axis] - radius)
        return c

    def fit(sign: float) -> int:
        return int((np.abs(np.hypot(*(band[:, :2] - candidate(sign)).T) - radius) < 0.1 * radius).sum())

    return candidate(1.0 if fit(1.0) >= fit(-1.0) else -1.0), radius


def _turn_to_x(direction: str) -> NDArray:
    """The rotation about z that turns the model's ``direction`` ("+y", "-x", ...) to +x."""
    angle = {"+x": 0.0, "-x": math.pi, "+y": -math.pi / 2, "-y": math.pi / 2}[direction]
    c, s = round(math.cos(angle)), round(math.sin(angle))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _turn_handle_to_x(points: NDArray, axis: str) -> NDArray:
    """The rotation about z that brings a handle on ``axis`` (the side its vertices reach furthest
    from the body's axis at the origin) to +x."""
    column = {"x": 0, "y": 1}[axis]
    sign = "+" if points[:, column].max() > -points[:, column].min() else "-"
    return _turn_to_x(sign + axis)


def recipe_round_container(points: NDArray, size: NDArray, spec: dict[str, Any]) -> list[dict[str, Any]]:
    """A ring of ``segments`` wall boxes ``wall`` thick and a ``bottom`` thick floor around the
    body's axis (:func:`body_axis`), and with a ``handle`` a box over what lies beyond the wall."""
    wall, bottom, segments = float(spec["wall"]), float(spec["bottom"]), int(spec["segments"])
    centre, radius = body_axis(points, spec)
    z0, z1 = float(points[:, 2].min()), float(points[:, 2].max())
    geoms: list[dict[str, Any]] = [
        {
            "type": "cylinder",
            "size": [round(radius, 6), round(bottom / 2, 6)],
            "pos": [round(float(centre[0]), 6), round(float(centre[1]), 6), round(z0 + bottom / 2, 6)],
        }
    ]
    chord = 2 * radius * math.tan(math.pi / segments)
    r = radius - wall / 2
    for k in range(segments):
        angle = 2 * math.pi * k / segments
        at = (centre[0] + r * math.cos(angle), centre[1] + r * math.sin(angle), (z0 + z1) / 2)
        geoms.append({**_box((wall / 2, chord / 2 + wall / 4, (z1 - z0) / 2), at), "yaw": round(angle, 6)})
    if spec.get("handle") is not None:
        axis = {"x": 0, "y": 1}[spec["handle"]]
        offset = points[:, axis] - centre[axis]
        sign = 1.0 if offset.max() > -offset.min() else -1.0
        beyond = points[sign * offset > radius * 0.98]
        lo, hi = beyond.min(axis=0), beyond.max(axis=0)
        geoms.append({**_box((hi - lo) / 2, (lo + hi) / 2), "handle": ("+" if sign > 0 else "-") + spec["handle"]})
    return geoms


def recipe_box_container(points: NDArray, size: NDArray, spec: dict[str, Any]) -> list[dict[str, Any]]:
    """Four walls ``wall`` thick and a ``bottom`` thick floor filling the bounding box, or with
    ``part`` (a material of the model: a hamper's sack; ``points`` are then that part's) that
    part's box in x and y, up to its top."""
    wall, bottom = float(spec["wall"]), float(spec["bottom"])
    hx, hy, hz = size / 2
    top = hz
    if spec.get("part") is not None:
        hx, hy = float(np.abs(points[:, 0]).max()), float(np.abs(points[:, 1]).max())
        top = float(points[:, 2].max())
    h, z = (top + hz) / 2, (top - hz) / 2  # the walls' half height and centre: from the bottom up to the top
    return [
        _box((hx, hy, bottom / 2), (0, 0, -hz + bottom / 2)),
        _box((wall / 2, hy, h), (hx - wall / 2, 0, z)),
        _box((wall / 2, hy, h), (-hx + wall / 2, 0, z)),
        _box((hx - wall, wall / 2, h), (0, hy - wall / 2, z)),
        _box((hx - wall, wall / 2, h), (0, -hy + wall / 2, z)),
    ]


PLATE_RING_INSET = 0.002
"""How far inside a plate's floor disc its rim ring ends (m), so that a finger pushing the plate at
its side meets the round disc, not a ring box's flat face (which would turn the push aside)."""


def recipe_plate(points: NDArray, size: NDArray, spec: dict[str, Any]) -> list[dict[str, Any]]:
    """A round plate: a floor disc as wide as the plate up to the well's surface (the highest vertex
    within half the radius of the axis: found, not given) and on it a ring of ``segments`` boxes
    ``rim`` wide up to the plate's top. What is put on the plate rests in its well, not on a hull's
    lid; a finger low at its side pushes a round disc; a gripper pinches the ring."""
    rim, segments = float(spec["rim"]), int(spec["segments"])
    radius = float(min(size[0], size[1]) / 2)
    z0, z1 = float(points[:, 2].min()), float(points[:, 2].max())
    near_axis = points[np.hypot(points[:, 0], points[:, 1]) < 0.5 * radius]
    well = float(near_axis[:, 2].max()) if len(near_axis) else z0 + (z1 - z0) / 2
    geoms: list[dict[str, Any]] = [
        {
            "type": "cylinder",
            "size": [round(radius, 6), round((well - z0) / 2, 6)],
            "pos": [0.0, 0.0, round((z0 + well) / 2, 6)],
        }
    ]
    chord = 2 * radius * math.tan(math.pi / segments)
    r = radius - PLATE_RING_INSET - rim / 2  # the disc's round edge stands proud: what a push meets
    for k in range(segments):
        angle = 2 * math.pi * k / segments
        at = (r * math.cos(angle), r * math.sin(angle), (well + z1) / 2)
        geoms.append({**_box((rim / 2, chord / 2, (z1 - well) / 2), at), "yaw": round(angle, 6)})
    return geoms


RECIPE_DEFAULTS: dict[str, dict[str, Any]] = {
    "box": {"inset": 0.0, "min_height": 0.0},
    "hull": {"max_vertices": 32, "round": False},
    "round_container": {"wall": 0.006, "bottom": 0.008, "segments": 12, "handle": None},
    "box_container": {"wall": 0.008, "bottom": 0.01, "part": None},
    "plate": {"rim": 0.03, "segments": 16},
    "ellipsoid": {},
}
"""Each recipe's parameters (m, or counts) where the selection gives none; the manifest records
the recipe with these filled in, which is what the object kind reads."""
RECIPES = {
    "box": recipe_box,
    "hull": recipe_hull,
    "round_container": recipe_round_container,
    "box_container": recipe_box_container,
    "plate": recipe_plate,
    "ellipsoid": recipe_ellipsoid,
}


# ----------------------------------------------------------------------------- writing
def _obj_text(part: Part) -> str:
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in part.positions]
    if part.uvs is not None:
        lines += [f"vt {u:.6f} {v:.6f}" for u, v in part.uvs]
        lines += [f"f {a + 1}/{a + 1} {b + 1}/{b + 1} {c + 1}/{c + 1}" for a, b, c in part.faces]
    else:
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in part.faces]
    return "\n".join(lines) + "\n"


def _hull_text(points: NDArray) -> str:
    from scipy.spatial import ConvexHull

    hull = ConvexHull(points)
    used = np.unique(hull.simplices)
    index = {int(v): i for i, v in enumerate(used)}
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in points[used]]
    lines += [f"f {index[int(a)] + 1} {index[int(b)] + 1} {index[int(c)] + 1}" for a, b, c in hull.simplices]
    return "\n".join(lines) + "\n"


def _png(data: bytes) -> bytes:
    image = Image.open(io.BytesIO(data)).convert("RGB")
    if max(image.size) > MAX_TEXTURE:
        scale = MAX_TEXTURE / max(image.size)
        image = image.resize((max(1, round(image.width * scale)), max(1, round(image.height * scale))), Image.LANCZOS)
    out = io.BytesIO()
    image.save(out, format="PNG", optimize=False, compress_level=9)
    return out.getvalue()


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def build_model(model_id: str, selection: dict[str, Any], out: Path, folder: Path | None = None) -> Built:
    """Convert one model of the selection into ``out/model_id`` (replacing what was there)."""
    m = selection["models"][model_id]
    source = selection["sources"][m["source"]]
    folder = Path(folder or source["folder"])
    archive_path = folder / m["archive"]
    if not archive_path.is_file():
        raise ConfigError(
            f"model {model_id}: {archive_path} not found; install the source package "
            f"({source.get('install', source['package'])}) or give its folder (--source)"
        )
    license_id = source["licenses"].get(m["archive"])
    if license_id not in ALLOWED_LICENSES:
        raise ConfigError(
            f"model {model_id}: license {license_id or 'unknown'!s} of {m['archive']} is not allowed "
            f"(allowed: {', '.join(ALLOWED_LICENSES)}; "
            "non-commercial, no-derivatives and proprietary models are refused)"
        )
    raw = archive_path.read_bytes()
    archive = zipfile.ZipFile(io.BytesIO(raw))
    header, entries = read_catalogue(archive)
    if m["model"] not in entries:
        raise ConfigError(f"model {model_id}: {m['model']} is not in {m['archive']}'s catalogue")
    entry = entries[m["model"]]
    obj_name = m["model"].lstrip("/")
    base = obj_name.rsplit("/", 1)[0]
    obj_text = archive.read(obj_name).decode("latin-1")
    mtl_file = re.search(r"^mtllib\s+(.+)$", obj_text, re.M)
    materials = read_mtl(archive.read(f"{base}/{mtl_file.group(1).strip()}").decode("latin-1")) if mtl_file else {}
    where = f"{m['archive']}:{obj_name}"
    whole = read_obj(obj_text, materials, where=where)
    drop = frozenset(m.get("drop", ()))
    if "keep" in m:  # every other object of the file is dropped
        objects = re.findall(r"^o\s+(.+?)\s*$", obj_text, re.M)
        missing = sorted(set(m["keep"]) - set(objects))
        if missing:
            raise ConfigError(f"model {model_id}: keep names {missing}, which {obj_name} has not (it has {objects})")
        drop = drop | frozenset(o for o in objects if o not in m["keep"])
    parts = read_obj(obj_text, materials, where=where, skip_objects=drop) if drop else whole
    if not parts:
        raise ConfigError(f"model {model_id}: nothing is left after dropping {sorted(drop)}")
    source_triangles = sum(len(p.faces) for p in parts)  # of what is kept
    parts = [simplify(p, t) for p, t in zip(parts, budget(parts, m["triangles"]))]
    # after simplifying, which moves vertices: exact size
    parts, size = place(parts, entry, m.get("size"), whole if drop else None)
    if m.get("double_sided", False):  # a thin shell (a bowl): drawn from inside too
        parts = [two_sided(p) for p in parts]
    every = np.concatenate([p.positions for p in parts])
    recipe = {**RECIPE_DEFAULTS[m["collision"]["recipe"]], **m["collision"]}  # recorded resolved
    if recipe["recipe"] == "round_container":  # the origin on the body's axis, not the handle's box
        centre, _ = body_axis(every, recipe)
        shift = np.array([centre[0], centre[1], 0.0])
        parts = [Part(p.material, p.positions - shift, p.uvs, p.faces) for p in parts]
        every = every - shift
        if recipe.get("handle") is not None:  # turned so that the handle points along +x, as every cup's does
            turn = _turn_handle_to_x(every, recipe["handle"])
            parts = [Part(p.material, p.positions @ turn.T, p.uvs, p.faces) for p in parts]
            every = every @ turn.T
            size = np.abs(turn) @ size
            recipe["handle"] = "x"

    if "front" in m:  # a utensil's head: turned to +x, the heading the experts and rubrics read
        if m["front"] not in ("+x", "-x", "+y", "-y"):
            raise ConfigError(f"model {model_id}: front {m['front']!r}: choose +x, -x, +y or -y")
        turn = _turn_to_x(m["front"])
        parts = [Part(p.material, p.positions @ turn.T, p.uvs, p.faces) for p in parts]
        every = every @ turn.T
        size = np.abs(turn) @ size

    files: dict[str, bytes] = {}
    part_rows = []
    for k, part in enumerate(parts):
        row: dict[str, Any] = {
            "file": f"part{k}.obj",
            "material": part.material.name,
            "rgba": [round(c, 4) for c in part.material.rgba],
            "triangles": int(len(part.faces)),
        }
        texture = part.material.texture
        if texture and part.uvs is not None:
            files[f"part{k}.png"] = _png(archive.read(f"{base}/{texture}"))
            row["texture"] = f"part{k}.png"
        files[f"part{k}.obj"] = _obj_text(part).encode()
        part_rows.append(row)
    fitted = every
    if recipe.get("part") is not None:  # the recipe fits one part (by material name)
        chosen = [p.positions for p in parts if p.material.name == recipe["part"]]
        if not chosen:
            names = sorted({p.material.name for p in parts})
            raise ConfigError(f"model {model_id}: collision part {recipe['part']!r} is no material of it ({names})")
        fitted = np.concatenate(chosen)
    collision = RECIPES[recipe["recipe"]](fitted, size, recipe)
    if any(g["type"] == "mesh" for g in collision):
        files["collision.obj"] = _hull_text(every).encode()
    manifest = {
        "id": model_id,
        "name": entry.get("name", model_id),
        "category": m["category"],
        "license": license_id,
        "author": entry.get("creator", header.get("provider", "")),
        "source": {
            "package": source["package"],
            "package_version": package_version(source["package"]),
            "catalogue": header.get("name", ""),
            "catalogue_version": header.get("version", ""),
            "catalogue_license": header.get("license", ""),
            "archive": m["archive"],
            "archive_sha256": _sha256(raw),
            "model": m["model"],
            "catalogue_id": entry.get("id", ""),
        },
        "size": [round(float(v), 6) for v in size],
        "bounds": [[round(float(v), 6) for v in every.min(axis=0)], [round(float(v), 6) for v in every.max(axis=0)]],
        "mass": float(m["mass"]),
        "triangles": {"source": source_triangles, "shipped": sum(r["triangles"] for r in part_rows)},
        "parts": part_rows,
        "collision": collision,
        "recipe": dict(sorted(recipe.items())),
        **({"heading": [1.0, 0.0, 0.0]} if "front" in m else {}),
        "files": {name: _sha256(data) for name, data in sorted(files.items())},
        "tools": tool_versions(),
    }
    target = out / model_id
    if target.exists():
        shutil.rmtree(target)
    target.mkdir(parents=True)
    for name, data in files.items():
        (target / name).write_bytes(data)
    (target / "manifest.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
    return Built(model_id, target, manifest["triangles"]["shipped"], source_triangles)


def write_attribution(out: Path) -> Path:
    """``ATTRIBUTION.md`` from every manifest under ``out``: model, author, license, source."""
    rows = []
    for manifest_path in sorted(out.glob("*/manifest.json")):
        m = json.loads(manifest_path.read_text())
        s = m["source"]
        rows.append(
            f"| `{m['id']}` | {m['name']} | {m['author']} | {m['license']} | "
            f"{s['catalogue']} ({s['archive']}, `{s['model']}`), Debian package `{s['package']}` |"
        )
    text = "\n".join(
        [
            "# Attribution",
            "",
            "The object meshes and textures under this folder are converted (re-oriented, rescaled,",
            "simplified, textures resized) by `wallbench assets build` from the models below. Each",
            "keeps its author's license; CC-BY models require this attribution. License texts:",
            "CC0 1.0 <https://creativecommons.org/publicdomain/zero/1.0/>, CC BY 3.0",
            "<https://creativecommons.org/licenses/by/3.0/>, CC BY 3.0 US",
            "<https://creativecommons.org/licenses/by/3.0/us/>.",
            "",
            "| id | model | author | license | source |",
            "|---|---|---|---|---|",
            *rows,
            "",
        ]
    )
    path = out / "ATTRIBUTION.md"
    path.write_text(text)
    return path


def build(
    models: list[str] | None = None,
    out: Path = OUTPUT,
    source_folder: Path | None = None,
    selection_path: Path = SELECTION,
) -> list[Built]:
    """Build the selected models (all by default) into ``out`` and rewrite its ATTRIBUTION.md."""
    selection = load_selection(selection_path)
    ids = models or list(selection["models"])
    unknown = [i for i in ids if i not in selection["models"]]
    if unknown:
        raise ConfigError(f"unknown model {unknown[0]!r}; models: {', '.join(selection['models'])}")
    out.mkdir(parents=True, exist_ok=True)
    built = [build_model(i, selection, out, source_folder) for i in ids]
    write_attribution(out)
    return built


def check(models: list[str] | None = None, shipped: Path = OUTPUT, source_folder: Path | None = None) -> list[str]:
    """Rebuild into a scratch folder and compare every file with the shipped one, byte for byte;
    the differences (the manifests' installed package version not counted), each saying whether
    the libraries differ from those the shipped files were built with."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        built = build(models, Path(tmp), source_folder)
        problems = []
        for b in built:
            theirs_manifest = shipped / b.model / "manifest.json"
            if not theirs_manifest.exists():
                problems.append(f"{b.model}: not shipped")
                continue
            ours, theirs = json.loads((b.folder / "manifest.json").read_text()), json.loads(theirs_manifest.read_text())
            note = ""
            if ours.get("tools") != theirs.get("tools"):
                note = f" (built here with {ours.get('tools')}, shipped with {theirs.get('tools')})"
            for m in (ours, theirs):
                m["source"].pop("package_version", None)
                m.pop("tools", None)
            if ours != theirs:
                problems.append(f"{b.model}/manifest.json differs{note}")
            names = sorted({p.name for p in b.folder.iterdir()} | {p.name for p in (shipped / b.model).iterdir()})
            for name in names:
                if name == "manifest.json":
                    continue
                a, c = b.folder / name, shipped / b.model / name
                if not a.exists() or not c.exists() or a.read_bytes() != c.read_bytes():
                    problems.append(f"{b.model}/{name} differs{note}")
        return problems
