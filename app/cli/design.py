"""``fuzzyride design SPEC --out DIR``: robust design (a spec with a ``design`` section).

The outer search (:mod:`app.engine.design`) over the design variables, each design's inner fuzzy
analysis in ``--workers`` local processes, then the full analysis of the best design:
``result.json`` (with its ``design`` section) and ``report.html`` (with the design section).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

__all__ = ["cmd_design", "register"]


def cmd_design(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    UsageError, load_spec = args.design_usage_error, args.design_load_spec
    from app.design.flow import run_design_analysis
    from app.rendering.report import write_report

    spec = load_spec(args.spec, args.set)
    if spec.design is None:
        raise UsageError("the spec has no design section (see README: Robust design)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    if workers < 1:
        raise UsageError("--workers must be at least 1")
    bar = tqdm(total=1000, unit="‰", disable=args.quiet, file=sys.stderr)

    def progress(fraction: float, stage: str) -> None:
        bar.n = min(1000, round(1000 * fraction))
        bar.set_description_str(stage[:60].ljust(60), refresh=False)
        bar.refresh()

    try:
        result = run_design_analysis(spec, workers=workers, progress=progress)
    finally:
        bar.close()
    result_path = out / "result.json"
    result_path.write_text(result.model_dump_json(), encoding="utf-8")
    report_path = out / "report.html"
    write_report(result, report_path, workers=workers)
    d = result.design
    assert d is not None
    best = ", ".join(f"{k} = {v:.6g}" for k, v in d["best"].items())
    print(f"best design: {best}; objectives {d['objectives']}; feasible: {d['feasible']}")
    for name, p in d["constraints"].items():
        print(f"  constraint {name!r}: possibility of exceeding {p:.3g}")
    print(
        f"{d['designs']} designs ({d['evaluations']} inner evaluations) in "
        f"{result.elapsed_s:.1f} s; wrote {result_path} and {report_path}"
    )
    return 0


def register(sub: Any, *, load_spec: Any, usage_error: type[Exception]) -> None:
    """Add the ``design`` command to the CLI's subparsers (``load_spec``/``usage_error``: the
    CLI's spec loader and usage error, passed in so this module does not import the CLI)."""
    p = sub.add_parser("design", help="robust design: best crisp design under the fuzzy inputs")
    p.add_argument("spec", metavar="SPEC", help="spec JSON file, '-' for stdin, or preset:NAME")
    p.add_argument("--set", action="append", default=[], metavar="PATH=VALUE")
    p.add_argument("--out", default="out", metavar="DIR", help="output folder (default: out)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="processes")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_design, design_load_spec=load_spec, design_usage_error=usage_error)
