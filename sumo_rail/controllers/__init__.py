"""Controller registry: built-ins by name, plug-ins by ``path/file.py:Class`` or ``module:Class``."""

from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path

from sumo_rail.controllers.base import Controller, ControlContext, Observation, Params
from sumo_rail.errors import ScenarioError

# Built-ins are imported lazily: the name is known before the module is loaded.
_BUILTIN = {
    "pid": "sumo_rail.controllers.pid:PID",
    "smc": "sumo_rail.controllers.smc:SMC",
    "fo-asmc": "sumo_rail.controllers.fo_asmc:FOASMC",
}
_REGISTERED: dict[str, type[Controller]] = {}


def register(cls: type[Controller]) -> type[Controller]:
    """Class decorator adding a controller under ``cls.name`` (duplicates refused)."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if cls.name in _REGISTERED and _REGISTERED[cls.name] is not cls:
        raise ValueError(f"a controller named {cls.name!r} is already registered")
    _REGISTERED[cls.name] = cls
    return cls


def available() -> list[str]:
    """Names of the built-in and registered controllers."""
    return sorted(set(_BUILTIN) | set(_REGISTERED))


def _load_entry(spec: str, base_dir: Path | None) -> type[Controller]:
    target, _, attr = spec.rpartition(":")
    if not target or not attr:
        raise ScenarioError(f"controller {spec!r}: expected 'module:Class' or 'path/file.py:Class'")
    if target.endswith(".py"):
        path = Path(target)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        if not path.is_file():
            raise ScenarioError(f"controller file not found: {path}")
        mod_name = f"sumo_rail_plugin_{path.stem}_{abs(hash(str(path.resolve())))}"
        module_spec = importlib.util.spec_from_file_location(mod_name, path)
        module = importlib.util.module_from_spec(module_spec)
        try:
            module_spec.loader.exec_module(module)
        except Exception as exc:
            raise ScenarioError(f"cannot load controller file {path}: {type(exc).__name__}: {exc}") from None
    else:
        try:
            module = importlib.import_module(target)
        except Exception as exc:  # ImportError, or whatever the module raises at import
            raise ScenarioError(f"cannot import controller module {target!r}: {type(exc).__name__}: {exc}") from None
    cls = getattr(module, attr, None)
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ScenarioError(f"{spec!r} does not name a sumo_rail Controller subclass")
    return cls


def get_controller(spec: str, base_dir: Path | None = None) -> type[Controller]:
    """Resolve a controller class from a name, ``module:Class`` or ``file.py:Class``."""
    if spec in _REGISTERED:
        return _REGISTERED[spec]
    if spec in _BUILTIN:
        return register(_load_entry(_BUILTIN[spec], None))
    if ":" in spec:
        return _load_entry(spec, base_dir)
    raise ScenarioError(f"unknown controller {spec!r}; built-in: {', '.join(sorted(_BUILTIN))} "
                        "(or give 'path/to/file.py:Class' / 'module:Class')")


__all__ = ["Controller", "ControlContext", "Observation", "Params", "register", "get_controller", "available"]
