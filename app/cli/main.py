"""The ``fuzzyride`` command line: thin handlers that parse, call the layer below, and format.

Bad input (an unreadable, empty or invalid spec, a bad ``--set``, an ``--out`` that is a file,
``--workers 0``) exits with code 2 and one line naming the field or the path, before any output
folder is created; nothing prints a traceback unless ``FUZZYRIDE_DEBUG=1``.

Plausibility warnings (:mod:`app.contract.plausibility`) and a run's warnings (proven misses, the
tire's lift-off) go to stderr as lines ``warning: ...``; they never change the exit code.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from app import __version__
from app.cli.common import (
    EXIT_USAGE,
    UsageError,
    budget_arguments,
    check_out_path,
    cli_limits,
    echo_overrides,
    load_spec,
    out_arguments,
    output_folder,
    print_warnings,
    spec_arguments,
    workers_arguments,
    workers_of,
)
from app.contract.presets import PRESETS, preset_text
from app.contract.results import AnalysisResult
from app.contract.spec import Spec

# --------------------------------------------------------------------------- spec loading


# --------------------------------------------------------------------------- commands


def cmd_preset(args: argparse.Namespace) -> int:
    if args.list or not args.name:
        for name, text in PRESETS.items():
            print(f"{name:16s} {text}")
        return 0
    try:
        sys.stdout.write(preset_text(args.name))
    except KeyError as exc:
        raise UsageError(str(exc.args[0])) from None
    return 0


def time_column(time: Any) -> list[float]:
    """Time values without float noise: ``0.013000000000000001`` → ``0.013`` (12 significant
    digits, far below any dt)."""
    return [float(f"{t:.12g}") for t in time.tolist()]


def no_negative_zero(values: Any) -> list[float]:
    """``-0.0`` → ``0.0`` (adding 0.0 changes no other value)."""
    return (values + 0.0).tolist()


def cmd_simulate(args: argparse.Namespace) -> int:
    import numpy as np

    from app.analysis.problem import build_problem
    from app.contract.catalog import unit_of
    from app.contract.plausibility import lift_off_message, plausibility_messages
    from app.engine.nonlinear import ELEMENT_FORCES
    from app.engine.vehicle import QuarterCarProblem

    check_out_path(args.out)
    spec = load_spec(args.spec, args.set)
    overrides = echo_overrides(args.set)
    print_warnings(plausibility_messages(spec))
    out = output_folder(args.out)
    problem = build_problem(spec)
    values = problem.base
    forces = bool(getattr(args, "element_forces", False))
    force_names: tuple[str, ...] = ()
    if forces:
        # the element forces' histories: the quarter car's, or per corner of a ride model
        force_names = (
            ELEMENT_FORCES
            if isinstance(problem, QuarterCarProblem)
            else problem.element_force_names
        )
        result = problem.simulate({}, histories=True, element_forces=True)
    else:
        result = problem.simulate({}, histories=True)
    time = time_column(problem.time)
    heights = problem.road_height()
    assert result.histories is not None
    histories = {name: np.asarray(result.histories[name][0]) for name in spec.outputs}
    loads = {c: float(v[0]) for c, v in spec.vehicle_model().static_loads(values).items()}
    load = next(iter(loads.values()))
    road: Any
    if isinstance(heights, dict):  # a ride model: the road each wheel meets
        road = {c: no_negative_zero(np.asarray(h)) for c, h in heights.items()}
        road_columns = {f"road_{c}_m": v for c, v in road.items()}
    else:
        road = no_negative_zero(heights)
        road_columns = {"road_m": road}
    doc: dict[str, Any] = {
        "spec": spec.model_dump(mode="json"),
        "overrides": list(args.set),
        "parameters": values,
        "static_wheel_load": load,
        **({"static_loads": loads} if isinstance(heights, dict) else {}),
        "time": time,
        "road": road,
        "outputs": {k: no_negative_zero(v) for k, v in histories.items()},
        "summary": {
            name: {
                "min": float(result.minimum[name][0]) + 0.0,
                "max": float(result.maximum[name][0]) + 0.0,
                "rms": float(result.rms[name][0]),
            }
            for name in spec.outputs
        },
    }
    if forces:
        doc["element_forces"] = {
            name: no_negative_zero(np.asarray(result.histories[name][0])) for name in force_names
        }
    if result.fractions is not None:
        # the nonlinear quarter car: the shares of the duration airborne and on each stop
        doc["fractions"] = {k: float(v[0]) for k, v in result.fractions.items()}
    spectral = _spectral_at(spec, values)
    if spectral is not None:
        doc["spectral"] = spectral
    json_path = out / "simulation.json"
    json_path.write_text(json.dumps(doc), encoding="utf-8")
    csv_path = out / "simulation.csv"
    with csv_path.open("w", newline="", encoding="utf-8") as fh:
        fh.write(f"# fuzzyride {__version__} simulate {args.spec}: spec {spec.name!r}\n")
        fh.write(f"# --set overrides: {overrides or 'none'}\n")
        fh.write(
            "# parameters (peak values): "
            + ", ".join(f"{k}={v:g}" for k, v in values.items())
            + "\n"
        )
        writer = csv.writer(fh)
        extra = doc.get("element_forces", {})
        writer.writerow(
            [
                "time_s",
                *road_columns,
                *(_csv_header(n) for n in spec.outputs),
                *(f"{n}_N" for n in extra),
            ]
        )
        cols = [
            time,
            *road_columns.values(),
            *(doc["outputs"][n] for n in spec.outputs),
            *extra.values(),
        ]
        writer.writerows(zip(*cols, strict=True))

    for name in spec.outputs:
        s = doc["summary"][name]
        print(
            f"{name:14s} min {s['min']:+.5g}  max {s['max']:+.5g}  rms {s['rms']:.5g}  "
            f"[{unit_of(name)}]"
        )
    for corner, corner_load in loads.items():
        force = _lowest_tire_force(doc["summary"], values, corner)
        if force is not None and force < -corner_load:
            where = f"at the {corner.replace('_', ' ')} wheel" if corner else ""
            print_warnings([lift_off_message(force, corner_load, where)])
    for name, row in (spectral or {}).items():
        text = "  ".join(f"{k} {v:.5g}" for k, v in row.items())
        print(f"{name:14s} spectral: {text}")
    if "fractions" in doc:
        text = ", ".join(
            f"{k.replace('_', ' ')} {100 * v:.3g} %" for k, v in doc["fractions"].items()
        )
        print(f"share of the duration: {text}")
    print(f"wrote {json_path} and {csv_path}")
    return 0


def _lowest_tire_force(
    summary: dict[str, Any], values: dict[str, float], corner: str = ""
) -> float | None:
    """The lowest dynamic tire force [N] of a simulation at ``corner`` (``""``: the quarter
    car's): the tire force's minimum, or −k2 times road holding's maximum."""
    prefix = f"{corner}_" if corner else ""
    if f"{prefix}tire_force" in summary:
        return float(summary[f"{prefix}tire_force"]["min"])
    if f"{prefix}road_holding" in summary:
        axle = corner.split("_")[0]
        k2 = values["model.k2"] if not corner else values[f"model.{axle}.k2"]
        return -float(k2) * float(summary[f"{prefix}road_holding"]["max"])
    return None


def _spectral_at(spec: Spec, values: dict[str, float]) -> dict[str, dict[str, float]] | None:
    """Every spectral statistic that applies to each output at ``values`` (an ISO 8608 road
    only; ``None`` for a measured profile): ``{output: {statistic: value}}``."""
    import numpy as np

    from app.analysis.spectral_part import spectral_statistics_of
    from app.contract.road_spec import Iso8608RoadSpec

    elements: tuple[str, ...] = getattr(spec.model, "nonlinear_elements", ())
    if not isinstance(spec.road, Iso8608RoadSpec) or elements:
        return None  # a measured profile, or nonlinear elements (the spectral mode is linear)
    one = {k: np.array([v]) for k, v in values.items()}
    stats = spectral_statistics_of(spec, one, list(spec.outputs), None)
    return {o: {k: float(v[0]) for k, v in stats[o].items()} for o in spec.outputs}


def _csv_header(name: str) -> str:
    """``acceleration`` → ``acceleration_m_per_s2``: the output's name and catalog unit."""
    from app.contract.catalog import unit_of

    unit = unit_of(name).replace("/", "_per_").replace("^2", "2")
    return f"{name}_{unit}"


def cmd_run(args: argparse.Namespace) -> int:
    from app.analysis import run_analysis
    from app.cli.report_writer import REPORT_MODULE, ReportWriter
    from app.client.progress import ProgressBar
    from app.contract.plausibility import plausibility_messages

    workers = workers_of(args)
    check_out_path(args.out)
    limits = cli_limits(args)
    spec = load_spec(args.spec, args.set, limits=limits)
    echo_overrides(args.set)
    early = plausibility_messages(spec)
    print_warnings(early)
    out = output_folder(args.out)
    result_path = out / "result.json"
    report_path = out / "report.html"
    # with workers, a forked renderer imports the report's modules (Plotly: ~0.3 s) while the
    # analysis runs; else a part thread with no part left imports them
    report = ReportWriter.start(report_path, workers)
    try:
        bar = ProgressBar(disable=args.quiet)
        if workers > 1:
            kind = "processes" if args.parallelism == "processes" else "threads"
            bar.stage(f"starting {workers} worker {kind}")
        try:
            result = run_analysis(
                spec,
                progress=bar,
                workers=workers,
                parallelism=args.parallelism,
                prefetch=() if report.forked else (REPORT_MODULE,),
                max_evaluations=limits.max_evaluations,
            )
            bar.stage(f"writing {result_path.name} and {report_path.name}")
            result_path.write_text(result.model_dump_json(), encoding="utf-8")
            report.write(result)
        finally:
            bar.close()
    finally:
        report.close()
    print_summary(result)
    print_warnings([w for w in result.warnings if w not in early])
    if result.warnings:
        print(f"{len(result.warnings)} warning(s), also in result.json and the report")
    print(
        f"{result.evaluations} evaluations in {result.elapsed_s:.1f} s; "
        f"wrote {result_path} and {report_path}"
    )
    return 0


def print_summary(result: AnalysisResult) -> None:
    """The answer first: Π, N and α* of every limit, then the bounds per output and α (a bound
    the evaluation budget cut is marked ``(truncated)``)."""
    for lim in result.limits:
        side = f"upper {lim.upper:g}" if lim.upper is not None else f"lower {lim.lower:g}"
        star = "none" if lim.alpha_star is None else f"{lim.alpha_star:.3g}"
        cut = " (truncated)" if lim.truncated else ""
        print(
            f"limit {lim.name!r} ({lim.output} {lim.statistic} {side} {lim.unit}): "
            f"possibility {lim.possibility:.3g}, necessity {lim.necessity:.3g}, α* {star}{cut}"
        )
        if lim.probability:
            low = min(lim.probability, key=lambda c: c.alpha)
            line = (
                f"  probability of exceeding within the record at α {low.alpha:g}: "
                f"[{100 * low.lower:.3g} %, {100 * low.upper:.3g} %]"
            )
            if lim.possibility_of_probability is not None:
                line += f"; possibility above the target {lim.possibility_of_probability:.3g}"
            print(line)
    for name, res in result.outputs.items():
        for b in res.history:
            cut = " (truncated)" if b.truncated else ""
            print(
                f"{name:14s} alpha {b.alpha:4.2f}  [{b.lower:+.5g}, {b.upper:+.5g}] {res.unit}{cut}"
            )
        for sb in res.spectral:
            cut = " (truncated)" if sb.truncated else ""
            print(
                f"{name:14s} {sb.statistic:13s} alpha {sb.alpha:4.2f}  "
                f"[{sb.lower:.5g}, {sb.upper:.5g}] {sb.unit}{cut}"
            )


def cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(Spec.model_json_schema(), indent=2))
    return 0


