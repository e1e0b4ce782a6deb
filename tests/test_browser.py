"""The HTML outputs in a real browser: headless Chromium, driven over the DevTools protocol.

Runs a one-scenario report (``reproduce(only="puma_pd_gravity")``) and its 3-D animation,
serves them from a loopback HTTP server and checks, in Chromium: no console errors or
uncaught exceptions, every ``<img>`` of the document's page decoded (``naturalWidth > 0``), and
the animation's WebGL canvas drew the robot (a screenshot of the canvas that is not blank
and that changes where the robot is hidden). The same canvas check runs on short
animations of the published arms (xArm7: STL meshes, drawn from their converted OBJ
files; UR5: COLLADA visuals), recorded with ``record_animation`` alone.

The commands composed as a user runs them (``reproduce`` of scenarios of two documents,
``run`` of one of them into the same folder, then ``reproduce --only`` of another, all
through :func:`diagrams.cli.main`) leave a report whose every page (the index and each
document's page), in a 1280 px wide window, scrolls not sideways, has a table of contents
whose every anchor names an element, decodes every figure and links only to what the
loopback server holds (HTTP 200, anchors of other pages included). The width check is
shown to fail on a page made too wide on purpose.

Chromium is driven through ``--remote-debugging-pipe`` (DevTools protocol messages on file
descriptors 3 and 4, NUL-separated JSON): no websocket client and no browser download, only
the system ``chromium`` (Debian: ``apt-get install chromium``). Skipped when it is absent.
"""

from __future__ import annotations

import base64
import fcntl
import functools
import http.server
import io
import json
import os
import select
import shutil
import subprocess
import tempfile
import threading
import time

import numpy as np
import pytest

pytestmark = pytest.mark.browser

SCENARIO = "puma_pd_gravity"

#: Scenarios of published arms (example-robot-data meshes) and the robot's node in the
#: Meshcat scene (``/drake/visualizer/<model instance>``: the URDF's robot name).
PUBLISHED_ARMS = {"xarm7_drrac_pose": "UF_ROBOT", "ur5_pd_gravity": "ur5"}

#: Simulated time of their animations (s): the robot's pose matters, not the motion.
ARM_DURATION = 0.2


def _chromium():
    for candidate in (shutil.which("chromium"), shutil.which("chromium-browser"),
                      "/usr/bin/chromium"):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


CHROMIUM = _chromium()

#: Launch flags. The last two ask for WebGL without a GPU (SwiftShader through ANGLE);
#: Chromium 156 still falls back to it by itself, but logs that the automatic fallback is
#: deprecated in favour of the explicit ``--enable-unsafe-swiftshader`` opt-in.
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-extensions", "--disable-default-apps", "--mute-audio",
    "--window-size=1280,900",
    "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]


class DevToolsError(RuntimeError):
    pass


