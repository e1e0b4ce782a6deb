"""The Meshcat animation export: one self-contained HTML page per spatial scenario."""

import dataclasses as dc
import re

import pytest

from diagrams.animation import embedded_commands, record_animation, spatial
from diagrams.runner import execute
from diagrams.scenario import load_scenario


@pytest.fixture(scope="module")
def puma_page(tmp_path_factory):
    path = tmp_path_factory.mktemp("animation") / "puma" / "animation.html"
    assert record_animation(load_scenario("puma_pd_gravity"), path) == path
    return path


def test_spatial():
    assert spatial(load_scenario("puma_pd_gravity"))
    assert spatial(load_scenario("xarm7_drrac_pose"))
    assert not spatial(load_scenario("planar_2link_boundary_darac"))


def test_page_holds_robot_and_recording(puma_page):
    page = puma_page.read_text(encoding="utf-8")
    assert puma_page.stat().st_size > 10_000
    commands = embedded_commands(page)
    assert any(b"set_object" in c and b"/drake/visualizer/puma560/" in c for c in commands)
    animations = [c for c in commands if b"set_animation" in c]
    assert len(animations) == 1
    assert b"/drake/visualizer/puma560/" in animations[0]
    # No temporary file left behind.
    assert [p.name for p in puma_page.parent.iterdir()] == ["animation.html"]


def test_page_is_self_contained(puma_page):
    page = puma_page.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, re.I)
    assert not re.search(r"<link[^>]*\bhref\s*=\s*[\"']?https?:", page, re.I)


def test_scene_is_cleared_between_recordings(puma_page, tmp_path):
    again = record_animation(load_scenario("puma_pd_gravity"), tmp_path / "again.html")
    first = embedded_commands(puma_page.read_text(encoding="utf-8"))
    second = embedded_commands(again.read_text(encoding="utf-8"))
    count = lambda cs: sum(b"set_object" in c for c in cs)  # noqa: E731
    assert count(second) == count(first)
    assert sum(b"set_animation" in c for c in second) == 1


def test_no_visualizer_unless_asked():
    from pydrake.geometry import MeshcatVisualizer

    built, result, _ = execute(load_scenario("puma_pd_gravity"))
    assert result.ok
    assert not any(isinstance(s, MeshcatVisualizer) for s in built.diagram.GetSystems())


def test_show_plays_the_run_in_the_live_view():
    from diagrams.animation import embedded_commands, shared_meshcat, show
    from diagrams.scenario import load_scenario

    url = show(load_scenario("puma_pd_gravity"))
    assert url.startswith("http://") and str(shared_meshcat().port()) in url
    commands = embedded_commands(shared_meshcat().StaticHtml())
    assert sum(b"set_animation" in c for c in commands) == 1


def test_animation_replays_the_logged_run_without_simulating_again(tmp_path, monkeypatch):
    """The runner hands its run to the animation: the page is made from the logged joints,
    and the scenario is not simulated a second time."""
    import diagrams.execution as execution

    scenario = load_scenario("puma_pd_gravity")
    scenario.duration = 0.5
    built, result, _ = execute(scenario)

    def no_second_run(*args, **kwargs):
        raise AssertionError("the scenario was simulated again")

    monkeypatch.setattr(execution, "simulate", no_second_run)
    page = record_animation(scenario, tmp_path / "a.html", built=built, result=result)
    commands = embedded_commands(page.read_text(encoding="utf-8"))
    assert sum(b"set_animation" in c for c in commands) == 1
    assert any(b"/drake/visualizer/puma560/" in c for c in commands)


@pytest.mark.parametrize("name,marker", [("puma_ik_near_wrist", b"puma560"),
                                         ("xarm7_clik_sphere", b"ball")])
def test_kinematic_loops_are_animated_from_their_integrator(tmp_path, name, marker):
    """Loops whose arm is an integrator (no simulated plant) replay the integrator's joints;
    the constrained-CLIK page also draws the obstacle."""
    scenario = load_scenario(name)
    scenario.duration = 0.3
    if name.startswith("puma_ik"):
        scenario.controller = dc.replace(scenario.controller,
                                         strategies=scenario.controller.strategies[:2])
    built, result, _ = execute(scenario)
    page = record_animation(scenario, tmp_path / "a.html", built=built, result=result)
    commands = embedded_commands(page.read_text(encoding="utf-8"))
    assert sum(b"set_animation" in c for c in commands) == 1
    assert any(b"set_object" in c and marker in c for c in commands)
