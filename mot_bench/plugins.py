"""Plug-in registries: trackers, detectors and OOD scorers, found the same way for bundled and users' code.

Three ways in, as in pluggy-style projects:
- an entry point in the group ``mot_bench.<kind>`` of an installed package (``mot-bench list`` shows it);
- the :func:`register_tracker` / :func:`register_detector` / :func:`register_ood_scorer` decorators for
  in-process registration;
- a ``some.module:ClassName`` reference, imported on demand without registration; a module that is not
  importable otherwise is looked up in the current folder too, as ``python -m`` would (no ``PYTHONPATH=.``).

:func:`resolve_plugin` resolves a plug-in once (name, class, typed parameters, defaults, whether it takes a
``fold``); :func:`build` makes an instance and refuses, in one line, a tracker without ``reset``/``update``
(:data:`REQUIRED`), so a broken plug-in is reported before any frame is played.

The core never imports a tracker by name: bundled baselines come in through entry points like any user's.
"""
from __future__ import annotations

import importlib
import inspect
import os
import sys
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Callable, Mapping, TypeVar

from mot_bench.errors import ConfigError, MotBenchError, PluginError
from mot_bench.tracker import REQUIRED_METHODS as TRACKER_METHODS
from mot_bench.tracker import REQUIRED_SIGNATURE as TRACKER_SIGNATURE
from mot_bench.tracker import missing_methods as missing_tracker_methods
from mot_bench.tracker import signature_problems as tracker_signature_problems

KINDS = ("trackers", "detectors", "ood_scorers")
T = TypeVar("T")


@dataclass
class PluginSpec:
    """A registered plug-in: its name, where it came from, and (once loaded) its class."""

    kind: str
    name: str
    target: str  # "module:attr"
    origin: str  # "entry point <dist>" | "decorator" | "reference"
    obj: Any = None

    def load(self) -> Any:
        if self.obj is None:
            obj = import_reference(self.target, what=f"{self.kind[:-1]} {self.name!r}")
            if not callable(obj):  # e.g. module:CONSTANT; inspecting its signature would raise TypeError
                raise PluginError(f"{self.kind[:-1]} {self.name!r}: {self.target} is not a class")
            self.obj = obj
        return self.obj

    def summary(self) -> str:
        """First line of the plug-in's docstring, for ``mot-bench list``."""
        try:
            doc = inspect.getdoc(self.load()) or ""
        except PluginError as exc:
            return f"(cannot load: {exc})"
        return doc.strip().splitlines()[0] if doc.strip() else ""


_registry: dict[str, dict[str, PluginSpec]] = {kind: {} for kind in KINDS}
_entry_points_loaded: set[str] = set()


def import_reference(target: str, what: str = "plug-in") -> Any:
    """Import ``module:attr`` (or ``module.attr``) with a one-line error on failure."""
    if ":" in target:
        module_name, _, attr = target.partition(":")
    else:
        module_name, _, attr = target.rpartition(".")
    if not module_name or not attr:
        raise PluginError(f"{what}: {target!r} is not a 'module:ClassName' reference")
    try:
        module = _import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure of user code is reported the same way
        raise PluginError(f"{what}: cannot import module {module_name!r}: {type(exc).__name__}: {exc}") from exc
    obj: Any = module
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise PluginError(f"{what}: module {module_name!r} has no attribute {attr!r}") from None
    return obj


