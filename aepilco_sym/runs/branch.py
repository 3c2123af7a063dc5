"""A new run folder started from the first trials of another, with other settings: the cheap
half of a paired comparison of two settings that act only from some trial on (a resumed run
makes the same computations as one that never stopped, so the new folder's first trials are
the ones its own settings would have made)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from ..learning.config import LearnerConfig
from .evaluate import EVAL
from .folder import CONFIG, TRIALS, RunFolderError, trial_lines, trial_npz


def branch_run(src: Path, dst: Path, k: int, config: LearnerConfig) -> int:
    """Write the run folder ``dst``: ``src``'s trials 0..k-1 (their trials.jsonl lines and
    .npz files) and ``src``'s config.json with ``config`` as its settings. Resuming ``dst``
    (run_to_folder, paper_repro.run) continues at trial k with ``config``. When k covers all
    of src's trials, its eval.json is copied too. Returns the number of trials taken.
    RunFolderError if ``dst`` exists or ``src`` lacks a trial's .npz (nothing is written)."""
    src, dst = Path(src), Path(dst)
    if dst.exists():
        raise RunFolderError(f"{dst} exists; a branch is only written into a new folder")
    lines = trial_lines(src)
    k = min(int(k), len(lines))
    missing = [trial_npz(i) for i in range(k) if not (src / trial_npz(i)).exists()]
    if missing:
        raise RunFolderError(f"{src}: {', '.join(missing)} missing, so its trials cannot be "
                             "taken (a repository keeps only config.json and trials.jsonl)")
    payload = json.loads((src / CONFIG).read_text())
    payload["config"] = json.loads(json.dumps(config.to_dict()))
    dst.mkdir(parents=True)
    (dst / CONFIG).write_text(json.dumps(payload, indent=2))
    (dst / TRIALS).write_text("".join(line + "\n" for line in lines[:k]))
    for i in range(k):
        shutil.copy2(src / trial_npz(i), dst)
    if k == len(lines) and (src / EVAL).exists():
        shutil.copy2(src / EVAL, dst)
    return k
