"""The animation's camera is aimed at the robot: in headless Chromium, the robot's pixels
span at least a third of the 1280 x 900 frame's height or width.

Short animations of three arms of different families and sizes (the PUMA 560 of the
joint-PD family, the published UR5, the Trussarm's truss drawn by its own view, with no
``SceneGraph``) are recorded with :func:`diagrams.animation.record_animation`, served and
opened in Chromium (the DevTools-pipe driver of ``test_browser``). The robot's pixels are
those that change when its scene node is hidden (as ``test_browser`` checks visibility);
their bounding box, measured on the canvas, must span :data:`MIN_SPAN` of the frame's
height or width. With Meshcat's own default camera the same robots span 12-27 %.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from test_browser import CHROMIUM, Chromium, serve_folder

pytestmark = pytest.mark.browser

#: scenario -> (the Meshcat node drawing the robot, the node whose meshes must have loaded)
FRAMED = {
    "puma_pd_gravity": ("/drake/visualizer", ["drake", "visualizer", "puma560"]),
    "ur5_pd_gravity": ("/drake/visualizer", ["drake", "visualizer", "ur5"]),
    "trussarm_square_fine": ("/trussarm", ["trussarm"]),
}
#: Simulated time of the animations (s): the framing is of the robot, not of its motion.
DURATION = {"puma_pd_gravity": 0.2, "ur5_pd_gravity": 0.2, "trussarm_square_fine": 1.0}
#: The smallest share of the frame's height or width the robot must span (issue #24).
MIN_SPAN = 1 / 3


@pytest.fixture(scope="module")
def framed_site(tmp_path_factory):
    """The three short animations (``<scenario>/animation.html``), served on 127.0.0.1."""
    from diagrams.animation import record_animation
    from diagrams.experiments import family
    from diagrams.robots import example_robot_data_dir
    from diagrams.scenario import load_scenario
    from diagrams.simulation import simulate

    if CHROMIUM is None:
        pytest.skip("headless Chromium not installed (apt-get install chromium)")
    if example_robot_data_dir() is None:
        pytest.skip("example-robot-data is not installed")
    out = tmp_path_factory.mktemp("framed")
    for name in FRAMED:
        scenario = load_scenario(name)
        scenario.duration = DURATION[name]
        # built and simulated only (a run this short has no family metrics to take)
        built = family(scenario).build(scenario)
        result = simulate(built.diagram, scenario.duration, built.context())
        assert result.status == "ok", (name, result.status)
        record_animation(scenario, out / name / "animation.html", built=built, result=result)
    yield from serve_folder(out)


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("headless Chromium not installed (apt-get install chromium)")
    chrome = Chromium(CHROMIUM)
    try:
        yield chrome
    finally:
        chrome.close()


def _robot_box(browser, url: str, node: str, loaded: list):
    """Open ``url``; the robot's pixels (changed when ``node`` is hidden) as their
    bounding box ``(top, bottom, left, right)`` on the canvas, the canvas ``(height,
    width)`` and the viewer's camera field of view."""
    session = browser.open(url)
    deadline = time.monotonic() + 20
    while True:
        state = browser.evaluate(session, """(() => {
            const node = viewer.scene_tree.find(%s);
            let meshes = 0;
            node.object.traverse(o => { if (o.isMesh) meshes += 1; });
            return {meshes: meshes, fov: viewer.camera.fov};
        })()""" % json.dumps(loaded))
        if state["meshes"] > 0 or time.monotonic() > deadline:
            break
        browser.pump(0.25)
    assert state["meshes"] > 0, state
    browser.pump(1.0)  # the recording plays to its end (a fraction of a second) and holds
    rect = browser.evaluate(session, """(() => {
        const r = document.querySelector('#meshcat-pane canvas').getBoundingClientRect();
        return {x: r.x, y: r.y, width: r.width, height: r.height};
    })()""")
    shown = browser.screenshot(session, rect)[..., :3]
    path = json.dumps([part for part in node.split("/") if part])
    browser.evaluate(session, f"viewer.set_property({path}, 'visible', false);"
                              "viewer.set_dirty()")
    browser.pump(0.5)
    hidden = browser.screenshot(session, rect)[..., :3]
    robot = np.abs(shown - hidden).max(axis=-1) > 0.1
    rows = np.nonzero(robot.sum(axis=1) >= 2)[0]  # (a stray antialiased pixel is no robot)
    cols = np.nonzero(robot.sum(axis=0) >= 2)[0]
    assert rows.size and cols.size, f"{url}: the robot is not on the canvas"
    assert not browser.errors(session), browser.errors(session)
    return (rows[0], rows[-1], cols[0], cols[-1]), robot.shape, state["fov"]


@pytest.mark.parametrize("scenario", sorted(FRAMED))
def test_the_robot_fills_a_third_of_the_frame(framed_site, browser, scenario):
    from diagrams.animation import CAMERA_FOV_DEG

    out, base = framed_site
    node, loaded = FRAMED[scenario]
    (top, bottom, left, right), (height, width), fov = _robot_box(
        browser, f"{base}/{scenario}/animation.html", node, loaded)
    assert (height, width) == (900, 1280), (height, width)
    assert fov == pytest.approx(CAMERA_FOV_DEG), "the framing assumes Meshcat's field of view"
    span_h, span_w = (bottom - top + 1) / height, (right - left + 1) / width
    assert max(span_h, span_w) >= MIN_SPAN, (
        f"{scenario}: the robot spans {span_h:.0%} of the frame's height and {span_w:.0%} of "
        f"its width (rows {top}-{bottom}, columns {left}-{right})")
    # all of it in the frame: not cut at an edge
    assert top > 0 and left > 0 and bottom < height - 1 and right < width - 1, (
        f"{scenario}: the robot touches the frame's edge (rows {top}-{bottom}, columns "
        f"{left}-{right})")
