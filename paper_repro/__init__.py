"""Reproduction of the AEPILCO paper's experiments (Tables 6-8, Figures 2-3): configs, runner,
report. Run from the repository root: ``python -m paper_repro.run`` then
``python -m paper_repro.report``."""
