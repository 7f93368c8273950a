"""The figures as plain data (:mod:`app.rendering.figures._figure`) against plotly, whose
``graph_objects`` they replace: every method replayed on both with the same arguments gives the
same ``to_plotly_json`` document, and every figure of the presets passes plotly's validators
unchanged."""

from __future__ import annotations

import base64
import copy
import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import plotly
import plotly.graph_objects as go
import plotly.subplots
import pytest
from plotly.utils import PlotlyJSONEncoder

from app.rendering.figures import _figure as plain
from app.rendering.figures.style import _TEMPLATE


def doc_of(fig: Any) -> Any:
    """A figure's document as JSON values (typed arrays stay as plotly writes them)."""
    return json.loads(json.dumps(fig.to_plotly_json(), cls=PlotlyJSONEncoder))


def both(rows: int = 0, **grid: Any) -> tuple[Any, plain.Figure]:
    if rows:
        return (
            plotly.subplots.make_subplots(rows=rows, cols=1, **grid),
            plain.make_subplots(rows=rows, cols=1, **grid),
        )
    return go.Figure(), plain.Figure()


TRACES = [
    {
        "x": np.linspace(0.0, 1.0, 7),
        "y": [1, 2.5, None, np.float64(4.0), 5, 6, 7],
        "mode": "lines+markers",
        "line_width": 2,
        "line": {"color": "#2166ac", "dash": "dash"},
        "marker": {"size": 8, "symbol": "circle-open", "color": "rgba(1,2,3,0.5)"},
        "name": "α = 0.5 lower",
        "legendgroup": "a0.5",
        "showlegend": False,
        "hovertemplate": "%{y:.4g} m<extra></extra>",
        "customdata": [np.array([1.0, 2.0]), (3.0, 4.0)],
    },
    {
        "x": (0.0, 1.0),
        "y": np.array([1, 2], dtype=np.int64),
        "fill": "tonexty",
        "fillcolor": "rgba(33,102,172,0.55)",
        "error_y": {"type": "data", "array": [0.1, 0.2]},
    },
]


def replay(fig: Any, *, row: int | None = None) -> None:
    at: dict[str, Any] = {"row": row, "col": 1} if row else {}
    fig.add_trace(
        go.Scatter(**copy.deepcopy(TRACES[0]))
        if isinstance(fig, go.Figure)
        else plain.scatter(**copy.deepcopy(TRACES[0])),
        **at,
    )
    fig.add_trace(
        go.Scatter(**copy.deepcopy(TRACES[1]))
        if isinstance(fig, go.Figure)
        else plain.scatter(**copy.deepcopy(TRACES[1])),
        **at,
    )
    bar = {"x": ["a", "b"], "y": [1, 2], "orientation": "v", "marker_color": "#762a83"}
    fig.add_trace(go.Bar(**bar) if isinstance(fig, go.Figure) else plain.bar(**bar), **at)
    fig.update_xaxes(type="log", title_text="frequency [Hz]", **at)
    fig.update_yaxes({"range": [0, 1.05]}, title={"text": "α"}, **at)
    fig.add_vline(x=0.3, line={"color": "#e41a1c", "dash": "dash"}, **at)
    fig.add_hline(y=0.7, line={"color": "#999", "dash": "dot"}, **at)
    fig.add_vrect(
        x0=0.1, x1=0.2, fillcolor="#9ecae1", opacity=0.12, line_width=0, layer="below", **at
    )
    fig.add_annotation(
        text="a note",
        xref="paper",
        yref=f"y{row if row and row > 1 else ''} domain",
        x=0.0,
        y=1.08,
        showarrow=False,
        font={"size": 11},
    )


def finish(fig: Any) -> None:
    fig.update_layout(
        template=go.layout.Template(_TEMPLATE) if isinstance(fig, go.Figure) else _TEMPLATE,
        title={"text": "A<br>title", "x": 0.0, "subtitle": {"text": "sub", "font": {"size": 11}}},
        height=430,
        margin={"l": 60, "r": 20, "t": 80, "b": 20},
        legend={"orientation": "h", "y": -0.02, "yref": "container"},
        showlegend=True,
        paper_bgcolor="#fefefe",
        xaxis_title_standoff=4,
    )
    fig.update_layout(margin={"t": 42}, title={"text": ""})
    fig.update_annotations(font={"size": 12})


