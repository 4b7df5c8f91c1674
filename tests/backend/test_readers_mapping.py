"""Engineers' text files as they come: unit suffixes in the header, a column -> channel / unit /
sign mapping, explicit time and position columns, refusals at the column, and the preview of
the import step (backend.io.preview).

Truth by construction: every file is written here from known arrays, so each read value is
checked against the array times the exact unit factor (g_n = 9.80665 m/s^2 by definition,
CGPM 1901; milli- and micro- prefixes exact). Values are printed with '%.9e' (relative rounding
5e-10), hence the 1e-9 relative tolerances; times with '%.6f' s at 1 kHz (exact steps).
"""
from __future__ import annotations

import io

import numpy as np
import pytest

from backend.io import (
    MeasurementError,
    UnitError,
    preview,
    read_measurement,
    read_profile,
    suffix_unit,
)
from solvers.timeseries import G_N

FS = 1000.0
T = np.arange(200) / FS
SLEEPER = 3.0 * np.sin(2 * np.pi * 25 * T)  # [m/s^2]
RAIL_G = -0.8 * np.sin(2 * np.pi * 60 * T)  # [g]


def engineers_file(header: str = "time_s,sleeper_accel_m_s2,rail_acc_g", t_scale: float = 1.0
                   ) -> bytes:
    rows = "\n".join(f"{t * t_scale:.6f},{a:.9e},{b:.9e}" for t, a, b in zip(T, SLEEPER, RAIL_G))
    return (header + "\n" + rows + "\n").encode()


@pytest.mark.parametrize("name,expected", [
    ("time_s", ("time", "s")), ("t_ms", ("t", "ms")), ("t_us", ("t", "us")),
    ("x_m", ("x", "m")), ("z_mm", ("z", "mm")), ("disp_um", ("disp", "um")),
    ("sleeper_accel_m_s2", ("sleeper_accel", "m/s^2")), ("a_m_s_2", ("a", "m/s^2")),
    ("acc_ms2", ("acc", "m/s^2")), ("acc_mm_s2", ("acc", "mm/s^2")),
    ("rail_acc_g", ("rail_acc", "g")), ("rail_G", ("rail", "g")), ("a_mg", ("a", "mg")),
    ("v_mm_s", ("v", "mm/s")), ("v_m_per_s", ("v", "m/s")), ("speed_km_h", ("speed", "km/h")),
    ("force_kn", ("force", "kN")), ("wheel_N", ("wheel", "N")), ("acc_m/s^2", ("acc", "m/s^2")),
    # not units: the name stays whole
    ("sleeper0", None), ("a1", None), ("g", None), ("ch_1", None), ("ballast_in", None),
    ("acc_x", None), ("_g", None), ("temp_C", None),
])
def test_suffix_units(name, expected):
    assert suffix_unit(name) == expected


def test_unit_suffixed_headers_read_in_si():
    """The issue's file: 'time_s, sleeper_accel_m_s2, rail_acc_g' used to be refused."""
    sl, ra = read_measurement(engineers_file(), "field.csv")
    assert (sl.channel, ra.channel) == ("sleeper_accel", "rail_acc")
    assert sl.fs == pytest.approx(FS, rel=1e-9) and sl.t0 == 0.0
    np.testing.assert_allclose(sl.data, SLEEPER, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ra.data, RAIL_G * G_N, rtol=1e-9, atol=1e-12)
    assert ra.source.original_unit == "g" and ra.source.conversion_factor == G_N
    step = next(s for s in ra.source.history if s.name == "map_column")
    assert step.parameters == {"column": "rail_acc_g", "channel": "rail_acc", "unit": "g",
                               "unit_source": "suffix"}


def test_time_in_ms_by_suffix():
    (s,) = read_measurement(engineers_file("t_ms,a_g,b_g", t_scale=1e3), "ms.csv",
                            channel="a")
    assert s.fs == pytest.approx(FS, rel=1e-9)
    np.testing.assert_allclose(s.data, SLEEPER * G_N, rtol=1e-9, atol=1e-12)


