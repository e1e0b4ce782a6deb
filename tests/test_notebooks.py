"""Every notebook executes without errors (short durations under MANIPULATOR_DIAGRAMS_TEST)
and shows its figures as pictures; the CLI draws the same figures with no display and
without pyplot."""

import base64
import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))

#: A cell that draws: a family's figures, a figure of diagrams.plots, or pyplot.
DRAWS = re.compile(r"figures?\(|\bplt\.")


def _png_size(data: bytes):
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _no_display_env():
    return {k: v for k, v in os.environ.items()
            if k not in ("DISPLAY", "WAYLAND_DISPLAY", "MPLBACKEND")}


def test_one_notebook_per_document():
    """00..05: the foundation and the five documents, one each; 99: the tutorial."""
    from diagrams.experiments import sources

    stems = [p.stem for p in NOTEBOOKS]
    assert [s[:3] for s in stems] == [f"{i:02d}_" for i in range(len(sources()))] + ["99_"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_shows_its_figures(path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("MANIPULATOR_DIAGRAMS_TEST", "1")
    nb = nbformat.read(path, as_version=4)
    assert all(not cell.get("outputs") for cell in nb.cells if cell.cell_type == "code"), \
        "outputs must be stripped in git"
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    code = [c for c in nb.cells if c.cell_type == "code"]
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors, [f"{e.ename}: {e.evalue}" for e in errors]

    images = 0
    for number, cell in enumerate(code, start=1):
        shown = [o for o in cell.outputs if o.output_type in ("execute_result", "display_data")]
        pictures = [base64.b64decode(o.data["image/png"]) for o in shown
                    if "image/png" in o.data]
        as_text = [o.data["text/plain"] for o in shown if "image/png" not in o.data
                   and o.data.get("text/plain", "").startswith("<Figure size")]
        assert not as_text, f"code cell {number}: a figure shown as text {as_text}"
        if DRAWS.search(cell.source):
            assert pictures, f"code cell {number} draws but shows no image/png:\n{cell.source}"
        for png in pictures:
            width, height = _png_size(png)
            assert width > 200 and height > 150, f"code cell {number}: a {width}x{height} image"
        images += len(pictures)
    assert images >= 1, f"{path.name}: no image/png output"


def test_cli_draws_without_a_display_or_pyplot(tmp_path):
    """``python -m diagrams run`` writes its PNGs with DISPLAY unset and never imports
    matplotlib.pyplot (no backend is selected: a Figure saves itself on the Agg canvas)."""
    script = textwrap.dedent(f"""
        import json, runpy, sys
        sys.argv = ["diagrams", "run", "puma_pd_gravity", "--out", {str(tmp_path)!r}]
        try:
            runpy.run_module("diagrams", run_name="__main__")
        except SystemExit as exc:
            code = exc.code
        print(json.dumps({{"code": code, "pyplot": "matplotlib.pyplot" in sys.modules,
                           "matplotlib": "matplotlib" in sys.modules}}))
    """)
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, env=_no_display_env(),
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen == {"code": 0, "pyplot": False, "matplotlib": True}, seen
    pngs = sorted((tmp_path / "puma_pd_gravity").glob("*.png"))
    assert pngs, "no figure written"
    for png in pngs:
        width, height = _png_size(png.read_bytes()[:24])
        assert width > 200 and height > 150, f"{png.name}: {width}x{height}"


def test_show_inline_registers_png_for_figures_only_when_asked():
    """Outside a kernel a figure leaves IPython's formatters alone; ``show_inline`` makes
    an IPython shell format a Figure as a PNG of the figure's size; pyplot stays out."""
    pytest.importorskip("IPython")
    script = textwrap.dedent("""
        import base64, json, sys
        from IPython.core.interactiveshell import InteractiveShell
        from diagrams import plots
        shell = InteractiveShell.instance()
        fig, axes = plots.figure(width=4.0, height=3.0)
        axes[0, 0].plot([0, 1], [1, 0])
        before = sorted(shell.display_formatter.format(fig)[0])
        plots.show_inline(shell)
        after = shell.display_formatter.format(fig)[0]
        png = base64.b64decode(after["image/png"])
        try:
            plots.show_inline(object())
            refused = ""
        except ValueError as exc:
            refused = str(exc)
        print(json.dumps({"before": before, "after": sorted(after), "png": png[:8].hex(),
                          "width": int.from_bytes(png[16:20], "big"),
                          "pyplot": "matplotlib.pyplot" in sys.modules, "refused": refused}))
    """)
    done = subprocess.run([sys.executable, "-c", script], env=_no_display_env(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    seen = json.loads(done.stdout.strip().splitlines()[-1])
    assert seen["before"] == ["text/plain"]
    assert seen["after"] == ["image/png", "text/plain"]
    assert seen["png"] == "89504e470d0a1a0a"
    # 4 in at the style's 110 dpi, cropped to the drawn content ("tight", as inline does)
    assert 300 < seen["width"] <= 440
    assert seen["pyplot"] is False
    assert seen["refused"].startswith("shell: expected an IPython shell")
