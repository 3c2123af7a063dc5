"""Runs on disk: the run folder (config.json, trials.jsonl, one .npz per trial), running a
configuration into it (resumable, locked), replaying a saved trial's policy search, the
learned policy of a folder, exporting it to ship (``export_policy``, ``load_policy``), and
the figures."""

from .export import export_policy
from .folder import (
    RunBusyError,
    RunFolderError,
    SavedRun,
    check_run,
    load_trials,
    open_run,
    read_run,
    run_lock,
    save_trial,
)
from .policy import RunPolicy, load_run_policy
from .replay import TrialReplay, replay_trial
from .runner import run_task, run_to_folder
from .shipped import FORMAT_VERSION, PolicyFileError, ShippedPolicy, load_policy, read_export

__all__ = ["FORMAT_VERSION", "PolicyFileError", "RunBusyError", "RunFolderError", "RunPolicy",
           "SavedRun", "ShippedPolicy", "TrialReplay", "check_run", "export_policy",
           "load_policy", "load_run_policy", "load_trials", "open_run", "read_export",
           "read_run", "replay_trial", "run_lock", "run_task", "run_to_folder", "save_trial"]
