"""What made a number: digests of the code, models and input files behind a result, so a result is reused only
when all of them are unchanged.

A researcher's loop is "edit my tracker (or my data), re-run into the same folder": a finished cell must then be
played again, never shown stale. The pieces of a cell's key (:func:`compare` names the one that moved):

- **code**: a plug-in's source files (:func:`code_digest`): the ``.py`` files of the top-level package its class
  comes from (every file of a package, since a tracker module imports its siblings), or its one module file;
  an entry point from an installed distribution adds that distribution's name and version. mot-bench's own code
  is one digest over ``mot_bench/**/*.py`` (:func:`mot_bench_digest`).
- **model files**: the weights a plug-in instance loaded (its ``model_files``, see :func:`instance_files`).
- **inputs**: every file a dataset loader read for a sequence (``Sequence.sources``: ground truth, detections,
  ``seqinfo.ini``, the video or image folder) and, for generated data, the generator's settings.

What is hashed, and why (:func:`path_digest`): a file of at most :data:`FULL_HASH_LIMIT` bytes (annotations,
detection files, checkpoints) by its whole content, SHA-256, so any edit counts, even one that keeps the size
and the time stamp; a larger file (a video) by its size, modification time and :data:`SAMPLES` blocks of
:data:`SAMPLE_BYTES` spread over it, as reading gigabytes of 4K video for every run would cost more than the
run; a folder (of images) by the names, sizes and modification times of its files, since an image edited in
place gets a new time stamp. Digests are cached per process by (path, size, modification time).
"""
from __future__ import annotations

import hashlib
import inspect
import json
import os
import sys
from functools import lru_cache
from pathlib import Path
from typing import Any, Iterable, Mapping

FULL_HASH_LIMIT = 64 * 1024 * 1024
SAMPLES = 16
SAMPLE_BYTES = 64 * 1024
DIGEST_CHARS = 16  # a digest as stored: 64 bits of SHA-256, far beyond any chance collision between two edits


def _short(h: Any) -> str:
    return h.hexdigest()[:DIGEST_CHARS]


def text_digest(obj: Any) -> str:
    """Digest of a JSON-serialisable object (sorted keys: equal objects, equal digests)."""
    return _short(hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()))


_file_cache: dict[tuple[str, int, int], str] = {}


