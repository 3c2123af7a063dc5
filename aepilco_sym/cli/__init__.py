"""The command line (``aepilco``): the only layer that looks systems up by name and prints."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
