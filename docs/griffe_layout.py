"""Griffe extension: the package as Python sees it at run time, for the API reference.

- ``aepilco_sym.problems`` has its source in the top-level problems/ folder (pyproject.toml's
  package-dir), where griffe's static search does not look: visit it there.
- A package that imports a function of the same name as the submodule defining it
  (``from .predict import predict`` in gp/) exposes the function, not the submodule: make the
  name point to the function, as ``aepilco_sym.gp.predict`` does at run time.
- Docstrings are plain text with ASCII equations (``D0*H``, ``<math.h>``), which Markdown would
  read as emphasis and HTML: outside code spans and indented blocks, ``*`` (but a list
  bullet) and ``<`` are escaped, so the reference shows what the source says.
"""

from __future__ import annotations

import re
from pathlib import Path

import griffe

_CODE = re.compile(r"(`+)[\s\S]+?\1")
_BULLET = re.compile(r"\s*\* ")


def plain_text(doc: str) -> str:
    """doc with Markdown's emphasis stars and tag openings escaped, code spans untouched."""
    spans = []

    def keep(match):
        spans.append(match.group())
        return f"\0{len(spans) - 1}\0"

    lines = _CODE.sub(keep, doc).split("\n")
    for i, line in enumerate(lines):
        if line.startswith("    "):
            continue
        bullet = _BULLET.match(line)
        head = bullet.group() if bullet else ""
        lines[i] = head + re.sub(r"<(?=[A-Za-z/])", "&lt;", line[len(head):].replace("*", r"\*"))
    return re.sub("\0(\\d+)\0", lambda m: spans[int(m.group(1))], "\n".join(lines))


def _visit_problems(pkg: griffe.Module, loader: griffe.GriffeLoader) -> None:
    folder = Path(pkg.filepath).parent.parent / "problems"
    init = folder / "__init__.py"
    parent = pkg
    for path in [init, *sorted(set(folder.glob("*.py")) - {init})]:
        code = path.read_text(encoding="utf-8")
        loader.lines_collection[path] = code.splitlines()
        name = "problems" if path == init else path.stem
        module = griffe.visit(name, path, code, parent=parent, extensions=loader.extensions,
                              docstring_parser=loader.docstring_parser,
                              docstring_options=loader.docstring_options,
                              lines_collection=loader.lines_collection,
                              modules_collection=loader.modules_collection)
        parent.set_member(name, module)
        parent = pkg.members["problems"]


def _unshadow(module: griffe.Module) -> None:
    for name, member in list(module.members.items()):
        if member.is_alias or not member.is_module:
            continue
        if module.imports.get(name) == f"{member.path}.{name}" and name in member.members:
            module.set_member(name, griffe.Alias(name, member.members[name], parent=module))
        else:
            _unshadow(member)


class RuntimeLayout(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = plain_text(obj.docstring.value)

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs) -> None:
        if pkg.name != "aepilco_sym":
            return
        if "problems" not in pkg.members:
            _visit_problems(pkg, loader)
        _unshadow(pkg)
