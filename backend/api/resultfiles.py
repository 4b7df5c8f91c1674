"""Stored results read lazily; shared by the job routes and the signal analysis
(:mod:`backend.api.signal`). The min/max decimation is :func:`solvers.signals.display.decimate_minmax`."""
from __future__ import annotations

import threading
from pathlib import Path as FsPath

import numpy as np
from fastapi import HTTPException

from solvers.results import Result, SeriesMeta
from solvers.signals.display import decimate_minmax  # noqa: F401 (re-exported)

from ..core import jsontext


#: npy headers are parsed with ``ast.literal_eval``; CPython 3.11's AST constructor keeps its
#: recursion depth in shared state, and two request threads parsing at once can fail with
#: "SystemError: AST constructor recursion depth mismatch" (python/cpython#106905; seen in a
#: fresh-clone CI run: a series request of the job page got a 500 and its plot never came).
#: Array reads of the request threads go through this lock.
NPY_READ_LOCK = threading.Lock()


class ResultFiles:
    """A stored result read lazily: the manifest, and single arrays on demand (a result can
    hold hundreds of MB of arrays; a series request needs two of them)."""

    def __init__(self, d: FsPath):
        self.dir = d
        try:
            with open(d / "manifest.json") as fh:
                self.manifest = jsontext.loads(fh.read())  # json.load's result (backend/core/jsontext.py)
            self.npz = np.load(d / "arrays.npz", allow_pickle=False)
        except FileNotFoundError:
            raise HTTPException(410, f"job {d.name}: result files are missing") from None
        self.names = list(self.npz.files)
        self.meta = {m["name"]: SeriesMeta(**m) for m in self.manifest.get("series", [])}

    @property
    def result(self) -> Result:
        """The manifest as a :class:`Result` (without arrays): older manifests' forms are converted."""
        return Result.model_validate(self.manifest)

    def array(self, name: str) -> np.ndarray:
        with NPY_READ_LOCK:
            return self.npz[name]

    def shape(self, name: str) -> tuple:
        """Shape from the .npy header only (no decompression of the data)."""
        with NPY_READ_LOCK, self.npz.zip.open(name + ".npy") as fh:
            major, _ = np.lib.format.read_magic(fh)
            read = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
            shape, _, _ = read(fh)
        return tuple(shape)

    def close(self) -> None:
        self.npz.close()