def _file_digest(path: Path, stat: os.stat_result) -> str:
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    cached = _file_cache.get(key)
    if cached is not None:
        return cached
    h = hashlib.sha256()
    with open(path, "rb") as handle:
        if stat.st_size <= FULL_HASH_LIMIT:
            for block in iter(lambda: handle.read(1 << 20), b""):
                h.update(block)
        else:  # a large video: size, time stamp and blocks spread over it (module docstring)
            h.update(f"sampled {stat.st_size} {stat.st_mtime_ns}".encode())
            for k in range(SAMPLES):
                handle.seek((stat.st_size - SAMPLE_BYTES) * k // (SAMPLES - 1))
                h.update(handle.read(SAMPLE_BYTES))
    _file_cache[key] = digest = _short(h)
    return digest


def path_digest(path: str | Path) -> str:
    """Digest of a file or folder as the module docstring says; ``"missing"`` for a path that does not exist."""
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        return "missing"
    if path.is_dir():
        listing = []
        for sub in sorted(path.rglob("*")):
            if sub.is_file():
                s = sub.stat()
                listing.append([sub.relative_to(path).as_posix(), s.st_size, s.st_mtime_ns])
        return text_digest(listing)
    return _file_digest(path, stat)


def files_digest(files: Mapping[str, str | Path]) -> dict[str, str]:
    """``{label: path_digest(path)}`` for each labelled path."""
    return {label: path_digest(path) for label, path in sorted(files.items())}


# --- versions ------------------------------------------------------------------------------------------

#: the distributions whose versions every output records (a run's config.json, a checkpoint's config.json, a row)
RECORDED_DISTRIBUTIONS = ("numpy", "scipy", "gymnasium", "opencv-contrib-python-headless", "torch")


def library_versions() -> dict[str, str]:
    """mot-bench's, Python's and :data:`RECORDED_DISTRIBUTIONS`' versions (those installed): the one record of
    what a run, a checkpoint and a leaderboard row were made with."""
    import platform
    from importlib import metadata

    from mot_bench import __version__

    out = {"mot_bench": __version__, "python": platform.python_version()}
    for dist in RECORDED_DISTRIBUTIONS:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    return out


def code_version() -> str:
    """Package version plus the git commit when run from a checkout (``0.1.0+g1234abc``)."""
    import subprocess

    from mot_bench import __version__

    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True,
            text=True, timeout=5, check=False,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        commit = ""
    return f"{__version__}+g{commit}" if commit else __version__


# --- code ----------------------------------------------------------------------------------------------

def _source_files(module_name: str) -> tuple[Path | None, list[Path]]:
    """(root the names are relative to, the ``.py`` files) of the top-level package of ``module_name``."""
    top = sys.modules.get(module_name.partition(".")[0])
    module = sys.modules.get(module_name)
    if top is not None and getattr(top, "__path__", None):  # a package: all of its modules
        roots = [Path(p) for p in top.__path__]
        files = sorted({f for root in roots for f in root.rglob("*.py") if "__pycache__" not in f.parts})
        return roots[0].parent, files
    source = getattr(module, "__file__", None)
    if not source or not source.endswith(".py"):
        return None, []
    path = Path(source)
    return path.parent, [path]


def _distribution_of(module_name: str) -> str | None:
    """``name==version`` of the installed distribution that provides ``module_name``'s top-level package."""
    from importlib import metadata

    top = module_name.partition(".")[0]
    names = metadata.packages_distributions().get(top) or []
    for name in names:
        try:
            return f"{name}=={metadata.version(name)}"
        except metadata.PackageNotFoundError:
            continue
    return None


@lru_cache(maxsize=None)
def _module_code(module_name: str) -> tuple[tuple[tuple[str, str], ...], str | None]:
    root, files = _source_files(module_name)
    digests = tuple((f.relative_to(root).as_posix() if root else f.name, path_digest(f)) for f in files)
    return digests, _distribution_of(module_name)


def code_digest(obj: Any) -> dict[str, Any]:
    """The code of a plug-in class (or any object with a ``__module__``): ``{"files": {name: digest},
    "distribution": "name==version" | None}``; ``{"files": None}`` when its source cannot be found (a class
    defined in ``__main__`` or a notebook): such code is never taken as unchanged (:func:`compare`)."""
    module_name = getattr(obj, "__module__", None) or ""
    if module_name in ("", "__main__", "builtins"):
        source = None
        try:
            source = inspect.getsourcefile(obj)
        except TypeError:
            pass
        if not source:
            return {"files": None, "distribution": None}
        return {"files": {Path(source).name: path_digest(source)}, "distribution": None}
    if module_name.partition(".")[0] == "mot_bench":  # a bundled plug-in: mot-bench's one digest says it all
        return {"files": {"mot_bench/**.py": mot_bench_digest()}, "distribution": _module_code("mot_bench")[1]}
    digests, dist = _module_code(module_name)
    if not digests:
        return {"files": None, "distribution": dist}
    return {"files": dict(digests), "distribution": dist}


@lru_cache(maxsize=1)
def mot_bench_digest() -> str:
    """One digest over mot-bench's own sources (``mot_bench/**/*.py``)."""
    digests, _ = _module_code("mot_bench")
    return text_digest(digests)


def clear_caches() -> None:
    """Forget the cached digests (a process that edits files and digests them again, e.g. a test)."""
    _file_cache.clear()
    _module_code.cache_clear()
    mot_bench_digest.cache_clear()


# --- plug-in instances -----------------------------------------------------------------------------------

def instance_files(instance: Any, params: Mapping[str, Any]) -> dict[str, str]:
    """The files a plug-in instance read besides its code: its ``model_files`` (a mapping label -> path, or a
    list of paths; the bundled learned trackers and detectors set it), plus every parameter whose value names an
    existing file or folder (a user's ``--param model=weights.pt``), as ``{label: digest}``."""
    files: dict[str, str | Path] = {}
    declared = getattr(instance, "model_files", None)
    if isinstance(declared, Mapping):
        files.update({str(k): v for k, v in declared.items()})
    elif isinstance(declared, Iterable) and not isinstance(declared, (str, bytes)):
        files.update({str(p): p for p in declared})
    for name, value in params.items():
        if isinstance(value, (str, Path)) and str(value) and len(str(value)) < 4096:
            try:
                exists = Path(value).exists()
            except OSError:
                exists = False
            if exists:
                files.setdefault(f"parameter {name}", value)
    return files_digest(files)


# --- comparing -------------------------------------------------------------------------------------------

#: how each part of a key is named when it moved (the order in which they are reported)
PARTS = {
    "mot_bench": "mot-bench code",  # first: a bundled plug-in's code digest is mot-bench's, so this says it
    "tracker_code": "tracker code",
    "tracker_files": "tracker's files",
    "detector_code": "detector code",
    "detector_files": "detector's files",
    "inputs": "input data",
    "metrics_version": "metrics version",
}


def _changed_names(old: Any, new: Any) -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        if set(old) == {"files", "distribution"} or set(new) == {"files", "distribution"}:
            names = _changed_names(old.get("files"), new.get("files"))
            if old.get("distribution") != new.get("distribution"):
                names.append(str(new.get("distribution")))
            return names
        return [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
    return []


def moved_parts(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """Every part of a key that differs between ``old`` and ``new``, each with the names that moved, e.g.
    ``["tracker code (baselines/sort.py)", "mot-bench code"]`` (parts outside :data:`PARTS` by their key)."""
    out = []
    for part in [*PARTS, *sorted((set(old) | set(new)) - set(PARTS))]:
        a, b = old.get(part), new.get(part)
        if a == b:
            continue
        names = _changed_names(a, b)
        label = PARTS.get(part, part)
        out.append(f"{label} ({', '.join(names[:3])}{', ...' if len(names) > 3 else ''})" if names else label)
    return out


def compare(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> str | None:
    """None when a finished cell's key ``old`` equals ``new``; else the reason, e.g. ``"tracker code changed
    (mytr.py)"``. A key recorded before keys existed (None) or code of unknown source never counts as equal."""
    if old is None:
        return "no provenance recorded (made by an older mot-bench)"
    for part, label in PARTS.items():
        a, b = old.get(part), new.get(part)
        if isinstance(b, dict) and b.get("files", 0) is None:
            return f"{label} has no source file to compare (defined in __main__?)"
        if a == b:
            continue
        names = _changed_names(a, b)
        return f"{label} changed ({', '.join(names[:3])}{', ...' if len(names) > 3 else ''})" if names else f"{label} changed"
    extra = sorted(set(old) ^ set(new))
    return f"provenance changed ({', '.join(extra)})" if extra else None
