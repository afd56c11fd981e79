"""Scene files: one TOML schema for both models (``model = "spfc"``, the default, or
``"fhem"``), read by :func:`load_scene`.

- :class:`~jaxdem.scene.spfc.SPFCScene`: packing, springs, walls, disks
  (:mod:`jaxdem.scene.spfc`);
- :class:`~jaxdem.scene.fhem.FHEMScene`: honeycomb mesh, material, faces
  (:mod:`jaxdem.scene.fhem`);
- both: optional ``[gravity]``, eigenforces / eigenstrain, ``[solver]``, and the
  ``[law]`` / ``[increments]`` of an incremental run (:mod:`jaxdem.scene.law`).

What a scene does not contain is not computed; ``tests/test_scene_pruning.py``
inspects the compiled programs for it.
"""

from pathlib import Path

from jaxdem.errors import SceneError
from jaxdem.scene.fhem import FHEMScene
from jaxdem.scene.law import Increments
from jaxdem.scene.schema import read_toml
from jaxdem.scene.spfc import SPFCScene

MODELS = {"spfc": SPFCScene, "fhem": FHEMScene}


def load_scene(path: str | Path) -> SPFCScene | FHEMScene:
    """Read and validate a scene file; relative data paths are taken from its folder."""
    data = read_toml(path)
    model = data.get("model", "spfc")
    if model not in MODELS:
        raise SceneError(f"model must be one of {sorted(MODELS)}, got {model!r}")
    if model == "fhem":
        return FHEMScene.from_dict(data)
    return SPFCScene.from_dict(data, base=Path(path).parent)


__all__ = ["FHEMScene", "Increments", "MODELS", "SPFCScene", "load_scene"]
