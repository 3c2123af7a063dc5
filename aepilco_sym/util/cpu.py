"""The processor's fields as Linux reports them (/proc/cpuinfo), read in one place: the
compiled blocks' cache key (native/build.py) and a run folder's machine record (runs/folder.py).
"""

from __future__ import annotations

from pathlib import Path


def cpu_fields(path: Path = Path("/proc/cpuinfo")) -> dict[str, str]:
    """The first processor's fields ('model name', 'cpu family', 'model', 'flags', ...);
    empty where ``path`` cannot be read (not Linux)."""
    try:
        text = Path(path).read_text()
    except OSError:
        return {}
    pairs = (line.split(":", 1) for line in text.split("\n\n")[0].splitlines() if ":" in line)
    return {k.strip(): v.strip() for k, v in pairs}