class Chromium:
    """Headless Chromium with the DevTools protocol on a pipe (fd 3: commands, fd 4: replies)."""

    def __init__(self, executable: str, timeout: float = 30.0):
        self.timeout = timeout
        self.profile = tempfile.mkdtemp(prefix="chromium-profile-")
        cmd_r, self._cmd_w = os.pipe()
        self._out_r, out_w = os.pipe()
        # In the child, the protocol's ends must be exactly fds 3 and 4: copies above 9
        # (close-on-exec) are moved there just before exec; every other fd of ours is
        # close-on-exec already (PEP 446).
        child_in = fcntl.fcntl(cmd_r, fcntl.F_DUPFD_CLOEXEC, 10)
        child_out = fcntl.fcntl(out_w, fcntl.F_DUPFD_CLOEXEC, 10)

        def _fds():
            os.dup2(child_in, 3)
            os.dup2(child_out, 4)

        self._log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [executable, *FLAGS, f"--user-data-dir={self.profile}", "--remote-debugging-pipe",
             "about:blank"],
            stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
            close_fds=False, preexec_fn=_fds,
        )
        for fd in (cmd_r, out_w, child_in, child_out):
            os.close(fd)
        self._buffer = b""
        self._next_id = 0
        self.events = []

    # -- protocol ----------------------------------------------------------------------
    def _read_message(self, deadline: float) -> dict:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise DevToolsError("timed out waiting for Chromium")
            ready, _, _ = select.select([self._out_r], [], [], left)
            if ready:
                chunk = os.read(self._out_r, 1 << 20)
                if not chunk:
                    raise DevToolsError(f"Chromium closed the pipe:\n{self.output()[-2000:]}")
                self._buffer += chunk
        raw, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(raw)

    def send(self, method: str, params=None, session=None, timeout=None) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        data = json.dumps(message).encode() + b"\0"
        while data:
            data = data[os.write(self._cmd_w, data):]
        deadline = time.monotonic() + (timeout or self.timeout)
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise DevToolsError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            if "method" in reply:
                self.events.append(reply)

    def wait_for(self, method: str, session=None, timeout=None) -> dict:
        deadline = time.monotonic() + (timeout or self.timeout)
        for event in self.events:
            if event["method"] == method and event.get("sessionId") == session:
                return event
        while True:
            event = self._read_message(deadline)
            if "method" in event:
                self.events.append(event)
                if event["method"] == method and event.get("sessionId") == session:
                    return event

    def pump(self, seconds: float) -> None:
        """Collect events for ``seconds`` (lets the page run: animation frames, fetches)."""
        deadline = time.monotonic() + seconds
        try:
            while True:
                event = self._read_message(deadline)
                if "method" in event:
                    self.events.append(event)
        except DevToolsError as exc:
            if "timed out" not in str(exc):
                raise

    # -- pages -------------------------------------------------------------------------
    def open(self, url: str) -> str:
        """A new tab on ``url``, loaded; returns its session id."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget",
                            {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page.enable", "Runtime.enable", "Log.enable", "Network.enable"):
            self.send(domain, session=session)
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": 1280, "height": 900, "deviceScaleFactor": 1, "mobile": False},
                  session=session)
        reply = self.send("Page.navigate", {"url": url}, session=session)
        if reply.get("errorText"):
            raise DevToolsError(f"navigate {url}: {reply['errorText']}")
        self.wait_for("Page.loadEventFired", session=session)
        return session

    def evaluate(self, session: str, expression: str):
        reply = self.send("Runtime.evaluate",
                          {"expression": expression, "returnByValue": True,
                           "awaitPromise": True}, session=session)
        if "exceptionDetails" in reply:
            raise DevToolsError(f"{expression}: {reply['exceptionDetails']}")
        return reply["result"].get("value")

    def screenshot(self, session: str, clip=None) -> np.ndarray:
        """The page (or ``clip`` = {x, y, width, height}) as an RGB(A) float array."""
        import matplotlib.image

        params = {"format": "png"}
        if clip:
            params["clip"] = dict(clip, scale=1)
        data = base64.b64decode(self.send("Page.captureScreenshot", params,
                                          session=session)["data"])
        return matplotlib.image.imread(io.BytesIO(data), format="png")

    def errors(self, session: str):
        """Console errors, uncaught exceptions and failed loads reported for ``session``."""
        found = []
        for event in self.events:
            if event.get("sessionId") != session:
                continue
            method, params = event["method"], event.get("params", {})
            if method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                found.append("console: " + " ".join(
                    str(a.get("value", a.get("description", ""))) for a in params.get("args", [])))
            elif method == "Runtime.exceptionThrown":
                details = params.get("exceptionDetails", {})
                found.append("exception: " + str(details.get("exception", {}).get(
                    "description", details.get("text"))))
            elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                entry = params["entry"]
                found.append(f"log: {entry.get('text')} {entry.get('url', '')}".strip())
        return found

    def requests(self, session: str):
        """Every URL the page requested (documents, images, scripts, fetches)."""
        return [e["params"]["request"]["url"] for e in self.events
                if e.get("sessionId") == session and e["method"] == "Network.requestWillBeSent"]

    def output(self) -> str:
        self._log.seek(0)
        return self._log.read().decode("utf-8", "replace")

    def close(self) -> None:
        try:
            self.send("Browser.close", timeout=5)
        except (DevToolsError, OSError):
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        for fd in (self._cmd_w, self._out_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self._log.close()
        shutil.rmtree(self.profile, ignore_errors=True)


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass

    def do_GET(self):
        if self.path == "/favicon.ico":  # not part of the report: no 404 in the console
            self.send_response(204)
            self.end_headers()
            return
        super().do_GET()


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The report and the animation, written once and served on 127.0.0.1."""
    from diagrams.runner import reproduce

    if CHROMIUM is None:
        pytest.skip("headless Chromium not installed (apt-get install chromium)")
    out = tmp_path_factory.mktemp("report")
    outcomes = reproduce(out, only=SCENARIO)
    assert [o.status for o in outcomes] == ["ok"]
    # reproduce records the animation of a spatial scenario and links it from the report
    assert outcomes[0].animation == "animation.html"
    page = json.loads((out / "summary.json").read_text())["pages"][outcomes[0].source]
    assert f"{SCENARIO}/animation.html" in (out / page).read_text()
    yield from serve_folder(out)


