"""How the suite is split and what its helpers share (tests/conftest.py, docs/testing.md "Suite cost").

* Every test on a Dask cluster is ``slow``: the real scheduler and workers (``dask_cluster``) and
  the in-process app's LocalCluster (``app_env``), so ``make test-fast`` starts no cluster.
* The truth world of the diagnosis tests (tests/diagnosis/truth_world.py) is one module under
  both names it is imported by, so its compiled loop is compiled once and cached by numba.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests import conftest as suite

ROOT = Path(__file__).resolve().parents[1]


class _Item:
    """What tests/conftest.py reads of a collected test."""

    def __init__(self, nodeid, fixturenames):
        self.nodeid, self.fixturenames, self.module, self.marks = nodeid, fixturenames, None, []

    def add_marker(self, m):
        self.marks.append(m.mark if hasattr(m, "mark") else m)

    def get_closest_marker(self, name):
        return next((m for m in self.marks if m.name == name), None)


def test_every_test_on_a_cluster_is_slow_and_no_other():
    items = [_Item("tests/backend/test_api.py::t", ("c", "app_env")),
             _Item("tests/backend/test_client.py::t", ("dask_cluster",)),
             _Item("tests/backend/test_hostile.py::t", ("app", "tmp_path")),
             _Item("tests/solvers/test_track.py::t", ())]
    suite.pytest_collection_modifyitems(None, items)
    slow = {i.nodeid.split("::")[0].rsplit("/", 1)[-1]: i.get_closest_marker("slow") is not None for i in items}
    assert slow == {"test_api.py": True, "test_client.py": True, "test_hostile.py": False, "test_track.py": False}
    # the groups are as before: the cluster's tests together on one worker, the rest by file
    assert [suite._group(i) for i in items] == ["app_env", "dask_cluster", "tests/backend/test_hostile.py",
                                                 "tests/solvers/test_track.py"]


def test_the_truth_world_is_one_module_under_both_names():
    sys.path.insert(0, str(ROOT / "tests" / "diagnosis"))
    try:
        import truth_world as a
        from tests.diagnosis import truth_world as b
    finally:
        sys.path.remove(str(ROOT / "tests" / "diagnosis"))
    assert a is b and a.Hidden is b.Hidden
    assert a._integrate._cache.__class__.__name__ != "NullCache"   # cache=True


_RUN = """
import sys, numpy as np
if sys.argv[1] == "plain":
    sys.path.insert(0, "tests/diagnosis")
    import truth_world as tw
else:
    from tests.diagnosis import truth_world as tw
f, a1, a2 = 1.0, np.zeros(1), np.zeros((1, 2))
b1 = np.ones(1, dtype=bool)
acc, disp = tw._integrate(a2, a2.copy(), 0.0, f, a1, np.zeros((1, 1)), a1, a1, 1e-5, f,
                          *[np.zeros(1) for _ in range(12)], f, a1, a1, a1, a1, b1,
                          f, f, f, f, f, f, f, f, f, False, f, f, f, f, f, False, f, f, f, 0.0, 0.0, 0)
print(sum(tw._integrate.stats.cache_hits.values()), sum(tw._integrate.stats.cache_misses.values()))
"""


@pytest.mark.slow   # two interpreters importing numba and the solvers' config: ~6 CPU-s
@pytest.mark.parametrize("first,then", [("plain", "package"), ("package", "plain")])
def test_the_truth_worlds_loop_is_compiled_once_for_both_names(tmp_path, first, then):
    """A kernel cached by a process that imported ``truth_world`` loads in one that imported
    ``tests.diagnosis.truth_world`` and the other way round (the e2e test and the diagnosis tests;
    commit 39e8d35 turned the cache off after ModuleNotFoundError 'truth_world')."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path), "PYTHONPATH": str(ROOT)}
    out = [subprocess.run([sys.executable, "-c", _RUN, name], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=300) for name in (first, then)]
    assert [o.returncode for o in out] == [0, 0], [o.stderr[-2000:] for o in out]
    assert [o.stdout.split() for o in out] == [["0", "1"], ["1", "0"]]   # compiled, then loaded
