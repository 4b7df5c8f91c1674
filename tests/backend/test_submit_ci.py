"""The README's CI section end to end against a key-protected server (issue 16):
``trackvib users add`` prints a key, ``TRACKVIB_API_KEY`` carries it, ``trackvib submit`` waits,
gates, writes JUnit and JSON reports; ``--timeout`` cancels the job on the server unless
``--detach``; usage errors exit 2 before anything is sent.

One real ``trackvib serve`` (embedded LocalCluster, the job double of conftest), so slow.
"""
from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET

import httpx
import pytest

from conftest import ROOT, base_scenario, child_env

#: Every test here runs the CLI in subprocesses (2-3 CPU-s each: the CLI imports the solvers);
#: the two without a server took 6.9 and 3.2 CPU-s of the fast tier (TRACKVIB_TEST_TIMELINE,
#: issue 17), so the whole file is in the slow tier, which ``make test`` runs.
pytestmark = pytest.mark.slow


def _cli(args, env, timeout=120):
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_usage_errors_exit_2_before_anything_is_sent(tmp_path):
    env = child_env()
    sc = tmp_path / "s.json"
    sc.write_text("{}")
    for argv, text in ((["submit"], "give a scenario file or --preset"),
                       (["submit", str(sc), "--preset", "solares-feve"], "not both"),
                       (["submit", "--preset", "solares-feve", "--timeout", "0"], "--timeout")):
        r = _cli([*argv, "--server", "http://127.0.0.1:9"], env)
        assert r.returncode == 2 and text in r.stderr and "Traceback" not in r.stderr, (argv, r.stderr)


def test_readme_ci_flow_with_keys_reports_and_timeout(server_factory, tmp_path):
    data = tmp_path / "data"
    env = child_env(TRACKVIB_DATA_DIR=data)
    r = _cli(["users", "add", "ci"], env)
    assert r.returncode == 0, r.stderr
    key = r.stdout.strip()
    srv = server_factory(TRACKVIB_DATA_DIR=data, TRACKVIB_REQUIRE_KEYS="true", TRACKVIB_WORKERS=1).start()
    ci = {**env, "TRACKVIB_API_KEY": key, "TRACKVIB_SERVER": srv.url}
    sc = tmp_path / "sc.json"
    sc.write_text(json.dumps(base_scenario(steps=2, dt=0.01)))
    slow = tmp_path / "slow.json"
    slow.write_text(json.dumps(base_scenario(steps=400, dt=0.05)))
    junit, report = tmp_path / "rep" / "junit.xml", tmp_path / "rep" / "gates.json"

    # without the key: 401 explained, exit 2
    r = _cli(["submit", str(sc), "--wait"], {**ci, "TRACKVIB_API_KEY": ""})
    assert r.returncode == 2 and "users add" in r.stderr, r.stderr

    # a holding and a tripping gate: exit 1; both reports say which
    r = _cli(["submit", str(sc), "--fail-if", "peak [m/s^2] > 10", "--fail-if", "peak > 5",
              "--junit", str(junit), "--json", str(report)], ci)
    assert r.returncode == 1 and "gate failed: peak [m/s^2] = 7.5 > 5" in r.stderr, r.stderr
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite.get("tests") == "3" and suite.get("failures") == "1"
    cases = {c.get("name"): c for c in suite.findall("testcase")}
    assert cases["peak > 5"].find("failure") is not None and cases["peak [m/s^2] > 10"].find("failure") is None
    rep = json.loads(report.read_text())
    assert rep["exit_code"] == 1 and rep["job"]["state"] == "succeeded"
    assert [g["passed"] for g in rep["gates"]] == [True, False] and rep["gates"][1]["value"] == 7.5

    # --timeout: the job is cancelled on the server (exit 3); with --detach it is left running
    r = _cli(["submit", str(slow), "--wait", "--timeout", "2", "--junit", str(junit)], ci)
    assert r.returncode == 3 and "cancelled it on the server" in r.stderr, r.stderr
    jid = r.stderr.split("submitted job ")[1].split()[0]
    h = {"X-API-Key": key}
    j = httpx.get(f"{srv.url}/api/v1/jobs/{jid}", params={"wait": 20}, headers=h).json()
    assert j["cancel_requested"] and j["state"] == "cancelled", j
    assert ET.parse(junit).getroot().find("testsuite").get("failures") == "1"
    r = _cli(["submit", str(slow), "--wait", "--timeout", "1", "--detach"], ci)
    assert r.returncode == 3 and "left running on the server (--detach)" in r.stderr, r.stderr
    jid = r.stderr.split("submitted job ")[1].split()[0]
    j = httpx.get(f"{srv.url}/api/v1/jobs/{jid}", headers=h).json()
    assert not j["cancel_requested"] and j["state"] in ("queued", "running")
    httpx.delete(f"{srv.url}/api/v1/jobs/{jid}", headers=h)


def test_serve_on_a_taken_port_says_so_at_once(tmp_path):
    """The bind is checked before the app and its LocalCluster start (issue 16: ~13 s)."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        r = _cli(["serve", "--port", str(port), "--data-dir", str(tmp_path / "d")], child_env(), timeout=60)
    assert r.returncode == 2 and f"cannot listen on 127.0.0.1:{port}" in r.stderr and "in use" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "d").exists(), "the app started (its lifespan makes the data dir) before the bind failed"
