"""Suite-wide collection rules: how the tests share pytest-xdist workers (``make test`` runs
``pytest -n 3 --dist loadgroup``).

Every test gets an ``xdist_group`` unless it names one itself (the verification cases group by
their module): the tests of one file run on one worker (a module-scoped fixture, e.g. a passage
run or a server, is built once), and the tests using one of the expensive session fixtures run
together on one worker, whatever their file, so each is built once and its timing-sensitive
tests see the same load as in a serial run:

* ``app_env``: the in-process app on a LocalCluster (test_api, test_uploads, ...);
* ``dask_cluster``: the real scheduler/worker processes, PostgreSQL API (test_client,
  test_faults, test_lifecycle);
* the browser tests (one service, one chromium).

A file whose tests share no module fixture and each run long (a whole diagnosis) sets
``XDIST_PER_TEST = True``: each of its tests is a group of its own, so the file's tests spread over
the workers instead of queueing on one (tests sharing a cached run name a common
``xdist_group`` themselves).

Order: xdist hands out whole groups in queue order, by default sorted by their number of tests,
which put one-test groups of 5-15 min (the README diagnosis, a CLI diagnosis, server restarts)
last, so one worker ran them alone at the end. Instead the long groups go first (longest
processing time first): a module that sets ``XDIST_FIRST = True`` (the single longest tests: the
README diagnosis at 6.9/8.3 m/s, 465 s at load 10, was collected late and ran alone at the end),
then the browser group, then every group holding a ``slow`` test, then the
rest, each in collection order (``pytest_configure`` turns xdist's reorder off; the tests of a
group keep their order).

Without xdist (``-p no:xdist`` or a plain ``pytest``) the groups do nothing.

Tests on the real ``dask scheduler``/``dask worker`` processes (``dask_cluster``, also behind
``pg_server``) are marked ``slow``: starting the cluster and the PostgreSQL API takes 20-45 s of
the first such test on a loaded machine (43 s for test_client_round_trip), outside the fast tier.
"""
from __future__ import annotations

import pytest

_SHARED = ("app_env", "dask_cluster")


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):  # xdist: keep the order set below
        config.option.loadscopereorder = False


def _group(item) -> str:
    m = item.get_closest_marker("xdist_group")
    return m.args[0] if m.args else m.kwargs.get("name", "default")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if "dask_cluster" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("xdist_group") is not None:
            continue
        path = item.nodeid.split("::")[0]
        names = getattr(item, "fixturenames", ())
        group = next((n for n in _SHARED if n in names), None)
        if group is None:
            if path.startswith("tests/e2e/"):
                group = "e2e"
            elif getattr(getattr(item, "module", None), "XDIST_PER_TEST", False):
                group = item.nodeid
            else:
                group = path
        item.add_marker(pytest.mark.xdist_group(group))
    rank: dict[str, int] = {}
    for item in items:
        g = _group(item)
        first = getattr(getattr(item, "module", None), "XDIST_FIRST", False)
        r = -1 if first else 0 if g == "e2e" else 1 if item.get_closest_marker("slow") else 2
        rank[g] = min(rank.get(g, 2), r)
    items.sort(key=lambda item: rank[_group(item)])   # stable: a group's tests keep their order


# ----------------------------------------------------------------- timeline (suite-time work)
# TRACKVIB_TEST_TIMELINE=FILE appends one JSON line per test: worker, node id, start and end
# (wall clock, s) and the worker's own CPU seconds over the test (children not included: servers
# and browsers run in other processes). It shows where a worker waits and which group ends last.
import json as _json  # noqa: E402
import os as _os  # noqa: E402
import time as _time  # noqa: E402


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    path = _os.environ.get("TRACKVIB_TEST_TIMELINE")
    if not path:
        yield
        return
    t0, c0 = _time.time(), _time.process_time()
    yield
    row = {"worker": _os.environ.get("PYTEST_XDIST_WORKER", "main"), "test": item.nodeid,
           "group": _group(item) if item.get_closest_marker("xdist_group") else "",
           "start": t0, "end": _time.time(), "cpu": _time.process_time() - c0}
    with open(path, "a") as f:
        f.write(_json.dumps(row) + "\n")
