"""SciPy's ``linear_sum_assignment`` without the ~0.3 s import of ``scipy.optimize``.

The solver is one compiled function, ``scipy/optimize/_lsap*.so`` (``scipy.optimize.linear_sum_assignment`` *is*
that function); importing it the usual way first runs ``scipy/optimize/__init__.py``, which loads every optimizer,
linprog, scipy.linalg and scipy.fft: most of a ``mot-bench eval``'s start-up. So the extension module is loaded
on its own, from SciPy's installed files, and nothing else of SciPy is imported. The function called is
SciPy's own, so every assignment (ties included) is the one ``scipy.optimize.linear_sum_assignment`` gives;
``tests/test_lsap.py`` checks it is the very same function once ``scipy.optimize`` is imported.

When ``scipy.optimize`` is already imported, or the file is not where SciPy 1.x keeps it, the public import is
used instead (same function, only slower to import).
"""
from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path
from typing import Any, Callable

import numpy as np

_MODULE = "scipy.optimize._lsap"
_solve: Callable[..., tuple[np.ndarray, np.ndarray]] | None = None


def _load_extension() -> Callable[..., tuple[np.ndarray, np.ndarray]] | None:
    """``linear_sum_assignment`` of SciPy's compiled ``_lsap`` module, loaded without its parent packages
    (left out of ``sys.modules``, so a later ``import scipy.optimize`` loads SciPy as usual); None when
    the file is not found or does not load."""
    spec = importlib.util.find_spec("scipy")  # locates the package without importing it
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = Path(folder) / "optimize" / f"_lsap{suffix}"
            if not path.is_file():
                continue
            had = _MODULE in sys.modules
            try:
                loader = importlib.machinery.ExtensionFileLoader(_MODULE, str(path))
                module_spec = importlib.util.spec_from_loader(_MODULE, loader)
                if module_spec is None:
                    return None
                module = importlib.util.module_from_spec(module_spec)
                loader.exec_module(module)
            except ImportError:
                return None
            finally:
                if not had:  # CPython enters a single-phase-init extension itself; SciPy's own import redoes it
                    sys.modules.pop(_MODULE, None)
            solve = getattr(module, "linear_sum_assignment", None)
            return solve if callable(solve) else None
    return None


def solver() -> Callable[..., tuple[np.ndarray, np.ndarray]]:
    """SciPy's ``linear_sum_assignment`` function (resolved once per process)."""
    global _solve
    if _solve is None:
        loaded = sys.modules.get("scipy.optimize")
        _solve = getattr(loaded, "linear_sum_assignment", None) or _load_extension()
        if _solve is None:
            from scipy.optimize import linear_sum_assignment

            _solve = linear_sum_assignment
    return _solve


def linear_sum_assignment(cost: Any, maximize: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.optimize.linear_sum_assignment(cost, maximize)``: rows and columns of an optimal assignment."""
    return solver()(cost, maximize)