def test_mapping_renames_flips_and_records():
    sl, ra = read_measurement(engineers_file(), "field.csv",
                              columns={"sleeper_accel_m_s2": "sleeper", "rail_acc": "rail"},
                              sign={"rail": -1})
    assert (sl.channel, ra.channel) == ("sleeper", "rail")
    np.testing.assert_allclose(ra.data, -RAIL_G * G_N, rtol=1e-9, atol=1e-12)
    assert [s.name for s in ra.source.history] == ["read", "map_column", "convert_to_si", "sign"]
    assert ra.source.history[-1].parameters == {"factor": -1}
    assert not any(s.name == "sign" for s in sl.source.history)
    # the channel filter takes the mapped name
    (only,) = read_measurement(engineers_file(), "field.csv", columns={"rail_acc_g": "rail"},
                               channel="rail")
    assert only.channel == "rail"


def test_dropped_text_column_and_explicit_time_column():
    text = "stamp,date,acc_g\n" + "\n".join(f"{k},2024-05-01,{v:.9e}" for k, v in
                                            enumerate(RAIL_G[:10]))
    with pytest.raises(MeasurementError, match=r"d\.csv: line 2, column 'date': '2024-05-01' is "
                                               r"not a number"):
        read_measurement(text.encode(), "d.csv", fs=FS, columns={"stamp": None})
    with pytest.raises(UnitError, match=r"column 'stamp': the time unit is missing.*"
                                        r"units=\{'stamp': 's'\}"):
        read_measurement(text.encode(), "d.csv", time_column="stamp", columns={"date": None})
    (s,) = read_measurement(text.encode(), "d.csv", time_column="stamp", units={"stamp": "ms"},
                            columns={"date": None})
    assert s.channel == "acc" and s.fs == pytest.approx(1000.0)
    np.testing.assert_allclose(s.data, RAIL_G[:10] * G_N, rtol=1e-9, atol=1e-12)


def test_units_mapping_declares_and_corrects_a_suffix():
    text = "time_s,acc,sensor_s\n0,1,2\n0.001,2,3\n0.002,3,4\n"
    with pytest.raises(UnitError, match=r"column 'acc': unit: the acceleration unit is missing"):
        read_measurement(text.encode(), "u.csv")
    with pytest.raises(UnitError, match=r"column 'sensor_s': unit 's' is a time unit but "
                                        r"'time_s' is the time column"):
        read_measurement(text.encode(), "u.csv", units={"acc": "g"})
    a, b = read_measurement(text.encode(), "u.csv", units={"acc": "g", "sensor_s": "mg"})
    assert b.channel == "sensor_s"  # the suffix was not a unit: the name stays whole
    np.testing.assert_allclose(a.data, [G_N, 2 * G_N, 3 * G_N], rtol=1e-15)
    np.testing.assert_allclose(b.data, [2e-3 * G_N, 3e-3 * G_N, 4e-3 * G_N], rtol=1e-15)


@pytest.mark.parametrize("kw,exc,match", [
    ({"columns": {"foo": "x"}}, MeasurementError,
     r"f\.csv: columns: no column 'foo' in the file; its columns are 'time_s', "
     r"'sleeper_accel_m_s2', 'rail_acc_g'"),
    ({"units": {"rail_acc_g": "furlong"}}, UnitError, r"column 'rail_acc_g': unit: unknown unit"),
    ({"sign": {"rail_acc": 2}}, MeasurementError, r"f\.csv: sign\.rail_acc: must be \+1 or -1"),
    ({"sign": {"nope": -1}}, MeasurementError, r"sign: no column 'nope'"),
    ({"columns": {"sleeper_accel_m_s2": "s", "rail_acc_g": "s"}}, MeasurementError,
     r"column 'rail_acc_g': channel name 's' is already given to column 'sleeper_accel_m_s2'"),
    ({"columns": ["a"]}, MeasurementError, r"columns: expected a mapping"),
    ({"unit": "m/s^2"}, UnitError,
     r"column 'rail_acc_g': its name ends in the unit 'g' but unit='m/s\^2' declares"),
    ({"time_column": "nope"}, MeasurementError, r"time_column: no column 'nope'"),
])
def test_refusals_name_the_column_or_option(kw, exc, match):
    with pytest.raises(exc, match=match):
        read_measurement(engineers_file(), "f.csv", **kw)