def test_a_plain_figure_is_plotly_s_figure() -> None:
    ref, ours = both()
    replay(ref)
    replay(ours)
    assert doc_of(ours) == doc_of(ref)  # with plotly's default template
    finish(ref)
    finish(ours)
    assert doc_of(ours) == doc_of(ref)


@pytest.mark.parametrize("rows", [1, 2, 3, 5])
@pytest.mark.parametrize("spacing", [0.02, 0.1, 0.249])
def test_a_grid_of_subplots_is_plotly_s_grid(rows: int, spacing: float) -> None:
    titles = [f"panel {k}" if k != 2 else "" for k in range(1, rows + 1)]
    ref, ours = both(rows, subplot_titles=titles, vertical_spacing=spacing)
    assert doc_of(ours) == doc_of(ref)
    for r in range(1, rows + 1):
        replay(ref, row=r if rows > 1 else None)
        replay(ours, row=r if rows > 1 else None)
    ref.update_xaxes(showgrid=False)  # every axis of the grid
    ours.update_xaxes(showgrid=False)
    finish(ref)
    finish(ours)
    assert doc_of(ours) == doc_of(ref)


def test_reading_a_figure_as_plotly_reads_it() -> None:
    ref, ours = both(2, subplot_titles=["a", "b"], vertical_spacing=0.1)
    replay(ref, row=2)
    replay(ours, row=2)
    finish(ref)
    finish(ours)
    for a, b in zip(ref.data, ours.data, strict=True):
        assert (a.name, a.xaxis, a.yaxis, a.type) == (b.name, b.xaxis, b.yaxis, b.type)
        assert (a.fill if a.type == "scatter" else None) == b.fill
        np.testing.assert_array_equal(np.asarray(a.x), np.asarray(b.x))
    assert [a.text for a in ref.layout.annotations] == [a.text for a in ours.layout.annotations]
    assert (ref.layout.margin.t, ref.layout.height, ref.layout.yaxis2.range) == (
        ours.layout.margin.t,
        ours.layout.height,
        tuple(ours.layout.yaxis2.range),
    )
    assert ref.layout.title.subtitle.text == ours.layout.title.subtitle.text


def test_a_row_outside_the_grid_is_refused() -> None:
    fig = plain.make_subplots(rows=2, vertical_spacing=0.1)
    with pytest.raises(ValueError, match="row=3"):
        fig.add_trace(plain.scatter(x=[0], y=[0]), row=3, col=1)
    with pytest.raises(ValueError, match="needs its row"):
        fig.add_vline(x=0.0)
    with pytest.raises(ValueError, match="row=1"):
        plain.Figure().update_xaxes(row=1, col=1, type="log")


def test_the_html_is_plotly_s_html() -> None:
    ref, ours = both()
    replay(ref)
    replay(ours)
    finish(ref)
    finish(ours)
    kw = {"full_html": False, "include_plotlyjs": False, "div_id": "fig-x"}
    pattern = r"Plotly\.newPlot\(\s*\"fig-x\",\s*(\[.*?\]),\s*(\{.*\}),\s*\{"
    a, b = (re.search(pattern, f.to_html(**kw), re.S) for f in (ref, ours))
    assert a and b
    assert json.loads(b.group(1)) == json.loads(a.group(1))
    assert json.loads(b.group(2)) == json.loads(a.group(2))


def test_every_underscored_property_name_of_plotly_is_known() -> None:
    """The names kept whole by the magic-underscore rule are every property of plotly's figure
    classes whose name has an underscore (read off plotly's generated classes)."""
    root = Path(plotly.__file__).parent / "graph_objs"
    names: set[str] = set()
    for path in root.rglob("*.py"):
        names |= set(
            re.findall(r"@property\s+def ([a-z0-9]+_[a-z0-9_]+)\(self\)", path.read_text())
        )
    assert names and names == set(plain._OWN_UNDERSCORE)


