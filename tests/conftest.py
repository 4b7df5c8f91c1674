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
* the browser tests, in two groups (``E2E_B``), each with one service and one chromium.

A file whose tests share no module fixture and each run long (a whole diagnosis) sets
``XDIST_PER_TEST = True``: each of its tests is a group of its own, so the file's tests spread over
the workers instead of queueing on one (tests sharing a cached run name a common
``xdist_group`` themselves).

Order: xdist hands out whole groups in queue order, by default sorted by their number of tests,
which put one-test groups of 5-15 min (the README diagnosis, a CLI diagnosis, server restarts)
last, so one worker ran them alone at the end. Instead the long groups go first (longest
processing time first): a module that sets ``XDIST_FIRST = True`` (the single longest tests: the
README diagnosis at 6.9/8.3 m/s, 465 s at load 10, was collected late and ran alone at the end),
then the two browser groups, then every group holding a ``slow`` test, then the
rest, each in collection order (``pytest_configure`` turns xdist's reorder off; the tests of a
group keep their order).

Without xdist (``-p no:xdist`` or a plain ``pytest``) the groups only order the tests (each
group in one stretch). The session services (``RELEASE_EARLY``) are stopped after the last test
of a worker's run that uses them, not at the end of the session, where they idled on CPU.

Tests on a Dask cluster are marked ``slow`` (``make test`` runs them, ``make test-fast`` does not:
the fast tier has "no restarts of real processes", README): on the real ``dask scheduler``/``dask
worker`` processes (``dask_cluster``, also behind ``pg_server``) starting the cluster and the
PostgreSQL API takes 20-45 s of the first such test on a loaded machine (43 s for
test_client_round_trip); the in-process app's LocalCluster (``app_env``: two worker processes that
import the solvers, restarted by the cancel tests) costs 12 CPU-s in its first test and its 47 tests
32 CPU-s, 18 % of the fast tier's CPU (docs/testing.md, "Suite cost").
"""
from __future__ import annotations

import pytest

_SHARED = ("app_env", "dask_cluster")
#: fixtures that start a Dask cluster: their tests are ``slow`` (the docstring)
_CLUSTERS = ("app_env", "dask_cluster")

#: The browser tests run in two groups, each on its own worker with its own service and chromium
#: (session fixtures are per worker; on one worker both groups share them). One group was the
#: suite's critical path: 680 s on one worker in a quiet 3-worker run, longer than the suite's
#: 10-minute goal. The files are split by their measured wall time (TRACKVIB_TEST_TIMELINE, load
#: 10-12, one worker: 380 s and 397 s); the verification table (three cases since issue 17, not
#: every case: ~28 CPU-s less) is computed by the service of the group holding test_dashboard.py.
E2E_B = {"test_compare_ui.py", "test_hammer_upload_ui.py", "test_measured_ui.py", "test_rig_ui.py",
         "test_turnout_ui.py"}


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):  # xdist: keep the order set below
        config.option.loadscopereorder = False


def _group(item) -> str:
    m = item.get_closest_marker("xdist_group")
    return m.args[0] if m.args else m.kwargs.get("name", "default")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if any(n in getattr(item, "fixturenames", ()) for n in _CLUSTERS):
            item.add_marker(pytest.mark.slow)
        if item.get_closest_marker("xdist_group") is not None:
            continue
        path = item.nodeid.split("::")[0]
        names = getattr(item, "fixturenames", ())
        group = next((n for n in _SHARED if n in names), None)
        if group is None:
            if path.startswith("tests/e2e/"):
                group = "e2e-b" if path.rsplit("/", 1)[-1] in E2E_B else "e2e-a"
            elif getattr(getattr(item, "module", None), "XDIST_PER_TEST", False):
                group = item.nodeid
            else:
                group = path
        item.add_marker(pytest.mark.xdist_group(group))
    rank: dict[str, int] = {}
    for item in items:
        g = _group(item)
        first = getattr(getattr(item, "module", None), "XDIST_FIRST", False)
        r = -1 if first else 0 if g.startswith("e2e") else 1 if item.get_closest_marker("slow") else 2
        rank[g] = min(rank.get(g, 2), r)
    first_at: dict[str, int] = {}
    for i, item in enumerate(items):
        first_at.setdefault(_group(item), i)
    # by rank, then each group whole, where its first test was (stable: a group's tests keep their
    # order). xdist's queue of groups is the same as with the rank alone (a group's place is its
    # first test); a run without xdist then also runs a group's tests in one stretch, so a session
    # fixture released after its group's last test (RELEASE_EARLY) is not started twice
    items.sort(key=lambda item: (rank[_group(item)], first_at[_group(item)]))


# ------------------------------------------------------- session services released early
#: Session fixtures that hold processes idling on CPU (issue 17): the in-process app's
#: LocalCluster and engine loops (``app_env``), the real scheduler and workers and the
#: PostgreSQL API (``dask_cluster``, ``pg_server``), the browser tests' service and chromium.
#: Their groups go first (above), so they lived on, idle, for the rest of a worker's run. Idle
#: CPU measured with TRACKVIB_TEST_TIMELINE on a test that sleeps after them (load 5): app_env +
#: dask_cluster + pg_server 12.6 CPU-s per 60 s (0.21 cores), the browser tests' service and
#: chromium 2.8 CPU-s per 40 s (0.07 cores); in a full run (load 8, 1280 s) they idled for 830 s
#: on one worker and ~870 s on each browser worker. Each is finished after the last test of the
#: worker's run that uses it (the next test does not: the tests using one of them are one xdist
#: group, run in one stretch); a later test that asks for it again simply starts it again.
RELEASE_EARLY = ("app_env", "pg_server", "dask_cluster", "service", "browser")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_teardown(item, nextitem):
    result = yield
    if nextitem is not None:
        needed = set(getattr(nextitem, "fixturenames", ()))
        used = set(getattr(item, "fixturenames", ()))
        defs = getattr(getattr(item, "_fixtureinfo", None), "name2fixturedefs", {})
        for name in RELEASE_EARLY:
            if name in used and name not in needed:
                for fd in defs.get(name, ()):
                    if fd.scope == "session":
                        fd.finish(item._request)   # its dependents first (their finalizers are on it)
    return result


# ----------------------------------------------------------------- timeline (suite-time work)
# TRACKVIB_TEST_TIMELINE=FILE appends one JSON line per test: worker, node id, group, start and end
# (wall clock, s), the worker's own CPU seconds over the test ("cpu") and the CPU of its child
# processes over the test ("child_cpu": the services, clusters, chromium and CLI subprocesses a
# test or fixture starts). Children are counted through psutil: every live descendant's own and
# reaped-children CPU, plus the worker's reaped children (RUSAGE_CHILDREN); a process that exits
# while its parent lives on is then counted in its parent's reaped time, so nothing is counted
# twice ("child_cpu_by" splits it by kind of process). Lost: a process orphaned by its parent's
# death (a SIGKILLed process group) since the last test end, and a process's CPU is counted at
# the end of the test it ran in, so a session fixture's start (a server's imports) and a service's
# background job land on the tests that were running then.
# It shows where a worker waits, where the CPU goes and which group ends last.
import json as _json  # noqa: E402
import os as _os  # noqa: E402
import resource as _resource  # noqa: E402
import time as _time  # noqa: E402


def _kind(p) -> str:
    """What a descendant process is, for the timeline: the executable, and for Python the
    module or script it runs (``backend.service_cli``, ``dask``, a multiprocessing worker)."""
    try:
        cmd = p.cmdline()
    except Exception:       # gone, or not ours to read
        return "?"
    name = _os.path.basename(cmd[0]) if cmd else "?"
    if name.startswith("python"):
        if "-m" in cmd[1:-1]:
            return "python -m " + cmd[cmd.index("-m") + 1]
        if "-c" in cmd[1:-1]:
            return "python -c " + ("multiprocessing" if "multiprocessing" in cmd[cmd.index("-c") + 1] else "...")
        return "python " + (_os.path.basename(cmd[1]) if len(cmd) > 1 else "")
    if name in ("dask", "trackvib", "chromium", "node") or name.startswith("chrom"):
        return name + (" " + cmd[1] if name == "dask" and len(cmd) > 1 else "")
    return name


def _children_cpu() -> tuple[float, dict[str, float]]:
    """CPU seconds (user + system) of every descendant of this process, live or reaped, and
    the same split by kind of live process (``reaped`` for the worker's finished children)."""
    ru = _resource.getrusage(_resource.RUSAGE_CHILDREN)
    by = {"reaped": ru.ru_utime + ru.ru_stime}
    try:
        import psutil
    except ImportError:        # reaped children only
        return by["reaped"], by
    for p in psutil.Process().children(recursive=True):
        try:
            t = p.cpu_times()
        except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
            continue
        k = _kind(p)
        by[k] = by.get(k, 0.0) + t.user + t.system + t.children_user + t.children_system
    return sum(by.values()), by


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    path = _os.environ.get("TRACKVIB_TEST_TIMELINE")
    if not path:
        yield
        return
    t0, c0, (k0, b0) = _time.time(), _time.process_time(), _children_cpu()
    yield
    k1, b1 = _children_cpu()
    row = {"worker": _os.environ.get("PYTEST_XDIST_WORKER", "main"), "test": item.nodeid,
           "group": _group(item) if item.get_closest_marker("xdist_group") else "",
           "start": t0, "end": _time.time(), "cpu": _time.process_time() - c0,
           "child_cpu": max(0.0, k1 - k0),
           "child_cpu_by": {k: round(v - b0.get(k, 0.0), 3) for k, v in b1.items() if abs(v - b0.get(k, 0.0)) > 0.005}}
    with open(path, "a") as f:
        f.write(_json.dumps(row) + "\n")
