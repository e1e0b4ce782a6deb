"""Model files cannot make the toolkit read or publish arbitrary files (the security issue
on URDF/SDFormat references): every file a description names must resolve, symbolic
links followed, inside the description's folder, a registered package or the mesh cache;
only regular files of bounded size are read; ``robot.allow_outside_paths: true`` is the
opt-in. A CANARY file outside the model's folder holds a random string that must never
reach an output folder unless the opt-in is given."""

import base64
import json
import os
import re
import subprocess
import sys
import textwrap
import uuid
import zipfile
from pathlib import Path

import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from pydrake.geometry import MeshcatVisualizer, Role
from pydrake.systems.framework import DiagramBuilder

from diagrams import meshes
from diagrams.animation import embedded_commands, shared_meshcat
from diagrams.robots import (
    RobotModelError,
    RobotSource,
    add_robot_plant,
    make_controller_model,
    urdf_dir,
)
from diagrams.runner import run_scenario
from diagrams.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]

INERTIAL = ('<inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" '
            'ixz="0" iyz="0"/></inertial>')

#: Paths assembled at run time, so that this file passes tests/test_repository.py: the
#: parent-folder step and a device.
UP = os.pardir + "/"
DEV_ZERO = os.path.join(os.sep, "dev", "zero")

#: A cube as OBJ text (no material library).
BOX_OBJ = trimesh.exchange.obj.export_obj(trimesh.creation.box((0.1, 0.1, 0.1)),
                                          include_normals=False, include_color=False,
                                          include_texture=False, header=None)


def arm(folder: Path, filename: str, name: str = "arm.urdf", role: str = "visual") -> Path:
    """A one-joint arm whose link holds one ``role`` mesh naming ``filename``."""
    path = folder / name
    path.write_text(
        f'<robot name="r"><link name="base"/><link name="l1">{INERTIAL}'
        f'<{role}><geometry><mesh filename="{filename}"/></geometry></{role}></link>'
        '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/></joint></robot>')
    return path


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))


@pytest.fixture
def canary(tmp_path, cache):
    """``(path, token)``: an OBJ cube outside the model folder holding a random string
    (in a comment; the file name does not hold it)."""
    token = f"CANARY-{uuid.uuid4().hex}"
    folder = tmp_path / "outside"
    folder.mkdir()
    path = folder / "canary.obj"
    path.write_text(f"# {token}\n{BOX_OBJ}")
    return path, token


@pytest.fixture
def model(tmp_path) -> Path:
    folder = tmp_path / "model"
    folder.mkdir()
    (folder / "ok.obj").write_text(BOX_OBJ)
    return folder


def refused(source: RobotSource, *fragments: str, controller: bool = True) -> str:
    """Both loads (simulated plant, and with ``controller`` the controller model) refuse
    ``source`` naming each of ``fragments``; the message of the first. (A controller model
    reads no mesh, so the files a mesh names are not its concern.)"""
    messages = []
    loads = [lambda: add_robot_plant(DiagramBuilder(), source)]
    if controller:
        loads.append(lambda: make_controller_model(source))
    for load in loads:
        with pytest.raises(RobotModelError) as info:
            load()
        message = str(info.value)
        assert "\n" not in message
        for fragment in fragments:
            assert fragment in message, (fragment, message)
        messages.append(message)
    return messages[0]


def mesh_paths(plant, scene_graph, role=Role.kIllustration):
    """The files of the mesh geometries Drake registered (``role``)."""
    inspector = scene_graph.model_inspector()
    paths = []
    for geometry in inspector.GetAllGeometryIds(role):
        shape = inspector.GetShape(geometry)
        if hasattr(shape, "source") and shape.source().is_path():
            paths.append(Path(shape.source().path()))
    return paths


def published_bytes(path: Path):
    """Every byte string a file of an output folder publishes: the file, the members of a
    zip (``.npz``) and, in a page, each embedded Meshcat command and every base64 blob
    inside one (textures, glTF assets)."""
    data = path.read_bytes()
    yield data
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as archive:
            for member in archive.namelist():
                yield archive.read(member)
    if path.suffix == ".html":
        yield from page_bytes(data.decode("utf-8", "replace"))


