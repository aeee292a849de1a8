"""``mot_bench.lsap``: SciPy's own ``linear_sum_assignment``, loaded without importing ``scipy.optimize``."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from mot_bench import lsap

LOAD = ("import sys\n"
        "from mot_bench import lsap\n"
        "solve = lsap.solver()\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))\n"
        "import scipy.optimize\n"
        "print(solve is scipy.optimize.linear_sum_assignment, scipy.optimize._lsap.linear_sum_assignment is solve)\n")


def test_loads_scipys_function_without_importing_scipy() -> None:
    """In a fresh process: no SciPy module is imported by the load (nor left half-registered), and a later
    ``import scipy.optimize`` gives the very function that was loaded."""
    proc = subprocess.run([sys.executable, "-c", LOAD], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines() == ["[]", "True True"]


def test_is_scipys_function_once_scipy_optimize_is_imported() -> None:
    import scipy.optimize

    assert lsap.solver() is scipy.optimize.linear_sum_assignment


@settings(max_examples=200, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 7), st.integers(0, 7)),
              elements=st.sampled_from([0.0, 0.25, 0.5, 1.0]) | st.floats(-10, 10)),
       st.booleans())
def test_same_assignment_as_scipy_optimize_ties_included(cost: np.ndarray, maximize: bool) -> None:
    from scipy.optimize import linear_sum_assignment

    rows, cols = lsap.linear_sum_assignment(cost, maximize)
    want_rows, want_cols = linear_sum_assignment(cost, maximize=maximize)
    assert rows.tolist() == want_rows.tolist() and cols.tolist() == want_cols.tolist()


def test_loads_nothing_when_the_file_is_not_there(monkeypatch, tmp_path) -> None:
    """A SciPy that keeps the solver elsewhere: nothing is loaded, and ``solver()`` then imports scipy.optimize."""
    import importlib.machinery
    import importlib.util

    (tmp_path / "optimize").mkdir()
    fake = importlib.machinery.ModuleSpec("scipy", None, is_package=True)
    fake.submodule_search_locations = [str(tmp_path)]
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: fake)
    assert lsap._load_extension() is None
