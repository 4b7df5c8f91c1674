"""Service benchmark: overhead, throughput under load, scale-out. Prints figures.

    python benchmarks/bench_service.py [--quick]

Each part starts a real ``trackvib serve`` (uvicorn subprocess, embedded engine,
SQLite WAL) in a temporary data directory. The job is the engine's test double
(``tests/backend/jobdouble.py``, loaded on the workers through
``TRACKVIB_ANALYSIS_MODULES``): a "trivial job" does no physics, so the figures are the
service's own cost (HTTP, database, Dask, result files), not a solver's.

1. latency: one client, sequential trivial jobs, submit → long-poll until done → GET result;
   median and p95 [ms], and the median per phase from the job's time stamps.
   ``--against CHECKOUT``: this checkout and another one (e.g. main) up at once, the jobs
   alternated between them, so the machine's load hits both alike; also the service's CPU per
   job and the median per phase of each. On the shared 2-core machine (load 5-13), after the
   second round of issue 16: main 89-107 ms median, branch 89-122 ms (no difference beyond the
   run-to-run spread), p95 150-274 against 204-247 ms; the service's CPU per job 92-111 ms
   against 71-82 ms (Dask's idle loops in the embedded cluster were most of it). After the
   third round (the scenario in its own table, the dispatch in the submit's thread, the
   worker's end datagram) at load 9-13: main 69-107 ms median, branch 50-69 ms (0.64-0.87 of
   main in five runs), p95 131-299 against 86-215 ms. The 30 ms goal is not shown at that
   load: ~12 process and thread hand-overs each wait for a core. After the fourth round (one
   heartbeat thread per worker, the result GET one thread round trip, with a float-text memo
   that was left out at merge) at load 15-18: 0.62-0.81 of main's median in four runs; without
   the memo at load 2.8: main 44 ms median, 69 ms p95, the branch 43 and 64. After the fifth
   round (admission and dispatch in one write transaction, and the long poll's row brought by the
   worker's datagram, which was left out at merge) at load 5-9: 0.90-1.08 of main's median in nine runs (median 0.93), main
   35-48 ms median, 45-84 ms p95; the p95 of two copies of one code differs by 5-8 ms (A/A).
   Sixth round (uvloop for uvicorn, uvloop for uvicorn and Dask, httptools; main under its own
   venv with ``--other-python``) at load 3-5: median ratio to main 0.98-1.02 per variant (24 runs; A/A 0.98-1.07), main 35-64 ms
   median; none adopted. Seventh round (embedded mode on the pool engine, backend/jobs/pool.py,
   instead of a LocalCluster; ``TRACKVIB_ENGINE=dask`` for the old one) at load 13-17: 0.86-1.00 of
   main's median in four runs, p95 lower in each (``--other-engine dask``: 0.82-0.85), queued -> started 9-10 ms -> 3 ms, the
   service's CPU per job 56-57 -> 41-42 ms. Eighth round (the admission in Core statements, JSON
   text through pydantic-core's parser, ``clean``'s one-pass copy, no read after a succeeded run)
   against the round's starting point, six runs (start orders in turn) at load 5.8-9.8: the
   service's CPU per job 3-5 ms lower in all six, the median lower in five (ratio 0.51-1.22, median
   0.83; an A/A pair 1.11 apart), the goal met in two (30 / 52 and 28 / 57 ms), the start in none.
   ``--other-first`` starts the other checkout's service first (run both orders);
   ``--other-python`` runs the other checkout under its own interpreter (compare a dependency). The tables
   are in docs/architecture.md ("where the time goes").
2. throughput: 20 concurrent clients submit 200 trivial jobs in all and wait for each; all
   must succeed; jobs per second and the peak RSS of the API process and of the whole
   service (API + scheduler + workers) [MiB].
3. scale-out: one sweep job of 200 CPU-bound runs (a fixed amount of work that takes 50 ms
   on an idle core; ``--part-ms``) fanned out over 1 versus 2 workers; wall time, speed-up.
   On a machine shared with other work the speed-up is bounded by the free cores.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Optional

import httpx
import psutil

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def scenario(**double) -> dict:
    from solvers.presets import get_preset
    d = get_preset("solares-feve").model_dump(mode="json")
    d["analysis"] = {"kind": "receptance"}
    d["description"] = json.dumps(double)
    return d


class Service:
    def __init__(self, workers: int, root: Path = ROOT, python: str = sys.executable, **env):
        s = socket.socket()
        s.bind(("127.0.0.1", 0))
        self.port = s.getsockname()[1]
        s.close()
        self.url = f"http://127.0.0.1:{self.port}"
        self.tmp = tempfile.TemporaryDirectory(prefix="tvbench-")
        e = dict(os.environ)
        e.update(PYTHONPATH=os.pathsep.join([str(root), str(root / "tests" / "backend")]),
                 TRACKVIB_ANALYSIS_MODULES='["jobdouble"]',
                 TRACKVIB_DATA_DIR=self.tmp.name, TRACKVIB_PORT=str(self.port), TRACKVIB_WORKERS=str(workers),
                 TRACKVIB_QUEUE_LIMIT="100000", **{k: str(v) for k, v in env.items()})
        self.proc = subprocess.Popen([python, "-m", "backend.service_cli", "serve"], cwd=root, env=e,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        end = time.monotonic() + 60
        while time.monotonic() < end:
            try:
                h = httpx.get(self.url + "/api/v1/health", timeout=2).json()
                if h["status"] == "ok" and h["workers"] == workers:
                    return
            except Exception:
                pass
            time.sleep(0.3)
        raise RuntimeError("service did not start")

    def rss(self) -> tuple[float, float]:
        """RSS of the API process and of the whole process tree [MiB]."""
        p = psutil.Process(self.proc.pid)
        own = p.memory_info().rss
        tree = own + sum(c.memory_info().rss for c in p.children(recursive=True))
        return own / 2**20, tree / 2**20

    def cpu(self) -> float:
        """CPU time used so far by the whole service (API, request processes, scheduler,
        workers), user + system [s]."""
        p = psutil.Process(self.proc.pid)
        t = 0.0
        for q in [p] + p.children(recursive=True):
            try:
                c = q.cpu_times()
                t += c.user + c.system
            except psutil.Error:
                pass
        return t

    def close(self):
        self.proc.send_signal(signal.SIGTERM)
        try:
            self.proc.wait(30)
        except subprocess.TimeoutExpired:
            pass
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.tmp.cleanup()


PHASES: list[dict] = []  # per job of bench_latency: where the time went [s]


def _utc(s: str) -> float:
    from datetime import datetime, timezone
    return datetime.fromisoformat(s.replace("Z", "+00:00")).replace(tzinfo=timezone.utc).timestamp()


def run_job(http: httpx.Client, body: dict, phases=False) -> float:
    """Submit, long-poll until done, GET the result; the wall time [s]. ``phases``: True, or a
    list, to append the job's phases (from its time stamps) to (True: ``PHASES``)."""
    t0 = time.perf_counter()
    w0 = time.time()
    r = http.post("/api/v1/jobs", json=body)
    while r.status_code == 429:
        time.sleep(float(r.headers.get("retry-after", 1)))
        r = http.post("/api/v1/jobs", json=body)
    r.raise_for_status()
    jid = r.json()["id"]
    while True:
        j = http.get(f"/api/v1/jobs/{jid}", params={"wait": 30}, timeout=60).json()
        if j["state"] in ("succeeded", "failed", "cancelled"):
            break
    w_done = time.time()
    if j["state"] != "succeeded":
        raise RuntimeError(f"job {jid} {j['state']}: {j['message']}")
    http.get(f"/api/v1/jobs/{jid}/result").raise_for_status()
    if phases is not False:  # server clocks (same host): submitted -> started -> finished -> client saw it -> result
        c, st, fi = _utc(j["created_at"]), _utc(j["started_at"]), _utc(j["finished_at"])
        (PHASES if phases is True else phases).append({"submit (HTTP + admit)": c - w0, "queued -> started (engine + Dask + claim)": st - c,
                       "started -> finished (task + result files)": fi - st,
                       "finished -> long-poll answered": w_done - fi, "GET result": time.time() - w_done})
    return time.perf_counter() - t0


