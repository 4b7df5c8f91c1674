"""Where the test suite's time goes, and how long it lasts on N cores (issue 17).

Record a run with the timeline plugin of tests/conftest.py (one JSON line per test: worker,
group, start/end wall clock, the worker's CPU and its child processes' CPU)::

    TRACKVIB_TEST_TIMELINE=/tmp/tl.jsonl nice -n 10 make test

then::

    python benchmarks/suite_cpu.py /tmp/tl.jsonl                 # totals, top 25 tests, top groups
    python benchmarks/suite_cpu.py /tmp/tl.jsonl --simulate       # + predicted makespan, current order
    python benchmarks/suite_cpu.py /tmp/tl.jsonl --write-costs tests/suite_costs.json

CPU seconds (user + sys of pytest and of every process it started) change little with the
machine's load; wall seconds do not, so the makespan is predicted from CPU: each test lasts
``cpu + wait`` where ``wait`` (time a test spends neither computing nor queued for a core:
sleeps, restarts, timeouts) is estimated as ``wall - cpu * load_factor`` clipped at 0, and the
workers share the cores (processor sharing: with k busy workers on c cores each computes at
min(1, c/k)). The simulator hands out whole xdist groups as pytest-xdist 3.x's
LoadGroupScheduling does (xdist/scheduler/loadscope.py): every worker gets the next group of
the queue, then another while the tests it holds but has not finished are <= 2, and again each
time one of its tests ends with <= 2 left; a group is never moved to another worker.

``--order`` takes the order and groups the suite hands xdist, written by the conftest with
``TRACKVIB_TEST_ORDER=FILE pytest -p no:xdist --collect-only -q`` (``node id<TAB>group`` lines):
the order of the tree it is run in, so two trees' orders can be simulated on one timeline.
Without it the timeline's own order (by start time) is simulated.
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import OrderedDict, defaultdict
from pathlib import Path


def load(path: Path) -> list[dict]:
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    last: dict[str, dict] = {}
    for r in rows:                      # a rerun of one id (several files appended): the last wins
        last[r["test"]] = r
    return list(last.values())


def cost(r: dict) -> float:
    return r["cpu"] + r["child_cpu"]


def groups(rows: list[dict]) -> dict[str, dict]:
    g: dict[str, dict] = defaultdict(lambda: {"cpu": 0.0, "wall": 0.0, "tests": 0})
    for r in rows:
        d = g[r["group"] or r["test"]]
        d["cpu"] += cost(r)
        d["wall"] += r["end"] - r["start"]
        d["tests"] += 1
    return dict(g)


def worker_spans(rows: list[dict]) -> dict[str, tuple[float, float, float]]:
    by: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        by[r["worker"]].append(r)
    t0 = min(r["start"] for r in rows)
    return {w: (min(r["start"] for r in rs) - t0, max(r["end"] for r in rs) - t0, sum(cost(r) for r in rs))
            for w, rs in sorted(by.items())}


def simulate(order: list[tuple[str, str]], dur: dict[str, tuple[float, float]], workers: int, cores: float,
             dt: float = 0.05) -> tuple[float, dict[int, list[str]]]:
    """Makespan [s] of the suite: ``order`` is the collected (node id, group) list, ``dur`` maps a
    node id to (cpu seconds, wait seconds). Returns the makespan and the groups each worker ran."""
    queue: OrderedDict[str, list[str]] = OrderedDict()
    for nid, g in order:
        queue.setdefault(g, []).append(nid)
    held: list[list[str]] = [[] for _ in range(workers)]     # tests assigned, not finished (head runs)
    ran: dict[int, list[str]] = defaultdict(list)

    def assign(w: int) -> None:
        g, tests = queue.popitem(last=False)
        held[w].extend(tests)
        ran[w].append(g)

    for w in range(min(workers, len(queue))):
        assign(w)
    for w in range(workers):
        if queue and len(held[w]) <= 2:
            assign(w)
    left = {}                    # worker -> [cpu left, wait left] of its running test
    for w in range(workers):
        if held[w]:
            c, wt = dur.get(held[w][0], (0.0, 0.0))
            left[w] = [c, wt]
    t = 0.0
    while left:
        busy = [w for w, (c, _) in left.items() if c > 0]
        rate = min(1.0, cores / len(busy)) if busy else 1.0
        # next event: the first test to end
        step = min((c / rate if c > 0 else wt) for c, wt in left.values())
        step = max(step, 1e-9)
        t += step
        done = []
        for w, cw in left.items():
            if cw[0] > 0:
                cw[0] -= step * rate
                if cw[0] <= 1e-9:
                    cw[0] = 0.0
            else:
                cw[1] -= step
            if cw[0] <= 0 and cw[1] <= 1e-9:
                done.append(w)
        for w in done:
            held[w].pop(0)
            del left[w]
            if queue and len(held[w]) <= 2:
                assign(w)
            if held[w]:
                c, wt = dur.get(held[w][0], (0.0, 0.0))
                left[w] = [c, wt]
        # a worker whose cpu ran out moves to its wait phase without an event: handled above
    return t, ran


def collected_order(rows: list[dict], order_file: Path | None) -> list[tuple[str, str]]:
    grp = {r["test"]: (r["group"] or r["test"]) for r in rows}
    if order_file is not None:   # "node id<TAB>group" lines (TRACKVIB_TEST_ORDER), or node ids only
        out = []
        for line in order_file.read_text().splitlines():
            if "::" not in line:
                continue
            nid, _, g = line.strip().partition("\t")
            out.append((nid, g or grp.get(nid, nid)))
        return out
    return [(r["test"], grp[r["test"]]) for r in sorted(rows, key=lambda r: r["start"])]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("timeline", type=Path, nargs="+")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--simulate", action="store_true", help="predicted makespan of the order(s)")
    ap.add_argument("--order", type=Path, action="append", default=[],
                    help="collected node ids, one a line (pytest --collect-only -q); repeatable")
    ap.add_argument("--workers", type=int, default=3)
    ap.add_argument("--cores", type=float, default=2.0)
    ap.add_argument("--load-factor", type=float, default=None,
                    help="wall seconds a CPU second took in the recorded run (for the wait estimate); "
                         "default: the 10th percentile of wall / CPU over the tests of >= 2 CPU-s")
    ap.add_argument("--write-costs", type=Path, help="write the groups' CPU seconds as a JSON table")
    a = ap.parse_args(argv)
    rows = [r for p in a.timeline for r in load(p)]
    if a.load_factor is None:
        ratios = sorted((r["end"] - r["start"]) / cost(r) for r in rows if cost(r) >= 2)
        a.load_factor = max(1.0, ratios[len(ratios) // 10]) if ratios else 1.0
    dur = {r["test"]: (cost(r), max(0.0, (r["end"] - r["start"]) - cost(r) * a.load_factor)) for r in rows}
    total = sum(cost(r) for r in rows)
    own = sum(r["cpu"] for r in rows)
    print(f"{len(rows)} tests: {total:.0f} CPU-s (pytest workers {own:.0f}, child processes {total - own:.0f}); "
          f"on {a.cores:g} cores >= {total / a.cores:.0f} s")
    spans = worker_spans(rows)
    for w, (s, e, c) in spans.items():
        print(f"  {w}: {s:6.0f} .. {e:6.0f} s wall, {c:6.0f} CPU-s")
    print(f"\ntop {a.top} tests by CPU-s (own + child) [wall s]:")
    for r in sorted(rows, key=cost, reverse=True)[:a.top]:
        print(f"  {cost(r):7.1f} {r['cpu']:6.1f}+{r['child_cpu']:6.1f} [{r['end'] - r['start']:6.1f}]  {r['test']}")
    gs = groups(rows)
    print(f"\ntop {a.top} groups by CPU-s [wall s, tests]:")
    for g, d in sorted(gs.items(), key=lambda kv: -kv[1]["cpu"])[:a.top]:
        print(f"  {d['cpu']:7.1f} [{d['wall']:6.1f}, {d['tests']:3d}]  {g}")
    print(f"\nload factor {a.load_factor:.2f} wall s per CPU-s; estimated waits (wall - CPU x factor) "
          f"{sum(w for _, w in dur.values()):.0f} s in all")
    if a.write_costs:
        secs: dict[str, float] = defaultdict(float)
        for r in rows:
            secs[r["group"] or r["test"]] += sum(dur[r["test"]])
        table = {"_what": "seconds per xdist group: CPU of the tests and their children + estimated waits "
                          "(benchmarks/suite_cpu.py --write-costs); groups of >= 3 s; read by tests/conftest.py"}
        table.update({g: round(v, 1) for g, v in sorted(secs.items(), key=lambda kv: -kv[1]) if v >= 3})
        a.write_costs.write_text(json.dumps(table, indent=1) + "\n")
        print(f"wrote {len(table) - 1} groups (>= 3 s) to {a.write_costs}")
    if a.simulate:
        waits = sum(w for _, w in dur.values())
        print(f"\nsimulated on {a.workers} workers, {a.cores:g} cores (waits estimated {waits:.0f} s in all):")
        orders = [(str(p), collected_order(rows, p)) for p in a.order] or [("recorded", collected_order(rows, None))]
        cpu_only = {k: (c, 0.0) for k, (c, _) in dur.items()}
        for name, order in orders:
            missing = sum(1 for nid, _ in order if nid not in dur)
            span0, _ = simulate(order, cpu_only, a.workers, a.cores)
            span, ran = simulate(order, dur, a.workers, a.cores)
            print(f"  {name}: makespan {span:.0f} s with the waits, {span0:.0f} s on CPU alone "
                  f"({missing} tests without a measurement, counted 0)")
            for w, gl in ran.items():
                c = sum(gs.get(g, {"cpu": 0})["cpu"] for g in gl)
                print(f"    worker {w}: {len(gl):3d} groups, {c:6.0f} CPU-s, first {gl[:3]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