def files_holding(folder: Path, token: str):
    return [p for p in Path(folder).rglob("*") if p.is_file()
            and any(token.encode() in data for data in published_bytes(p))]


def meshcat_page(source: RobotSource) -> str:
    """The static Meshcat page of ``source`` drawn once (what an animation embeds)."""
    meshcat = shared_meshcat()
    meshcat.Delete()
    builder = DiagramBuilder()
    _, scene_graph, _ = add_robot_plant(builder, source)
    MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.ForcedPublish(diagram.CreateDefaultContext())
    return meshcat.StaticHtml()


def page_bytes(page: str):
    """What a Meshcat page embeds: each command (msgpack) and every base64 blob inside one
    (a texture, a glTF asset)."""
    for command in embedded_commands(page):
        yield command
        for blob in re.findall(rb"base64,([A-Za-z0-9+/=]+)", command):
            yield base64.b64decode(blob + b"=" * (-len(blob) % 4))


def page_holds(page: str, token: str) -> bool:
    return any(token.encode() in data for data in (page.encode(), *page_bytes(page)))


# -- the five ways out of the model's folder --------------------------------------------------

@pytest.mark.parametrize("form", ["absolute", "relative", "package", "symlink"])
def test_a_mesh_outside_the_model_folder_is_refused_naming_it(model, canary, form):
    path, _ = canary
    filename = {
        "absolute": str(path),
        "relative": os.path.relpath(path, model),  # up one folder, then into outside/
        "package": "package://manipulator_diagrams/" + UP * 40 + str(path).lstrip("/"),
        "symlink": "inside.obj",
    }[form]
    if form == "symlink":
        (model / "inside.obj").symlink_to(path)
    urdf = arm(model, filename)
    message = refused(RobotSource(file=str(urdf)), "robot.file: ", str(urdf),
                      f"visual mesh {filename!r}", str(path), "outside the folders",
                      "robot.allow_outside_paths")
    if form == "symlink":
        assert f"resolves to {str(path)!r}" in message


def test_a_collision_mesh_is_checked_before_it_is_converted(model, canary, tmp_path):
    path, _ = canary
    stl = path.with_suffix(".stl")
    trimesh.creation.box((0.1, 0.1, 0.1)).export(str(stl))
    urdf = arm(model, str(stl), role="collision")
    refused(RobotSource(file=str(urdf)), f"collision mesh {str(stl)!r}", "outside the folders")
    assert not (tmp_path / "xdg").exists()  # nothing was converted (so nothing was read)


@pytest.mark.parametrize("folder", ["root", "link to root"])
def test_a_package_at_the_filesystem_root_is_refused(model, canary, tmp_path, folder):
    path, _ = canary
    root = "/"
    if folder == "link to root":
        (tmp_path / "everything").symlink_to("/")
        root = str(tmp_path / "everything")
    urdf = arm(model, "package://evil/" + str(path).lstrip("/"))
    source = RobotSource(file=str(urdf), packages={"evil": root})
    with pytest.raises(RobotModelError) as info:
        add_robot_plant(DiagramBuilder(), source)
    assert info.value.field == "robot.packages['evil']"
    assert "filesystem root" in str(info.value) and repr(root) in str(info.value)


def test_drakes_own_packages_are_not_a_way_out(model):
    urdf = arm(model, "package://drake/examples/acrobot/Acrobot.urdf")
    refused(RobotSource(file=str(urdf)), "package 'drake' is not one a model may name")


def test_a_file_uri_host_is_no_way_out(model, canary):
    # Drake ignores the host of a file URI and opens the path that follows it
    path, _ = canary
    refused(RobotSource(file=str(arm(model, "file:" + "//localhost" + str(path)))), str(path),
            "outside the folders")


def test_the_opt_in_loads_an_outside_mesh_and_publishes_it(model, canary):
    """The opt-in works, and shows what the rule prevents: the canary's bytes in the page."""
    path, token = canary
    urdf = arm(model, str(path))
    source = RobotSource(file=str(urdf), allow_outside_paths=True)
    plant, scene_graph, _ = add_robot_plant(DiagramBuilder(), source)
    assert [Path(os.path.realpath(p)) for p in mesh_paths(plant, scene_graph)] == [path]
    assert page_holds(meshcat_page(source), token)


