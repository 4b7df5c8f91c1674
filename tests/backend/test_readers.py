"""Measured-data model (solvers.timeseries) and format readers (backend.io).

Reference signal of every tests/data file (tests/data/make_files.py, README.md): a 100 Hz sine
of amplitude 0.5 g, fs = 2048 Hz, 512 samples, t0 = 0. Truth in SI: amplitude
0.5 * 9.80665 = 4.903325 m/s^2 (g_n exact by definition, CGPM 1901).
"""
from __future__ import annotations

import io
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from backend.io import (
    FORMATS,
    MeasurementError,
    UnitError,
    check_size,
    detect_format,
    is_csv,
    is_hdf5,
    is_mat,
    is_tdms,
    is_uff,
    is_wav,
    read_measurement,
    read_profile,
)
from solvers.timeseries import G_N, RailProfile, TimeSeries, convert_to_si, parse_unit

DATA = Path(__file__).resolve().parents[1] / "data"
FS, N, F0, AMP = 2048.0, 512, 100.0, 0.5 * G_N


def load(name: str) -> bytes:
    return (DATA / name).read_bytes()


def truth() -> np.ndarray:
    return AMP * np.sin(2 * np.pi * F0 * np.arange(N) / FS)


# file, format, extra kwargs, tolerance on max|a - truth| / AMP, tolerance on fs (relative).
# Why each tolerance:
#  - binary float64 storage (mat, h5, tdms, binary UFF values): only the float64 product by
#    g_n, 1e-12.
#  - CSV '%.9e' values: relative rounding 5e-10 -> 1e-9; times '%.9f' s (or '%12.6f' ms):
#    +-5e-10 s over a 0.2495 s span -> fs within 4e-9 -> 1e-8.
#  - semicolon file: values '%.9f' g, absolute 5e-10 g on 0.5 g -> 1e-9; fs from '# fs: 2048'.
#  - UFF ASCII: values '%20.11e' -> 1e-10; the abscissa increment is a Fortran E13.5 field
#    (6 significant digits: 4.88281e-04 for 4.8828125e-04), relative <= 1.02e-6 -> 1.1e-6 on fs.
#  - WAV int16: full scale 2 g, rounding to 1/32768 of full scale: |error| <= 2/65536 g
#    = 6.1e-5 of the 0.5 g amplitude -> 6.2e-5.
CASES = [
    ("sine_comma.csv", "csv", {}, 1e-9, 1e-8),
    ("sine_semicolon.txt", "csv", {}, 1e-9, 1e-15),
    ("sine_whitespace.txt", "csv", {}, 1e-9, 1e-8),
    ("sine_v5.mat", "mat", {}, 1e-12, 1e-15),
    ("sine_v73.mat", "mat", {}, 1e-12, 1e-15),
    ("sine_ascii.uff", "uff58", {}, 1e-10, 1.1e-6),
    ("sine_binary.uff", "uff58", {}, 1e-12, 1.1e-6),
    ("sine.tdms", "tdms", {}, 1e-12, 1e-15),
    ("sine_int16.wav", "wav", {"unit": "g", "calibration": 2.0}, 6.2e-5, 1e-15),
    ("sine.h5", "hdf5", {}, 1e-12, 1e-15),
]


# ---------------------------------------------------------------------------------------
# Round trips
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("name,fmt,kw,tol_a,tol_fs", CASES, ids=[c[0] for c in CASES])
def test_round_trip_sine_in_g_read_back_in_si(name, fmt, kw, tol_a, tol_fs):
    b = load(name)
    assert detect_format(b, name) == fmt
    series = read_measurement(b, name, **kw)
    s = series[0]
    assert s.quantity == "acceleration" and s.unit == "m/s^2"
    assert s.n_samples == N and s.t0 == pytest.approx(0.0, abs=1e-12)
    assert abs(s.fs - FS) / FS <= tol_fs
    err = np.max(np.abs(s.data - truth())) / AMP
    assert err <= tol_a, f"max error {err:.3g} of amplitude"
    # amplitude from the RMS over 25 whole periods: A = sqrt(2) * rms
    assert math.sqrt(2 * np.mean(s.data ** 2)) == pytest.approx(AMP, rel=max(tol_a, 1e-12))
    assert s.source.file_name == name and s.source.format == fmt
    assert s.source.conversion_factor == pytest.approx(G_N if fmt != "wav" else 2.0 * G_N)
    assert s.source.history[0].name == "read"
    assert s.source.history[-1].name == "convert_to_si"


