"""The API reference (docs/api.md): pdoc builds it from the docstrings of ``diagrams`` and
``systems`` without an import failure, and its pages hold the public API a user needs.

Built once per run into a temporary folder (about 15 s on two busy cores; without the
source views, which the reference a user builds keeps). Skipped when pdoc is not installed
(it is in the ``test`` extra)."""

import html
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pdoc")

ROOT = Path(__file__).resolve().parents[1]

#: What pdoc says when it cannot document a module: a missing or broken import, a module
#: it could not find or load, or a subprocess an import tried to start.
IMPORT_FAILURES = ("Error loading", "Error importing", "Cannot find spec", "cannot load",
                   "Suppressed execution", "ModuleNotFoundError", "ImportError")

#: page → names that must be documented on it (anchors of the page)
KEY_API = {
    "diagrams/builders.html": ["begin_loop", "close_loop", "finish_loop", "Built",
                               "LoopStart", "add_logger"],
    "diagrams/analysis.html": ["linearize", "find_equilibrium", "Linearization",
                               "Linearization.is_stable", "lyapunov", "lyapunov_along",
                               "NotAnEquilibriumWarning"],
    "diagrams/simulation.html": ["simulate", "settings_options", "Result", "Signal"],
    "diagrams/testing.html": ["assert_ok", "assert_converges", "assert_within_limits",
                              "assert_stable_linearization", "SimulationAssertionError"],
    "diagrams/experiments.html": ["family", "family_of", "register", "families"],
    "diagrams/scenario.html": ["Scenario", "SimulationConfig", "Budget", "load_scenario"],
    "diagrams/experiments/joint_pd.html": ["build_joint_pd_loop", "JointPd"],
    "systems/joint_pd/blocks.html": ["PdGravityController"],
}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("api")
    run = subprocess.run(
        [sys.executable, "-m", "pdoc", "--no-show-source", "-o", str(out), "diagrams",
         "systems"],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    return out, run


def test_pdoc_builds_the_reference_without_import_failures(reference):
    out, run = reference
    assert run.returncode == 0, run.stderr[-2000:]
    failures = [line for line in run.stderr.splitlines()
                if any(word in line for word in IMPORT_FAILURES)]
    assert not failures, "\n".join(failures)
    # every module of both packages has its page (the CLI's __main__ is not a module page)
    for package in ("diagrams", "systems"):
        modules = {p.relative_to(ROOT).with_suffix("") for p in (ROOT / package).rglob("*.py")
                   if p.name != "__main__.py" and "__pycache__" not in p.parts}
        for module in modules:
            page = (module.parent if module.name == "__init__" else module).with_suffix(".html")
            assert (out / page).is_file(), f"no page for {module}"
    assert (out / "index.html").is_file()


@pytest.mark.parametrize("page", sorted(KEY_API))
def test_the_key_public_api_is_documented(reference, page):
    out, _ = reference
    text = (out / page).read_text(encoding="utf-8")
    anchors = set(re.findall(r'id="([A-Za-z_][\w.]*)"', text))
    missing = [name for name in KEY_API[page] if name not in anchors]
    assert not missing, f"{page}: not documented: {missing}"
    # a docstring made it: the page holds prose, not only signatures
    assert len(html.unescape(re.sub(r"<[^>]+>", " ", text)).split()) > 150
