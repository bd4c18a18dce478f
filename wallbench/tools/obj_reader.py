"""A small Wavefront OBJ + MTL reader for the asset pipeline: triangles by material, with texture
coordinates, colours and texture file names.

Reads what furniture catalogues write: ``v``, ``vt``, ``f`` (triangles and polygons, fanned;
``v``, ``v/vt``, ``v//vn`` and ``v/vt/vn`` corners; negative indices count from the end),
``usemtl``, and from the MTL ``newmtl``, ``Kd``, ``d`` / ``Tr`` and ``map_Kd``. Everything else
(normals, groups, smoothing, other maps) is ignored: MuJoCo computes normals itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wallbench.errors import ConfigError


@dataclass(frozen=True)
class Material:
    name: str
    rgba: tuple[float, float, float, float]
    """Diffuse colour and opacity (``Kd``, ``d``), each in [0, 1]."""
    texture: str | None = None
    """``map_Kd``: the diffuse texture's file name as the MTL gives it (relative to the MTL)."""


@dataclass(frozen=True)
class Part:
    """The triangles of one material: corners expanded (one vertex per distinct position and
    texture coordinate pair), in the file's own units and axes."""

    material: Material
    positions: NDArray[np.float64]
    """(N, 3) vertex positions."""
    uvs: NDArray[np.float64] | None
    """(N, 2) texture coordinates (OBJ convention: v up), or None if the part has none."""
    faces: NDArray[np.int64]
    """(M, 3) vertex indices, counter-clockwise seen from outside."""


class ObjError(ConfigError):
    """A file the reader cannot take, with the file and line."""


def read_mtl(text: str, where: str = "<mtl>") -> dict[str, Material]:
    """The materials of an MTL file by name."""
    out: dict[str, Material] = {}
    name: str | None = None
    fields: dict[str, object] = {}

    def close() -> None:
        if name is not None:
            kd = fields.get("Kd", (0.8, 0.8, 0.8))
            alpha = float(fields.get("d", 1.0))
            rgba = tuple(float(np.clip(c, 0.0, 1.0)) for c in (*kd, alpha))  # type: ignore[misc]
            out[name] = Material(name, rgba, fields.get("map_Kd"))  # type: ignore[arg-type]

    for number, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        key, _, rest = line.partition(" ")
        rest = rest.strip()
        try:
            if key == "newmtl":
                close()
                name, fields = rest, {}
            elif key == "Kd":
                fields["Kd"] = tuple(float(v) for v in rest.split()[:3])
            elif key == "d":
                fields["d"] = float(rest.split()[0])
            elif key == "Tr":
                fields.setdefault("d", 1.0 - float(rest.split()[0]))
            elif key == "map_Kd":
                fields["map_Kd"] = rest.split()[-1]  # options (-s, -o ...) come before the file
        except ValueError as exc:
            raise ObjError(f"{where}:{number}: cannot read {line!r} ({exc})") from None
    close()
    return out


def read_obj(
    text: str, materials: dict[str, Material], where: str = "<obj>", skip_objects: frozenset[str] = frozenset()
) -> list[Part]:
    """The triangles of an OBJ file, one :class:`Part` per material used (in first-use order);
    faces before any ``usemtl`` get a grey default material. Faces of the objects (``o`` names)
    in ``skip_objects`` are left out (a saucer under a cup, say)."""
    positions: list[tuple[float, float, float]] = []
    uvs: list[tuple[float, float]] = []
    corners: dict[str, list[tuple[int, int]]] = {}  # material -> fanned triangle corners (v, vt)
    current = ""
    skipping = False
    default = Material("", (0.8, 0.8, 0.8, 1.0))
    for number, raw in enumerate(text.splitlines(), 1):
        if not raw or raw[0] not in "vfuo":
            continue
        parts = raw.split()
        key = parts[0]
        try:
            if key == "v":
                positions.append((float(parts[1]), float(parts[2]), float(parts[3])))
            elif key == "vt":
                uvs.append((float(parts[1]), float(parts[2]) if len(parts) > 2 else 0.0))
            elif key == "o":
                skipping = " ".join(parts[1:]) in skip_objects
            elif key == "usemtl":
                current = " ".join(parts[1:])
                if current not in materials:
                    raise ObjError(f"{where}:{number}: material {current!r} is not in the MTL file")
            elif key == "f" and not skipping:
                ring = [_corner(c, len(positions), len(uvs)) for c in parts[1:]]
                if len(ring) < 3:
                    raise ObjError(f"{where}:{number}: a face needs three corners, got {len(ring)}")
                out = corners.setdefault(current, [])
                for i in range(1, len(ring) - 1):
                    out.extend((ring[0], ring[i], ring[i + 1]))
        except (ValueError, IndexError) as exc:
            if isinstance(exc, ObjError):
                raise
            raise ObjError(f"{where}:{number}: cannot read {raw.strip()!r} ({exc})") from None
    points = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    coords = np.asarray(uvs, dtype=np.float64).reshape(-1, 2)
    result = []
    for name, flat in corners.items():
        pairs = np.asarray(flat, dtype=np.int64).reshape(-1, 2)
        textured = bool((pairs[:, 1] >= 0).all()) and len(coords) > 0
        keys = pairs if textured else pairs[:, :1]
        unique, inverse = np.unique(keys, axis=0, return_inverse=True)
        result.append(
            Part(
                material=materials.get(name, default),
                positions=points[unique[:, 0]],
                uvs=coords[unique[:, 1]] if textured else None,
                faces=inverse.reshape(-1, 3).astype(np.int64),
            )
        )
    return result


def _corner(text: str, n_positions: int, n_uvs: int) -> tuple[int, int]:
    fields = text.split("/")
    v = _index(fields[0], n_positions)
    vt = _index(fields[1], n_uvs) if len(fields) > 1 and fields[1] else -1
    return v, vt


def _index(text: str, count: int) -> int:
    i = int(text)
    index = i - 1 if i > 0 else count + i
    if not 0 <= index < count:
        raise ValueError(f"index {i} out of range (1..{count})")
    return index
