import os
import sys
from pathlib import Path

# The command lines the tests call (the main job, scenes) turn JAX's persistent compilation
# cache on (jaxdem.compile_cache), by default in ~/.cache/jaxdem/xla, shared by the two xdist
# workers and other runs on the machine: twice this session a worker died with SIGABRT inside
# the cache (jax compilation_cache put_executable_and_time, then get_executable_and_time).
# The tests run without it; tests/test_compile_cache.py names its own folder.
os.environ.setdefault("JAXDEM_COMPILE_CACHE", "off")

sys.path.insert(0, str(Path(__file__).parent))