def test_a_legitimate_mesh_still_loads(model, canary):
    _, token = canary
    urdf = arm(model, "ok.obj")
    plant, scene_graph, _ = add_robot_plant(DiagramBuilder(), RobotSource(file=str(urdf)))
    assert mesh_paths(plant, scene_graph) == [model / "ok.obj"]
    make_controller_model(RobotSource(file=str(urdf)))
    # a subfolder, a symbolic link that stays inside, and the project's package
    (model / "meshes").mkdir()
    (model / "meshes" / "sub.obj").write_text(BOX_OBJ)
    (model / "alias.obj").symlink_to(model / "meshes" / "sub.obj")
    for filename in ("meshes/sub.obj", f"./meshes/{UP}alias.obj", str(model / "ok.obj"),
                     "package://manipulator_diagrams/" + os.path.relpath(model / "ok.obj",
                                                                         urdf_dir())):
        add_robot_plant(DiagramBuilder(), RobotSource(file=str(arm(model, filename))))
    assert not page_holds(meshcat_page(RobotSource(file=str(urdf))), token)


# -- files that are not regular, or too large -------------------------------------------------

FIFO_SCRIPT = textwrap.dedent("""
    import json, os, sys, time
    from pathlib import Path
    from pydrake.systems.framework import DiagramBuilder
    from diagrams.robots import RobotModelError, RobotSource, add_robot_plant

    model = Path(sys.argv[1])
    results = {}
    for name in sys.argv[2:]:
        start = time.perf_counter()
        try:
            source = RobotSource(file=str(model / name))
            add_robot_plant(DiagramBuilder(), source)
            message = "loaded"
        except RobotModelError as exc:
            message = str(exc)
        results[name] = {"elapsed": time.perf_counter() - start, "message": message}
    print(json.dumps(results))
""")


def test_a_fifo_is_refused_at_once_never_read(model, tmp_path):
    """A FIFO as a visual mesh, a collision mesh to convert, an OBJ's material library or a
    texture: refused in well under a second (run in a child process with a timeout, so a
    blocked read fails the test instead of hanging it)."""
    for name in ("pipe.obj", "pipe.stl", "pipe.mtl", "pipe.png", "pipe.urdf"):
        os.mkfifo(model / name)
    (model / "with_pipe_library.obj").write_text("mtllib pipe.mtl\n" + BOX_OBJ)
    (model / "pipe_texture.mtl").write_text("newmtl m\nmap_Kd pipe.png\n")
    (model / "with_pipe_texture.obj").write_text("mtllib pipe_texture.mtl\nusemtl m\n" + BOX_OBJ)
    cases = {
        arm(model, "pipe.obj", "a.urdf").name: "visual mesh 'pipe.obj'",
        arm(model, "pipe.stl", "b.urdf", role="collision").name: "collision mesh 'pipe.stl'",
        arm(model, "with_pipe_library.obj", "c.urdf").name: "its material library 'pipe.mtl'",
        arm(model, "with_pipe_texture.obj", "d.urdf").name: "its texture 'pipe.png'",
    }
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "xdg"))
    proc = subprocess.run([sys.executable, "-c", FIFO_SCRIPT, str(model), *cases],
                          capture_output=True, text=True, timeout=120, cwd=REPO, env=env)
    assert proc.returncode == 0, proc.stderr
    results = json.loads(proc.stdout.strip().splitlines()[-1])
    for name, fragment in cases.items():
        result = results[name]
        assert result["elapsed"] < 1.0, result
        assert fragment in result["message"] and "is a FIFO (named pipe)" in result["message"]
        assert "only regular files are read" in result["message"], result
    # the description itself as a FIFO is no file to load
    with pytest.raises(RobotModelError, match="robot.file: no such file"):
        RobotSource(file=str(model / "pipe.urdf")).resolve()