def test_a_velocity_suffix_where_acceleration_is_asked():
    text = b"t_ms,v_mm_s\n0,1\n1,2\n2,3\n"
    with pytest.raises(UnitError, match=r"column 'v_mm_s': unit 'mm/s' \(read from the name's "
                                        r"suffix\) is a velocity unit"):
        read_measurement(text, "v.csv")
    (v,) = read_measurement(text, "v.csv", quantity=None)
    assert v.quantity == "velocity" and v.channel == "v"
    np.testing.assert_allclose(v.data, [1e-3, 2e-3, 3e-3], rtol=1e-15)


def test_bracket_units_keep_precedence_over_a_mapping():
    with pytest.raises(MeasurementError, match=r"column 'a': units maps it to 'mg' but the header "
                                               r"declares 'g'"):
        read_measurement(b"time [s],a [g]\n0,1\n0.001,2\n", "b.csv", units={"a": "mg"})
    # the same unit spelled differently is no conflict
    (s,) = read_measurement(b"time [s],a [m/s^2]\n0,1\n0.001,2\n", "b.csv", units={"a": "m/s²"})
    assert s.data[1] == 2.0


def test_profile_with_suffixes_mapping_and_sign():
    x = np.arange(9) * 0.25  # [m]
    z = 0.4 * np.cos(x)  # [mm]
    body = "\n".join(f"{a:.6f},{b:.9e},{-b:.9e}" for a, b in zip(x, z))
    p = read_profile(("x_m,z_mm\n" + "\n".join(f"{a:.6f},{b:.9e}" for a, b in zip(x, z))).encode(),
                     "p.csv")
    np.testing.assert_allclose(p.position, x, rtol=1e-12)
    np.testing.assert_allclose(p.elevation, z * 1e-3, rtol=1e-9)
    assert p.source.original_unit == "mm"
    # x_m, z_m: the "no position column"
    p2 = read_profile(("x_m,z_m\n" + "\n".join(f"{a:.6f},{b * 1e-3:.9e}" for a, b in
                                               zip(x, z))).encode(), "p.csv")
    np.testing.assert_allclose(p2.elevation, z * 1e-3, rtol=1e-9)
    two = ("chainage_km,zl_mm,zr_mm\n" + body).encode()
    with pytest.raises(MeasurementError, match=r"exactly one elevation column besides "
                                               r"'chainage_km'; found 2 \('zl_mm', 'zr_mm'\)"):
        read_profile(two, "two.csv")
    p3 = read_profile(two, "two.csv", elevation_column="zr_mm", sign={"zr_mm": -1})
    np.testing.assert_allclose(p3.position, x * 1e3, rtol=1e-12)
    np.testing.assert_allclose(p3.elevation, z * 1e-3, rtol=1e-9)  # -(-z)
    assert p3.source.history[-1].name == "sign"
    p4 = read_profile(two, "two.csv", columns={"zr_mm": None})
    np.testing.assert_allclose(p4.elevation, z * 1e-3, rtol=1e-9)
    with pytest.raises(MeasurementError, match=r"no position column.*position_column"):
        read_profile(b"km,z_mm\n0,1\n1,2\n", "k.csv")
    p5 = read_profile(b"km,z_mm\n0,1\n1,2\n", "k.csv", position_column="km", units={"km": "km"})
    np.testing.assert_allclose(p5.position, [0.0, 1000.0])


def test_mapping_on_a_mat_file():
    import scipy.io

    buf = io.BytesIO()
    scipy.io.savemat(buf, {"a": RAIL_G, "a_unit": "g", "b": SLEEPER, "b_unit": "m/s^2",
                           "fs": FS})
    (s,) = read_measurement(buf.getvalue(), "m.mat", columns={"a": "rail", "b": None},
                            sign={"rail": -1})
    assert s.channel == "rail" and [h.name for h in s.source.history][-2:] == ["rename", "sign"]
    np.testing.assert_allclose(s.data, -RAIL_G * G_N, rtol=1e-12)
    with pytest.raises(MeasurementError, match=r"m\.mat: columns: no column 'zz'"):
        read_measurement(buf.getvalue(), "m.mat", columns={"zz": "x"})
    with pytest.raises(MeasurementError, match=r"m\.mat: time_column: only delimited text"):
        read_measurement(buf.getvalue(), "m.mat", time_column="t")