def _seconds_text(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.2g} s" if seconds < 10 else f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} min" if seconds < 5400 else f"{seconds / 3600:.1f} h"


def cmd_validate(args: argparse.Namespace) -> int:
    from app.contract.cost import estimate_cost
    from app.contract.plausibility import plausibility_messages

    workers = workers_of(args)
    spec = load_spec(args.spec, args.set, limits=cli_limits(args))
    echo_overrides(args.set)
    print_warnings(plausibility_messages(spec))
    cost = estimate_cost(spec)
    params = ", ".join(spec.uncertain_parameters()) or "none"
    seconds, basis = cost.seconds(workers)
    steps = f" of {cost.time_steps:,} time steps" if cost.time_domain_evaluations else ""
    print(
        f"{spec.name}: valid; uncertain: {params}; about {cost.evaluations:,} evaluations{steps} "
        f"expected (at most {cost.ceiling:,})"
    )
    print(f"estimated run time: ≈ {_seconds_text(seconds)}: {basis}")
    return 0


# --------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fuzzyride",
        description="Fuzzy interval analysis of vehicle ride over uncertain parameters and roads.",
    )
    parser.add_argument("--version", action="version", version=f"fuzzyride {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    spec, out, budget = spec_arguments(), out_arguments(), budget_arguments()

    p = sub.add_parser("preset", help="print a built-in spec (paper, quick, ...)")
    p.add_argument("name", nargs="?", help="preset name; omit to list them")
    p.add_argument("--list", action="store_true", help="list the presets")
    p.set_defaults(func=cmd_preset)

    p = sub.add_parser(
        "simulate",
        parents=[spec, out],
        help="simulate at the peak value of every fuzzy parameter (with --set overrides)",
    )
    p.add_argument(
        "--element-forces",
        action="store_true",
        help="also write the damper's and the stops' forces [N] as histories (half and full "
        "car: per corner, <corner>_damper_force, ...)",
    )
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "run",
        parents=[spec, out, workers_arguments(), budget],
        help="run the fuzzy interval analysis: result.json and report.html",
    )
    p.add_argument(
        "--parallelism",
        choices=["threads", "processes"],
        default="threads",
        help="run the parts in threads of this process (default) or in spawned processes",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "validate",
        parents=[spec, workers_arguments("cores for the estimate"), budget],
        help="validate a spec and estimate its cost and run time",
    )
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("schema", help="print the spec's JSON schema")
    p.set_defaults(func=cmd_schema)

    from app.cli.design import register as register_design
    from app.cli.service import register

    register(sub)
    register_design(sub, parents=[spec, out, workers_arguments("processes"), budget])

    from app.cli.remote import register as register_remote

    register_remote(sub)

    from app.cli.road import add_road_parser

    add_road_parser(sub)

    return parser


