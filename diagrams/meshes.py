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

Only regular files are read, and none larger than :data:`MAX_FILE_BYTES`
(:func:`check_regular_file`, checked before a file is opened: a FIFO, a device, a socket or
a folder is refused at once, never read). A mesh names files of its own that Drake reads
and Meshcat embeds in a recording: an OBJ's material library (``mtllib``) and the textures
it maps, a glTF's buffers and images; :func:`check_supporting_files` hands each to a
caller's check before it is read (:mod:`diagrams.robots` confines them to the folders a
model may name). A conversion reads supporting files (textures, external buffers) from the
mesh's own folder only, with the same checks.

This module knows nothing about robot descriptions: it takes and returns paths, and raises
:class:`MeshConversionError` (:mod:`diagrams.robots` reports it as a ``RobotModelError``
naming the robot file).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import json
import os
import re
import stat
from pathlib import Path
from typing import Callable, List, Optional
from urllib.parse import unquote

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

#: The largest file a robot description may name, in bytes (the description itself, a
#: mesh, a material library, a texture, a glTF buffer): a larger one is refused before it
#: is read.
MAX_FILE_BYTES = 256 * 1024 * 1024


class MeshConversionError(RuntimeError):
    """A mesh file could not be read or converted; the message names the file."""


class RefusedFileError(MeshConversionError):
    """A file that is not read: not a regular file (a FIFO, a device, a socket, a folder)
    or larger than :data:`MAX_FILE_BYTES`; the message names the file."""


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


_FILE_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
               (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"),
               (stat.S_ISDIR, "a folder"))


def _size_limit_text() -> str:
    return f"{MAX_FILE_BYTES / 2**20:g} MiB (diagrams.meshes.MAX_FILE_BYTES)"


def _refuse_mode(path, mode: int, size: int) -> None:
    if not stat.S_ISREG(mode):
        kind = next((name for test, name in _FILE_KINDS if test(mode)), "not a regular file")
        raise RefusedFileError(f"{str(path)!r} is {kind}: only regular files are read")
    if size > MAX_FILE_BYTES:
        raise RefusedFileError(f"{str(path)!r} is {size / 2**20:.1f} MiB, over the limit of "
                               f"{_size_limit_text()}")


def check_regular_file(path) -> Optional[os.stat_result]:
    """The status of ``path`` (symbolic links followed) when it is a regular file of at most
    :data:`MAX_FILE_BYTES`; ``None`` when there is no such file.

    Only ``stat`` is called, so a FIFO is refused at once instead of blocking a reader.

    Raises
    ------
    RefusedFileError
        ``path`` is a FIFO, a device, a socket or a folder, is larger than
        :data:`MAX_FILE_BYTES`, or cannot be looked at (the message names it).
    """
    try:
        info = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except (OSError, ValueError) as exc:  # a loop of links, no permission, a NUL byte
        raise RefusedFileError(f"{str(path)!r} cannot be read ({exc})") from None
    _refuse_mode(path, info.st_mode, info.st_size)
    return info


