"""3-D animations of a scenario: a Meshcat recording exported as one self-contained HTML file.

:func:`record_animation` *replays* a run: the joints logged in its result
(:meth:`diagrams.builders.Built.shown_positions`) drive a geometry-only copy of the arm
(with any obstacles of the diagram) in a small diagram stepped through the logged times, so
the scenario is never simulated a second time and the metrics never depend on
visualisation. ``Meshcat.StaticHtml()`` then gives the scene, the animation and Meshcat's
JavaScript in one page that plays offline from ``file://``.

One Meshcat server (``pydrake.geometry.StartMeshcat``, on localhost) is started on first use
and reused: starting one per scenario is slow. Its scene is cleared before each recording.
"""

from __future__ import annotations

import base64
import re
import threading
from pathlib import Path
from typing import List

import numpy as np
from pydrake.geometry import MeshcatVisualizer, StartMeshcat
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.execution import execute
from diagrams.files import write_text
from diagrams.robots import ROBOTS
from diagrams.scenario import Scenario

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
    """Every ``MeshcatVisualizer`` in ``diagram`` (searched recursively), and every other
    system with the same recording interface (``StartRecording``, ``StopRecording``,
    ``PublishRecording``; e.g. the Trussarm's truss view)."""
    found = []
    for system in diagram.GetSystems():
        if isinstance(system, MeshcatVisualizer) or callable(
                getattr(system, "PublishRecording", None)):
            found.append(system)
        elif hasattr(system, "GetSystems"):
            found.extend(_visualizers(system))
    return found


def replay(built, result, meshcat) -> None:
    """Clear ``meshcat`` and publish, as its recording, the arm of ``built`` moving through
    the joints logged in ``result`` (:meth:`diagrams.builders.Built.shown_positions`, held
    linearly between samples), drawn by :meth:`diagrams.builders.Built.add_view` (the
    arm and the built diagram's extra geometry, e.g. obstacles).

    Nothing is simulated again: a small diagram of a ``TrajectorySource`` of the logged
    joints, a geometry-only plant and a ``MeshcatVisualizer`` is stepped through the
    logged times.
    """
    t, q = built.shown_positions(result)
    keep = np.concatenate([[True], np.diff(t) > 0])  # drop repeated sample times
    t, q = t[keep], q[keep]
    if len(t) < 2:
        raise ValueError("result: fewer than two logged samples to replay")
    meshcat.Delete()
    meshcat.DeleteRecording()
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, q.T)))
    built.add_view(builder, source.get_output_port(), meshcat)
    diagram = builder.Build()
    visualizers = _visualizers(diagram)
    for vis in visualizers:
        vis.StartRecording(set_transforms_while_recording=False)
    simulator = Simulator(diagram)
    simulator.get_mutable_context().SetTime(float(t[0]))
    simulator.Initialize()
    simulator.AdvanceTo(float(t[-1]))
    for vis in visualizers:
        vis.StopRecording()
        vis.PublishRecording()


def show(scenario: Scenario, meshcat=None, built=None, result=None) -> str:
    """Play ``scenario`` in a live Meshcat view (notebooks): replay its run (``built`` and
    ``result`` of :func:`diagrams.execution.execute`; run now when not given) into the
    shared Meshcat and return the view's URL (replay it with the animation controls)."""
    meshcat = shared_meshcat() if meshcat is None else meshcat
    if built is None or result is None:
        built, result, _ = execute(scenario)
    with _lock:
        replay(built, result, meshcat)
    return meshcat.web_url()


def record_animation(scenario: Scenario, path, meshcat=None, built=None, result=None) -> Path:
    """Write the animation of ``scenario``'s run to ``path`` as one self-contained page.

    ``built``/``result``: the run to replay (from :func:`diagrams.execution.execute`);
    when not given the scenario is run once here. ``meshcat`` defaults to the shared
    instance (:func:`shared_meshcat`). The file is written atomically. A run that stopped
    early (diverged) is replayed up to where it stopped. Returns ``path``.
    """
    meshcat = shared_meshcat() if meshcat is None else meshcat
    if built is None or result is None:
        built, result, _ = execute(scenario)
    with _lock:
        replay(built, result, meshcat)
        page = meshcat.StaticHtml()
    return write_text(path, page)


def embedded_commands(page: str) -> List[bytes]:
    """The Meshcat commands a ``StaticHtml`` page replays (msgpack bytes, in page order).

    Each holds its ``type`` (``set_object``, ``set_transform``, ``set_property``,
    ``set_animation``) and scene ``path`` as plain msgpack strings, so
    ``b"set_animation" in command`` finds the recording.
    """
    return [base64.b64decode(blob) for blob in _EMBEDDED.findall(page)]