def _fail(message: str, code: int) -> NoReturn:
    print(f"fuzzyride: error: {message}", file=sys.stderr)
    raise SystemExit(code)


_ran: list[str] = []
"""The commands :func:`main` has completed in this process (for :func:`entry`)."""


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fuzzyride`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        code = int(args.func(args))
        _ran.append(str(args.command))
        return code
    except UsageError as exc:
        _fail(str(exc), EXIT_USAGE)
    except KeyboardInterrupt:
        _fail("interrupted", 130)
    except Exception as exc:
        if os.environ.get("FUZZYRIDE_DEBUG"):
            raise
        _fail(f"{type(exc).__name__}: {exc} (set FUZZYRIDE_DEBUG=1 for a traceback)", 1)


_LEAVE_AT_ONCE = ("run", "simulate")
"""Commands after which :func:`entry` skips the interpreter's teardown (their output is written
and flushed; nothing of theirs is left to clean up)."""


def entry(argv: Sequence[str] | None = None) -> NoReturn:
    """The ``fuzzyride`` console script and ``python -m app.cli``: :func:`main`, then exit.

    After a successful ``run`` or ``simulate`` the process leaves by ``os._exit`` once stdout
    and stderr are flushed and the ``atexit`` handlers have run: the interpreter's teardown
    (freeing every module of numpy, scipy, numba, plotly and pydantic, and joining the idle
    threads of the thread pools) took 0.3-0.5 s of a 3 s ``fuzzyride run`` and does nothing
    the user sees. Every other command, and any failure, exits normally.
    """
    code = main(argv)
    if code == 0 and _ran[-1:] and _ran[-1] in _LEAVE_AT_ONCE:
        import atexit

        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        atexit._run_exitfuncs()
        os._exit(0)
    raise SystemExit(code)


if __name__ == "__main__":
    entry()
