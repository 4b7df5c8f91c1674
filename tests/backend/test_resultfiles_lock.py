"""Array reads of the request threads are serialised (backend.api.resultfiles.NPY_READ_LOCK):
npy headers are parsed with ast.literal_eval, and CPython 3.11's AST constructor fails under
concurrent use ("SystemError: AST constructor recursion depth mismatch", python/cpython#106905;
a fresh-clone CI run lost a job page's plot to it). The race itself is too rare to provoke in a
test; this checks that a read waits for the lock, which is what prevents it."""
from __future__ import annotations

import json
import threading

import numpy as np

from backend.api.resultfiles import NPY_READ_LOCK, ResultFiles


def test_array_and_shape_reads_wait_for_the_npy_lock(tmp_path):
    np.savez(tmp_path / "arrays.npz", a=np.arange(5.0))
    (tmp_path / "manifest.json").write_text(json.dumps({"series": []}))
    rf = ResultFiles(tmp_path)
    got = {}
    for what, call in (("array", lambda: rf.array("a")), ("shape", lambda: rf.shape("a"))):
        with NPY_READ_LOCK:
            th = threading.Thread(target=lambda w=what, c=call: got.__setitem__(w, c()), daemon=True)
            th.start()
            th.join(0.5)
            assert th.is_alive() and what not in got, f"{what} read while another thread held the lock"
        th.join(5)
        assert what in got
    assert got["shape"] == (5,) and np.array_equal(got["array"], np.arange(5.0))
    rf.close()
