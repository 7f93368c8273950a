"""Benchmark of the report's figures: every figure of a result built and rendered into the HTML
report, on the plain-data figures (:mod:`app.rendering.figures._figure`) against the same builders
on plotly's graph objects (the naive approach, the library the plain figures replace:
``tests/plotly_backed.py``), in the same run, on the same results.

The results are those of the ``paper`` preset (the paper case: history, envelope, Monte Carlo)
and of the ``full-car-spectral`` preset (the full car in the frequency domain), 23 and 38 figures,
each run once at the preset's own budget. One process, serial (``workers=1``); best and median
of ``--repeats`` calls of :func:`app.rendering.report.render_report` (its figures built inside).

Measured on a 2-core AVX2 machine (2026-12-25): the paper case's report 0.13 s against plotly's
0.96 s (7.5 times faster), the full car's 0.17 s against 2.27 s (13.4 times);
``report_figures_per_s=206.0 ratio_vs_plotly=10.90``.

Run: ``python benchmarks/bench_figures.py [--repeats 3]``. The last line is
``report_figures_per_s=<float> ratio_vs_plotly=<float>`` (figures per second over both reports).
"""

from __future__ import annotations

import argparse
import warnings

from _common import best_and_median  # also puts the repository root on sys.path

from app.analysis import run_analysis
from app.contract.presets import load_preset
from app.contract.spec import parse_spec
from app.rendering.figures import figure_names
from app.rendering.report import render_report
from tests.plotly_backed import plotly_backed

PRESETS = ("paper", "full-car-spectral")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = {p: run_analysis(parse_spec(load_preset(p))) for p in PRESETS}
    n_figures = sum(len(figure_names(r)) for r in results.values())
    total = {"plain": 0.0, "plotly": 0.0}
    for preset, result in results.items():
        render_report(result)  # first calls: imports, caches
        with plotly_backed():
            render_report(result)
        plain, plain_med = best_and_median(lambda r=result: render_report(r), args.repeats)
        with plotly_backed():
            ref, ref_med = best_and_median(lambda r=result: render_report(r), args.repeats)
        total["plain"] += plain
        total["plotly"] += ref
        print(
            f"{preset}: {len(figure_names(result))} figures; report {plain:.3f} s (median "
            f"{plain_med:.3f}) against plotly's {ref:.3f} s (median {ref_med:.3f}): "
            f"{ref / plain:.1f} times faster"
        )
    print(
        f"report_figures_per_s={n_figures / total['plain']:.1f} "
        f"ratio_vs_plotly={total['plotly'] / total['plain']:.2f}"
    )


if __name__ == "__main__":
    main()
