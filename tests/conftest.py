import os
import sys
from pathlib import Path

# The command lines the tests call (the main job, scenes) turn JAX's persistent compilation
# cache on (jaxdem.io.compile_cache), by default in ~/.cache/jaxdem/xla, shared by the two xdist
# workers and other runs on the machine; the tests run without it (tests/test_compile_cache.py
# names its own folder). Not the cause of the native worker crashes: those died inside XLA's
# compilation, with the cache (a write, a read) and without it (a compile), and are rerun.
os.environ.setdefault("JAXDEM_COMPILE_CACHE", "off")

sys.path.insert(0, str(Path(__file__).parent))
