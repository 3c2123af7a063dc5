"""The ``aepilco`` command: ``run``, ``list``, ``eval``, ``codegen``, ``export``, ``fit-gp``
and ``optimise``.

A system is named once, here: a built-in name, FILE.py:NAME or module:NAME
(problems.load_problem); everything below receives the Problem object. Bad input prints a
message and exits with code 2 before anything is written.
"""

from __future__ import annotations

import argparse
import sys

from . import codegen, evaluate, export, offline, run


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="aepilco", description="PILCO / AEPILCO with exact "
                                 "symbolic derivatives")
    sub = ap.add_subparsers(dest="command", required=True)
    run.add_parser(sub)
    sub.add_parser("list", help="list the built-in systems and their key settings")
    codegen.add_parser(sub)
    evaluate.add_parser(sub)
    export.add_parser(sub)
    offline.add_parsers(sub)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    a = ap.parse_args(argv)
    if a.command == "list":
        return run.cmd_list()
    if a.command == "codegen":
        return codegen.cmd_codegen(a, ap)
    if a.command == "eval":
        return evaluate.cmd_eval(a, ap)
    if a.command == "export":
        return export.cmd_export(a, ap)
    if a.command == "fit-gp":
        return offline.cmd_fit_gp(a, ap)
    if a.command == "optimise":
        return offline.cmd_optimise(a, ap)
    return run.cmd_run(a, ap)


if __name__ == "__main__":
    sys.exit(main())