def test_csv_second_channel_in_si_needs_no_conversion():
    s = read_measurement(load("sine_comma.csv"), "sine_comma.csv", channel="a2")
    assert len(s) == 1 and s[0].channel == "a2"
    assert s[0].source.original_unit == "m/s^2" and s[0].source.conversion_factor == 1.0
    assert np.max(np.abs(s[0].data - truth())) / AMP < 1e-9


def test_semicolon_file_reads_two_channels_and_sign():
    a1, a2 = read_measurement(load("sine_semicolon.txt"), "sine_semicolon.txt")
    assert (a1.channel, a2.channel) == ("a1", "a2")
    np.testing.assert_allclose(a2.data, -a1.data, rtol=0, atol=1e-12)


def test_tdms_channel_by_bare_name_and_unknown_channel_lists_names():
    b = load("sine.tdms")
    assert read_measurement(b, "x.tdms", channel="a1")[0].channel == "accel/a1"
    with pytest.raises(MeasurementError, match=r"x\.tdms: channel 'zz' not found.*accel/a1"):
        read_measurement(b, "x.tdms", channel="zz")


def test_is_functions_accept_path_and_bytes():
    checks = {is_csv: "sine_comma.csv", is_mat: "sine_v5.mat", is_uff: "sine_ascii.uff",
              is_tdms: "sine.tdms", is_wav: "sine_int16.wav", is_hdf5: "sine.h5"}
    for fn, name in checks.items():
        assert fn(DATA / name) and fn(load(name)), name
    assert not is_wav(load("sine.tdms")) and not is_tdms(load("sine_int16.wav"))
    assert not is_csv(load("sine_v5.mat"))
    assert is_hdf5(load("sine_v73.mat")) and detect_format(load("sine_v73.mat")) == "mat"


def test_timeseries_json_round_trip_is_exact():
    s = read_measurement(load("sine_v5.mat"), "sine_v5.mat")[0]
    d = json.loads(json.dumps(s.to_dict()))
    assert isinstance(d["data"], list)
    s2 = TimeSeries.from_dict(d)
    assert s2 == s
    assert s2 != s.with_step("scale", data=2 * s.data, factor=2.0)
    np.testing.assert_array_equal(s2.data, s.data)


def test_profile_csv():
    p = read_profile(load("profile.csv"), "profile.csv")
    assert isinstance(p, RailProfile)
    assert p.n_points == 401 and p.length == pytest.approx(2.0)
    np.testing.assert_allclose(np.diff(p.position), 0.005, rtol=1e-9)
    # 20 um corrugation, values printed with 6 decimals in um -> 5e-13 m
    np.testing.assert_allclose(p.elevation, 20e-6 * np.sin(2 * np.pi * p.position / 0.1), atol=1e-12)
    assert p.source.original_unit == "um" and p.source.conversion_factor == 1e-6


