"""MkDocs hook: serve files that live outside docs/ as pages of the site, in place.

The notebooks (notebooks/NN_*.py, rendered and executed by mkdocs-jupyter), REPRODUCTION.md
with the figures it shows (paper_repro/results/) and NOTATION.md keep their one copy where the
project keeps them; this hook adds them to the site at the same relative paths, so their own
relative links work. The notebooks import their shared set-up (``_common``) from their folder,
so that folder goes on the kernels' PYTHONPATH.
"""

from __future__ import annotations

import os
from pathlib import Path

from mkdocs.plugins import event_priority
from mkdocs.structure.files import File

PAGES = ["REPRODUCTION.md", "NOTATION.md", "notebooks/[0-9][0-9]_*.py",
         "paper_repro/results/*/*.png"]


def _root(config) -> Path:
    return Path(config["config_file_path"]).resolve().parent


def on_config(config):
    notebooks = str(_root(config) / "notebooks")
    paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if notebooks not in paths:  # mkdocs serve loads the config again on every change
        os.environ["PYTHONPATH"] = os.pathsep.join([notebooks, *paths])
    return config


@event_priority(100)  # before mkdocs-jupyter looks at the files
def on_files(files, config):
    root = _root(config)
    for pattern in PAGES:
        for path in sorted(root.glob(pattern)):
            files.append(File(path.relative_to(root).as_posix(), str(root), config["site_dir"],
                              config["use_directory_urls"]))
    return files