def read_regular_file(path) -> bytes:
    """The bytes of the regular file ``path``, read with the checks of
    :func:`check_regular_file` made on the open file itself (opened without blocking, so a
    file swapped for a FIFO after a check cannot block either) and at most
    :data:`MAX_FILE_BYTES` read.

    Raises
    ------
    RefusedFileError
        As :func:`check_regular_file`, or the file grew past the limit while read.
    OSError
        The file is missing or cannot be opened.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        _refuse_mode(path, info.st_mode, info.st_size)
        data = f.read(MAX_FILE_BYTES + 1)
    if len(data) > MAX_FILE_BYTES:
        raise RefusedFileError(f"{str(path)!r} is over the limit of {_size_limit_text()}")
    return data


#: The files an OBJ names: Drake's Meshcat reads the first ``mtllib`` name (any text
#: after ``"mtllib "``), tinyobj every name of every ``mtllib`` line.
_MTLLIB = re.compile(rb"mtllib(?=\s)")
_FIRST_WORD = re.compile(rb"\s*(\S+)")
#: The texture names Drake's Meshcat reads from a material library (its regular
#: expression, ``map_.+\s([^\s]+)\s*(?:$|\r|\n)``, on bytes); the last word of every
#: line starting with a map keyword is taken as well.
_MTL_MAP = re.compile(rb"map_[^\r\n]+\s(\S+)\s*(?:\Z|\r|\n)")
_MTL_MAP_KEYWORDS = (b"bump", b"disp", b"decal", b"refl", b"norm")
_LINE_BREAK = re.compile(rb"[\r\n]")


def _mtllib_names(data: bytes) -> List[bytes]:
    names = []
    for match in _MTLLIB.finditer(data):
        first = _FIRST_WORD.match(data, match.end())
        if first:
            names.append(first.group(1))
        end = _LINE_BREAK.search(data, match.end())
        names.extend(data[match.end():end.start() if end else len(data)].split())
    return list(dict.fromkeys(names))


def _texture_names(mtl: bytes) -> List[bytes]:
    names = [m.group(1) for m in _MTL_MAP.finditer(mtl)]
    for line in _LINE_BREAK.split(mtl):
        words = line.split()
        if len(words) > 1 and (words[0].startswith(b"map_") or words[0] in _MTL_MAP_KEYWORDS):
            names.append(words[-1])
    return list(dict.fromkeys(names))


def _gltf_names(data: bytes) -> List[tuple[str, str]]:
    try:
        document = json.loads(data)
    except ValueError:
        return []  # Drake cannot read it either, and then reads nothing beside it
    found = []
    for array in ("images", "buffers"):
        items = document.get(array) if isinstance(document, dict) else None
        for item in items if isinstance(items, list) else ():
            uri = item.get("uri") if isinstance(item, dict) else None
            if isinstance(uri, str) and not uri.startswith("data:"):
                # read as written (Drake's Meshcat) and percent-decoded (a glTF reader)
                found.extend((f"glTF {array[:-1]}", name) for name in dict.fromkeys(
                    (uri, unquote(uri))))
    return found


def check_supporting_files(path, check: Callable[[str, str, Path], bool]) -> None:
    """Hand every file that Drake and its Meshcat read beside the mesh file ``path`` to
    ``check(what, name, target)`` *before* it is read: ``what`` says what the file is
    (``"material library"``, ``"texture"``, ``"glTF buffer"``, ``"glTF image"``),
    ``name`` is how the mesh names it and ``target`` is the path opened (relative names
    are taken from the folder of ``path`` as given, as Drake does). ``check`` raises to
    refuse a file, and returns whether it exists (a material library is read, for the
    textures it names, only then).

    An OBJ names its material library (``mtllib``; every name the line holds, and the
    first word after ``"mtllib "`` as Drake's Meshcat reads it), the library names
    textures (``map_*`` and the other map keywords); a glTF names its buffers and images
    (``data:`` URIs excepted; each name also percent-decoded). Other formats name no file
    that Drake reads. ``path`` itself must have passed ``check`` already.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".obj", ".gltf"):
        return
    data = read_regular_file(path)
    folder = path.parent
    if suffix == ".gltf":
        for what, name in _gltf_names(data):
            check(what, name, folder / name)
        return
    for raw in _mtllib_names(data):
        name = os.fsdecode(raw)
        library = folder / name
        if not check("material library", name, library):
            continue
        for texture in _texture_names(read_regular_file(library)):
            # Drake's Meshcat looks for textures beside the OBJ, not beside the library
            check("texture", os.fsdecode(texture), folder / os.fsdecode(texture))


def content_hash(path) -> str:
    """SHA-256 (hex) of the bytes of the file ``path``: the key of its converted OBJ."""
    check_regular_file(path)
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

    Files the mesh names (textures, a glTF's external buffers) are read from the mesh's
    own folder only, regular files of at most :data:`MAX_FILE_BYTES`; a texture that is
    refused is left out (textures are not converted), a refused buffer fails the
    conversion.

    Raises
    ------
    MeshConversionError
        ``trimesh`` cannot read the file (``.dae`` needs ``pycollada``) or it holds no
        triangles; :class:`RefusedFileError` when the file itself is not a regular file or
        is too large.
    """
    import trimesh  # here, not at the top: a load that finds every OBJ cached never pays for it

    source = Path(path)
    check_regular_file(source)
    try:
        scene = trimesh.load_scene(str(source), resolver=_confined_resolver(source))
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


@functools.lru_cache(maxsize=None)
def _confined_resolver_type():
    """The trimesh resolver class of :func:`_confined_resolver` (made on first use:
    trimesh is imported only when a mesh is converted)."""
    from trimesh.resolvers import FilePathResolver

    class ConfinedResolver(FilePathResolver):
        """Reads the files a mesh names from the mesh's own folder (symbolic links resolved)
        only, and only regular files of at most :data:`MAX_FILE_BYTES`."""

        def get(self, name):
            folder = Path(self.parent).resolve()
            target = (folder / str(name).strip()).resolve()
            if not target.is_relative_to(folder):
                raise ValueError(f"{str(name)!r} is outside the mesh's folder {str(folder)!r}")
            if check_regular_file(target) is None:
                raise FileNotFoundError(str(target))
            return read_regular_file(target)

        def namespaced(self, namespace):
            return type(self)(os.path.join(self.parent, namespace))

    return ConfinedResolver


def _confined_resolver(source: Path):
    """A trimesh resolver for the files the mesh ``source`` names (textures, buffers)."""
    return _confined_resolver_type()(str(source))
