"""``python -m paper_repro.report [...]``: the arguments are cli.main's."""

from .cli import main

if __name__ == "__main__":
    raise SystemExit(main())