# ---------------------------------------------------------------------------------------
# The model and units
# ---------------------------------------------------------------------------------------
def test_convert_to_si_factors():
    assert convert_to_si([1.0], "g", "acceleration")[1] == 9.80665
    for u in ("m/s^2", "m/s²", "M/S^2", "m s^-2", "m·s⁻²", "[m/s/s]", "ms-2"):
        assert parse_unit(u, "acceleration")[1:] == ("m/s^2", 1.0), u
    assert convert_to_si(2.0, "mm/s²", "acceleration")[1] == 1e-3
    assert convert_to_si(2.0, "cm/s^2", "acceleration")[1] == 1e-2
    assert convert_to_si(1.0, "mm/s", "velocity")[1] == 1e-3
    assert convert_to_si(1.0, "in/s", "velocity")[1] == 0.0254  # exact inch
    for u in ("µm", "μm", "um"):  # micro sign and Greek mu
        assert convert_to_si(1.0, u, "displacement")[1] == 1e-6
    assert convert_to_si(1.0, "mm", "displacement")[1] == 1e-3
    assert convert_to_si(3.0, "kN", "force")[0] == pytest.approx(3000.0)
    assert parse_unit("mN", "force")[2] == 1e-3 and parse_unit("MN", "force")[2] == 1e6
    v, _ = convert_to_si(np.array([1.0, -2.0]), "g", "acceleration")
    np.testing.assert_array_equal(v, [9.80665, -19.6133])


def test_unit_errors_say_how_to_declare():
    with pytest.raises(UnitError, match=r"unit.*missing.*'# unit: g'"):
        convert_to_si([1.0], None, "acceleration")
    with pytest.raises(UnitError, match=r"unknown acceleration unit 'furlong/s\^2'.*unit=\.\.\."):
        convert_to_si([1.0], "furlong/s^2", "acceleration")
    with pytest.raises(UnitError, match=r"'mm/s' is a velocity unit.*quantity='velocity'"):
        convert_to_si([1.0], "mm/s", "acceleration")
    assert issubclass(UnitError, ValueError) and issubclass(MeasurementError, ValueError)


def _ts(**kw):
    base = {"channel": "a", "quantity": "acceleration", "unit": "m/s^2", "fs": 100.0,
            "data": [0.0, 1.0]}
    base.update(kw)
    return TimeSeries(**base)


@pytest.mark.parametrize("kw,field,text", [
    ({"fs": 0.0}, "fs", "positive"),
    ({"fs": -5.0}, "fs", "positive"),
    ({"data": [1.0, float("nan"), 2.0]}, "data", "non-finite.*index 1"),
    ({"data": [1.0]}, "data", "at least 2"),
    ({"unit": "g"}, "unit", "must be 'm/s\\^2'"),
    ({"quantity": "pressure"}, "quantity", ""),
])
def test_timeseries_validation_names_the_field(kw, field, text):
    with pytest.raises(ValueError, match=rf"(?s){field}.*{text}"):
        _ts(**kw)


def test_timeseries_time_vector_and_duration():
    s = _ts(fs=4.0, t0=1.5, data=[0, 1, 2, 3, 4, 5, 6, 7])
    np.testing.assert_allclose(s.t, 1.5 + np.arange(8) / 4.0)
    assert s.duration == 2.0  # N / fs
    with pytest.raises(ValueError):
        s.data[0] = 1.0  # read-only array: the model is frozen


