"""JAX's persistent compilation cache for the command lines.

``jaxdem`` and ``python -m calibration`` compile the same programs on every run (the
same scenes, specimens and studies); with the cache on, XLA's executables are kept on
disk and a later run of the same program loads instead of compiling. On by default for
the command lines, in ``~/.cache/jaxdem/xla`` (or ``$JAXDEM_COMPILE_CACHE``); opt out
with ``--no-compile-cache`` or ``JAXDEM_COMPILE_CACHE=off``. Programs with host
callbacks (the CHOLMOD and AMG solves) are not cacheable by JAX and are compiled as
before; docs/guide/montecarlo.md gives what the cache saves on the main job and the study commands.
The library itself never turns it on: that stays the caller's choice.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax

ENV = "JAXDEM_COMPILE_CACHE"
OFF = ("0", "off", "no", "false")
MIN_COMPILE_SECONDS = 0.2  # cache programs that took at least this long to compile


def enable(opt_out: bool = False) -> Path | None:
    """Turn the persistent cache on (module docstring); returns its folder, or ``None``
    when opted out."""
    setting = os.environ.get(ENV, "")
    if opt_out or setting.lower() in OFF:
        return None
    folder = Path(setting).expanduser() if setting else Path.home() / ".cache" / "jaxdem" / "xla"
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    return folder
