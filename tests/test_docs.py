"""The documentation site (mkdocs.yml, docs/) builds in strict mode: every page, the six
notebooks executed in quick mode with their figures, the API reference with every public name
of each layer. A broken link, an unresolved cross-reference or a notebook that raises fails the
build. Skipped when the docs tools are not installed (the test extra installs them)."""

from __future__ import annotations

import html
import importlib
import os
import re
import shutil
import subprocess
import sys
from importlib.util import find_spec
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOOLS = ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python", "mkdocs_jupyter")
pytestmark = pytest.mark.skipif(not all(find_spec(m.split(".")[0]) and find_spec(m)
                                        for m in TOOLS),
                                reason="docs tools not installed (pip install -e '.[docs]')")
LAYERS = ("problems", "gp", "policy", "plant", "objective", "codegen", "learning", "envs", "runs")
NOTEBOOKS = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.py"))


def build(project: Path, site: Path, figures: Path, execute: bool = True,
          timeout: float = 900) -> subprocess.CompletedProcess:
    """mkdocs build --strict of project/mkdocs.yml into site, notebooks in quick mode."""
    env = dict(os.environ, AEPILCO_NOTEBOOK_QUICK="1", AEPILCO_FIGURES=str(figures),
               AEPILCO_DOCS_EXECUTE="true" if execute else "false", NO_MKDOCS_2_WARNING="1",
               OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                           "-f", str(project / "mkdocs.yml"), "-d", str(site)],
                          cwd=project, env=env, capture_output=True, text=True, timeout=timeout)


def text_of(page: Path) -> str:
    """The visible text of a built page, without whitespace (markup splits it unevenly)."""
    return "".join(html.unescape(re.sub(r"<[^>]+>", "", page.read_text())).split())


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("docs")
    proc = build(ROOT, tmp / "site", tmp / "figures")
    assert proc.returncode == 0, f"docs build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
    return tmp / "site"


def test_notebooks_are_rendered_executed_with_figures(site):
    assert len(NOTEBOOKS) == 6
    for name in NOTEBOOKS:
        page = (site / "notebooks" / name / "index.html").read_text()
        images = re.findall(r'<img[^>]*src="data:image/png;base64,', page)
        assert images, f"{name}: no figure in the rendered page"
        assert f"notebook {int(name[:2])} done" in page, f"{name}: no output of its last cell"


def test_api_reference_lists_every_public_name_with_its_docstring(site):
    for layer in ("", *LAYERS):
        module = importlib.import_module("aepilco_sym" + (f".{layer}" if layer else ""))
        page = site / "api" / layer / "index.html"
        anchors = set(re.findall(r'id="([\w.]+)"', page.read_text()))
        text = text_of(page)
        for name in module.__all__:
            assert f"{module.__name__}.{name}" in anchors, f"{module.__name__}.{name} missing"
            obj = getattr(module, name)
            doc = (getattr(obj, "__doc__", None) or "") if callable(obj) else ""
            if doc and doc is not getattr(type(obj), "__doc__", None):
                first = "".join(doc.split()[:6]).replace("`", "")
                assert first in text, f"{module.__name__}.{name}: docstring {first!r} not shown"


def test_pages_from_the_repository_are_in_the_site(site):
    assert "--8<--" not in "".join(p.read_text() for p in site.rglob("*.html")), "snippet left"
    assert "pipinstall-e'.[test]'&&python-mpytest-q" in text_of(
        site / "getting-started" / "index.html")
    reproduction = (ROOT / "REPRODUCTION.md").read_text()
    figures = re.findall(r"!\[[^]]*\]\(([^)]+\.png)\)", reproduction)
    assert figures
    for fig in figures:
        assert (site / fig).is_file(), fig
    assert "ReproductionoftheAEPILCOpaper" in text_of(site / "REPRODUCTION" / "index.html")


def project_copy(tmp: Path) -> Path:
    """A copy of the docs project: docs/ and mkdocs.yml copied, the rest linked."""
    project = tmp / "project"
    project.mkdir()
    for entry in ROOT.iterdir():
        if entry.name in ("docs", "mkdocs.yml"):
            (shutil.copytree if entry.is_dir() else shutil.copy)(entry, project / entry.name)
        elif entry.name not in (".git", "site"):
            (project / entry.name).symlink_to(entry)
    return project


BREAKS = {
    "nothing": None,
    "link": ("guide/export.md", "\nSee [the missing page](no-such-page.md).\n", "no-such-page.md"),
    "reference": ("guide/export.md", "\nSee [fit][aepilco_sym.gp.no_such_function].\n",
                  "aepilco_sym.gp.no_such_function"),
    "README section": ("guide/export.md", '\n--8<-- "README.md:no-such-section"\n',
                       "no-such-section"),
}


@pytest.mark.parametrize("broken", BREAKS)
def test_a_broken_page_fails_the_build(broken, tmp_path):
    project = project_copy(tmp_path)
    if BREAKS[broken]:
        page, addition, _ = BREAKS[broken]
        with open(project / "docs" / page, "a") as f:
            f.write(addition)
    proc = build(project, tmp_path / "site", tmp_path / "figures", execute=False, timeout=300)
    out = proc.stdout + proc.stderr
    if BREAKS[broken] is None:  # the copy itself builds: what fails below is the breakage
        assert proc.returncode == 0, out[-3000:]
    else:
        assert proc.returncode != 0 and BREAKS[broken][2] in out, out[-3000:]


def test_a_notebook_that_raises_fails_the_build(tmp_path):
    project = project_copy(tmp_path)
    (project / "notebooks").unlink()
    (project / "notebooks").mkdir()
    for k, name in enumerate(NOTEBOOKS):
        check = "x == 2" if k == 2 else "x == 1"  # the third notebook's check fails
        (project / "notebooks" / f"{name}.py").write_text(
            f"# %% [markdown]\n# # {name}\n\n# %%\nx = 1\n\n"
            f"# %%\nassert {check}, 'live check failed'\n")
    proc = build(project, tmp_path / "site", tmp_path / "figures", timeout=300)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0 and "live check failed" in out, out[-3000:]