def test_rail_profile_validation():
    with pytest.raises(ValueError, match=r"position: must be strictly increasing; position\[2\] = 1.0 m"):
        RailProfile(position=[0.0, 1.0, 1.0], elevation=[0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"elevation: 2 elevations for 3 positions"):
        RailProfile(position=[0.0, 1.0, 2.0], elevation=[0.0, 0.0])
    with pytest.raises(ValueError, match=r"elevation: 1 non-finite value"):
        RailProfile(position=[0.0, 1.0, 2.0], elevation=[0.0, float("nan"), 0.0])
    p = RailProfile(position=[0.0, 0.3, 1.0], elevation=[0.0, 1e-6, 0.0])  # non-uniform spacing is fine
    d = json.loads(json.dumps(p.to_dict()))
    assert set(d) == {"position", "elevation"}  # no source given: none written (scenario hashes unchanged)
    assert RailProfile.from_dict(d).length == 1.0


def test_rail_profile_old_names_load_with_a_deprecation_warning():
    """x/z, the readers' names before the one profile model: scenario JSON and stored uploads
    written with them still load, to the same profile; a user's JSON gets a DeprecationWarning."""
    new = RailProfile(position=[0.0, 0.3, 1.0], elevation=[0.0, 1e-6, 0.0])
    with pytest.warns(DeprecationWarning, match=r"'x' and 'z' are deprecated names; write 'position' and 'elevation'"):
        old = RailProfile.model_validate({"x": [0.0, 0.3, 1.0], "z": [0.0, 1e-6, 0.0]})
    assert old == new and old.to_dict() == new.to_dict()
    with pytest.warns(DeprecationWarning, match=r"'z' are deprecated"):
        assert RailProfile(position=[0.0, 0.3, 1.0], z=[0.0, 1e-6, 0.0]) == new  # one old name
    with pytest.warns(DeprecationWarning, match=r"RailProfile.z is deprecated; use RailProfile.elevation"):
        assert new.z[1] == 1e-6  # code reading the old attribute names still works
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # stored data TrackVib wrote itself: no warning
        assert RailProfile.from_dict({"x": [0.0, 0.3, 1.0], "z": [0.0, 1e-6, 0.0], "source": {}}).position[1] == 0.3
    with pytest.raises(ValueError, match=r"position: given twice, as 'position' and as its deprecated name 'x'"):
        RailProfile.from_dict({"x": [0.0, 1.0], "position": [0.0, 1.0], "elevation": [0.0, 0.0]})
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match=r"position: must be strictly increasing"):
        RailProfile.model_validate({"x": [0.0, 2.0, 1.0], "z": [0.0, 0.0, 0.0]})  # old names, same checks


# ---------------------------------------------------------------------------------------
# Bad input
# ---------------------------------------------------------------------------------------
def csv(text: str) -> bytes:
    return text.encode()


def test_empty_file():
    for name in ("a.csv", "a.mat", "a.tdms"):
        with pytest.raises(MeasurementError, match=rf"{name}: the file is empty \(0 bytes\)"):
            read_measurement(b"", name)


def test_unknown_format():
    blob = bytes(range(256)) * 4
    with pytest.raises(MeasurementError, match=r"blob\.xyz: unknown file format; supported"):
        read_measurement(blob, "blob.xyz")


BINARY = ["sine_v5.mat", "sine_v73.mat", "sine_ascii.uff", "sine_binary.uff", "sine.tdms",
          "sine_int16.wav", "sine.h5"]


