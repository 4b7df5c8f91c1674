"""The cases of world 2: a TUNING set (``t-``) and eight HELD-OUT sets (``h-``, ``v-``, ``w-``, ``x-``, ``y-``, ``z-``, ``a-``, ``b-``).

Every case is one hidden cause (a catalogue cause of ``solvers.diagnosis.inputs.CAUSES``),
``none`` (a control), an outside-catalogue effect (truth: ``unexplained``) or two catalogue
causes at once (``combined``). Per catalogue cause: 3 tuning cases (one per speed band) and 6
held-out cases (three speed bands × with/without a survey). Every ``h-`` case had been run by the
end of 2026-12-17, so the ``v-`` set (added 2026-12-18, never run before its first benchmark) is a
fresh held-out sample: per catalogue cause one case per speed band, with and without a survey in
turn; three controls, one case of each outside effect, three combined pairs. The ``v-`` set was run
on 2026-12-18, so the ``w-`` set (added 2026-12-18 in the eighth session, the same design as
``v-`` with the survey states swapped and the other three combined pairs) is the next fresh
sample. The ``w-`` set was run on 2026-12-18 and a decision (a revert) was taken on it, so the
``x-`` set (added 2026-12-18 at the start of the ninth session, before any of its cases was
generated: the ``v-`` survey pattern, other controls' and outside effects' bands, the ``v-`` pairs
with new draws) is the next fresh sample, run only by the lead on the code to be reported: it
was run once, on d543089 (docs/diagnosis_world2.md, "Fourth held-out set"), so the next honest
figure needs a fifth set: ``y-`` (added 2026-12-18 at the start of the tenth session, before any
helper started and before any of its cases was generated: the ``w-`` survey pattern and pairs
with new draws, the controls' and outside effects' bands shifted), run only by the lead on the
code to be reported: it was run once, on 1f2b527 (docs/diagnosis_world2.md, "Fifth held-out
set"), so the next honest figure needs a sixth set: ``z-`` (added 2026-12-18 at the start of the
eleventh session, before any helper started and before any of its cases was generated: the
``v-`` survey pattern, pairs mixed from both earlier patterns, new draws), run only by the lead
on the code to be reported: it was run once, on 17c51f7 (docs/diagnosis_world2.md, "Sixth held-out
set"), so the next honest figure needs a seventh set: ``a-`` (added 2026-12-18 at the start of
the twelfth session, before any helper started and before any of its cases was generated: the
``w-`` survey pattern, pairs [1, 3, 5], new draws, the controls' and outside effects' bands
shifted again), run only by the lead on the code to be reported: it was run once, on e167be7
(docs/diagnosis_world2.md, "Seventh held-out set"), so the next honest figure needs an eighth
set: ``b-`` (added 2026-12-18 at the start of the thirteenth session, before any helper started
and before any of its cases was generated: the ``v-`` survey pattern, pairs [0, 2, 3], new
draws, the controls' and outside effects' bands shifted again), run only by the lead on the code
to be reported: it was run once, on 6294bac (docs/diagnosis_world2.md, "Eighth held-out set"), so
the next honest figure needs a ninth set, defined before any helper starts (``b-`` stays refused
by the tuning benchmarks until then: SEEN_PREFIXES is every set but the newest). Everything else about a case
(parameters, sample rate, units, sign conventions, wheel detector, car types, site) is drawn
from a generator seeded by the case id, so a case is reproducible from its id alone.

Speed bands [m/s] of the first passage (true speed): low 5–12, mid 12–25, high 25–40; the
second passage runs 10–30 % faster (slower in the high band), inside 5–40 m/s.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import numpy as np

CATALOGUE = ("wheel_flat", "rail_joint", "corrugation", "unmodelled_resonance", "sensor_bandwidth",
             "foundation_stiffness", "layer_damping", "hanging_sleeper", "speed_error")
OUTSIDE = ("drift", "rattle", "loose_sensor")
#: the sets by id prefix, with the name the benchmark's tables and the CLIs use
SETS = {"t": "tuning", "h": "held-out", "v": "second held-out", "w": "third held-out",
        "x": "fourth held-out", "y": "fifth held-out", "z": "sixth held-out",
        "a": "seventh held-out", "b": "eighth held-out"}
#: the prefixes of the tuning and seen sets: every set but the newest, which only the lead runs,
#: on the code to be reported (benchmarks that tune refuse anything else)
SEEN_PREFIXES = tuple(f"{p}-" for p in list(SETS)[:-1])
BANDS = {"low": (5.0, 12.0), "mid": (12.0, 25.0), "high": (25.0, 40.0)}
COMBINED = [("wheel_flat", "foundation_stiffness"), ("rail_joint", "sensor_bandwidth"),
            ("corrugation", "layer_damping"), ("speed_error", "unmodelled_resonance"),
            ("hanging_sleeper", "wheel_flat"), ("foundation_stiffness", "corrugation")]


@dataclass(frozen=True)
class Case:
    id: str
    causes: tuple              # catalogue causes hidden (empty: control), or one of OUTSIDE
    band: str
    survey: bool
    extra: dict = field(default_factory=dict, hash=False, compare=False)

    @property
    def label(self) -> str:
        """The right answer: a catalogue cause, 'none', 'unexplained' or 'combined:a+b'."""
        if not self.causes:
            return "none"
        if self.causes[0] in OUTSIDE:
            return "unexplained"
        if len(self.causes) > 1:
            return "combined:" + "+".join(self.causes)
        return self.causes[0]

    def spec(self) -> dict:
        return {"id": self.id, "causes": list(self.causes), "band": self.band, "survey": self.survey}

    def rng(self) -> np.random.Generator:
        h = int(hashlib.sha256(self.id.encode()).hexdigest()[:12], 16)
        return np.random.default_rng(h)


def _cases() -> list[Case]:
    out = []
    for c in CATALOGUE:
        for i, (band, sv) in enumerate([("low", True), ("mid", False), ("high", True)]):
            out.append(Case(f"t-{c}-{i}", (c,), band, sv))
        for i, (band, sv) in enumerate([(b, s) for b in BANDS for s in (True, False)]):
            out.append(Case(f"h-{c}-{i}", (c,), band, sv))
    for i, (band, sv) in enumerate([("low", False), ("high", True)]):
        out.append(Case(f"t-none-{i}", (), band, sv))
    for i, (band, sv) in enumerate([(b, s) for b in BANDS for s in (True, False)]):
        out.append(Case(f"h-none-{i}", (), band, sv))
    for j, c in enumerate(OUTSIDE):
        out.append(Case(f"t-{c}-0", (c,), ["mid", "high", "low"][j], j % 2 == 0))
        for i, (band, sv) in enumerate([("low", True), ("high", False)]):
            out.append(Case(f"h-{c}-{i}", (c,), band, sv))
    for i, pair in enumerate(COMBINED[:2]):
        out.append(Case(f"t-combined-{i}", pair, ["mid", "high"][i], i == 0))
    for i, pair in enumerate(COMBINED[2:]):
        out.append(Case(f"h-combined-{i}", pair, list(BANDS)[i % 3], i % 2 == 0))
    # the second to sixth held-out sets: their ids seed new draws of every parameter
    _fresh(out, "v", 0, [("low", True), ("mid", False), ("high", True)], 0, 1, [0, 3, 5], 1, 1)
    # survey states the other way round from v-
    _fresh(out, "w", 1, [("low", False), ("mid", True), ("high", False)], 1, 0, [1, 2, 4], 0, 0)
    _fresh(out, "x", 0, [("low", True), ("mid", False), ("high", False)], 2, 1, [0, 3, 5], 2, 0)
    # the w- survey pattern and pairs, the controls' and outside effects' bands shifted
    _fresh(out, "y", 1, [("low", False), ("mid", True), ("high", True)], 2, 0, [1, 2, 4], 1, 1)
    # the v- survey pattern, pairs taken from both earlier patterns, other bands
    _fresh(out, "z", 0, [("low", False), ("mid", False), ("high", True)], 1, 1, [0, 2, 4], 0, 1)
    # the w- survey pattern, pairs [1, 3, 5], the controls' and outside effects' bands shifted again
    _fresh(out, "a", 1, [("mid", True), ("high", False), ("low", True)], 0, 1, [1, 3, 5], 2, 0)
    # the v- survey pattern, pairs [0, 2, 3], the controls' and outside effects' bands shifted again
    _fresh(out, "b", 0, [("high", False), ("low", True), ("mid", False)], 2, 0, [0, 2, 3], 1, 0)
    return out


def _fresh(out: list, p: str, parity: int, controls: list, shift: int, oparity: int,
           pairs: list, pshift: int, pparity: int) -> None:
    """One fresh held-out set ``p-``: per catalogue cause one case per speed band (a survey when
    the band's index plus the cause's is of ``parity``), the ``controls`` (band, survey), one case
    of each outside effect (bands shifted by ``shift``), and the combined ``pairs`` (indices of
    COMBINED, bands shifted by ``pshift``, a survey for the pair index of ``pparity``)."""
    bands = list(BANDS)
    for k, c in enumerate(CATALOGUE):
        for i, band in enumerate(bands):
            out.append(Case(f"{p}-{c}-{i}", (c,), band, (i + k) % 2 == parity))
    for i, (band, sv) in enumerate(controls):
        out.append(Case(f"{p}-none-{i}", (), band, sv))
    for j, c in enumerate(OUTSIDE):
        out.append(Case(f"{p}-{c}-0", (c,), bands[(j + shift) % 3], j % 2 == oparity))
    for i, n in enumerate(pairs):
        out.append(Case(f"{p}-combined-{i}", COMBINED[n], bands[(i + pshift) % 3], i % 2 == pparity))


CASES = _cases()
BY_ID = {c.id: c for c in CASES}


def select(only: str | None = None, set_: str | None = None) -> list[Case]:
    """Cases whose id starts with ``only`` (an id or a prefix such as 'h-' or 't-wheel'; several
    separated by commas), in one of SETS."""
    cs = CASES
    if set_:
        cs = [c for c in cs if c.id.startswith(set_.rstrip("-") + "-")]
    if only:
        pre = [p.strip() for p in only.split(",") if p.strip()]
        cs = [c for c in cs if any(c.id == p or c.id.startswith(p) for p in pre)]
    return cs


def draw(case: Case) -> dict:
    """Everything random about a case, from its id: effects' parameters and the campaign's conventions."""
    rng = case.rng()
    lo, hi = BANDS[case.band]
    v1 = float(rng.uniform(lo, hi))
    v2 = float(v1 * rng.uniform(1.1, 1.3)) if v1 * 1.1 <= 40 else float(v1 * rng.uniform(0.75, 0.9))
    v2 = min(max(v2, 5.0), 40.0)
    eff: dict = {}
    truth: dict = {}
    for c in case.causes:
        p = _effect(c, rng)
        eff.update(p["effects"])
        truth[c] = p["truth"]
    return {
        "true_speeds": [v1, v2],
        "consists": [str(rng.choice(["MT", "TM", "MM", "TT"])) for _ in range(2)],
        "fs": float(rng.choice([5000.0, 4096.0])),
        "unit": str(rng.choice(["m_s2", "g"], p=[0.6, 0.4])),
        "positive": {"sleeper_accel": "up", "rail_accel": str(rng.choice(["up", "down"], p=[0.7, 0.3]))},
        "survey_positive": str(rng.choice(["up", "down"])),
        "detector": bool(rng.random() < 0.5),
        "sensor_chainage_m": float(round(rng.uniform(1000.0, 40000.0), 2)),
        "chainage_shift_m": [float(rng.normal(0, 0.3)) for _ in range(2)],
        "site_seed": int(rng.integers(1, 2 ** 31)),
        "effects": eff,
        "truth": truth,
    }


def _effect(cause: str, rng) -> dict:
    u = rng.uniform
    if cause == "wheel_flat":
        p = dict(axle=int(rng.integers(0, 8)), length_m=float(u(0.03, 0.06)), phase_m=float(u(0.0, 2.7)))
        return {"effects": {"flat": p}, "truth": dict(p)}
    if cause == "rail_joint":
        s = float(u(12.0, 25.0))
        p = dict(spacing_m=s, offset_m=float(u(-s / 2, s / 2)), depth_m=float(u(1.0e-3, 2.5e-3)),
                 half_length_m=float(u(0.3, 0.6)))
        return {"effects": {"joints": p}, "truth": dict(spacing_m=s, position_m=p["offset_m"], depth_m=p["depth_m"],
                                                         half_length_m=p["half_length_m"])}
    if cause == "corrugation":
        p = dict(wavelength_m=float(u(0.03, 0.08)), amplitude_m=float(u(15e-6, 40e-6)))
        return {"effects": {"corrugation": p}, "truth": dict(p)}
    if cause == "foundation_stiffness":
        f = float(u(0.5, 0.7)) if rng.random() < 0.5 else float(u(1.5, 2.0))
        return {"effects": {"ballast_factor": f}, "truth": {"ballast_stiffness_factor": f}}
    if cause == "layer_damping":
        f = float(u(0.25, 0.5)) if rng.random() < 0.5 else float(u(2.0, 4.0))
        return {"effects": {"damping_factor": f}, "truth": {"damping_factor": f}}
    if cause == "hanging_sleeper":
        p = dict(gap_fraction=float(u(0.3, 0.7)))
        return {"effects": {"hanging": p}, "truth": dict(p)}     # gap_m added after the FE statics
    if cause == "unmodelled_resonance":
        p = dict(frequency_hz=float(u(150.0, 700.0)), damping_ratio=float(u(0.02, 0.06)))
        return {"effects": {"mount": p}, "truth": dict(p, where="sleeper_accel mount")}
    if cause == "sensor_bandwidth":
        p = dict(corner_frequency_hz=float(u(120.0, 400.0)), order=int(rng.integers(2, 5)))
        return {"effects": {"bandwidth": p}, "truth": dict(p)}
    if cause == "speed_error":
        f = 1.0 + float(rng.choice([-1, 1])) * float(u(0.05, 0.15))
        return {"effects": {"speed_factor": f}, "truth": {"speed_factor": f}}
    if cause == "drift":
        p = dict(channel=str(rng.choice(["sleeper_accel", "rail_accel"])), ratio=float(u(1.0, 3.0)))
        return {"effects": {"drift": p}, "truth": dict(p)}
    if cause == "rattle":
        p = dict(channel=str(rng.choice(["sleeper_accel", "rail_accel"])), rate_hz=float(u(2.0, 6.0)),
                 ratio=float(u(3.0, 8.0)))
        return {"effects": {"rattle": p}, "truth": dict(p)}
    if cause == "loose_sensor":
        p = dict(threshold_fraction=float(u(0.3, 0.6)))
        return {"effects": {"loose": p}, "truth": dict(p, where="rail_accel magnet mount")}
    raise ValueError(f"unknown cause {cause!r}")


def spec_json(case: Case) -> str:
    return json.dumps({"spec": case.spec(), "draw": draw(case)}, sort_keys=True)


def _check():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids)), 'case ids must be unique'


_check()
