"""Mesh files that Drake cannot use, converted once to Wavefront OBJ and cached.

Published robot descriptions often reference STL meshes, and COLLADA (``.dae``) meshes for
collision. Drake 1.51 accepts neither everywhere:

* **proximity (collision) role**: SceneGraph computes a convex hull of every mesh and
  accepts only ``.obj``, ``.vtk`` and ``.gltf`` (an STL fails at registration with
  "MakeConvexHull only applies to .obj, .vtk, and .gltf meshes");
* **illustration role**: Drake's Meshcat draws only ``.obj``, ``.gltf`` and ``.dae``; an
  STL visual is registered but never drawn (one warning, an empty scene).

:func:`usable` says whether a mesh file can be used in a role as it is;
:func:`converted_obj` converts one that cannot (with ``trimesh``; ``.dae`` files also need
``pycollada``) and returns the OBJ's path. Conversion happens once per mesh *content*:
the OBJ is named by the SHA-256 of the source file's bytes and kept in
:func:`cache_dir` (``$XDG_CACHE_HOME/manipulator-diagrams/meshes``, by default under ``.cache`` in the
user's home folder), outside the package and never beside the
user's files, and it is written atomically (:func:`diagrams.files.write_text`: a temporary
file in the cache folder, then ``os.replace``), so concurrent runs never see half a file.

Only geometry is converted: vertices in the mesh file's own frame and units (a COLLADA
``<unit meter=...>`` is applied; every node transform of a COLLADA scene is baked in; its
``<up_axis>`` is not: ``Z_UP``, the ROS convention, is taken as it is), with vertex
normals, and no materials (the description's own colour still applies). Scaling asked for
by the robot description (URDF ``<mesh scale=...>``, SDFormat ``<scale>``) stays in the
description and is applied by Drake, as for any other mesh.

This module knows nothing about robot descriptions: it takes and returns paths, and raises
:class:`MeshConversionError` (:mod:`diagrams.robots` reports it as a ``RobotModelError``
naming the robot file).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from pathlib import Path
from typing import Optional

from diagrams.files import write_text

#: Mesh formats Drake's SceneGraph accepts in the proximity (collision) role.
COLLISION_FORMATS = (".obj", ".vtk", ".gltf")

#: Mesh formats Drake's Meshcat draws (illustration role).
VISUAL_FORMATS = (".obj", ".gltf", ".dae")

#: Triangle-mesh formats :func:`converted_obj` reads (through ``trimesh``).
CONVERTIBLE_FORMATS = (".stl", ".dae", ".ply", ".off", ".glb")

#: Roles a mesh can have in a robot description.
ROLES = ("visual", "collision")

#: Name of the cache's sub-folder of ``$XDG_CACHE_HOME``.
CACHE_NAME = "manipulator-diagrams"


class MeshConversionError(RuntimeError):
    """A mesh file could not be read or converted; the message names the file."""


def cache_dir() -> Path:
    """The folder holding converted meshes (created on first conversion, not here).

    ``$XDG_CACHE_HOME/manipulator-diagrams/meshes``; ``$XDG_CACHE_HOME`` defaults to
    ``.cache`` in the home folder when unset, empty or relative (as the XDG Base Directory specification
    prescribes).
    """
    base = os.environ.get("XDG_CACHE_HOME", "")
    root = Path(base) if base and os.path.isabs(base) else Path.home() / ".cache"
    return root / CACHE_NAME / "meshes"


def usable(path, role: str) -> bool:
    """Whether Drake can use the mesh file ``path`` as it is in ``role``.

    Parameters
    ----------
    path
        Mesh file name (only its extension is looked at).
    role
        ``"visual"`` or ``"collision"``.

    Returns
    -------
    bool
        ``True`` when the extension is one of :data:`VISUAL_FORMATS` or
        :data:`COLLISION_FORMATS`, respectively.
    """
    if role not in ROLES:
        raise ValueError(f"role: expected one of {ROLES}, got {role!r}")
    formats = VISUAL_FORMATS if role == "visual" else COLLISION_FORMATS
    return Path(path).suffix.lower() in formats


def convertible(path) -> bool:
    """Whether :func:`converted_obj` is meant to read the mesh file ``path``: its extension
    is one of :data:`CONVERTIBLE_FORMATS`."""
    return Path(path).suffix.lower() in CONVERTIBLE_FORMATS


def content_hash(path) -> str:
    """SHA-256 (hex) of the bytes of the file ``path``: the key of its converted OBJ."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def cached_obj_path(path, cache: Optional[Path] = None) -> Path:
    """Where the OBJ converted from ``path`` is (or will be) kept: ``<sha256>.obj``."""
    return Path(cache if cache is not None else cache_dir()) / f"{content_hash(path)}.obj"


def converted_obj(path, cache: Optional[Path] = None) -> Path:
    """The OBJ version of the mesh file ``path``, converted on first use and cached.

    Parameters
    ----------
    path
        An existing mesh file in a format ``trimesh`` reads (STL, COLLADA, PLY, ...).
    cache
        Cache folder; default :func:`cache_dir`.

    Returns
    -------
    pathlib.Path
        Absolute path of ``<cache>/<sha256 of the file>.obj``. An existing file there is
        reused as it is (it was written atomically, so it is complete).

    Raises
    ------
    MeshConversionError
        The file is missing or unreadable, holds no triangles, or the cache cannot be
        written.
    """
    source = Path(path)
    try:
        target = cached_obj_path(source, cache).absolute()
    except OSError as exc:
        raise MeshConversionError(f"mesh {str(source)!r}: cannot read it ({exc})") from None
    if target.is_file():
        return target
    text = obj_text(source)
    try:
        write_text(target, text)
    except OSError as exc:
        raise MeshConversionError(
            f"mesh {str(source)!r}: cannot write the converted OBJ to {str(target)!r} "
            f"({exc}); set XDG_CACHE_HOME to a writable folder"
        ) from None
    return target


def obj_text(path) -> str:
    """The triangles of the mesh file ``path`` as Wavefront OBJ text (in the file's frame).

    Every geometry of a scene file (COLLADA) is transformed by its node's pose and
    concatenated; the file's declared unit, if any, is converted to metres. Vertex normals
    are included, materials and textures are not.

    Raises
    ------
    MeshConversionError
        ``trimesh`` cannot read the file (``.dae`` needs ``pycollada``) or it holds no
        triangles.
    """
    import trimesh  # here, not at the top: a load that finds every OBJ cached never pays for it

    source = Path(path)
    try:
        scene = trimesh.load_scene(str(source))
        if scene.units not in (None, "m", "meter", "meters"):
            scene = scene.convert_units("meters")
        mesh = scene.to_mesh()
    except Exception as exc:  # trimesh raises many types (ValueError, KeyError, ImportError...)
        needs_collada = source.suffix.lower() == ".dae" and not importlib.util.find_spec("collada")
        hint = " (reading .dae files needs the 'pycollada' package)" if needs_collada else ""
        raise MeshConversionError(
            f"mesh {str(source)!r}: cannot be converted to OBJ: {exc}{hint}"
        ) from None
    if len(mesh.faces) == 0:
        raise MeshConversionError(f"mesh {str(source)!r}: holds no triangles")
    return trimesh.exchange.obj.export_obj(
        mesh, include_normals=True, include_color=False, include_texture=False, header=None
    )
