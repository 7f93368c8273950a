"""Figures (app.rendering.figures) and the self-contained HTML report (app.rendering.report)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import plotly.graph_objects as go
import plotly.offline
import pytest

from app.contract.results import AnalysisResult, Bound, InputSummary, OutputResult, RoadSummary
from app.rendering.figures import (
    FIGURES,
    MAX_POINTS,
    build_all,
    build_figure,
    decimate_indices,
    figure_json,
    figure_names,
    figure_title,
)
from app.rendering.report import render_report, write_report
from tests.factories import N_STEPS, make_result

EVIL = "<script>alert(1)</script>"


@pytest.fixture(scope="module")
def result() -> AnalysisResult:
    return make_result(name=EVIL)


@pytest.fixture(scope="module")
def report(result: AnalysisResult) -> str:
    return render_report(result)


def _axes(layout: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {k: v for k, v in layout.items() if re.fullmatch(r"[xy]axis\d*", k)}


def _trace(doc: dict[str, Any], name: str) -> dict[str, Any]:
    (trace,) = [t for t in doc["data"] if t.get("name") == name]
    return trace


# --------------------------------------------------------------------------- names and registry


def test_figure_names_of_a_full_result(result: AnalysisResult) -> None:
    assert figure_names(result) == [
        "inputs",
        "road",
        "output-acceleration",
        "rms-acceleration",
        "bound-inputs-acceleration",
        "bound-inputs-rms-acceleration",
        "envelope-acceleration",
        "envelope-inputs-acceleration",
        "envelope-runs-acceleration",
        "output-tire_force",
        "bound-inputs-tire_force",
        "convergence",
    ]
    assert next(iter(FIGURES)) == "inputs"
    assert all(isinstance(t, str) and callable(b) for t, b in FIGURES.values())


def test_figures_that_do_not_apply_are_not_listed() -> None:
    r = make_result(envelope=False, rms=False)
    names = figure_names(r)
    assert not [n for n in names if n.startswith(("envelope", "rms-", "bound-inputs-rms"))]
    assert "output-acceleration" in names and "bound-inputs-acceleration" in names


@pytest.mark.parametrize(
    "name",
    [
        "nope",
        "output-speed",
        "envelope-tire_force",
        "output",
        "envelope-inputs-tire_force",
        "envelope-runs-tire_force",
        "envelope-inputs-series-acceleration",
    ],
)
def test_unknown_figure_name_raises_key_error(result: AnalysisResult, name: str) -> None:
    with pytest.raises(KeyError):
        build_figure(result, name)
    with pytest.raises(KeyError):
        figure_json(result, name)
    with pytest.raises(KeyError):
        figure_title(result, name)


def test_envelope_figures_absent_when_the_mode_did_not_run() -> None:
    r = make_result(envelope=False)
    with pytest.raises(KeyError):
        build_figure(r, "envelope-acceleration")


# --------------------------------------------------------------------------- every figure


def test_every_figure_builds_and_serializes(result: AnalysisResult) -> None:
    names = figure_names(result)
    built = build_all(result)
    assert list(built) == names
    for name in names:
        fig = build_figure(result, name)
        go.Figure(fig.to_plotly_json())  # plotly's validators accept it (strict: unknown raises)
        doc = figure_json(result, name)
        text = json.dumps(doc, allow_nan=False)  # strict JSON: no NaN, no numpy types
        assert "bdata" not in text  # plain arrays, readable by any plotly.js
        assert doc["data"], name
        assert doc["layout"]["title"]["text"], name
        assert figure_title(result, name)


def test_every_axis_title_has_a_unit(result: AnalysisResult) -> None:
    for name in figure_names(result):
        axes = _axes(figure_json(result, name)["layout"])
        assert axes, name
        for key, axis in axes.items():
            title = axis.get("title", {}).get("text", "")
            assert re.search(r"\[[^\]]+\]", title), f"{name}.{key}: {title!r}"


def test_units_of_inputs_and_outputs_reach_the_axes(result: AnalysisResult) -> None:
    layout = figure_json(result, "output-acceleration")["layout"]
    assert layout["xaxis"]["title"]["text"].endswith("[m/s²]")
    titles = [a["title"]["text"] for a in _axes(figure_json(result, "inputs")["layout"]).values()]
    assert "m1 [kg]" in titles and "k2 [N/m]" in titles and "G0 [m³/cycle]" in titles
    road = figure_json(result, "road")["layout"]
    assert road["xaxis2"]["type"] == "log" and road["yaxis2"]["type"] == "log"
    assert "[cycle/m]" in road["xaxis2"]["title"]["text"]
    assert "[m³]" in road["yaxis2"]["title"]["text"]
    assert "class C" in road["title"]["text"]


def test_figures_are_deterministic(result: AnalysisResult) -> None:
    again = AnalysisResult.model_validate_json(result.model_dump_json())
    for name in figure_names(result):
        assert json.dumps(figure_json(result, name)) == json.dumps(figure_json(again, name))


# --------------------------------------------------------------------------- content


def test_output_figure_has_bounds_cross_checks_and_flags(result: AnalysisResult) -> None:
    doc = figure_json(result, "output-acceleration")
    hist = sorted(result.outputs["acceleration"].history, key=lambda b: b.alpha)
    lower = _trace(doc, "fuzzy lower bound (soa)")
    assert lower["x"] == [b.lower for b in hist] and lower["y"] == [b.alpha for b in hist]
    mc = _trace(doc, "Monte Carlo hull (cross-check)")
    assert mc["marker"]["color"] == "#e41a1c" and mc["mode"] == "markers"
    vx = _trace(doc, "vertex hull (cross-check)")
    assert len(vx["x"]) == 2 * len(hist)
    miss = _trace(doc, "proven miss: cross-check value taken")
    assert miss["marker"]["symbol"] == "star"
    assert miss["y"] == [0.5] and "vertex" in miss["hovertext"][0]
    clamp = _trace(doc, "clamped by α-nesting")
    assert clamp["y"] == [1.0] and clamp["x"] == [hist[2].lower]


def test_bound_inputs_show_degenerate_intervals(result: AnalysisResult) -> None:
    doc = figure_json(result, "bound-inputs-acceleration")
    assert "(argmin = argmax) at α = 0, 0.5" in doc["layout"]["title"]["subtitle"]["text"]
    at_lo = [t for t in doc["data"] if t.get("name", "").startswith("input at the lower")]
    at_hi = [t for t in doc["data"] if t.get("name", "").startswith("input at the upper")]
    assert len(at_lo) == len(at_hi) == 3  # one subplot per input
    assert [t["x"] for t in at_lo] == [t["x"] for t in at_hi]  # argmin == argmax
    other = figure_json(result, "bound-inputs-tire_force")
    # tire force: distinct inputs at the bounds (α = 1 is the crisp peak: not degenerate)
    assert "argmin = argmax) at" not in other["layout"]["title"]["subtitle"]["text"]


def test_envelope_decimation_keeps_global_extremes_and_caps_length(
    result: AnalysisResult,
) -> None:
    doc = figure_json(result, "envelope-acceleration")
    for level in result.outputs["acceleration"].envelope:
        a = f"{level.alpha:g}"
        lo = _trace(doc, f"α = {a}")
        hi = _trace(doc, f"α = {a} upper(t)")
        assert len(level.lower_array()) == N_STEPS > MAX_POINTS
        assert 0 < len(lo["y"]) <= MAX_POINTS and len(lo["x"]) == len(lo["y"])
        assert 0 < len(hi["y"]) <= MAX_POINTS
        assert min(lo["y"]) == min(level.lower_array())  # exactly, not approximately
        assert max(hi["y"]) == max(level.upper_array())
        assert lo["fill"] == "tonexty"
        t = np.asarray(result.time)
        i = int(np.argmin(level.lower_array()))
        assert t[i] in lo["x"]  # at its own time
        assert lo["x"] == sorted(lo["x"])
    # α = 0 (lightest, widest) drawn first, darker levels on top
    fills = [t["fillcolor"] for t in doc["data"] if t.get("fill") == "tonexty"]
    assert fills == sorted(fills, reverse=True)


def _runs_by_scan(values: list[float], lo: float, hi: float) -> list[tuple[str, int, int]]:
    """Stretches (end, first step, last step + 1) at one end of [lo, hi], by a plain loop."""
    tol = 1e-6 * (hi - lo)
    runs: list[tuple[str, int, int]] = []
    current: str | None = None
    for i, v in enumerate(values):
        end = "low" if v <= lo + tol else "high" if v >= hi - tol else None
        if end is not None and end == current:
            runs[-1] = (end, runs[-1][1], i + 1)
        elif end is not None:
            runs.append((end, i, i + 1))
        current = end
    return runs


def test_envelope_runs_are_the_longest_stretches_at_one_end(result: AnalysisResult) -> None:
    """Per input and side, the bars are the five longest stretches of the α = 0 envelope's
    attaining input at one end of its cut, each at its own time and of its own length, as a
    plain scan of the time steps finds them; the row names how many stretches there are."""
    doc = figure_json(result, "envelope-runs-acceleration")
    bars = [t for t in doc["data"] if t["type"] == "bar"]
    assert {t["name"] for t in bars} == {"at the low end of its cut", "at the high end of its cut"}
    drawn: dict[str, list[tuple[str, float, float]]] = {}
    for t in bars:
        end = "low" if "low" in t["name"] else "high"
        for y, base, x in zip(t["y"], t["base"], t["x"], strict=True):
            drawn.setdefault(y, []).append((end, base, x))
    lvl = result.outputs["acceleration"].envelope[0]
    assert lvl.alpha == 0.0
    names = lvl.point_names()
    points = lvl.point_table().tolist()
    time = result.time
    dt = time[1] - time[0]
    rows = []
    for name, inp in result.inputs.items():
        cut = inp.cuts[0]
        column = names.index(name)
        for side, which in (("lower", lvl.argmin_indices()), ("upper", lvl.argmax_indices())):
            per_step = [points[k][column] for k in which.tolist()]
            runs = _runs_by_scan(per_step, cut.lower, cut.upper)
            longest = sorted(runs, key=lambda r: (-(r[2] - r[1]), r[1]))[:5]
            row = f"{name.rsplit('.', 1)[-1]} at {side}(t): {len(runs):,} stretches"
            if runs:
                row += f", longest {(longest[0][2] - longest[0][1]) * dt:.3g} s"
            rows.append(row)
            want = sorted((e, time[a], (b - a) * dt) for e, a, b in longest)
            got = sorted(drawn.get(row, []))
            assert len(got) == len(want) <= 5, row
            for (ge, gb, gx), (we, wb, wx) in zip(got, want, strict=True):
                assert ge == we and gb == pytest.approx(wb) and gx == pytest.approx(wx), row
    assert set(drawn) <= set(rows)
    assert doc["layout"]["yaxis"]["categoryarray"] == rows
    assert doc["layout"]["xaxis"]["title"]["text"] == "time [s]"


def test_convergence_and_road_figures(result: AnalysisResult) -> None:
    doc = figure_json(result, "convergence")
    traces = doc["data"]
    assert len(traces) == len(result.convergence)
    assert sum(1 for t in traces if t["showlegend"]) == 6  # one per (side, α)
    road = figure_json(result, "road")
    height = road["data"][0]
    assert len(height["y"]) <= MAX_POINTS
    assert min(height["y"]) == min(result.road.height)
    assert max(height["y"]) == max(result.road.height)


# --------------------------------------------------------------------------- decimation


@pytest.mark.parametrize("keep", ["min", "max", "both"])
@pytest.mark.parametrize("n", [1, 3999, 4000, 4001, 12345, 100_000])
def test_decimate_indices(keep: Any, n: int) -> None:
    rng = np.random.default_rng(n)
    v = rng.standard_normal(n)
    idx = decimate_indices(v, MAX_POINTS, keep=keep)
    assert idx.size <= MAX_POINTS
    assert np.all(np.diff(idx) > 0) and idx[0] >= 0 and idx[-1] < n
    if n <= MAX_POINTS:
        assert idx.size == n
    if keep in ("min", "both"):
        assert v[idx].min() == v.min()
    if keep in ("max", "both"):
        assert v[idx].max() == v.max()


def test_decimate_indices_ignores_nan() -> None:
    v = np.linspace(0.0, 1.0, 10_000)
    v[::3] = np.nan
    idx = decimate_indices(v, 100, keep="min")
    assert not np.isnan(v[idx]).any()
    assert v[idx].min() == np.nanmin(v)


# --------------------------------------------------------------------------- sparse results


def _sparse_result() -> AnalysisResult:
    """One crisp-ish output with history bounds only: no cross-checks, no road, no traces."""
    inp = InputSummary(
        unit="kg",
        kind="triangular",
        cuts=[{"lower": 1.0, "upper": 3.0}],  # type: ignore[list-item]
        alphas=[0.0],
        membership_x=[1.0, 2.0, 3.0],
        membership_mu=[0.0, 1.0, 0.0],
    )
    return AnalysisResult(
        fuzzyride_version="0.1.0",
        spec={},
        static_wheel_load=3000.0,
        time=[0.0, 0.1],
        inputs={"model.m1": inp},
        road=RoadSummary(kind="profile", height=[]),
        outputs={
            "working_space": OutputResult(
                unit="m",
                history=[
                    Bound(alpha=0.0, lower=-0.01, upper=0.02, argmin={}, argmax={}, evaluations=4)
                ],
            )
        },
        evaluations=4,
        elapsed_s=0.1,
        method="vertex",
    )


def test_sparse_result_builds_and_reports() -> None:
    r = _sparse_result()
    assert figure_names(r) == ["inputs", "output-working_space", "bound-inputs-working_space"]
    for name in figure_names(r):
        json.dumps(figure_json(r, name), allow_nan=False)
    html = render_report(r)
    assert "fuzzyride report: analysis" in html
    assert html.count("Plotly.newPlot(") == 3


# --------------------------------------------------------------------------- report


def _without_plotlyjs(report: str) -> str:
    js = plotly.offline.get_plotlyjs()
    assert report.count(js) == 1
    return report.replace(js, "")


def test_report_embeds_plotlyjs_once_in_the_head(report: str) -> None:
    js = plotly.offline.get_plotlyjs()
    head, _, body = report.partition("</head>")
    assert js in head and js not in body


def test_report_loads_nothing_external(report: str) -> None:
    rest = _without_plotlyjs(report)
    assert "http://" not in rest and "https://" not in rest
    assert not re.search(r"<script\b[^>]*\bsrc\s*=", rest, re.I)
    assert not re.search(r"<link\b", rest, re.I)
    assert not re.search(r"<img\b", rest, re.I)
    assert not re.search(r"<iframe\b", rest, re.I)
    assert not re.search(r"@import|url\(", rest, re.I)
    assert "Content-Security-Policy" in rest and "default-src 'none'" in rest
    # the only hrefs are in-page anchors
    hrefs = re.findall(r"\bhref\s*=\s*['\"]([^'\"]*)", rest, re.I)
    assert hrefs and all(h.startswith("#") for h in hrefs)


def test_report_escapes_the_spec_name(report: str) -> None:
    assert EVIL not in report
    assert "<script>alert" not in report
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in report
    assert "<title>fuzzyride report: &lt;script&gt;alert(1)&lt;/script&gt;</title>" in report


def test_report_has_every_figure_summary_table_and_spec(
    report: str, result: AnalysisResult
) -> None:
    rest = _without_plotlyjs(report)
    names = figure_names(result)
    assert rest.count("Plotly.newPlot(") == len(names)
    for name in names:
        assert f'id="fig-{name}"' in rest
    for text in (
        "54,321",  # evaluations
        "1 min 23 s",  # elapsed
        "3330.5 N",  # static wheel load
        "lower [m/s²]",
        "upper [N]",
        "argmin: inputs at the lower bound",
        "m1 [kg]",
        "G0 [m³/cycle]",
        "proven miss",
        "envelope pool doubling",
        "<details>",
        "&quot;alpha_levels&quot;",
    ):
        assert text in rest, text


def test_report_is_deterministic(result: AnalysisResult, report: str) -> None:
    assert render_report(result) == report


def test_write_report(tmp_path: Path, result: AnalysisResult, report: str) -> None:
    path = write_report(result, tmp_path / "report.html")
    assert path.read_text(encoding="utf-8") == report