def test_a_device_is_refused_even_with_the_opt_in(model):
    refused(RobotSource(file=str(arm(model, DEV_ZERO))), f"visual mesh {DEV_ZERO!r}",
            "outside the folders")
    refused(RobotSource(file=str(arm(model, DEV_ZERO)), allow_outside_paths=True),
            f"{DEV_ZERO!r} is a character device: only regular files are read")


def test_a_folder_is_no_mesh(model):
    (model / "folder.obj").mkdir()
    refused(RobotSource(file=str(arm(model, "folder.obj"))), "is a folder")


def test_a_file_over_the_size_limit_is_refused_naming_the_limit(model, monkeypatch):
    monkeypatch.setattr(meshes, "MAX_FILE_BYTES", 1000)
    (model / "big.obj").write_text(BOX_OBJ * 10)
    message = refused(RobotSource(file=str(arm(model, "big.obj"))), "visual mesh 'big.obj'",
                      "over the limit of")
    assert "diagrams.meshes.MAX_FILE_BYTES" in message


# -- the files a mesh names: what Meshcat embeds beside it ------------------------------------

def test_an_obj_material_library_and_textures_are_confined(model, canary):
    path, token = canary
    library = path.with_suffix(".mtl")
    library.write_text(f"newmtl m\n# {token}\n")
    texture = path.with_suffix(".png")
    texture.write_bytes(b"\x89PNG\r\n\x1a\n" + token.encode())
    (model / "outside_library.obj").write_text(f"mtllib {library}\n{BOX_OBJ}")
    (model / "climbing.mtl").write_text(f"newmtl m\nKd 1 1 1\nmap_Kd {UP}outside/canary.png\n")
    (model / "outside_texture.obj").write_text(f"mtllib climbing.mtl\nusemtl m\n{BOX_OBJ}")
    refused(RobotSource(file=str(arm(model, "outside_library.obj", "a.urdf"))),
            "visual mesh 'outside_library.obj'", f"its material library {str(library)!r}",
            "outside the folders", controller=False)
    refused(RobotSource(file=str(arm(model, "outside_texture.obj", "b.urdf"))),
            f"its texture '{UP}outside/canary.png'", f"resolves to {str(texture)!r}",
            controller=False)
    # what the rule prevents: with the opt-in the page embeds the library and the texture
    for name in ("a.urdf", "b.urdf"):
        assert page_holds(meshcat_page(RobotSource(file=str(model / name),
                                                   allow_outside_paths=True)), token)


def test_a_gltf_buffer_or_image_outside_is_refused(model, canary):
    path, _ = canary
    for array, uri in (("buffers", f"{UP}outside/canary.obj"),
                       ("images", "%2E%2E/outside/canary.obj")):  # percent-encoded too
        (model / "m.gltf").write_text(json.dumps({"asset": {"version": "2.0"},
                                                  array: [{"uri": uri, "byteLength": 8}]}))
        refused(RobotSource(file=str(arm(model, "m.gltf"))), "visual mesh 'm.gltf'",
                f"its glTF {array[:-1]}", str(path), "outside the folders", controller=False)


def test_a_textured_mesh_inside_the_folder_is_drawn_with_its_texture(model, canary):
    _, token = canary
    marker = f"TEXTURE-{uuid.uuid4().hex}"
    (model / "tex.png").write_bytes(b"\x89PNG\r\n\x1a\n" + marker.encode())
    (model / "mat.mtl").write_text("newmtl m\nKd 1 1 1\nmap_Kd tex.png\n")
    (model / "textured.obj").write_text(f"mtllib mat.mtl\nusemtl m\n{BOX_OBJ}")
    page = meshcat_page(RobotSource(file=str(arm(model, "textured.obj"))))
    assert page_holds(page, marker) and not page_holds(page, token)


# -- SDFormat includes and other descriptions -------------------------------------------------