@pytest.fixture(scope="module")
def preset_results() -> dict[str, Any]:
    """Tiny runs of presets that between them draw every figure family."""
    import warnings

    from app.analysis import run_analysis
    from app.contract.spec import parse_spec
    from app.design import run_design
    from app.design.flow import finish_design
    from tests.test_every_command import tiny

    out: dict[str, Any] = {}
    cases = [
        ("paper-limits", ["history", "envelope", "spectral"]),
        ("paper-probability-spectral", ["spectral"]),
        ("paper-probability", ["history"]),
        ("paper-nonlinear", ["history", "envelope"]),
        ("half-car", ["history", "envelope", "spectral"]),
    ]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for preset, modes in cases:
            out[preset] = run_analysis(parse_spec(tiny(preset, modes)), workers=1)
        spec = parse_spec(tiny("paper-design", ["spectral"]))
        out["paper-design"] = finish_design(spec, run_design(spec)[1])
    return out


def test_every_figure_family_draws_what_plotly_draws(preset_results: dict[str, Any]) -> None:
    """The same builders on plotly's graph objects (tests/plotly_backed.py) and on the plain
    figures give the same document, for the first figure of each kind of every result; plotly's
    objects validate every property as they are set (an unknown one raises)."""
    from app.rendering.figures import build_figure
    from app.rendering.figures.registry import _index
    from tests.plotly_backed import plotly_backed

    kinds: set[str] = set()
    for preset, result in preset_results.items():
        first: dict[str, str] = {}
        for name, (kind, _) in _index(result).items():
            first.setdefault(kind, name)
        kinds |= set(first)
        for name in first.values():
            ours = doc_of(build_figure(result, name))
            with plotly_backed():
                ref = build_figure(result, name)
            assert isinstance(ref, go.Figure)
            assert ours == doc_of(ref), (preset, name, differences(doc_of(ref), ours))
    assert {"inputs", "road", "output", "envelope", "limits", "elements", "pbox", "design"} <= kinds


def plotly_plain_json(doc: dict[str, Any]) -> Any:
    """A figure's document as plain JSON the way plotly writes it: its typed arrays decoded to
    lists of floats and everything through plotly's JSON encoder (non-finite → null)."""

    def plain(obj: Any) -> Any:
        if isinstance(obj, np.ndarray):
            return obj.astype(float).ravel().tolist()
        if isinstance(obj, dict):
            if "bdata" in obj and "dtype" in obj:
                raw = base64.b64decode(obj["bdata"])
                return plain(np.frombuffer(raw, dtype=np.dtype(obj["dtype"])))
            return {k: plain(v) for k, v in obj.items()}
        if isinstance(obj, list | tuple):
            return [plain(v) for v in obj]
        return obj

    return json.loads(json.dumps(plain(doc), cls=PlotlyJSONEncoder))


def test_the_api_s_figure_json_is_plotly_s_document_as_plain_json(
    preset_results: dict[str, Any],
) -> None:
    """figure_doc (the API's and the worker's figure JSON) is the plotly document with plain
    arrays, for every figure of the presets; strict JSON (no NaN, no typed arrays)."""
    from app.rendering.figures import build_all, figure_doc

    n = 0
    for preset, result in preset_results.items():
        for name, fig in build_all(result).items():
            doc = figure_doc(fig)
            ref = plotly_plain_json(fig.to_plotly_json())
            assert doc == ref, (preset, name, differences(ref, doc))
            assert "bdata" not in json.dumps(doc, allow_nan=False)
            n += 1
    assert n > 100


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Where two JSON documents differ (the paths, a few)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}.{k}: only in one" for k in set(a) ^ set(b)]
        for k in set(a) & set(b):
            out += differences(a[k], b[k], f"{path}.{k}")
        return out[:10]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{path}[{i}]")
        ][:10]
    return [] if a == b else [f"{path}: {str(a)[:80]} != {str(b)[:80]}"]
