"""3-D animations of a scenario: a Meshcat recording exported as one self-contained HTML file.

:func:`record_animation` builds the scenario *with* a :class:`MeshcatVisualizer` (the only
place one is added: :func:`diagrams.runner.execute` without ``meshcat`` builds none, so the
metrics and figures never depend on visualisation), records the simulated motion and writes
``Meshcat.StaticHtml()``: the scene, the animation and Meshcat's JavaScript in one page
that plays offline from ``file://``.

One Meshcat server (``pydrake.geometry.StartMeshcat``, on localhost) is started on first use
and reused: starting one per scenario is slow. Its scene is cleared before each recording.
"""

from __future__ import annotations

import base64
import re
import threading
from pathlib import Path
from typing import List

from pydrake.geometry import MeshcatVisualizer, StartMeshcat

from diagrams.experiments import family
from diagrams.files import write_text
from diagrams.robots import ROBOTS
from diagrams.scenario import Scenario
from diagrams.simulation import simulate

_meshcat = None
_lock = threading.Lock()


#: How ``Meshcat.StaticHtml()`` embeds each scene command (msgpack, base64 in a data: URL).
_EMBEDDED = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"\)')


def shared_meshcat():
    """The module's Meshcat instance, started on first call (a local server, no internet)."""
    global _meshcat
    with _lock:
        if _meshcat is None:
            _meshcat = StartMeshcat()
        return _meshcat


def spatial(scenario: Scenario) -> bool:
    """Whether ``scenario``'s robot is spatial (worth a 3-D animation): the robot
    catalogue marks the planar ones (:attr:`diagrams.robots.NamedRobot.planar`); a robot
    file is taken as spatial."""
    info = ROBOTS.get(scenario.robot.name)
    return not (info is not None and info.planar)


def _visualizers(diagram):
    """Every ``MeshcatVisualizer`` in ``diagram`` (searched recursively)."""
    found = []
    for system in diagram.GetSystems():
        if isinstance(system, MeshcatVisualizer):
            found.append(system)
        elif hasattr(system, "GetSystems"):
            found.extend(_visualizers(system))
    return found


def _record(scenario: Scenario, meshcat) -> None:
    """Clear ``meshcat``, simulate ``scenario`` into it and publish the recording."""
    meshcat.Delete()
    meshcat.DeleteRecording()
    built = family(scenario).build(scenario, meshcat=meshcat)
    visualizers = _visualizers(built.diagram)
    if not visualizers:
        raise RuntimeError(f"{scenario.name}: the built diagram has no MeshcatVisualizer")
    for vis in visualizers:
        vis.StartRecording(set_transforms_while_recording=False)
    sim = scenario.simulation
    simulate(built.diagram, scenario.duration, built.context(),
             state_bound=sim.state_bound, integrator=sim.integrator,
             accuracy=sim.accuracy, max_step=sim.max_step)
    for vis in visualizers:
        vis.StopRecording()
        vis.PublishRecording()


def show(scenario: Scenario, meshcat=None) -> str:
    """Play ``scenario`` in a live Meshcat view (notebooks): simulate it into the shared
    Meshcat, publish the recording (replay it with the view's animation controls) and
    return the view's URL."""
    meshcat = shared_meshcat() if meshcat is None else meshcat
    with _lock:
        _record(scenario, meshcat)
    return meshcat.web_url()


def record_animation(scenario: Scenario, path, meshcat=None) -> Path:
    """Simulate ``scenario`` with a Meshcat visualizer and write the animation to ``path``.

    ``meshcat`` defaults to the shared instance (:func:`shared_meshcat`). The file is
    written atomically (temporary file in the same folder, then renamed). Returns ``path``.
    A run that stops early (diverges) is still recorded up to where it stopped.
    """
    meshcat = shared_meshcat() if meshcat is None else meshcat
    with _lock:
        _record(scenario, meshcat)
        page = meshcat.StaticHtml()
    return write_text(path, page)


def embedded_commands(page: str) -> List[bytes]:
    """The Meshcat commands a ``StaticHtml`` page replays (msgpack bytes, in page order).

    Each holds its ``type`` (``set_object``, ``set_transform``, ``set_property``,
    ``set_animation``) and scene ``path`` as plain msgpack strings, so
    ``b"set_animation" in command`` finds the recording.
    """
    return [base64.b64decode(blob) for blob in _EMBEDDED.findall(page)]