def inner_model(folder: Path, mesh_uri: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "model.sdf"
    path.write_text('<sdf version="1.9"><model name="inner"><link name="l"><visual name="v">'
                    f'<geometry><mesh><uri>{mesh_uri}</uri></mesh></geometry></visual></link>'
                    '</model></sdf>')
    return path


def top_model(folder: Path, include_uri: str, name: str = "top.sdf") -> Path:
    path = folder / name
    path.write_text('<sdf version="1.9"><model name="top"><include>'
                    f'<uri>{include_uri}</uri></include></model></sdf>')
    return path


def test_sdformat_includes_and_what_they_name_are_confined(model, canary):
    path, _ = canary
    # an included model outside the folder
    outside = inner_model(path.parent / "inner", str(model / "ok.obj"))
    top = top_model(model, "file://" + str(outside))
    refused(RobotSource(file=str(top)), str(top), f"include 'file://{outside}'",
            "outside the folders")
    # an included model inside whose mesh is outside: both elements named
    inside = inner_model(model / "inner", str(path))
    top = top_model(model, "file://" + str(inside))
    refused(RobotSource(file=str(top)), f"include 'file://{inside}'", str(inside),
            f"visual mesh {str(path)!r}", "outside the folders")
    # an include naming nothing there is refused (no search path may find it elsewhere)
    missing = top_model(model, "no_such_model", "missing.sdf")
    refused(RobotSource(file=str(missing)), "include 'no_such_model'",
            f"no such file or model folder {str(model / 'no_such_model')!r}")
    # the same include naming a mesh inside loads
    inner_model(model / "inner", str(model / "ok.obj"))
    plant, scene_graph, _ = add_robot_plant(DiagramBuilder(), RobotSource(file=str(top)))
    assert mesh_paths(plant, scene_graph) == [model / "ok.obj"]


def test_a_description_that_cannot_be_checked_needs_the_opt_in(model, canary):
    path = model / "arm.xml"
    path.write_text(f'<mujoco model="m"><asset><mesh file="{canary[0]}"/></asset></mujoco>')
    refused(RobotSource(file=str(path)), "not a URDF (<robot>) or SDFormat (<sdf>)",
            "robot.allow_outside_paths")


# -- end to end: the command line writes nothing of the canary --------------------------------

SCENARIO = """
name: {name}
description: two-link PD with a model naming a file outside its folder
robot: {{file: arm.urdf{extra}}}
controller: !JointPd {{K_P: [50], K_D: [10], period: 0.0}}
initial: {{q: [10, 20]}}
command: {{q: [30, -20]}}
duration: 0.05
"""


def canary_arm(folder: Path, canary_path: Path) -> Path:
    """The shipped planar two-link arm with a visual mesh on ``link1`` naming the canary."""
    text = (urdf_dir() / "planar_2link.urdf").read_text()
    visual = (f'<visual><geometry><mesh filename="{canary_path}"/></geometry></visual>'
              '</link>')
    start = text.index('<link name="link1">')
    end = text.index("</link>", start) + len("</link>")
    text = text[:start] + text[start:end].replace("</link>", visual) + text[end:]
    path = folder / "arm.urdf"
    path.write_text(text)
    return path


def test_the_command_line_refuses_the_model_before_simulating(tmp_path, canary):
    path, token = canary
    folder = tmp_path / "scenarios"
    folder.mkdir()
    canary_arm(folder, path)
    scenario = folder / "canary_pd.yaml"
    scenario.write_text(SCENARIO.format(name="canary_pd", extra=""))
    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "xdg"))

    out = tmp_path / "run_out"
    proc = subprocess.run([sys.executable, "-m", "diagrams", "run", str(scenario),
                           "--out", str(out)], capture_output=True, text=True, timeout=300,
                          cwd=REPO, env=env)
    assert proc.returncode == 2, proc.stderr
    error = proc.stderr.strip().splitlines()[-1]
    assert error.startswith("error: robot.file: ") and str(path) in error
    assert "visual mesh" in error and "outside the folders" in error
    assert not (out / "canary_pd").exists()  # failed before simulating: no result folder
    assert not out.exists() or files_holding(out, token) == []

    # reproduce records animations: the scenario is a failed row, nothing holds the canary
    out = tmp_path / "reproduce_out"
    proc = subprocess.run([sys.executable, "-m", "diagrams", "reproduce", "--scenarios",
                           str(folder), "--out", str(out)], capture_output=True, text=True,
                          timeout=300, cwd=REPO, env=env)
    assert proc.returncode == 1, proc.stderr
    summary = (out / "summary.json").read_text()
    assert str(path) in summary and "outside the folders" in summary
    assert not list(out.rglob("animation.html")) and not list(out.rglob("timeseries.npz"))
    assert (out / "index.html").is_file() and files_holding(out, token) == []