@pytest.mark.parametrize("name", BINARY)
def test_truncated_file_is_refused_with_the_file_name(name):
    b = load(name)
    kw = {"unit": "g", "calibration": 2.0} if name.endswith(".wav") else {}
    for cut in (len(b) // 2, len(b) - 10):
        with pytest.raises(MeasurementError, match=rf"{name}: .*(truncated|corrupt)"):
            read_measurement(b[:cut], name, **kw)


@pytest.mark.parametrize("name", BINARY)
def test_corrupt_header_is_refused(name):
    b = load(name)
    kw = {"unit": "g", "calibration": 2.0} if name.endswith(".wav") else {}
    bad = b[:20] + b"\x00" * (len(b) - 20)  # magic kept, everything after zeroed
    with pytest.raises(MeasurementError, match=rf"{name}: "):
        read_measurement(bad, name, **kw)


@pytest.mark.parametrize("name", BINARY)
def test_no_parser_exception_leaks(name):
    """Cuts and byte flips at fixed places: only our ValueErrors (or a valid read) come out."""
    b = load(name)
    kw = {"unit": "g", "calibration": 2.0} if name.endswith(".wav") else {}
    rng = np.random.default_rng(0)
    variants = [b[:k] for k in np.linspace(1, len(b) - 1, 8).astype(int)]
    for _ in range(6):
        m = bytearray(b)
        pos = rng.integers(0, len(b), 16)
        for p in pos:
            m[p] = int(rng.integers(0, 256))
        variants.append(bytes(m))
    for v in variants:
        try:
            out = read_measurement(v, name, **kw)
        except (MeasurementError, UnitError) as exc:
            assert name in str(exc)
        else:
            assert all(np.isfinite(s.data).all() for s in out)


def test_nan_in_csv_names_line_and_column():
    text = "time [s],a [g]\n0,0.1\n0.001,nan\n0.002,0.3\n"
    with pytest.raises(MeasurementError, match=r"d\.csv: line 3, column 'a'.*NaN"):
        read_measurement(csv(text), "d.csv")


def test_missing_unit_csv():
    with pytest.raises(UnitError, match=r"d\.csv: column 'a'.*missing.*'# unit: g'"):
        read_measurement(csv("time [s],a\n0,1\n0.5,2\n1.0,3\n"), "d.csv")
    # the same file with a declared unit reads
    s = read_measurement(csv("time [s],a\n0,1\n0.5,2\n1.0,3\n"), "d.csv", unit="mm/s^2")[0]
    np.testing.assert_allclose(s.data, [1e-3, 2e-3, 3e-3])
    s = read_measurement(csv("# unit: g\ntime [s],a\n0,1\n0.5,2\n"), "d.csv")[0]
    assert s.source.original_unit == "g" and s.fs == 2.0


def test_missing_time_unit_and_missing_rate():
    with pytest.raises(UnitError, match=r"column 'time'.*time unit is missing.*'time \[s\]'"):
        read_measurement(csv("time,a [g]\n0,1\n1,2\n"), "d.csv")
    with pytest.raises(MeasurementError, match=r"no sample rate.*fs="):
        read_measurement(csv("a [g]\n1\n2\n3\n"), "d.csv")
    assert read_measurement(csv("a [g]\n1\n2\n3\n"), "d.csv", fs=10.0)[0].fs == 10.0


def test_missing_unit_wav_and_hdf5():
    with pytest.raises(UnitError, match=r"sine_int16\.wav: .*no physical unit.*calibration"):
        read_measurement(load("sine_int16.wav"), "sine_int16.wav")
    with pytest.raises(UnitError, match=r"calibration missing"):
        read_measurement(load("sine_int16.wav"), "sine_int16.wav", unit="g")
    import h5py

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        f.attrs["fs"] = 100.0
        f.create_dataset("a", data=np.arange(10.0))
        f.create_dataset("label", data="not numbers")  # string dataset: skipped, not read
    with pytest.raises(UnitError, match=r"x\.h5: channel 'a'.*unit is missing"):
        read_measurement(buf.getvalue(), "x.h5")
    s = read_measurement(buf.getvalue(), "x.h5", unit="g")
    assert [t.channel for t in s] == ["a"]


def test_inconsistent_column_lengths():
    with pytest.raises(MeasurementError, match=r"d\.csv: line 4: 1 values but the header has 2"):
        read_measurement(csv("time [s],a [g]\n0,1\n1,2\n2\n3,4\n"), "d.csv")
    with pytest.raises(MeasurementError, match=r"line 3, column 'b'.*empty value"):
        read_measurement(csv("a [g];b [g]\n1;2\n3;\n"), "d.csv", fs=1.0)


def test_too_few_samples():
    with pytest.raises(MeasurementError, match=r"d\.csv: .*at least 2"):
        read_measurement(csv("time [s],a [g]\n0,1\n"), "d.csv")
    with pytest.raises(MeasurementError, match=r"column 'a': too few samples \(1\)"):
        read_measurement(csv("a [g]\n1\n"), "d.csv", fs=5.0)


def test_non_uniform_time_names_the_line():
    rows = [f"{t},{t}" for t in (0.0, 0.001, 0.002, 0.00305, 0.004)]
    with pytest.raises(MeasurementError, match=r"non-uniform time step at line 5 \(data row 4\)"):
        read_measurement(csv("t [s],a [g]\n" + "\n".join(rows)), "d.csv")
    rows = [f"{t},{t}" for t in (0.0, 0.001, 0.002, 0.003005, 0.004)]  # 0.5 % jitter: accepted
    assert read_measurement(csv("t [s],a [g]\n" + "\n".join(rows)), "d.csv")[0].fs == \
        pytest.approx(1000.0)


def test_time_rounded_to_its_last_digit_is_not_non_uniform():
    """51.2 kHz with times to 1 us: steps of 19 or 20 us (+-2.6 %) are rounding, not jitter."""
    t = np.arange(200) / 51200.0
    text = "time [s],a [g]\n" + "\n".join(f"{x:.6f},0.1" for x in t)
    s = read_measurement(text.encode(), "r.csv")[0]
    # fs from the end points: (N-1) / (t[-1] - t[0]), t[-1] rounded by <= 0.5 us of 3.9 ms
    assert s.fs == pytest.approx(51200.0, rel=1.3e-4)
    t[100] += 2e-6  # a real 10 % jitter is still refused
    text = "time [s],a [g]\n" + "\n".join(f"{x:.6f},0.1" for x in t)
    with pytest.raises(MeasurementError, match=r"non-uniform time step at line 102"):
        read_measurement(text.encode(), "r.csv")


def test_time_in_ms_and_tab_delimiter():
    text = "time [ms]\tv [mm/s]\n0\t1\n0.5\t2\n1.0\t3\n"
    with pytest.raises(UnitError, match=r"'mm/s' is a velocity unit.*quantity='velocity'"):
        read_measurement(csv(text), "d.tsv")
    s = read_measurement(csv(text), "d.tsv", quantity=None)[0]
    assert s.quantity == "velocity" and s.unit == "m/s" and s.fs == pytest.approx(2000.0)


def test_declared_unit_or_fs_conflicting_with_file():
    b = load("sine_comma.csv")
    with pytest.raises(MeasurementError, match=r"unit='mm/s\^2' was passed but the file "
                                               r"declares 'g'"):
        read_measurement(b, "sine_comma.csv", unit="mm/s^2", channel="a1")
    with pytest.raises(MeasurementError, match=r"fs=1000\.0 Hz was passed but the file gives"):
        read_measurement(load("sine_v5.mat"), "sine_v5.mat", fs=1000.0)


def test_uff_without_unit_label_needs_unit():
    b = load("sine_ascii.uff").replace(b" g                   \n", b" NONE                \n", 1)
    with pytest.raises(UnitError, match=r"x\.uff: channel 'a1'.*unit is missing"):
        read_measurement(b, "x.uff")
    assert read_measurement(b, "x.uff", unit="g")[0].source.original_unit == "g"


def test_hdf5_external_storage_is_refused(tmp_path):
    """A dataset whose raw data lives in a server-side file must not be read."""
    import h5py

    secret = tmp_path / "secret.bin"
    secret.write_bytes(np.arange(8.0).tobytes())
    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        ds = f.create_dataset("a", shape=(8,), dtype="f8", external=[(str(secret), 0, 64)])
        ds.attrs["unit"], ds.attrs["fs"] = "g", 10.0
        f["elsewhere"] = h5py.ExternalLink(str(tmp_path / "other.h5"), "/x")
    with pytest.raises(MeasurementError, match=r"x\.h5: dataset '/a' stores its data in "
                                               r"external file"):
        read_measurement(buf.getvalue(), "x.h5")


def test_mat_decompression_bomb_guard(monkeypatch):
    import scipy.io

    from backend.io import matlab

    buf = io.BytesIO()
    scipy.io.savemat(buf, {"a": np.zeros(4096), "a_unit": "g", "fs": 100.0},
                     do_compression=True)
    assert len(buf.getvalue()) < 2000  # 32 KiB of zeros compress well
    assert read_measurement(buf.getvalue(), "z.mat")[0].n_samples == 4096
    monkeypatch.setattr(matlab, "MAX_DECOMPRESSED", 10_000)
    with pytest.raises(MeasurementError, match=r"z\.mat: a compressed variable expands"):
        read_measurement(buf.getvalue(), "z.mat")


def test_check_size():
    check_size(10, 100)
    with pytest.raises(MeasurementError, match=r"exceeds the size limit"):
        check_size(101, 100)
    with pytest.raises(MeasurementError, match=r"empty"):
        check_size(0, 100)


def test_registry_is_complete():
    assert set(FORMATS) == {"csv", "mat", "uff58", "tdms", "wav", "hdf5"}


# ---------------------------------------------------------------------------------------
# Further layouts of each format (built in memory; truth known by construction)
# ---------------------------------------------------------------------------------------
def test_mat_matrix_with_time_vector_and_per_variable_units():
    import scipy.io

    t = np.arange(200) / 500.0  # [s]
    acc = np.column_stack([np.sin(t), np.cos(t)])  # 200 x 2 matrix, g
    force = 1.5 * np.ones(200)  # kN
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"time": t, "acc": acc, "acc_unit": "g", "F": force,
                           "F_unit": "kN", "note": "run 3"})
    out = read_measurement(buf.getvalue(), "m.mat", quantity=None)
    by = {s.channel: s for s in out}
    assert set(by) == {"acc_1", "acc_2", "F"}
    assert by["acc_2"].fs == pytest.approx(500.0) and by["acc_2"].quantity == "acceleration"
    np.testing.assert_allclose(by["acc_2"].data, G_N * np.cos(t), rtol=1e-12)
    assert by["F"].quantity == "force" and by["F"].unit == "N"
    np.testing.assert_allclose(by["F"].data, 1500.0)
    with pytest.raises(UnitError, match=r"channel 'F'.*'kN' is a force unit"):
        read_measurement(buf.getvalue(), "m.mat")  # default quantity: acceleration


