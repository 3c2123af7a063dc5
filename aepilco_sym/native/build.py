"""The one place that runs the C compiler: shared libraries from C sources, cached on disk.

Every .so the package builds (the GP-moments block, a generated objective, an exported
policy) goes through ``compile_shared``: each .c file is compiled with its own flags plus
-fPIC, then linked with ``-shared ... -lm`` (plus -pthread for threaded ones).
Linking without -ffast-math matters: gcc would add crtfastmath.o, whose constructor turns on
flush-to-zero for the whole process. The result is moved into place with os.replace, so
concurrent processes never load a partial file. ``cached_library`` keys a library by a hash
of its sources, flags, link flags, compiler and CPU.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..util.cpu import cpu_fields

#: Bumped whenever the way a library is built changes, so cached .so files are rebuilt.
BUILD_RECIPE = "4: each .c with its flags and -fPIC, link -shared [link flags] -lm"


@dataclass(frozen=True)
class CSource:
    """One file of a library: ``flags`` compile a .c file; None marks a header."""

    name: str
    text: str
    flags: tuple[str, ...] | None = None


def package_source(name: str) -> str:
    """Text of a C file shipped with the package (aepilco_sym/native/c/NAME)."""
    return (resources.files(__package__) / "c" / name).read_text()


def compiler() -> str | None:
    """The C compiler to use ($CC, else cc/gcc/clang on PATH), or None."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return cand
    return None


def require_compiler() -> str:
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler found (set CC, or use the 'graph' backend)")
    return cc


def cache_dir() -> Path:
    """Where compiled libraries live: $AEPILCO_CACHE or ~/.cache/aepilco_sym, /kernels."""
    root = os.environ.get("AEPILCO_CACHE") or Path.home() / ".cache" / "aepilco_sym"
    path = Path(root) / "kernels"
    path.mkdir(parents=True, exist_ok=True)
    return path


def cpu_tag() -> str:
    """CPU identity for the cache key: -march=native code must not move to another CPU."""
    fields = cpu_fields()
    if not fields:
        return platform.machine() + platform.processor()
    return platform.machine() + "|".join(f"{k}: {fields.get(k)}" for k in ("model name", "flags"))


def compile_shared(sources: Sequence[CSource], so_path: Path,
                   link: Sequence[str] = ()) -> Path:
    """Compile ``sources`` (headers beside them) and link the shared library ``so_path``
    (``link``: extra linker flags, e.g. -pthread).

    Raises RuntimeError with the compiler's message if a step fails.
    """
    cc = require_compiler()
    so_path = Path(so_path)
    with tempfile.TemporaryDirectory() as tmp:
        for src in sources:
            (Path(tmp) / src.name).write_text(src.text)
        objs = []
        for src in sources:
            if src.flags is None:
                continue
            obj = Path(tmp) / (Path(src.name).stem + ".o")
            _run([cc, *src.flags, "-fPIC", "-c", str(Path(tmp) / src.name), "-o", str(obj)],
                 f"compiling {src.name}")
            objs.append(str(obj))
        out = Path(tmp) / so_path.name
        _run([cc, "-shared", *objs, "-o", str(out), *link, "-lm"], f"linking {so_path.name}")
        so_path.parent.mkdir(parents=True, exist_ok=True)
        os.replace(out, so_path)
    return so_path


def _run(cmd: list[str], what: str) -> None:
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{what} failed:\n{proc.stderr}")


def cached_library(base: str, sources: Sequence[CSource], link: Sequence[str] = ()) -> Path:
    """``cache_dir()/BASE_HASH.so`` for these sources, compiled on first use."""
    h = hashlib.sha1(f"{BUILD_RECIPE}|{require_compiler()}|{cpu_tag()}|{list(link)}".encode())
    for src in sources:
        h.update(f"|{src.name}|{src.flags!r}|".encode() + src.text.encode())
    so = cache_dir() / f"{base}_{h.hexdigest()[:12]}.so"
    if not so.exists():
        compile_shared(sources, so, link)
    return so
