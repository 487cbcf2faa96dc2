"""Request bodies from a JSON file and command-line flags (flags override the file).

The bodies are the ones POST /plan and POST /simulate take, validated by the same schemas:
times in s, masses in kg, lengths in m, angles in rad.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import orjson
import pydantic

from application.schemas.plan import PlanRequest
from application.schemas.simulate import SimulateRequest
from backhoe_cli.errors import CliError, describe
from planning.planners import PLANNERS

PLAN_FLAGS = {"scenario": "scenario", "method": "method", "duration": "duration",
              "sample_time": "sample_time", "machine": "machine"}
"""argparse destination -> PlanRequest field, for the flags both commands share."""


def load_json(path: str | None) -> dict[str, Any]:
    """The JSON object in ``path`` ({} when no path is given)."""
    if path is None:
        return {}
    try:
        data = orjson.loads(Path(path).read_bytes())
    except OSError as exc:
        raise CliError(f"cannot read request file {path}: {exc.strerror}") from None
    except orjson.JSONDecodeError as exc:
        raise CliError(f"request file {path} is not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise CliError(f"request file {path} must hold a JSON object, not {type(data).__name__}")
    return data


def methods_of(text: str | None) -> list[str | None]:
    """Planner names from ``--method``: one name, a comma-separated list, or ``all``.
    ``[None]`` when the flag is absent (the request's or the scenario's method)."""
    if text is None:
        return [None]
    if text.strip() == "all":
        return list(PLANNERS)
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in PLANNERS]
    if unknown or not names:
        raise CliError(f"invalid request: method: unknown method {', '.join(unknown) or '(none)'}"
                       f" (limit one of {', '.join(PLANNERS)}, or all)")
    return list(dict.fromkeys(names))


def _plan_overrides(args: argparse.Namespace) -> dict[str, Any]:
    return {field: getattr(args, dest) for dest, field in PLAN_FLAGS.items()
            if getattr(args, dest, None) is not None}


def plan_dict(args: argparse.Namespace, method: str | None) -> dict[str, Any]:
    """The /plan body as a dict: ``--request`` file, then the flags, then ``method``."""
    body = {**load_json(args.request), **_plan_overrides(args)}
    if method is not None:
        body["method"] = method
    return body


def _validated(schema, body: dict[str, Any]):
    """``schema`` validating ``body``; a ``CliError`` naming the field, value and limit if not."""
    try:
        return schema.model_validate(body)
    except pydantic.ValidationError as exc:
        raise CliError(describe(exc, body)) from None


def plan_request(body: dict[str, Any]) -> PlanRequest:
    """A validated /plan body."""
    return _validated(PlanRequest, body)


def simulate_dict(args: argparse.Namespace) -> dict[str, Any]:
    """The /simulate body as a dict: ``--request`` file, then the flags.

    Plan flags (scenario, method, duration, sample time, machine) go into ``plan``;
    ``--controller``, ``--gains``, ``--payload`` (kg), ``--soil`` (category), ``--actuator``,
    ``--model-error`` (-) and ``--hold-time`` (s) into the body.
    """
    body = load_json(args.request)
    if "plan" not in body and set(body) & set(PlanRequest.model_fields) - {"machine", "format"}:
        raise CliError(f"invalid request: --request {args.request} holds a /plan body; "
                       'simulate takes it as its plan: wrap it as {"plan": {...}} (the /simulate '
                       'body, e.g. {"plan": {"scenario": "paper-digging"}, "payload": 200})')
    plan = body.get("plan", {})
    if not isinstance(plan, dict):
        raise CliError("invalid request: plan: must be a JSON object")
    body["plan"] = {**plan, **_plan_overrides(args)}
    if args.method is not None:
        methods = methods_of(args.method)
        if len(methods) > 1:
            raise CliError("invalid request: method: simulate takes one method "
                           f"(value {args.method})")
        body["plan"]["method"] = methods[0]
    controller = body.get("controller")
    if args.controller is not None:
        kind_given = isinstance(controller, dict) and controller.get("kind") == args.controller
        controller = controller if kind_given else {"kind": args.controller}
    if args.gains is not None:
        controller = controller if isinstance(controller, dict) else {"kind": "pid"}
        if controller.get("kind") != "pid":
            raise CliError("invalid request: controller.gains: --gains needs the pid controller "
                           f"(value {args.gains}, limit --controller pid)")
        controller = {**controller, "gains": args.gains}
    if controller is not None:
        body["controller"] = controller
    if args.payload is not None:
        body["payload"] = args.payload
    if args.soil is not None:
        soil = body.get("soil")
        body["soil"] = {**soil, "category": args.soil} if isinstance(soil, dict) else args.soil
    for flag in ("actuator", "model_error", "hold_time"):
        if getattr(args, flag) is not None:
            body[flag] = getattr(args, flag)
    return body


def simulate_request(body: dict[str, Any]) -> SimulateRequest:
    """A validated /simulate body."""
    return _validated(SimulateRequest, body)