def _import_module(name: str) -> Any:
    """Import ``name``; a top-level module missing from sys.path is looked up in the current folder, as ``python -m``
    puts it first on sys.path (the folder stays on sys.path, so worker processes forked later find it too)."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        cwd = os.getcwd()
        top = name.partition(".")[0]
        if exc.name != top or cwd in sys.path or "" in sys.path:
            raise
        if not (os.path.isfile(os.path.join(cwd, f"{top}.py")) or os.path.isdir(os.path.join(cwd, top))):
            raise
        sys.path.insert(0, cwd)
        importlib.invalidate_caches()
        return importlib.import_module(name)


def _load_entry_points(kind: str) -> None:
    """Every kind's entry points, from one scan of the installed distributions (each scan reads all of their
    metadata, ~40 ms with a few hundred installed; a run needs trackers and detectors)."""
    if kind in _entry_points_loaded:
        return
    found = metadata.entry_points()
    for each in _registry:
        if each in _entry_points_loaded:
            continue
        _entry_points_loaded.add(each)
        for ep in found.select(group=f"mot_bench.{each}"):
            if ep.name in _registry[each]:
                continue
            dist = getattr(ep, "dist", None)
            origin = f"entry point ({dist.name})" if dist is not None else "entry point"
            _registry[each][ep.name] = PluginSpec(each, ep.name, ep.value, origin)


def _register(kind: str, name: str | None) -> Callable[[T], T]:
    def decorator(obj: T) -> T:
        key = name or getattr(obj, "name", None) or obj.__name__.lower()  # type: ignore[attr-defined]
        target = f"{obj.__module__}:{obj.__qualname__}"  # type: ignore[attr-defined]
        _registry[kind][key] = PluginSpec(kind, key, target, "decorator", obj)
        return obj

    return decorator


def register_tracker(name: str | None = None) -> Callable[[T], T]:
    """Class decorator: make a tracker available as ``--tracker NAME`` in this process."""
    return _register("trackers", name)


def register_detector(name: str | None = None) -> Callable[[T], T]:
    """Class decorator: make a detection source available as ``--detector NAME`` in this process."""
    return _register("detectors", name)


def register_ood_scorer(name: str | None = None) -> Callable[[T], T]:
    """Class decorator: make an OOD scorer available as ``--scorer NAME`` in this process."""
    return _register("ood_scorers", name)


def available(kind: str) -> dict[str, PluginSpec]:
    """All plug-ins of ``kind`` by name (entry points and decorated classes), sorted."""
    if kind not in _registry:
        raise ValueError(f"unknown plug-in kind {kind!r}")
    _load_entry_points(kind)
    return dict(sorted(_registry[kind].items()))


def resolve(kind: str, name: str) -> PluginSpec:
    """Find a plug-in by registered name or ``module:ClassName`` reference."""
    plugins = available(kind)
    if name in plugins:
        return plugins[name]
    if ":" in name:
        return PluginSpec(kind, name, name, "reference")
    known = ", ".join(plugins) or "none"
    raise PluginError(f"unknown {kind[:-1].replace('_', ' ')} {name!r} (available: {known}; or give module:ClassName)")


# --- hyper-parameters -------------------------------------------------------------------------------

def parameters_of(cls: Any) -> dict[str, inspect.Parameter]:
    """Keyword hyper-parameters accepted by a plug-in class's constructor."""
    sig = inspect.signature(cls)
    return {
        n: p
        for n, p in sig.parameters.items()
        if p.kind in (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    }


def defaults_of(cls: Any) -> dict[str, Any]:
    return {n: p.default for n, p in parameters_of(cls).items() if p.default is not inspect.Parameter.empty}


def _convert(raw: str, default: Any, annotation: Any, name: str, valid: str, option: str = "--param") -> Any:
    kind = type(default) if default is not inspect.Parameter.empty and default is not None else None
    if kind is None and isinstance(annotation, type):
        kind = annotation
    if kind is None and isinstance(annotation, str):
        kind = {"int": int, "float": float, "bool": bool, "str": str}.get(annotation.split("|")[0].strip())
    try:
        if kind is bool:
            low = raw.strip().lower()
            if low in ("1", "true", "yes", "on"):
                return True
            if low in ("0", "false", "no", "off"):
                return False
            raise ValueError(raw)
        if kind is int:
            return int(raw)
        if kind is float:
            return float(raw)
    except ValueError:
        expected = kind.__name__ if kind is not None else "a value"
        raise ConfigError(f"{option} {name}={raw}: expected {expected} (valid parameters: {valid})") from None
    return raw


def option_of(kind: str) -> str:
    """The command-line option that carries a plug-in kind's parameters (named in error messages)."""
    return "--detector-param" if kind == "detectors" else "--param"


def parse_params(cls: Any, pairs: list[str] | None, plugin_name: str = "", option: str = "--param") -> dict[str, Any]:
    """Turn ``NAME=VALUE`` strings into typed constructor keywords, validated against ``cls``'s signature.

    ``option`` is the command-line option the pairs came from, so a message names the one the user typed.
    """
    params = parameters_of(cls)
    valid = ", ".join(f"{n}={p.default!r}" if p.default is not inspect.Parameter.empty else n for n, p in params.items())
    valid = valid or "none"
    out: dict[str, Any] = {}
    for pair in pairs or []:
        name, sep, raw = pair.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ConfigError(f"{option} {pair!r}: expected NAME=VALUE")
        if name not in params:
            who = f" for {plugin_name}" if plugin_name else ""
            raise ConfigError(f"{option} {name}: unknown parameter{who} (valid parameters: {valid})")
        p = params[name]
        out[name] = _convert(raw, p.default, p.annotation, name, valid, option)
    return out


# Methods a plug-in of each kind must have, checked by build() before the run plays anything (the tracker's
# are those of mot_bench.tracker.TrackerProtocol).
REQUIRED: dict[str, tuple[str, ...]] = {"trackers": TRACKER_METHODS, "detectors": ("reset", "detect")}
_SIGNATURES = {"trackers": TRACKER_SIGNATURE + " (and attach_detector(detector) when it sets needs_detector)",
               "detectors": "reset(sequence, seed) and detect(frame_number, frame)"}


def check_interface(kind: str, name: str, obj: Any) -> None:
    """Refuse, in one line, a plug-in (class or instance) without the methods its kind requires."""
    if kind == "trackers":  # the tracker's own rule (attach_detector is required with needs_detector)
        missing = missing_tracker_methods(obj)
        if not missing:
            problems = tracker_signature_problems(obj)
            if problems:
                raise PluginError(f"tracker {name!r}: {problems[0]}; a tracker needs {_SIGNATURES['trackers']}")
    else:
        missing = [m for m in REQUIRED.get(kind, ()) if not callable(getattr(obj, m, None))]
    if missing:
        label = obj.__name__ if isinstance(obj, type) else type(obj).__name__
        raise PluginError(f"{kind[:-1]} {name!r}: {label} has no {' or '.join(m + '()' for m in missing)} "
                          f"method; a {kind[:-1]} needs {_SIGNATURES[kind]}")


@dataclass
class ResolvedPlugin:
    """A plug-in resolved once: its name, class, the typed parameters given and the constructor's defaults.

    ``fold_aware``: the constructor takes ``fold`` (e.g. one trained model per fold), so a run gives it the cell's
    fold unless the user set ``fold`` (``fold_given``).
    """

    kind: str
    name: str
    cls: Any
    params: dict[str, Any] = field(default_factory=dict)
    defaults: dict[str, Any] = field(default_factory=dict)
    fold_aware: bool = False
    fold_given: bool = False

    @property
    def effective(self) -> dict[str, Any]:
        """Every constructor parameter with its value in this run (defaults, then what was given)."""
        return {**self.defaults, **self.params}

    def build(self, **overrides: Any) -> Any:
        """A fresh instance (``overrides`` win over the given parameters)."""
        params = {**self.params, **overrides}
        try:
            instance = self.cls(**params)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{self.kind[:-1]} {self.name!r}: bad parameters: {exc}") from exc
        except MotBenchError:
            raise  # already one line naming what is wrong (e.g. a CheckpointError)
        except Exception as exc:  # noqa: BLE001 - whatever a plug-in's constructor raises is reported in one line
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            raise PluginError(f"{self.kind[:-1]} {self.name!r}: constructor raised {type(exc).__name__}: "
                              f"{first}") from exc
        check_interface(self.kind, self.name, instance)
        return instance


def check_values(cls: Any, values: Mapping[str, Any], plugin_name: str = "", option: str = "--param") -> dict[str, Any]:
    """Typed constructor keywords (a script's or a declaration's), checked against ``cls``'s signature as
    :func:`parse_params` checks strings: unknown names refused, a value of the default's type (an int where a float
    is expected is taken as that float; a bool is never a number)."""
    params = parameters_of(cls)
    valid = ", ".join(f"{n}={p.default!r}" if p.default is not inspect.Parameter.empty else n for n, p in params.items())
    out: dict[str, Any] = {}
    for name, value in values.items():
        if name not in params:
            who = f" for {plugin_name}" if plugin_name else ""
            raise ConfigError(f"{option} {name}: unknown parameter{who} (valid parameters: {valid or 'none'})")
        default = params[name].default
        kind = type(default) if default is not inspect.Parameter.empty and default is not None else None
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        elif kind in (bool, int, float, str) and value is not None and (
                not isinstance(value, kind) or (kind is not bool and isinstance(value, bool))):
            raise ConfigError(f"{option} {name}={value!r}: expected {kind.__name__} (valid parameters: {valid})")
        out[name] = value
    return out


def resolve_plugin(kind: str, name: str, pairs: list[str] | Mapping[str, Any] | None = None) -> ResolvedPlugin:
    """Find, load and check a plug-in and its parameters, once for a whole run: ``NAME=VALUE`` strings (the command
    line's) parsed by the constructor's signature, or typed values (a script's) checked against it."""
    spec = resolve(kind, name)
    cls = spec.load()
    if not callable(cls):
        raise PluginError(f"{kind[:-1]} {name!r}: {spec.target} is not a class")
    if isinstance(cls, type):
        check_interface(kind, name, cls)
    if isinstance(pairs, Mapping):
        params = check_values(cls, pairs, name, option_of(kind))
    else:
        params = parse_params(cls, pairs, name, option_of(kind))
    accepted = parameters_of(cls)
    return ResolvedPlugin(kind, name, cls, params, defaults_of(cls), "fold" in accepted, "fold" in params)


def build(kind: str, name: str, pairs: list[str] | Mapping[str, Any] | None = None,
          **overrides: Any) -> tuple[Any, dict[str, Any]]:
    """Resolve, validate parameters and instantiate a plug-in; returns (instance, effective params)."""
    plugin = resolve_plugin(kind, name, pairs)
    instance = plugin.build(**overrides)
    return instance, {**plugin.effective, **overrides}