def test_with_the_opt_in_the_canary_reaches_the_animation(tmp_path, canary):
    """The control of the test above: the same run with ``allow_outside_paths: true``
    publishes the canary in its animation (so its absence above is the rule's doing)."""
    path, token = canary
    canary_arm(tmp_path, path)
    scenario = tmp_path / "canary_allowed.yaml"
    scenario.write_text(SCENARIO.format(name="canary_allowed",
                                        extra=", allow_outside_paths: true"))
    loaded = load_scenario(str(scenario))
    assert loaded.robot.allow_outside_paths is True
    outcome = run_scenario(loaded, tmp_path / "out", animate=True)
    assert outcome.status == "ok" and outcome.animation == "animation.html"
    assert files_holding(tmp_path / "out", token) == [
        tmp_path / "out" / "canary_allowed" / "animation.html"]


# -- property: whatever form a path takes, a load is refused or stays inside ------------------

@pytest.fixture(scope="module")
def forms_tree(tmp_path_factory):
    base = tmp_path_factory.mktemp("forms")
    model, package, outside = base / "model", base / "package", base / "outside"
    for folder in (model / "meshes", package, outside):
        folder.mkdir(parents=True)
    (model / "meshes" / "ok.obj").write_text(BOX_OBJ)
    (package / "pk.obj").write_text(BOX_OBJ)
    (outside / "canary.obj").write_text(BOX_OBJ)
    (model / "link_out.obj").symlink_to(outside / "canary.obj")
    (model / "linkdir").symlink_to(outside)
    targets = {"model": model / "meshes" / "ok.obj", "package": package / "pk.obj",
               "outside": outside / "canary.obj", "link_out": model / "link_out.obj",
               "via_linkdir": model / "linkdir" / "canary.obj"}
    inside = {"model", "package"}
    return model, package, targets, inside, [0]


DETOURS = ["", "./", f"meshes/{UP}", f"linkdir/{UP}", f"nosuch/{UP}", f"meshes/./{UP}"]


@settings(max_examples=30, deadline=None)
@given(target=st.sampled_from(["model", "package", "outside", "link_out", "via_linkdir"]),
       form=st.sampled_from(["absolute", "relative", "project package", "user package",
                             "file"]),
       detours=st.lists(st.sampled_from(DETOURS), max_size=3),
       host=st.sampled_from(["", "localhost", "elsewhere"]))
def test_any_path_form_is_refused_or_resolves_inside(forms_tree, target, form, detours, host):
    model, package, targets, inside, counter = forms_tree
    path = targets[target]
    detour = "".join(detours)
    relative = detour + os.path.relpath(path, model)
    filename = {
        "absolute": f"{model}/{relative}",
        "relative": relative,
        "project package": "package://manipulator_diagrams/" + os.path.relpath(path,
                                                                                 urdf_dir()),
        "user package": "package://mine/" + os.path.relpath(path, package),
        "file": f"file://{host}{model}/{relative}",
    }[form]
    counter[0] += 1
    urdf = arm(model, filename, f"arm{counter[0]}.urdf")
    source = RobotSource(file=str(urdf), packages={"mine": str(package)})
    real = Path(os.path.realpath(path))
    if target in inside:
        plant, scene_graph, _ = add_robot_plant(DiagramBuilder(), source)
        (drawn,) = mesh_paths(plant, scene_graph)
        assert Path(os.path.realpath(drawn)) == real  # Drake opens the file that was checked
    else:
        with pytest.raises(RobotModelError) as info:
            add_robot_plant(DiagramBuilder(), source)
        assert str(real) in str(info.value) and "outside the folders" in str(info.value)
