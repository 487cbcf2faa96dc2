"""``backhoe``: plan, simulate and draw the paper's figures from the command line.

    backhoe plan --scenario paper-digging --method all
    backhoe simulate --scenario paper-levelling --payload 200 --soil II --out run.csv
    backhoe figures --out docs/figures
    backhoe animate --scenario paper-digging --method toppra --out digging.gif

Requests are the JSON bodies of POST /plan and POST /simulate (SI units: m, rad, s, kg), from a
file, from flags, or both (flags win). Invalid or infeasible requests print one line naming the
field, the value and the limit, and exit with code 2.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import pydantic

from backhoe_cli.errors import USAGE_ERROR, CliError, describe
from backhoe_cli.output import FORMATS
from backhoe_cli.progress import Progress
from planning.errors import PlanningError
from planning.planners import PLANNERS


def _add_plan_flags(parser: argparse.ArgumentParser, request_help: str,
                    outputs: bool = True) -> None:
    parser.add_argument("--scenario", help="a named request (paper-digging, paper-levelling)")
    parser.add_argument("--method", help=", ".join(PLANNERS) + (
        "; several comma-separated, or all, to compare" if parser.prog.endswith("plan") else ""))
    parser.add_argument("--request", metavar="FILE.json", help=request_help)
    parser.add_argument("--duration", type=float, metavar="S", help="plan duration, s "
                        "(default: the shortest the rod limits allow)")
    parser.add_argument("--sample-time", type=float, metavar="S", dest="sample_time",
                        help="time between plan samples, s (default 0.005)")
    parser.add_argument("--machine", metavar="ID", help="machine id (default boreks2201)")
    if not outputs:
        return
    parser.add_argument("--out", metavar="FILE", help="write the result: .json or .csv")
    parser.add_argument("--format", choices=FORMATS,
                        help="columns (the API's payload) or joint_trajectory (ROS "
                             "trajectory_msgs/JointTrajectory JSON); default: the request's "
                             "`format`, else columns")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="backhoe", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    plan = commands.add_parser("plan", help="plan a trajectory and print its summary",
                               description="Plan a trajectory (the POST /plan body) and print "
                                           "durations, peak rod speeds and accelerations against "
                                           "their limits.")
    _add_plan_flags(plan, "a POST /plan body")
    plan.set_defaults(run=_plan)

    simulate = commands.add_parser("simulate", help="run a plan on the dynamic model",
                                   description="Run a plan on the dynamic model (the POST "
                                               "/simulate body) and print tracking errors.")
    _add_plan_flags(simulate, "a POST /simulate body")
    simulate.add_argument("--controller", choices=("pid", "none"),
                          help="pid (feedforward + equation (22)) or none (feedforward only)")
    simulate.add_argument("--gains", choices=("tuned", "paper_table1"), help="PID gain set")
    simulate.add_argument("--payload", type=float, metavar="KG", help="soil in the bucket, kg")
    simulate.add_argument("--soil", choices=("I", "II", "III", "IV"),
                          help="soil category digging resistance")
    simulate.add_argument("--actuator", choices=("hydraulic", "force"),
                          help="hydraulic (valves, chambers, oil; default) or force (ideal)")
    simulate.add_argument("--model-error", type=float, metavar="RATIO", dest="model_error",
                          help="plant masses over the controller's nominal ones (default 1)")
    simulate.add_argument("--hold-time", type=float, metavar="S", dest="hold_time",
                          help="time simulated past the plan's end holding its last pose, s "
                               "(default 0)")
    simulate.set_defaults(run=_simulate)

    animate = commands.add_parser("animate", help="a GIF of the arm moving along a plan",
                                  description="Plan a trajectory (the POST /plan body) and write "
                                              "a GIF of the arm, drawn to scale from its pins, "
                                              "moving along it.")
    _add_plan_flags(animate, "a POST /plan body", outputs=False)
    animate.add_argument("--out", required=True, metavar="FILE.gif", help="the GIF to write")
    animate.add_argument("--fps", type=float, default=25.0,
                         help="frames per second of plan time, Hz (default 25; 1 to 100)")
    animate.set_defaults(run=_animate)

    figures = commands.add_parser("figures", help="draw the paper's Figs. 4-14 and a method "
                                                  "comparison as PNGs",
                                  description="Plan and simulate the paper's digging and "
                                              "levelling and draw Figs. 4-14 for our model, plus "
                                              "methods_<path>.png comparing planners.")
    figures.add_argument("--out", required=True, metavar="DIR", help="folder for the PNGs")
    figures.add_argument("--methods", default="all",
                         help="methods compared in methods_<path>.png (comma-separated or all)")
    figures.add_argument("--only", metavar="NAMES",
                         help="comma-separated subset, e.g. fig05,fig09,methods_digging")
    figures.add_argument("--sample-time", type=float, default=0.005, metavar="S",
                         dest="sample_time", help="plan sample time, s (default 0.005)")
    figures.add_argument("--dpi", type=int, default=100, help="PNG resolution (default 100)")
    figures.add_argument("--list", action="store_true",
                         help="print the files that would be written, and stop")
    figures.set_defaults(run=_figures)
    return parser


def _plan(args: argparse.Namespace) -> int:
    from application.answers import plan_answer
    from backhoe_cli import engine, output, requests, tables

    methods = requests.methods_of(args.method)
    fmt = output.format_of(args.format, requests.load_json(args.request))
    target = output.check_target(args.out, fmt)
    results: dict[str, dict | str] = {}
    progress = Progress(len(methods)) if len(methods) > 1 else None  # a comparison takes a while
    for method in methods:
        body = requests.plan_dict(args, method)
        request = requests.plan_request(body)
        if progress:
            progress.step(f"planning with {method}")
        try:
            results[method or request.method] = engine.plan(request)
        except (PlanningError, pydantic.ValidationError) as exc:
            if len(methods) == 1:
                raise
            results[method] = describe(exc, body)
    answers = {m: plan_answer(r) if isinstance(r, dict) else r for m, r in results.items()}
    first = next((a for a in answers.values() if not isinstance(a, str)), None)
    where = (first and first.summary.scenario) or args.scenario or "request"
    machine = first.machine if first else args.machine or "-"
    print(tables.plan_table({m: a if isinstance(a, str) else a.summary
                             for m, a in answers.items()}, f"plan: {where} on {machine}"))
    written = []
    if target is not None:
        for method, payload in results.items():
            if isinstance(payload, dict):
                path = target if len(results) == 1 else output.with_suffix_tag(target, method)
                written.append(output.write(path, fmt, payload, "plan"))
    for path in written:
        print(f"wrote {path}")
    return USAGE_ERROR if any(isinstance(r, str) for r in results.values()) else 0


def _simulate(args: argparse.Namespace) -> int:
    from application.answers import simulation_answer
    from backhoe_cli import engine, output, requests, tables

    fmt = output.format_of(args.format, requests.load_json(args.request))
    target = output.check_target(args.out, fmt)
    request = requests.simulate_request(requests.simulate_dict(args))
    where = request.plan.scenario or "request"
    method = request.plan.method
    progress = Progress(1)
    progress.step(f"planning with {method} and simulating ({request.controller.kind}, "
                  f"{request.actuator})")
    payload = engine.simulate(request)
    progress.done()
    answer = simulation_answer(payload)
    print(tables.simulation_table(answer.summary, f"simulate: {where} ({method}) on "
                                                  f"{answer.machine}"))
    if target is not None:
        print(f"wrote {output.write(target, fmt, payload, 'simulate')}")
    return 0


def _animate(args: argparse.Namespace) -> int:
    from application.answers import plan_answer
    from backhoe_cli import engine, requests
    from backhoe_cli.animation import write_gif

    target = Path(args.out)
    if target.suffix.lower() != ".gif":
        raise CliError(f"--out {args.out}: an animation is written as GIF (limit .gif)")
    if not target.parent.exists():
        raise CliError(f"--out {args.out}: folder {target.parent} does not exist")
    if not 1.0 <= args.fps <= 100.0:
        raise CliError(f"--fps {args.fps:g}: outside [1, 100] Hz")
    methods = requests.methods_of(args.method)
    if len(methods) > 1:
        raise CliError(f"--method {args.method}: animate draws one method (limit 1)")
    method = methods[0]
    request = requests.plan_request(requests.plan_dict(args, method))
    payload = engine.plan(request)
    answer = plan_answer(payload)
    summary = answer.summary
    progress = Progress(1)
    progress.step(f"drawing {target.name} at {args.fps:g} fps")
    title = f"{summary.scenario or 'plan'}: {summary.method}, T = {summary.duration:.2f} s"
    try:
        frames = write_gif(engine.machine(answer.machine), payload, target, args.fps, title)
    except OSError as exc:
        raise CliError(f"cannot write {target}: {exc.strerror or exc}") from None
    progress.done()
    print(f"wrote {target}: {frames} frames at {args.fps:g} fps, {title}")
    return 0


def _figures(args: argparse.Namespace) -> int:
    from backhoe_cli import paper, requests

    methods = [m for m in requests.methods_of(args.methods) if m]
    names = paper.selected(args.only)
    if args.list:
        for name in names:
            print(paper.FIGURES[name].file)
        return 0
    if not 10 <= args.dpi <= 600:
        raise CliError(f"--dpi {args.dpi}: outside [10, 600]")
    written = paper.run(args.out, names, methods, args.sample_time, args.dpi)
    print("wrote:")
    for path in written:
        print(f"  {path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; the exit code: 0, or 2 for a request that cannot be fulfilled."""
    args = build_parser().parse_args(argv)
    try:
        return args.run(args)
    except (pydantic.ValidationError, PlanningError) as exc:
        message = describe(exc)
    except CliError as exc:
        message = str(exc)
    print(f"backhoe {args.command}: {message}", file=sys.stderr)
    return USAGE_ERROR


if __name__ == "__main__":
    sys.exit(main())
