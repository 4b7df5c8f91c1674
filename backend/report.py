"""Self-contained HTML report of a Result (plotly.js inlined: opens offline, shareable)."""
from __future__ import annotations

import html
import json

import numpy as np
import plotly.graph_objects as go
from plotly.subplots import make_subplots

from solvers.diagnosis_report import MISFIT_UNITS, DiagnosisReport
from solvers.results import Result
from solvers.signals.display import decimate_minmax

# Okabe–Ito palette: distinguishable with the common colour-vision deficiencies
PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000"]
MAX_POINTS = 20000


def _decimate(x: np.ndarray, y: np.ndarray, n: int = MAX_POINTS):
    """Min/max decimation for display: keeps every peak of a long series (the API's own)."""
    return decimate_minmax(x, y, n)


def _by_group(result: Result) -> dict[str, list]:
    g: dict[str, list] = {}
    for s in result.series:
        if s.axis and s.name in result.arrays and s.axis in result.arrays:
            g.setdefault(s.group, []).append(s)
    return g


def _axis_title(meta, result) -> str:
    return f"{meta.quantity} [{meta.unit}]"


def _transfer_figures(result: Result, metas) -> list[tuple[str, go.Figure]]:
    """Transfer functions: magnitude in dB re 1 (unit)/N, phase, coherence, one figure per estimate family."""
    out = []
    mags = [m for m in metas if m.name.endswith(".magnitude")]
    by_unit: dict[str, list] = {}
    for m in mags:
        by_unit.setdefault(m.unit, []).append(m)
    for unit, ms in by_unit.items():
        fig = make_subplots(rows=3, cols=1, shared_xaxes=True, row_heights=[0.5, 0.25, 0.25],
                            vertical_spacing=0.05)
        for i, m in enumerate(ms):
            base = m.name[: -len(".magnitude")]
            col = PALETTE[i % 8]
            f = result.arrays[m.axis]
            mag = np.abs(result.arrays[m.name])
            with np.errstate(divide="ignore"):
                db = 20 * np.log10(np.where(mag > 0, mag, np.nan))
            fig.add_trace(go.Scatter(x=f, y=db, name=base, line=dict(color=col, width=1.3)), row=1, col=1)
            if base + ".phase" in result.arrays:
                fig.add_trace(go.Scatter(x=f, y=np.degrees(result.arrays[base + ".phase"]), name=base + " phase",
                                         showlegend=False, line=dict(color=col, width=1)), row=2, col=1)
            if base + ".coherence" in result.arrays:
                fig.add_trace(go.Scatter(x=f, y=result.arrays[base + ".coherence"], name=base + " coherence",
                                         showlegend=False, line=dict(color=col, width=1)), row=3, col=1)
        fig.update_yaxes(title_text=f"|H| [dB re 1 {unit}]", row=1, col=1)
        fig.update_yaxes(title_text="phase [deg]", row=2, col=1)
        fig.update_yaxes(title_text="coherence [-]", range=[0, 1.05], row=3, col=1)
        fig.update_xaxes(type="log")
        fig.update_xaxes(title_text="frequency [Hz]", row=3, col=1)
        fig.update_layout(title=f"Transfer functions ({unit})", height=640, template="plotly_white",
                          margin=dict(l=70, r=20, t=60, b=50))
        out.append(("transfer", fig))
    return out


