"""backend.core.jsontext.loads: json.loads' results and errors, through a faster parser (issue 16)."""
from __future__ import annotations

import json
import math
import random
import struct

import pytest

from backend.core import jsontext


def _same(a, b) -> bool:
    """Equal as JSON values, NaN equal to NaN, -0.0 told from 0.0, int told from float."""
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or (a == b and math.copysign(1, a) == math.copysign(1, b))
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def test_floats_parse_to_the_same_doubles():
    rng = random.Random(16)
    bits = [struct.unpack("d", struct.pack("Q", rng.getrandbits(64)))[0] for _ in range(50_000)]
    vals = [v for v in bits if math.isfinite(v)] + [rng.random() * 10 ** rng.randint(-300, 300) for _ in range(50_000)]
    vals += [5e-324, 2.2250738585072011e-308, 1.7976931348623157e308, -0.0, 0.1, 1e16, 1e-05, 123456789.125]
    text = json.dumps(vals)
    assert _same(jsontext.loads(text), json.loads(text))
    assert _same(jsontext.loads(text.encode()), json.loads(text.encode()))


@pytest.mark.parametrize("doc", [
    '{"a": 1, "a": 2}', '{"z": 1, "a": [1, 2.5, -0, -0.0, 1E5, 0.1e1]}', "123456789012345678901234567890",
    "[NaN, Infinity, -Infinity, 1e400, -1e400, 1e-400]", '"\\u00e9\\ud83d\\ude00 \\" \\\\ \\/ \\b\\f\\n\\r\\t"',
    '"\\ud800"', '["\\udc00\\ud800"]', "null", " [true, false, null] ", "[]", "{}", "[" * 3000 + "]" * 3000,
])
def test_documents_load_as_json_loads_loads_them(doc):
    try:
        want = json.loads(doc)
    except RecursionError:
        with pytest.raises(RecursionError):
            jsontext.loads(doc)
        return
    assert _same(jsontext.loads(doc), want)


@pytest.mark.parametrize("doc", [
    b"\xef\xbb\xbf[1, 2]",                                   # UTF-8 with a BOM: json.loads takes it
    '{"a": [1.5, "é"]}'.encode("utf-16"),                     # UTF-16: json.loads detects it
    '{"a": [1.5, "é"]}'.encode("utf-32-le"),
])
def test_bytes_in_other_encodings_load_as_before(doc):
    assert _same(jsontext.loads(doc), json.loads(doc))


@pytest.mark.parametrize("doc", [
    "[1,]", "{'a': 1}", "01", "1.", ".5", "+1", "[1] x", '"a\nb"', "nan", "inf", "-NaN", "", " ", "tru",
    '{"a" 1}', '{"a": 1,}', "[1 2]", "0x10", "/* c */ 1", "[1]\x00", b"\xff\xfe\x00",
])
def test_what_json_loads_refuses_is_refused_with_its_error(doc):
    with pytest.raises(Exception) as want:
        json.loads(doc)
    with pytest.raises(type(want.value)) as got:
        jsontext.loads(doc)
    assert str(got.value) == str(want.value)


def test_a_submission_body_and_a_manifest_parse_as_before():
    from backend.api.prepare import parse_json
    from solvers.presets import get_preset
    body = json.dumps({"scenario": get_preset("solares-feve").model_dump(mode="json")}).encode()
    assert _same(parse_json(body), json.loads(body))
    manifest = json.dumps({"metrics": {"a [-]": float("nan")}, "scenario": json.loads(body)["scenario"]}, allow_nan=True)
    assert _same(jsontext.loads(manifest), json.loads(manifest))
