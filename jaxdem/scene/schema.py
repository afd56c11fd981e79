"""Validation helpers shared by the scene readers: allowed keys, numbers, units, DOF values.

Every check raises :class:`~jaxdem.errors.SceneError` naming the table and key.

A dimensional value may be a plain number (in the scene's consistent units) or a
string with a unit, ``"69 GPa"``, ``"10 mm"``, ``"2.5e8 N/m"``, converted to SI; a
unit of the wrong kind (``E = "10 mm"``) or an unknown one is an error that lists the
allowed units (:data:`UNITS`). Mixing SI plain numbers with unit strings is fine;
plain numbers in other units are not converted.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from jaxdem.errors import SceneError


def read_toml(path: str | Path) -> dict:
    """The parsed TOML mapping of a scene file, or a :class:`SceneError` naming the file."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise SceneError(f"cannot read scene {path}: {err}") from None


def check_keys(table, allowed: set, where: str) -> None:
    """``table`` must be a TOML table whose keys all lie in ``allowed``."""
    if not isinstance(table, dict):
        raise SceneError(f"{where} must be a table, got {table!r}")
    unknown = set(table) - allowed
    if unknown:
        raise SceneError(f"unknown key(s) {sorted(unknown)} in {where}; allowed: {sorted(allowed)}")


UNITS = {  # SI factor of every unit a scene may name, by the kind of quantity
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "km": 1e3},
    "force": {"N": 1.0, "kN": 1e3, "MN": 1e6},
    "stress": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "stiffness": {"N/m": 1.0, "kN/m": 1e3, "MN/m": 1e6, "N/mm": 1e3, "kN/mm": 1e6, "MN/mm": 1e9},
    "moment": {"N m": 1.0, "kN m": 1e3, "N mm": 1e-3},
    "density": {"kg/m3": 1.0, "g/cm3": 1e3, "t/m3": 1e3},
    "work": {"J": 1.0, "N m": 1.0, "N mm": 1e-3, "mJ": 1e-3},  # an SPFC bond's fracture energy
    "energy per area": {"J/m2": 1.0, "N/m": 1.0, "kJ/m2": 1e3, "N/mm": 1e3},  # an FHEM interface's
}


def quantity(value, kind: str | None, where: str) -> float:
    """A number, or a ``"value unit"`` string of the ``kind`` of :data:`UNITS`, in SI."""
    if isinstance(value, str) and value != "free":
        text = value.strip()
        head, _, unit = text.partition(" ")
        allowed = UNITS.get(kind, {})
        if not allowed:
            raise SceneError(f"{where} takes a plain number (it has no unit), got {value!r}")
        try:
            magnitude = float(head)
        except ValueError:
            raise SceneError(f"{where} must be a number or 'value unit', got {value!r}") from None
        unit = unit.strip()
        if unit not in allowed:
            raise SceneError(f"{where} needs a {kind} unit ({', '.join(allowed)}), got {unit!r} in {value!r}")
        return magnitude * allowed[unit]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(f"{where} must be a number, got {value!r}")
    return float(value)


def number(table, key, where, default=None, positive=False, non_negative=False, kind: str | None = None) -> float:
    """``table[key]`` (or ``default``) as a float, converted to SI when given with a unit
    of ``kind`` (module docstring); a missing value without default, a non-number, a
    wrong unit or a value of the wrong sign is a :class:`SceneError`."""
    value = table.get(key, default)
    if value is None:
        raise SceneError(f"{where} needs '{key}'")
    value = quantity(value, kind, f"{where}.{key}")
    if positive and not value > 0:
        raise SceneError(f"{where}.{key} must be positive, got {value!r}")
    if non_negative and not value >= 0:
        raise SceneError(f"{where}.{key} must be non-negative, got {value!r}")
    return float(value)


def integer(table, key, where, default=None, minimum=1) -> int:
    """``table[key]`` (or ``default``) as an int of at least ``minimum``."""
    value = table.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise SceneError(f"{where}.{key} must be an integer >= {minimum}, got {value!r}")
    return value


def choice(table, key, where, options, default):
    """``table[key]`` (or ``default``), which must be one of ``options``."""
    value = table.get(key, default)
    if value not in options:
        raise SceneError(f"{where}.{key} must be one of {list(options)}, got {value!r}")
    return value


def flag(table, key, where, default: bool) -> bool:
    """The boolean ``table[key]`` (``default`` when absent); any other type is a
    :class:`~jaxdem.errors.SceneError` that names ``where.key``."""
    value = table.get(key, default)
    if not isinstance(value, bool):
        raise SceneError(f"{where}.{key} must be true or false, got {value!r}")
    return value


def pair(table, key, where, default=(0.0, 0.0)):
    """``table[key]`` as a pair of numbers ``[x, y]``."""
    value = table.get(key, list(default))
    if (not isinstance(value, list) or len(value) != 2
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
        raise SceneError(f"{where}.{key} must be a pair of numbers [x, y], got {value!r}")
    return [float(v) for v in value]


def apply_dofs(spec, names, rows, fixed, prescribed, where) -> None:
    """Set the DOFs named in ``spec`` (``names[k]`` is column ``k``) on ``rows``: a number
    (or a length with its unit, for ``ux`` and ``uy``) prescribes that value, ``"free"``
    frees the DOF; DOFs not named keep their state."""
    for k, name in enumerate(names):
        if name not in spec:
            continue
        value = spec[name]
        if value == "free":
            fixed[rows, k] = False
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            raise SceneError(f"{where}.{name} must be a number or \"free\", got {value!r}")
        fixed[rows, k] = True
        prescribed[rows, k] = quantity(value, "length" if name in ("ux", "uy") else None, f"{where}.{name}")
