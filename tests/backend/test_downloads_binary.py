"""Arrays as npz and HDF5 downloads, and the Python client's numpy arrays (issue 16: the
client downloaded everything as JSON, 17.8 MB for the default preset)."""
from __future__ import annotations

import io
import json

import h5py
import numpy as np
import pytest

from backend.client import ServiceError, TrackVibClient
from conftest import base_scenario, wait_job


@pytest.fixture(scope="module")
def done(app_env):
    c, A = app_env["client"], app_env["alice"]
    jid = c.post("/api/v1/jobs", json={"scenario": base_scenario(steps=2, dt=0.01, n=5000)}, headers=A).json()["id"]
    assert wait_job(c, jid, A)["state"] == "succeeded"
    return c, A, jid


def test_npz_is_the_stored_arrays_and_smaller_than_json(done):
    c, A, jid = done
    r = c.get(f"/api/v1/jobs/{jid}/download", params={"format": "npz"}, headers=A)
    assert r.status_code == 200 and r.headers["content-type"] == "application/octet-stream"
    z = np.load(io.BytesIO(r.content), allow_pickle=False)
    full = c.get(f"/api/v1/jobs/{jid}/download", params={"format": "json"}, headers=A)
    arrays = full.json()["arrays"]
    assert set(z.files) == set(arrays)
    for k in z.files:  # the same values as the JSON download, bit for bit
        np.testing.assert_array_equal(z[k], np.asarray(arrays[k], dtype=z[k].dtype))
    assert len(r.content) < len(full.content) / 3
    one = np.load(io.BytesIO(c.get(f"/api/v1/jobs/{jid}/download", params={"format": "npz", "series": "a"},
                                   headers=A).content))
    assert one.files == ["a"] and one["a"].max() == 7.5


def test_hdf5_has_units_and_the_manifest(done):
    c, A, jid = done
    r = c.get(f"/api/v1/jobs/{jid}/download", params={"format": "hdf5"}, headers=A)
    assert r.status_code == 200
    with h5py.File(io.BytesIO(r.content), "r") as h5:
        assert h5["a"].attrs["unit"] == "m/s^2" and h5["a"][()].max() == 7.5
        assert {m["key"]: m["value"] for m in json.loads(h5.attrs["metrics"])}["peak [m/s^2]"] == 7.5


def test_unknown_series_is_404_naming_it(done):
    c, A, jid = done
    r = c.get(f"/api/v1/jobs/{jid}/download", params={"format": "npz", "series": "a,nope"}, headers=A)
    assert r.status_code == 404 and "nope" in r.json()["detail"]


def test_python_client_returns_numpy_arrays(done):
    c, A, jid = done
    tv = TrackVibClient("http://testserver")
    tv.http.close()
    tv.http = c  # the in-process app (TestClient is an httpx.Client)
    c.headers.update(A)
    try:
        arrs = tv.arrays(jid)
        assert isinstance(arrs["a"], np.ndarray) and arrs["a"].dtype == float and arrs["a"].size == 5000
        assert list(tv.arrays(jid, ["a"])) == ["a"]
        with pytest.raises(ServiceError) as e:
            tv.arrays(jid, ["nope"])
        assert e.value.status == 404
    finally:
        for k in A:
            c.headers.pop(k, None)