def bench_latency(n: int) -> dict:
    svc = Service(workers=2)
    try:
        with httpx.Client(base_url=svc.url, timeout=60) as http:
            body = {"scenario": scenario(steps=0, n=10)}
            with ThreadPoolExecutor(2) as ex:  # warm-up: imports on both workers
                list(ex.map(lambda i: run_job(httpx.Client(base_url=svc.url, timeout=60),
                                              {"scenario": scenario(steps=1, dt=0.3, warm=i)}), range(2)))
            PHASES.clear()
            lat = sorted(run_job(http, body, phases=True) for _ in range(n))
    finally:
        svc.close()
    p95 = lat[min(len(lat) - 1, int(round(0.95 * (len(lat) - 1))))]
    phases = {k: 1e3 * statistics.median(p[k] for p in PHASES) for k in PHASES[0]}
    return {"n": n, "median_ms": 1e3 * statistics.median(lat), "p95_ms": 1e3 * p95, "max_ms": 1e3 * lat[-1],
            "phases_median_ms": phases}


def bench_latency_against(n: int, other: Path, other_first: bool = False, other_python: str = sys.executable,
                          other_env: Optional[dict] = None) -> dict:
    """Latency of this checkout and of ``other`` (another checkout, e.g. ``git worktree add
    /tmp/base main``), both services up at once and the jobs alternated between them, so that
    the machine's load (which moves the figures by a factor of three on a shared machine) hits
    both alike. ``other_first``: start the other checkout's service first (on 2026-12-18 the
    branch's p95 was above main's in five runs of five when it was started first, at or below
    in four of four when started second; two A/A runs did not show the order mattering: run
    both orders). ``other_python``: the other checkout's interpreter (its own virtual
    environment, when the two differ in their dependencies)."""
    order = [("other", other), ("this", ROOT)] if other_first else [("this", ROOT), ("other", other)]
    svcs = {k: Service(workers=2, root=r, python=other_python if k == "other" else sys.executable,
                       **((other_env or {}) if k == "other" else {})) for k, r in order}
    lat: dict[str, list[float]] = {k: [] for k in svcs}
    ph: dict[str, list[dict]] = {k: [] for k in svcs}
    try:
        https = {k: httpx.Client(base_url=v.url, timeout=60) for k, v in svcs.items()}
        body = {"scenario": scenario(steps=0, n=10)}
        for k, v in svcs.items():
            with ThreadPoolExecutor(2) as ex:  # warm-up: imports on both workers
                list(ex.map(lambda i: run_job(httpx.Client(base_url=v.url, timeout=60),
                                              {"scenario": scenario(steps=1, dt=0.3, warm=i)}), range(2)))
        cpu0 = {k: v.cpu() for k, v in svcs.items()}
        for i in range(n):
            for k in (("this", "other") if i % 2 else ("other", "this")):
                lat[k].append(run_job(https[k], body, phases=ph[k]))
        cpu = {k: (v.cpu() - cpu0[k]) / n for k, v in svcs.items()}
    finally:
        for v in svcs.values():
            v.close()
    out = {"n": n, "load": os.getloadavg()[0]}
    for k, v in lat.items():
        v.sort()
        out[k] = {"median_ms": 1e3 * statistics.median(v), "p95_ms": 1e3 * v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))],
                  "cpu_ms": 1e3 * cpu[k],
                  "phases_median_ms": {p: 1e3 * statistics.median(x[p] for x in ph[k]) for p in ph[k][0]}}
    return out