@pytest.fixture(scope="module")
def arm_site(tmp_path_factory):
    """Short animations of the published arms (``<scenario>/animation.html``), served."""
    from diagrams.animation import record_animation
    from diagrams.robots import example_robot_data_dir
    from diagrams.scenario import load_scenario

    if CHROMIUM is None:
        pytest.skip("headless Chromium not installed (apt-get install chromium)")
    if example_robot_data_dir() is None:
        pytest.skip("example-robot-data is not installed")
    out = tmp_path_factory.mktemp("arms")
    for name in PUBLISHED_ARMS:
        scenario = load_scenario(name)
        scenario.duration = ARM_DURATION
        record_animation(scenario, out / name / "animation.html")
    yield from serve_folder(out)


def serve_folder(folder):
    """Serve ``folder`` on 127.0.0.1 while the generator is open: yields ``(folder, url)``."""
    handler = functools.partial(_QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield folder, f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


@pytest.fixture(scope="module")
def browser():
    if CHROMIUM is None:
        pytest.skip("headless Chromium not installed (apt-get install chromium)")
    chrome = Chromium(CHROMIUM)
    try:
        yield chrome
    finally:
        chrome.close()


def test_report_figures_render(site, browser):
    out, base = site
    page = json.loads((out / "summary.json").read_text())["pages"]["foundation"]
    assert f"href='{page}'" in (out / "index.html").read_text()
    session = browser.open(f"{base}/{page}")
    images = browser.evaluate(session, """
        Promise.all(Array.from(document.images).map(img => img.decode().catch(() => null)))
          .then(() => Array.from(document.images).map(
              img => [img.getAttribute('src'), img.complete, img.naturalWidth]))
    """)
    assert images, f"{page} has no <img>"
    assert any(src.startswith(f"{SCENARIO}/") for src, _, _ in images), images
    blank = [src for src, complete, width in images if not (complete and width > 0)]
    assert not blank, f"figures that did not render: {blank}"
    assert not browser.errors(session), browser.errors(session)
    assert all(url.startswith(base) for url in browser.requests(session))


def _offline(url: str, base: str) -> bool:
    return url.startswith((base, "data:", "blob:"))


def test_animation_canvas_renders(site, browser):
    out, base = site
    _check_robot_drawn(browser, base, f"{SCENARIO}/animation.html", "puma560")


@pytest.mark.parametrize("scenario", sorted(PUBLISHED_ARMS))
def test_published_arm_is_visible(arm_site, browser, scenario):
    """The xArm7 (STL meshes, converted to OBJ) and the UR5 (COLLADA visuals) are drawn."""
    out, base = arm_site
    _check_robot_drawn(browser, base, f"{scenario}/animation.html", PUBLISHED_ARMS[scenario])


def _check_robot_drawn(browser, base: str, page: str, robot: str) -> None:
    """Open ``page`` and check that its WebGL canvas shows the robot ``robot``.

    The robot's meshes must load (``/drake/visualizer/<robot>`` has children, the scene
    has meshes), the canvas must not be blank, and hiding ``/drake/visualizer`` must
    change a share of its pixels. No console error; nothing fetched from outside.
    """
    session = browser.open(f"{base}/{page}")
    # Let the embedded commands (data: fetches) load the robot, and a few frames draw.
    deadline = time.monotonic() + 20
    while True:
        loaded = browser.evaluate(session, """(() => {
            const node = viewer.scene_tree.find(['drake', 'visualizer', %s]);
            let meshes = 0;
            viewer.scene.traverse(o => { if (o.isMesh) meshes += 1; });
            return {meshes: meshes, children: Object.keys(node.children).length,
                    clips: viewer.animator.clips ? viewer.animator.clips.length : null};
        })()""" % json.dumps(robot))
        if loaded["meshes"] > 0 and loaded["children"] > 0 or time.monotonic() > deadline:
            break
        browser.pump(0.25)
    assert loaded["children"] > 0 and loaded["meshes"] > 0, loaded
    browser.pump(1.0)
    webgl = browser.evaluate(session, """(() => {
        const canvas = document.querySelector('#meshcat-pane canvas');
        if (!canvas) return null;
        const gl = viewer.renderer.getContext();
        const r = canvas.getBoundingClientRect();
        return {x: r.x, y: r.y, width: r.width, height: r.height,
                lost: gl.isContextLost(),
                renderer: gl.getParameter(gl.RENDERER)};
    })()""")
    assert webgl is not None, "no <canvas> in #meshcat-pane"
    assert not webgl["lost"], webgl
    assert webgl["width"] > 100 and webgl["height"] > 100, webgl
    clip = {k: webgl[k] for k in ("x", "y", "width", "height")}
    shown = browser.screenshot(session, clip)[..., :3]
    assert shown.std() > 0.01, f"blank canvas (pixel std {shown.std():.4f})"
    # Something was drawn besides the background: hide the robot, redraw, compare. Meshcat
    # draws on demand: once a short recording has played, a changed property is drawn only
    # when the viewer is marked dirty.
    browser.evaluate(session, "viewer.set_property(['drake', 'visualizer'], 'visible', false);"
                              "viewer.set_dirty()")
    browser.pump(0.5)
    hidden = browser.screenshot(session, clip)[..., :3]
    changed = float(np.mean(np.abs(shown - hidden).max(axis=-1) > 0.1))
    assert changed > 0.001, f"{robot} is not visible on the canvas ({changed:.2%} pixels)"
    assert not browser.errors(session), browser.errors(session)
    # Self-contained: nothing requested beyond the page itself and its data:/blob: URLs.
    external = [u for u in browser.requests(session) if not _offline(u, base)]
    assert not external, external


# ------------------------------------------------ the report after commands that compose

#: Shipped scenarios of two documents (copied unchanged: each ends with its task achieved)
#: for the composed commands; the first two record a 3-D animation.
COMPOSED = ("puma_pd_gravity", "wu_lin_ex1_darac", "wu_lin_ex1_drrac")

#: Checks of one page, in the page: its width, its table of contents, its images, and
#: every link fetched from the server (a link to another page's anchor: that page is
#: parsed and the anchor looked up).
PAGE_CHECKS = """(async () => {
  await Promise.all(Array.from(document.images).map(i => i.decode().catch(() => null)));
  const out = {scrollWidth: document.documentElement.scrollWidth,
               innerWidth: window.innerWidth,
               toc: Array.from(document.querySelectorAll('nav.toc a[href]'))
                      .map(a => a.getAttribute('href')),
               images: Array.from(document.images).map(
                      i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0]),
               links: [], missingAnchors: []};
  const pages = {};
  for (const a of document.querySelectorAll('a[href]')) {
    const href = a.getAttribute('href');
    const url = new URL(href, location.href);
    let doc = document;
    if (url.origin !== location.origin) { out.links.push([href, 'external']); continue; }
    if (url.pathname !== location.pathname) {
      const reply = await fetch(url.href, {cache: 'no-store'});
      out.links.push([href, reply.status]);
      if (!url.hash || !reply.ok) continue;
      if (!(url.pathname in pages))
        pages[url.pathname] = new DOMParser().parseFromString(await reply.text(), 'text/html');
      doc = pages[url.pathname];
    }
    if (url.hash && !doc.getElementById(decodeURIComponent(url.hash.slice(1))))
      out.missingAnchors.push(href);
  }
  return out;
})()"""


@pytest.fixture(scope="module")
def composed_site(tmp_path_factory):
    """``reproduce`` of :data:`COMPOSED`, ``run`` of the first into the same folder, then
    ``reproduce --only`` of the last, as a user types them; the folder served."""
    from diagrams.cli import main
    from diagrams.scenario import shipped_scenarios

    if CHROMIUM is None:
        pytest.skip("headless Chromium not installed (apt-get install chromium)")
    root = tmp_path_factory.mktemp("composed")
    scenarios, out = root / "scenarios", root / "out"
    scenarios.mkdir()
    shipped = shipped_scenarios()
    for name in COMPOSED:
        shutil.copy(shipped[name], scenarios / f"{name}.yaml")
    common = ["--scenarios", str(scenarios), "--out", str(out), "--no-falsify"]
    summaries = []
    assert main(["reproduce", *common]) == 0
    summaries.append(json.loads((out / "summary.json").read_text()))
    assert main(["run", str(scenarios / f"{COMPOSED[0]}.yaml"), "--out", str(out)]) == 0
    summaries.append(json.loads((out / "summary.json").read_text()))
    assert main(["reproduce", *common, "--only", COMPOSED[-1]]) == 0
    yield from ((folder, base, summaries) for folder, base in serve_folder(out))


def test_the_composed_commands_leave_one_consistent_report(composed_site):
    from diagrams.files import owned

    out, base, (first, after_run) = composed_site
    summary = json.loads((out / "summary.json").read_text())
    rows = {s["scenario"]: s for s in summary["scenarios"]}
    assert sorted(rows) == sorted(COMPOSED) and summary["earlier_runs"] == []
    # ``run`` rewrote its row (the run's own outcome) and kept the other two
    assert [s["scenario"] for s in after_run["scenarios"] if not s["kept"]] == [COMPOSED[0]]
    assert sorted(s["scenario"] for s in after_run["scenarios"]) == sorted(COMPOSED)
    # the last reproduce ran only its own row; the others are kept, each with the time its
    # folder was written (by ``run`` for the first, by the first reproduce for the second)
    assert [s for s in rows if not rows[s]["kept"]] == [COMPOSED[-1]]
    written = owned(out)
    for name in COMPOSED[:2]:
        assert rows[name]["ran_at"] == written[name]["written"], name
    before = {s["scenario"]: s for s in first["scenarios"]}
    assert rows[COMPOSED[1]]["ran_at"] == before[COMPOSED[1]]["ran_at"]
    assert all(rows[s]["status"] == "ok" and rows[s]["task"] == "achieved" for s in rows)
    assert summary["pages"] == {"foundation": "report.foundation.html",
                                "resolved_acceleration": "report.resolved_acceleration.html"}
    # a row links its animation exactly when its folder holds one
    for name, row in rows.items():
        holds = (out / name / "animation.html").is_file()
        assert (row["animation"] == "animation.html") == holds, name
        page = (out / summary["pages"][row["source"]]).read_text()
        assert (f"href='{name}/animation.html'" in page) == holds, name
    assert rows[COMPOSED[-1]]["animation"] == "animation.html"


@pytest.mark.parametrize("page", ["index.html", "report.foundation.html",
                                  "report.resolved_acceleration.html"])
def test_every_report_page_fits_the_window_and_every_link_resolves(composed_site, browser,
                                                                   page):
    out, base, _ = composed_site
    summary = json.loads((out / "summary.json").read_text())
    assert page == "index.html" or page in summary["pages"].values()
    session = browser.open(f"{base}/{page}")
    found = browser.evaluate(session, PAGE_CHECKS)
    assert found["innerWidth"] == 1280
    assert found["scrollWidth"] <= found["innerWidth"], found["scrollWidth"]
    assert found["toc"], "no table of contents"
    assert all(link.startswith("#") for link in found["toc"]), found["toc"]
    assert not found["missingAnchors"], found["missingAnchors"]
    statuses = dict(found["links"])
    assert statuses and all(code == 200 for code in statuses.values()), found["links"]
    blank = [src for src, ok in found["images"] if not ok]
    assert not blank, f"figures that did not render: {blank}"
    if page == "index.html":  # the index links every document's page
        assert set(summary["pages"].values()) <= set(statuses)
    else:
        assert found["images"], "a document page without its figures"
        section = next(s for s, name in summary["pages"].items() if name == page)
        for row in summary["scenarios"]:
            if row["source"] == section:
                assert f"#run-{row['scenario']}" in found["toc"]
                shown = {src for src, _ in found["images"]}
                assert {f"{row['folder']}/{f}" for f in row["figures"]} <= shown, row

    assert not browser.errors(session), browser.errors(session)
    assert all(url.startswith(base) for url in browser.requests(session))


def test_the_width_check_fails_on_a_page_too_wide(composed_site, browser):
    out, base, _ = composed_site
    (out / "too_wide.html").write_text(
        "<!doctype html><html><body><nav class='toc'><a href='#x'>x</a></nav>"
        "<table id='x'><tr>" + "<td>a_long_unbreakable_metric_name</td>" * 60
        + "</tr></table></body></html>")
    session = browser.open(f"{base}/too_wide.html")
    found = browser.evaluate(session, PAGE_CHECKS)
    assert found["scrollWidth"] > found["innerWidth"] == 1280
