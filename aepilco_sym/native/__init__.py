"""Native code: the C sources shipped with the package (c/*.c) and the one routine that
compiles them (build.py). Depends on nothing else in the package."""

from .build import CSource, cache_dir, cached_library, compile_shared, compiler
from .gp_block import block_threads, gp_block_compiled, set_block_threads

__all__ = ["CSource", "block_threads", "cache_dir", "cached_library", "compile_shared",
           "compiler", "gp_block_compiled", "set_block_threads"]