def test_preview_guesses_roles_units_and_problems():
    pv = preview(engineers_file(), "field.csv", rows=3)
    assert pv["ok"] and pv["format"] == "csv" and pv["delimiter"] == "comma"
    assert pv["n_rows"] == 200 and pv["fs"] == pytest.approx(FS) and pv["duration"] == 0.2
    assert pv["rows"][1] == ["0.001000", f"{SLEEPER[1]:.9e}", f"{RAIL_G[1]:.9e}"]
    cols = {c["header"]: c for c in pv["columns"]}
    assert cols["time_s"]["role"] == "time" and cols["time_s"]["unit"] == "s"
    assert cols["rail_acc_g"] == {
        "index": 2, "header": "rail_acc_g", "name": "rail_acc_g", "unit": "g",
        "unit_source": "suffix", "role": "channel", "channel": "rail_acc",
        "quantity": "acceleration", "sign": None, "problem": None}
    # a column problem is reported at the column, the others are still described
    bad = b"time_s,acc,date\n0,1,x\n0.001,2,y\n"
    pv = preview(bad, "bad.csv")
    assert not pv["ok"] and pv["problems"] == []
    by = {c["header"]: c for c in pv["columns"]}
    assert "unit is missing" in by["acc"]["problem"]
    assert "'x' is not a number" in by["date"]["problem"]
    assert by["time_s"]["problem"] is None
    pv = preview(bad, "bad.csv", units={"acc": "g"}, columns={"date": None})
    assert pv["ok"] and {c["header"]: c["role"] for c in pv["columns"]}["date"] == "ignored"
    # file-level problems go to 'problems'
    pv = preview(b"a_g\n1\n2\n", "nofs.csv")
    assert not pv["ok"] and "no sample rate" in pv["problems"][0]
    pv = preview(b"x_m,z_mm\n0,1\n0.5,2\n", "p.csv", kind="profile")
    assert pv["ok"] and [c["role"] for c in pv["columns"]] == ["position", "elevation"]
    assert pv["x_end"] == 0.5


def test_preview_agrees_with_the_reader():
    """ok is True exactly when read_measurement succeeds with the same options."""
    cases = [({}, b"time_s,a_g\n0,1\n0.001,2\n"), ({}, b"time_s,a\n0,1\n0.001,2\n"),
             ({"units": {"a": "g"}}, b"time_s,a\n0,1\n0.001,2\n"),
             ({}, b"time_s,a_g\n0,1\n0.001,nan\n"), ({"channel": "b"}, b"time_s,a_g,b_g\n0,1,x\n0.001,2,3\n"),
             ({"channel": "a"}, b"time_s,a_g,b_g\n0,1,x\n0.001,2,3\n"),
             ({}, b"t_ms,gps_time_s,a_g\n0,1,1\n1,2,2\n"), ({"fs": 500.0}, b"time_s,a_g\n0,1\n0.001,2\n")]
    for kw, data in cases:
        try:
            read_measurement(data, "c.csv", **kw)
            ok = True
        except (MeasurementError, UnitError):
            ok = False
        assert preview(data, "c.csv", **kw)["ok"] is ok, (kw, data)


def test_preview_of_a_binary_format():
    import scipy.io

    buf = io.BytesIO()
    scipy.io.savemat(buf, {"a": np.array([0.5, -0.25, 1.0]), "a_unit": "g", "fs": 10.0})
    pv = preview(buf.getvalue(), "m.mat", rows=2)
    assert pv["ok"] and pv["format"] == "mat" and pv["rows"] == [["0.5"], ["-0.25"]]
    assert pv["columns"][0]["unit"] == "g" and pv["columns"][0]["role"] == "channel"
    pv = preview(buf.getvalue(), "m.mat", unit="mm/s^2")
    assert not pv["ok"] and "was passed but the file declares" in pv["problems"][0]


def test_t0_comment_line_is_read():
    """'# t0: 5' was documented but never matched (the comment-key pattern had no digits)."""
    (s,) = read_measurement(b"# fs: 1024\n# t0: 5\nsleeper_accel_m_s2\n1\n2\n3\n", "t0.csv")
    assert s.t0 == 5.0 and s.fs == 1024.0 and s.channel == "sleeper_accel"
    pv = preview(b"# fs: 1024\n# t0: 5\nsleeper_accel_m_s2\n1\n2\n3\n", "t0.csv")
    assert pv["t0"] == 5.0 and pv["meta"] == {"fs": "1024", "t0": "5"}
