"""The README's `trackvib diagnose` line runs as printed on examples/diagnosis/ (issue 10).

The command is read from the README itself (continuation lines joined, the trailing comment
dropped), only its --out folder is redirected to a temporary one; it must exit 0, print a
verdict, and write the result. It runs the whole diagnosis (~1–2 min): slow tier.
"""
import json
import os
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: the longest single test of the suite: handed to a worker first (tests/conftest.py)
XDIST_FIRST = True


def _readme_command() -> list[str]:
    text = (ROOT / "README.md").read_text()
    lines = text.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("trackvib diagnose "))
    cmd = ""
    while True:
        part = lines[i].split("#", 1)[0].rstrip()
        cont = part.endswith("\\")
        cmd += part.rstrip("\\") + " "
        if not cont:
            break
        i += 1
    return shlex.split(cmd)


def test_the_readme_line_names_files_that_exist():
    args = _readme_command()
    files = [a for a in args if a.startswith("examples/")]
    assert len(files) >= 4, args
    for f in files:
        assert (ROOT / f).is_file(), f


_RUN: dict = {}


def _run_readme(tmp_path_factory):
    if "info" not in _RUN:
        args = _readme_command()
        out = tmp_path_factory.mktemp("readme") / "diag"
        args[args.index("--out") + 1] = str(out)
        exe = Path(sys.executable).with_name("trackvib")
        try:
            p = subprocess.run([str(exe), *args[1:]], cwd=ROOT, capture_output=True, text=True, timeout=900,
                               env={**os.environ, "PYTHONPATH": str(ROOT)})
        except subprocess.TimeoutExpired as exc:  # kept: the second test must not run the diagnosis again
            _RUN.update(timeout=exc, info=None)
        else:
            _RUN.update(p=p, info=json.loads((out / "result.json").read_text())["info"] if p.returncode == 0 else None)
    if "timeout" in _RUN:
        pytest.fail(f"the README's diagnose line did not finish in {_RUN['timeout'].timeout} s")
    return _RUN["p"], _RUN["info"]


@pytest.mark.slow
def test_the_readme_diagnose_line_runs_as_printed(tmp_path_factory):
    p, info = _run_readme(tmp_path_factory)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "verdict:" in p.stdout and "Traceback" not in p.stderr
    assert info["verdict"] in ("explained", "none", "unexplained")


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="issue 10 known gap: at 6.9/8.3 m/s with a 0.25 m survey the flat "
                   "is not fitted, and spectral shapers (sensor_bandwidth, layer_damping) absorb its "
                   "spectrum with ~22-24 % validated gain")
def test_the_readme_example_names_its_hidden_flat(tmp_path_factory):
    p, info = _run_readme(tmp_path_factory)
    truth = json.loads((ROOT / "examples/diagnosis/truth.json").read_text())
    assert info["causes"][0] == truth["hidden"], (info["causes"], info.get("verdict_reasons"))