def figures(result: Result) -> list[tuple[str, go.Figure]]:
    """One Plotly figure per plot group present in the result."""
    out = []
    groups = _by_group(result)
    titles = {"accelerogram": "Predicted accelerograms", "velocity": "Velocity",
              "spectrum": "Amplitude spectra", "third_octave": "1/3-octave velocity levels",
              "attenuation": "Attenuation with depth", "force": "Wheel–rail force",
              "transfer": "Transfer functions", "diagnosis": "Diagnosis"}
    for group in ["accelerogram", "spectrum", "third_octave", "attenuation", "force",
                  "transfer", "diagnosis", "velocity"]:
        metas = groups.get(group)
        if not metas:
            continue
        if group == "transfer" and any(m.name.endswith(".magnitude") for m in metas):
            out += _transfer_figures(result, metas)
            continue
        units = list(dict.fromkeys(m.unit for m in metas))
        if group == "spectrum" and len(units) > 1:     # one figure per unit (PSDs of forces, displacements, ...)
            for u in units:
                fig = go.Figure()
                for i, m in enumerate(x for x in metas if x.unit == u):
                    fig.add_trace(go.Scatter(x=result.arrays[m.axis], y=result.arrays[m.name], name=m.label,
                                             mode="lines", line=dict(color=PALETTE[i % 8], width=1.2)))
                fig.update_xaxes(title_text="frequency [Hz]", type="log")
                fig.update_yaxes(title_text=f"{metas[0].quantity} [{u}]", type="log")
                fig.update_layout(title=f"{titles['spectrum']} [{u}]", height=420, template="plotly_white",
                                  margin=dict(l=70, r=20, t=60, b=50))
                out.append((group, fig))
            continue
        if group == "accelerogram" and len(metas) > 1:
            fig = make_subplots(rows=len(metas), cols=1, shared_xaxes=True,
                                subplot_titles=[m.label for m in metas], vertical_spacing=0.06)
            for i, m in enumerate(metas):
                x, y = _decimate(result.arrays[m.axis], result.arrays[m.name])
                fig.add_trace(go.Scattergl(x=x, y=y, name=m.label, line=dict(color=PALETTE[i % 8], width=1)),
                              row=i + 1, col=1)
                fig.update_yaxes(title_text=f"a [{m.unit}]", row=i + 1, col=1)
            fig.update_xaxes(title_text="time [s]", row=len(metas), col=1)
            fig.update_layout(height=230 * len(metas) + 80)
        else:
            fig = go.Figure()
            for i, m in enumerate(metas):
                x, y = _decimate(result.arrays[m.axis], result.arrays[m.name])
                ax = next((s for s in result.series if s.name == m.axis), None)
                mode = "lines+markers" if group in ("attenuation", "third_octave") else "lines"
                if group == "attenuation":
                    fig.add_trace(go.Scatter(x=y, y=x, name=m.label, mode=mode, line=dict(color=PALETTE[i % 8])))
                else:
                    fig.add_trace(go.Scatter(x=x, y=y, name=m.label, mode=mode, line=dict(color=PALETTE[i % 8], width=1.2)))
            m0 = metas[0]
            ax = next((s for s in result.series if s.name == m0.axis), None)
            xt = f"{ax.quantity} [{ax.unit}]" if ax else m0.axis
            if group == "attenuation":
                fig.update_xaxes(title_text=_axis_title(m0, result), type="log")
                fig.update_yaxes(title_text=xt, autorange="reversed")
            else:
                fig.update_xaxes(title_text=xt)
                fig.update_yaxes(title_text=_axis_title(m0, result))
            if group in ("spectrum", "transfer"):
                fig.update_xaxes(type="log")
                fig.update_yaxes(type="log" if group == "spectrum" else "linear")
            if group == "third_octave":
                fig.update_xaxes(type="log")
            fig.update_layout(height=420)
        fig.update_layout(title=titles.get(group, group), template="plotly_white",
                          margin=dict(l=70, r=20, t=60, b=50))
        out.append((group, fig))
    return out


def _table(rows: list[dict]) -> str:
    if not rows:
        return ""
    cols = list(rows[0].keys())
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in cols)
    body = ""
    for r in rows:
        cells = []
        for c in cols:
            v = r.get(c, "")
            cells.append(f"<td>{v:.4g}</td>" if isinstance(v, float) else f"<td>{html.escape(str(v))}</td>")
        body += "<tr>" + "".join(cells) + "</tr>"
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _num(v, fmt: str = ".4g") -> str:
    return "–" if v is None else (format(v, fmt) if isinstance(v, float) else html.escape(str(v)))


