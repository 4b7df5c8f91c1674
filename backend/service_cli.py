"""Service subcommands of ``trackvib``: serve, submit, users, jobs.

``backend.cli`` calls :func:`add_commands`; ``python -m backend.service_cli ...`` works too.

Exit codes of ``submit``: 0 the job succeeded and every ``--fail-if`` gate holds; 1 the job
failed, was cancelled or a gate failed (the reason is printed); 2 bad input (scenario file,
gate syntax, neither or both of a file and --preset, rejected by the server); 3 the server could
not be reached, or the job did not end within ``--timeout`` (it is then cancelled on the server,
unless ``--detach``); 130 interrupted. ``--junit FILE`` / ``--json FILE`` report the job and
each gate whatever the outcome.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path


def _settings(args, **extra):
    from backend.core.settings import Settings
    kw = {}
    for a, f in (("data_dir", "data_dir"), ("db_url", "db_url"), ("host", "host"), ("port", "port"),
                 ("workers", "workers"), ("scheduler", "dask_scheduler_address")):
        v = getattr(args, a, None)
        if v is not None:
            kw[f] = v
    kw.update(extra)
    return Settings(**kw)


def bind_socket(host: str, port: int):
    """A listening socket on (host, port), or OSError. Bound before the app and its cluster
    start, so a port in use is reported at once (not after ~13 s of starting a LocalCluster),
    and handed to uvicorn, so nothing can take the port in between."""
    import socket
    infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    family, socktype, proto, _, addr = infos[0]
    sock = socket.socket(family, socktype, proto)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as uvicorn: TIME_WAIT is not "in use"
        if family == socket.AF_INET6:
            sock.setsockopt(socket.IPPROTO_IPV6, socket.IPV6_V6ONLY, 1)
        sock.bind(addr)
        sock.listen(2048)
    except OSError:
        sock.close()
        raise
    return sock  # not inheritable: a worker process must never hold the API's port


def cmd_serve(args) -> int:
    import errno

    import uvicorn

    from backend.app import create_app
    from backend.core.http import LingeringH11Protocol
    from backend.jobs.store import Store
    s = _settings(args)
    if s.keys_required:
        s.data_dir.mkdir(parents=True, exist_ok=True)
        if not Store(s.database_url).users():
            print(f"trackvib serve: binding {s.host} requires API keys and there is no user yet; "
                  "create one with `trackvib users add NAME`", file=sys.stderr)
    try:
        sock = bind_socket(s.host, s.port)
    except OSError as exc:
        why = ("the port is in use (another `trackvib serve`? choose --port or TRACKVIB_PORT)"
               if exc.errno == errno.EADDRINUSE else exc.strerror or str(exc))
        print(f"trackvib serve: error: cannot listen on {s.host}:{s.port}: {why}", file=sys.stderr)
        return 2
    where = (("embedded worker processes" if s.engine == "pool" else "embedded LocalCluster") if s.embedded
             else s.dask_scheduler_address)
    print(f"trackvib serve: http://{s.host}:{s.port}  data {s.data_dir.resolve()}  engine {where}"
          f"  keys {'required' if s.keys_required else 'not required (local user)'}", file=sys.stderr)
    # h11 answering an oversized request line/header block with 414/431 and a lingering close
    # (uvicorn's own protocols reset the connection under the answer)
    config = uvicorn.Config(create_app(s), host=s.host, port=s.port, workers=1, log_level=args.log_level,
                            timeout_graceful_shutdown=10, http=LingeringH11Protocol)
    try:
        uvicorn.Server(config).run(sockets=[sock])
    finally:
        sock.close()
    return 0


def cmd_users_add(args) -> int:
    from backend.jobs.store import Store
    s = _settings(args)
    s.data_dir.mkdir(parents=True, exist_ok=True)
    try:
        u, key = Store(s.database_url).add_user(args.name)
    except ValueError as exc:
        print(f"trackvib: error: {exc}", file=sys.stderr)
        return 2
    print(f"user {u.name} created; API key (shown once, store it now):", file=sys.stderr)
    print(key)
    return 0


def cmd_users_list(args) -> int:
    from backend.jobs.store import Store
    s = _settings(args)
    for u in Store(s.database_url).users():
        print(f"{u.id:>4}  {u.name:<24} {'key' if u.key_hash else 'no key (local)'}")
    return 0


def cmd_jobs(args) -> int:
    rows = []
    if args.server:
        import httpx

        from backend.client import ServiceError, TrackVibClient
        try:
            with TrackVibClient(args.server, _key(args)) as c:
                rows = c.jobs(state=args.state)
        except ServiceError as exc:
            print(f"trackvib: error: {exc}", file=sys.stderr)
            return 2
        except (httpx.HTTPError, OSError, ValueError, KeyError, TypeError) as exc:  # connection, TLS, timeout; an answer not of a TrackVib server
            print(f"trackvib: error: cannot reach {args.server}: {exc}", file=sys.stderr)
            return 3
    else:
        from backend.api.schemas import JobOut
        from backend.jobs.store import Store
        s = _settings(args)
        rows = [JobOut.of(j).model_dump() for j in Store(s.database_url).list(state=args.state, limit=args.limit)]
    if args.json:
        print(json.dumps(rows, indent=1))
        return 0
    for j in rows:
        print(f"{j['id']}  {j['state']:<11} {100 * j['progress']:5.1f} %  {j['kind']:<12} {j['created_at'][:19]}  {j['name']}  {j['message'][:60]}")
    return 0


def _key(args):
    return getattr(args, "api_key", None) or os.environ.get("TRACKVIB_API_KEY")


def _usage(msg: str) -> int:
    print(f"trackvib submit: error: {msg}", file=sys.stderr)
    return 2


class _Reports:
    """The ``--junit`` and ``--json`` files of a submit, written once whatever the outcome."""

    def __init__(self, args):
        self.junit, self.json, self.t0 = args.junit, args.json_report, time.monotonic()

    def write(self, code: int, job: dict | None = None, gates: list | None = None, error: str = "") -> int:
        from backend.client import junit_xml
        gates = gates or []
        secs = time.monotonic() - self.t0
        for path, text in ((self.junit, lambda: junit_xml(job, gates, error, secs)),
                           (self.json, lambda: json.dumps({
                               "exit_code": code, "passed": code == 0, "error": error, "seconds": round(secs, 3),
                               "job": None if job is None else {k: job.get(k) for k in
                                                                ("id", "name", "kind", "state", "message", "metrics")},
                               "gates": gates}, indent=1, allow_nan=False, default=str))):
            if path:
                p = Path(path)
                try:
                    p.parent.mkdir(parents=True, exist_ok=True)
                    p.write_text(text())
                except OSError as exc:
                    print(f"trackvib submit: error: cannot write {p}: {exc}", file=sys.stderr)
                    code = code or 2
        return code


def cmd_submit(args) -> int:
    from backend.client import ServiceError, TrackVibClient, evaluate_gates, metric_values, parse_gate
    if args.scenario and args.preset:
        return _usage(f"give a scenario file or --preset, not both (got {args.scenario!r} and --preset {args.preset!r})")
    if not args.scenario and not args.preset:
        return _usage("give a scenario file or --preset NAME (see 'trackvib presets')")
    if not (args.timeout > 0):
        return _usage(f"--timeout: must be a positive number of seconds, not {args.timeout:g}")
    try:
        for g in args.fail_if:
            parse_gate(g)
    except ValueError as exc:
        return _usage(str(exc))
    wait = args.wait or bool(args.fail_if or args.junit or args.json_report or args.out)
    reports = _Reports(args)
    scenario = None
    if not args.preset:
        from backend.cli_core import UserError, load_scenario
        try:
            scenario = load_scenario(args.scenario).model_dump(mode="json")
        except (UserError, ValueError, OSError) as exc:
            print(f"trackvib: error: {exc}", file=sys.stderr)
            return reports.write(2, error=str(exc))
    job = None
    try:
        with TrackVibClient(args.server, _key(args), timeout=60) as c:
            job = c.submit(scenario, preset=args.preset, use_cache=args.use_cache, name=args.name or "")
            print(f"submitted job {job['id']} ({job['kind']}){' [cached]' if job.get('cached') else ''}", file=sys.stderr)
            if not wait:
                print(job["id"])
                return 0
            try:
                job = c.wait(job["id"], timeout=args.timeout)
            except KeyboardInterrupt:
                if not args.detach:
                    c.cancel(job["id"])
                    print(f"trackvib: interrupted; cancelled job {job['id']} on the server", file=sys.stderr)
                else:
                    print(f"trackvib: interrupted; job {job['id']} left running on the server (--detach)", file=sys.stderr)
                return reports.write(130, job, error="interrupted")
            if job["state"] not in ("succeeded", "failed", "cancelled"):
                if args.detach:
                    msg = (f"job {job['id']} still {job['state']} after {args.timeout:g} s; left running on the server "
                           f"(--detach): follow it with `trackvib jobs --server {args.server}`")
                else:
                    job = c.cancel(job["id"])
                    msg = (f"job {job['id']} still running after {args.timeout:g} s; cancelled it on the server "
                           "(--detach leaves it running)")
                print(f"trackvib: error: {msg}", file=sys.stderr)
                return reports.write(3, job, error=msg)
            if args.out and job["state"] == "succeeded":
                out = Path(args.out)
                c.download(job["id"], out / "result.json", "json")
                c.download(job["id"], out / "metrics.csv", "csv")
                print(f"wrote {out}/result.json, {out}/metrics.csv", file=sys.stderr)
    except ServiceError as exc:
        msg = f"the server refused: {exc}"
        if exc.status == 401:
            msg += " (set TRACKVIB_API_KEY or --api-key; an administrator creates keys with `trackvib users add NAME`)"
        print(f"trackvib: error: {msg}", file=sys.stderr)
        return reports.write(2 if 400 <= exc.status < 500 else 3, job, error=msg)
    except Exception as exc:  # connection refused, timeouts
        msg = f"cannot reach {args.server}: {type(exc).__name__}: {exc}"
        print(f"trackvib: error: {msg}", file=sys.stderr)
        return reports.write(3, job, error=msg)
    if job["state"] != "succeeded":
        print(f"job {job['id']} {job['state']}: {job['message']}", file=sys.stderr)
        if job.get("error"):
            print(job["error"], file=sys.stderr)
        return reports.write(1, job, error=job.get("error") or job["message"])
    for k, v in metric_values(job["metrics"]).items():
        print(f"  {k:<48} {v}")
    rows = evaluate_gates(job["metrics"], args.fail_if)
    failures = [r["message"] for r in rows if not r["passed"]]
    for f in failures:
        print(f, file=sys.stderr)
    if failures:
        return reports.write(1, job, rows)
    print(f"job {job['id']} succeeded" + (f"; {len(args.fail_if)} gate(s) hold" if args.fail_if else ""), file=sys.stderr)
    return reports.write(0, job, rows)


def cmd_metrics(args) -> int:
    """The metric names an analysis produces, with unit and meaning (solvers/metrics.py)."""
    from solvers import metrics as M
    if args.kind and args.preset:
        print("trackvib metrics: error: give an analysis kind or --preset, not both", file=sys.stderr)
        return 2
    scenario = None
    if args.preset:
        from solvers.presets import get_preset
        try:
            scenario = get_preset(args.preset)
        except KeyError as exc:
            print(f"trackvib metrics: error: --preset: {exc.args[0]}", file=sys.stderr)
            return 2
        kinds = [scenario.analysis.kind]
    elif args.kind:
        if args.kind not in M.CATALOGUE:
            print(f"trackvib metrics: error: {args.kind!r} is not an analysis kind; kinds: {', '.join(M.kinds())}",
                  file=sys.stderr)
            return 2
        kinds = [args.kind]
    else:
        kinds = M.kinds()
    rows = [{"kind": k, **r} for k in kinds for r in M.describe(k, scenario)]
    if args.json:
        print(json.dumps(rows, indent=1, ensure_ascii=False))
        return 0
    for k in kinds:
        print(f"{k}:" + ("" if any(r["kind"] == k for r in rows) else "  (no metrics of its own)"))
        for r in rows:
            if r["kind"] == k:
                print(f"  {r['metric']:<56} {r['meaning']}")
    return 0


def _db_opts(p):
    p.add_argument("--data-dir", type=Path, default=None, help="data directory (TRACKVIB_DATA_DIR)")
    p.add_argument("--db-url", default=None, help="database URL (TRACKVIB_DB_URL)")


def add_commands(subparsers) -> None:
    """Add ``serve``, ``submit``, ``users`` and ``jobs`` to an argparse subparsers object."""
    p = subparsers.add_parser("serve", help="run the API with its job engine")
    _db_opts(p)
    p.add_argument("--host", default=None, help="bind address (default 127.0.0.1; elsewhere requires API keys)")
    p.add_argument("--port", type=int, default=None, help="port (default 8000)")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default 2)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address (DASK_SCHEDULER_ADDRESS); default: embedded")
    p.add_argument("--log-level", default="warning")
    p.set_defaults(func=cmd_serve)

    p = subparsers.add_parser("submit", help="submit a scenario to a server, wait, gate on the result (CI)")
    p.add_argument("scenario", nargs="?", help="scenario JSON file")
    p.add_argument("--preset", help="submit a preset instead of a file")
    p.add_argument("--server", default=os.environ.get("TRACKVIB_SERVER", "http://127.0.0.1:8000"),
                   help="server URL (TRACKVIB_SERVER; default http://127.0.0.1:8000)")
    p.add_argument("--api-key", default=None, help="API key (or TRACKVIB_API_KEY)")
    p.add_argument("--wait", action="store_true", help="wait for the job to end (implied by --fail-if, --junit, --json, --out)")
    p.add_argument("--timeout", type=float, default=3600.0,
                   help="longest wait [s]; then the job is cancelled on the server (exit 3) unless --detach")
    p.add_argument("--detach", action="store_true", help="on --timeout or Ctrl-C leave the job running on the server")
    p.add_argument("--junit", default=None, metavar="FILE", help="write a JUnit XML report (the job and each gate a test case)")
    p.add_argument("--json", dest="json_report", default=None, metavar="FILE",
                   help="write a JSON report: exit code, job, metrics, each gate's value and verdict")
    p.add_argument("--fail-if", action="append", default=[], metavar="'METRIC OP LIMIT'",
                   help="exit 1 when the comparison holds, e.g. 'sleeper.max_peak [m/s^2] > 0.5' (repeatable)")
    p.add_argument("--out", default=None, help="download result.json and metrics.csv here")
    p.add_argument("--use-cache", action="store_true", help="reuse an earlier identical job's result")
    p.add_argument("--name", default=None, help="job label")
    p.set_defaults(func=cmd_submit)

    p = subparsers.add_parser("metrics", help="list the metric names an analysis produces (unit, meaning), for --fail-if")
    p.add_argument("kind", nargs="?", help="analysis kind (default: every kind)")
    p.add_argument("--preset", help="the preset's analysis, with its sensor names in the metric names")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_metrics)

    p = subparsers.add_parser("users", help="manage API users")
    us = p.add_subparsers(dest="users_command", required=True)
    a = us.add_parser("add", help="create a user and print a new API key once")
    a.add_argument("name")
    _db_opts(a)
    a.set_defaults(func=cmd_users_add)
    a = us.add_parser("list", help="list users")
    _db_opts(a)
    a.set_defaults(func=cmd_users_list)

    p = subparsers.add_parser("jobs", help="list jobs (from the database, or --server)")
    _db_opts(p)
    p.add_argument("--server", default=None)
    p.add_argument("--api-key", default=None)
    p.add_argument("--state", default=None)
    p.add_argument("--limit", type=int, default=50)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_jobs)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="trackvib")
    add_commands(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