def test_mat_time_vector_length_mismatch():
    import scipy.io

    buf = io.BytesIO()
    scipy.io.savemat(buf, {"t": np.arange(10) / 10, "a": np.zeros(9), "unit": "g"})
    with pytest.raises(MeasurementError, match=r"variable 'a': 9 samples but the time vector "
                                               r"has 10"):
        read_measurement(buf.getvalue(), "m.mat")


def test_hdf5_time_dataset_in_ms():
    import h5py

    buf = io.BytesIO()
    with h5py.File(buf, "w") as f:
        g = f.create_group("run")
        td = g.create_dataset("time", data=5.0 + np.arange(100) * 0.25)  # ms
        td.attrs["unit"] = "ms"
        g.create_dataset("v", data=np.arange(100.0)).attrs["unit"] = "mm/s"
    s = read_measurement(buf.getvalue(), "t.h5", quantity="velocity")[0]
    assert s.channel == "run/v" and s.fs == pytest.approx(4000.0)
    assert s.t0 == pytest.approx(0.005) and s.data[10] == pytest.approx(0.010)


def test_uff_uneven_abscissa_and_several_channels(tmp_path):
    import pyuff

    t = np.arange(64) / 256.0
    p = tmp_path / "u.uff"
    for node, (unit, typ, amp) in enumerate([("m/s", 11, 2.0), ("N", 13, 3.0)], start=1):
        ds = pyuff.prepare_58(binary=0, func_type=1, rsp_node=node, rsp_dir=3, ref_node=0,
                              ref_dir=0, abscissa_spacing=0, abscissa_spec_data_type=17,
                              abscissa_axis_units_lab="s", ordinate_spec_data_type=typ,
                              ordinate_axis_units_lab=unit, orddenom_spec_data_type=0,
                              z_axis_spec_data_type=0, data=amp * np.sin(40 * t), x=t)
        pyuff.UFF(str(p)).write_sets([ds], mode="add")
    out = read_measurement(p.read_bytes(), "u.uff", quantity=None)
    assert [(s.channel, s.quantity) for s in out] == [("node1:3", "velocity"),
                                                        ("node2:3", "force")]
    # uneven abscissa stored as E13.5 (6 digits): fs within 1e-5
    assert out[0].fs == pytest.approx(256.0, rel=1e-5)
    np.testing.assert_allclose(out[1].data, 3.0 * np.sin(40 * t), atol=1e-10)