def _diagnosis_html(d: DiagnosisReport) -> str:
    """The typed diagnosis report: verdict and headline, its reasons, each claimed cause with
    its parameters (unit, 1-sigma), every candidate with its validated gain, what remains."""
    out = [f"<h2>Diagnosis: {html.escape(d.verdict)}</h2>", f"<p><b>{html.escape(d.headline)}</b></p>"]
    if d.verdict_reasons:
        out.append("<ul>" + "".join(f"<li>{html.escape(r)}</li>" for r in d.verdict_reasons) + "</ul>")
    for f in d.accepted:
        before, after = f.misfit("validation", f.metric, "before"), f.misfit("validation", f.metric, "after")
        out.append(f"<h3>Cause: {html.escape(f.cause)}</h3><p>validated gain {_num(f.gain_pct, '.1f')} % on the "
                   f"{html.escape(f.metric)} misfit [{MISFIT_UNITS[f.metric]}] of the validation data "
                   f"({_num(before, '.3g')} → {_num(after, '.3g')}; threshold {f.min_gain_pct:g} %)"
                   + (f"; per run: {html.escape(f.nuisance)}" if f.nuisance else "") + "</p>")
        out.append(_table([{"parameter": p.name, "value": p.value, "unit": p.unit or "?", "1-sigma": "–" if p.uncertainty is None else p.uncertainty}
                           for p in f.parameter_table]))
        if f.uncertainty_note:
            out.append(f"<p><small>{html.escape(f.uncertainty_note)}</small></p>")
    rows = []
    for f in d.findings:
        why = ("fit failed: " + f.failure) if f.failed else ("claimed" if f.claimed else
               f.bound_test if f.bound_test.startswith("not claimed") else
               (f"gain below {f.min_gain_pct:g} %" if f.gain_pct is not None and f.gain_pct < f.min_gain_pct
                else ("effect too small" + (f" (needs {f.effect_test})" if f.effect_test else "") if not f.effect_significant else "not claimed")))
        rows.append({"rank": f.rank if f.rank is not None else "–", "cause": f.cause, "misfit": f"{f.metric} [{MISFIT_UNITS[f.metric]}]",
                     "validated gain [%]": "–" if f.gain_pct is None else f.gain_pct, "threshold [%]": f.min_gain_pct,
                     "combined gain [%]": "–" if f.combined_gain_pct is None else f.combined_gain_pct,
                     "parameters": ", ".join(f"{p.name} = {_num(p.value)}" for p in f.parameter_table), "outcome": why})
    if rows:
        out.append("<h3>Every candidate (first round)</h3>" + _table(rows))
    u = d.unexplained_residual
    if u is not None:
        out.append(f"<p>Unexplained events: {u.n_events}" + (f" ({html.escape(u.note)})" if u.note else "") + ".</p>")
    if d.split:
        out.append(f"<p>How the gain is measured: {html.escape(d.split)}.</p>")
    if d.summary:
        out.append(f"<p><small>{html.escape(d.summary)}</small></p>")
    return "".join(out)


def render_html(result: Result, title: str | None = None) -> str:
    """A single HTML file with every plot, the metrics, tables and provenance."""
    figs = figures(result)
    parts = []
    for i, (group, fig) in enumerate(figs):
        parts.append(f"<h2>{html.escape(fig.layout.title.text or group)}</h2>")
        parts.append(fig.to_html(full_html=False, include_plotlyjs=(i == 0),
                                 config={"displaylogo": False, "toImageButtonOptions": {"format": "svg"}}))
    result.metrics.describe(result.kind)
    metrics = _table([{"metric": m.name, "value": m.value, "unit": m.unit, "meaning": m.description}
                      for m in result.metrics.root])
    tables = "".join(f"<h3>{html.escape(t.name)}</h3>{_table(t.rows)}" for t in result.table_list())
    p = result.provenance
    prov = _table([{"model": p.model, "TrackVib version": p.package_version, "scenario hash": p.scenario_hash,
                    "inputs hash": p.inputs_hash or "–", "created": p.created}])
    if p.steps:
        prov += _table([{"step": st.name, "parameters": json.dumps(st.parameters, default=str)} for st in p.steps])
    title = title or f"TrackVib — {result.scenario.get('name', result.kind)}"
    warn = "".join(f"<li>{html.escape(w)}</li>" for w in result.warnings)
    return f"""<!doctype html><html lang="en"><head><meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>body{{font-family:system-ui,sans-serif;max-width:1200px;margin:auto;padding:1em;color:#222}}
table{{border-collapse:collapse;margin:.5em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;font-size:13px;text-align:left}}
th{{background:#f1f4f8}}pre{{background:#f6f6f6;padding:.6em;font-size:12px;overflow:auto}}</style></head>
<body><h1>{html.escape(title)}</h1><p>Analysis: <b>{html.escape(result.kind)}</b>.
Values in SI units; levels in dB state their reference.</p>
{('<h2>Warnings</h2><ul>' + warn + '</ul>') if warn else ''}
{_diagnosis_html(result.diagnosis) if result.diagnosis is not None else ''}
{''.join(parts)}
<h2>Metrics</h2>{metrics}{tables}
<h2>Provenance</h2>{prov}</body></html>"""