def bench_throughput(n_jobs: int, n_clients: int) -> dict:
    svc = Service(workers=2)
    peak = [0.0, 0.0]
    stop = threading.Event()

    def sample():
        while not stop.is_set():
            try:
                own, tree = svc.rss()
                peak[0], peak[1] = max(peak[0], own), max(peak[1], tree)
            except psutil.Error:
                pass
            time.sleep(0.1)
    th = threading.Thread(target=sample, daemon=True)
    th.start()
    try:
        per = [n_jobs // n_clients + (1 if i < n_jobs % n_clients else 0) for i in range(n_clients)]

        def client(k: int) -> int:
            with httpx.Client(base_url=svc.url, timeout=60) as http:
                for i in range(per[k]):
                    run_job(http, {"scenario": scenario(steps=0, n=10, client=k, i=i)})
            return per[k]
        t0 = time.perf_counter()
        with ThreadPoolExecutor(n_clients) as ex:
            done = sum(ex.map(client, range(n_clients)))
        wall = time.perf_counter() - t0
    finally:
        stop.set()
        th.join()
        svc.close()
    return {"jobs": done, "clients": n_clients, "wall_s": wall, "jobs_per_s": done / wall,
            "peak_rss_api_MiB": peak[0], "peak_rss_service_MiB": peak[1]}


def spin_iterations(part_ms: float) -> int:
    """Iterations of the double's CPU work that take ``part_ms`` on one core (best of 5)."""
    import numpy as np
    n = 2000
    best = min(_timed(lambda: [np.sqrt(np.arange(2000.0)).sum() for _ in range(n)]) for _ in range(5))
    return max(1, int(n * part_ms / 1e3 / best))


def _timed(f) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def bench_scaleout(n_runs: int, part_ms: float, repeat: int = 2) -> dict:
    """Interleaved 1-worker and 2-worker runs (``repeat`` each), best wall time of each, so a
    change in the machine's load hits both alike."""
    iters = spin_iterations(part_ms)
    svcs = {w: Service(workers=w) for w in (1, 2)}
    walls: dict[int, list[float]] = {1: [], 2: []}
    try:
        for w, svc in svcs.items():  # warm-up: imports on every worker
            with httpx.Client(base_url=svc.url, timeout=60) as http:
                warm = scenario(steps=1, dt=0.001)
                warm["analysis"] = {"kind": "sweep", "parameter": "track.ballast.stiffness",
                                    "values": [5e7, 6e7, 7e7, 8e7], "base_kind": "receptance"}
                run_job(http, {"scenario": warm})
        for r in range(repeat):
            for w, svc in svcs.items():
                with httpx.Client(base_url=svc.url, timeout=60) as http:
                    sc = scenario(steps=1, spin=iters, rep=r)
                    sc["analysis"] = {"kind": "sweep", "parameter": "track.ballast.stiffness",
                                      "values": [4e7 + 1e5 * i for i in range(n_runs)], "base_kind": "receptance"}
                    walls[w].append(run_job(http, {"scenario": sc}))
    finally:
        for svc in svcs.values():
            svc.close()
    b1, b2 = min(walls[1]), min(walls[2])
    return {"runs": n_runs, "part_ms": part_ms, "wall_1_worker_s": b1, "wall_2_workers_s": b2,
            "speedup": b1 / b2, "serial_compute_s": n_runs * part_ms / 1e3, "cpus": os.cpu_count(),
            "all_1": walls[1], "all_2": walls[2], "load": os.getloadavg()[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller counts")
    ap.add_argument("--part-ms", type=float, default=50.0)
    ap.add_argument("--only", choices=["latency"], help="run only this part")
    ap.add_argument("--against", type=Path, metavar="CHECKOUT",
                    help="latency only: this checkout against another one, jobs alternated between the two")
    ap.add_argument("--other-first", action="store_true",
                    help="with --against: start the other checkout's service first (run both orders)")
    ap.add_argument("--other-engine", choices=["dask", "pool"],
                    help="latency only: this checkout against itself with TRACKVIB_ENGINE set to this for the other "
                         "service (e.g. dask: the LocalCluster against the default pool engine), jobs alternated")
    ap.add_argument("--other-python", metavar="PYTHON", default=sys.executable,
                    help="with --against: the other checkout's Python (e.g. its .venv/bin/python, when its "
                         "dependencies differ from this one's); default this interpreter")
    a = ap.parse_args(argv)
    n_lat, n_jobs, n_runs = (10, 40, 40) if a.quick else (50, 200, 200)
    if a.against or a.other_engine:
        other = a.against.resolve() if a.against else ROOT
        env = {"TRACKVIB_ENGINE": a.other_engine} if a.other_engine else None
        r = bench_latency_against(n_lat, other, a.other_first, a.other_python, env)
        other_name = str(other) + (f" (TRACKVIB_ENGINE={a.other_engine})" if a.other_engine else "")
        for k, name in (("other", other_name), ("this", str(ROOT))):
            print(f"latency (trivial job, embedded, {r['n']} alternated) {name}: median {r[k]['median_ms']:.0f} ms, "
                  f"p95 {r[k]['p95_ms']:.0f} ms; service CPU {r[k]['cpu_ms']:.0f} ms per job (all its processes, "
                  "idle ones included)", flush=True)
            print("  median per phase: " + "; ".join(f"{p} {v:.1f} ms" for p, v in r[k]["phases_median_ms"].items()),
                  flush=True)
        print(f"  load average {r['load']:.1f} on {os.cpu_count()} CPUs", flush=True)
        return 0
    lat = bench_latency(n_lat)
    print(f"latency (trivial job, embedded, {lat['n']} sequential): median {lat['median_ms']:.0f} ms, "
          f"p95 {lat['p95_ms']:.0f} ms, max {lat['max_ms']:.0f} ms", flush=True)
    print("  median per phase: " + "; ".join(f"{k} {v:.1f} ms" for k, v in lat["phases_median_ms"].items()), flush=True)
    if a.only == "latency":
        return 0
    thr = bench_throughput(n_jobs, 20)
    print(f"throughput: {thr['jobs']} jobs from {thr['clients']} clients in {thr['wall_s']:.1f} s = "
          f"{thr['jobs_per_s']:.1f} jobs/s, all succeeded; peak RSS API {thr['peak_rss_api_MiB']:.0f} MiB, "
          f"service (API + scheduler + 2 workers) {thr['peak_rss_service_MiB']:.0f} MiB", flush=True)
    sc = bench_scaleout(n_runs, a.part_ms)
    print(f"scale-out: sweep of {sc['runs']} runs x {sc['part_ms']:.0f} ms CPU: 1 worker {sc['wall_1_worker_s']:.1f} s, "
          f"2 workers {sc['wall_2_workers_s']:.1f} s, speed-up {sc['speedup']:.2f} "
          f"(best of {len(sc['all_1'])} interleaved; serial compute {sc['serial_compute_s']:.1f} s; "
          f"{sc['cpus']} CPUs, load average {sc['load']:.1f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