def test_tdms_without_increment_needs_fs():
    from nptdms import ChannelObject, TdmsWriter

    buf = io.BytesIO()
    with TdmsWriter(buf) as w:
        w.write_segment([ChannelObject("g", "a", np.arange(10.0),
                                       properties={"unit_string": "m/s^2"})])
    with pytest.raises(MeasurementError, match=r"channel 'g/a': no sample rate.*fs="):
        read_measurement(buf.getvalue(), "n.tdms")
    s = read_measurement(buf.getvalue(), "n.tdms", fs=50.0)[0]
    assert s.fs == 50.0 and s.source.conversion_factor == 1.0


def test_wav_stereo_float_and_uint8():
    from scipy.io import wavfile

    x = np.column_stack([np.linspace(-1, 1, 100), 0.5 * np.ones(100)]).astype(np.float32)
    buf = io.BytesIO()
    wavfile.write(buf, 1000, x)
    _, ch2 = read_measurement(buf.getvalue(), "s.wav", unit="mm/s", calibration=10.0,
                                quantity="velocity")
    assert ch2.channel == "ch2" and ch2.fs == 1000.0
    np.testing.assert_allclose(ch2.data, 0.5 * 10.0 * 1e-3, rtol=1e-7)
    buf = io.BytesIO()
    wavfile.write(buf, 8000, np.array([128, 192, 64, 255], dtype=np.uint8))
    s = read_measurement(buf.getvalue(), "u.wav", unit="g", calibration=1.0)[0]
    np.testing.assert_allclose(s.data / G_N, [0.0, 0.5, -0.5, 127 / 128])


def test_headerless_csv_and_whitespace_with_comment_meta():
    s = read_measurement(b"# fs: 10 Hz\n# unit: um\n1 2\n3 4\n5 6\n", "h.txt",
                         quantity="displacement")
    assert [x.channel for x in s] == ["ch1", "ch2"] and s[0].fs == 10.0
    np.testing.assert_allclose(s[1].data, [2e-6, 4e-6, 6e-6])


def test_text_without_numbers_is_unknown_format():
    with pytest.raises(MeasurementError, match=r"unknown file format"):
        read_measurement(b"hello world\nno numbers here\n", "notes.txt")


def test_profile_errors():
    with pytest.raises(MeasurementError, match=r"p\.csv: no position column"):
        read_profile(b"a [m],z [um]\n0,1\n1,2\n", "p.csv")
    with pytest.raises(UnitError, match=r"column 'position'.*position unit is missing"):
        read_profile(b"position,z [um]\n0,1\n1,2\n", "p.csv")
    with pytest.raises(MeasurementError, match=r"strictly increasing; line 4"):
        read_profile(b"position [m],z [um]\n0,1\n1,2\n1,3\n", "p.csv")
    with pytest.raises(UnitError, match=r"column 'z'.*unit is missing"):
        read_profile(b"position [mm],z\n0,1\n1,2\n", "p.csv")
    p = read_profile(b"position [mm],z\n0,1\n1,2\n", "p.csv", unit="mm")
    np.testing.assert_allclose(p.position, [0.0, 1e-3])
    np.testing.assert_allclose(p.elevation, [1e-3, 2e-3])
    with pytest.raises(MeasurementError, match=r"rail profiles are read from delimited text"):
        read_profile(load("sine.h5"), "sine.h5")
