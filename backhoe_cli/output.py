"""Writing payloads to files: ``.json`` (the API's JSON), ``.csv`` (one row per sample, units in
the header) or, with ``--format joint_trajectory``, a ROS trajectory_msgs/JointTrajectory JSON."""

from __future__ import annotations

from pathlib import Path

from backhoe_cli.errors import CliError

FORMATS = ("columns", "joint_trajectory")


def format_of(flag: str | None, request: dict) -> str:
    """The output format: ``--format`` if given, else the request file's ``format``, else
    ``columns``."""
    fmt = flag or request.get("format") or "columns"
    if fmt not in FORMATS:
        raise CliError(f"invalid request: format: {fmt!r} is not one of {', '.join(FORMATS)}")
    return fmt


def check_target(out: str | None, fmt: str) -> Path | None:
    """The output path, refused before any work when its suffix does not fit the format."""
    if out is None:
        if fmt != "columns":
            raise CliError(f"--format {fmt} needs --out FILE.json")
        return None
    path = Path(out)
    suffix = path.suffix.lower()
    if suffix not in (".json", ".csv"):
        raise CliError(f"--out {out}: unknown file type {suffix or '(none)'} (limit .json or .csv)")
    if fmt == "joint_trajectory" and suffix != ".json":
        raise CliError(f"--out {out}: a joint_trajectory is written as JSON (limit .json)")
    if not path.parent.exists():
        raise CliError(f"--out {out}: folder {path.parent} does not exist")
    return path


def with_suffix_tag(path: Path, tag: str) -> Path:
    """``plan.csv`` -> ``plan-<tag>.csv`` (one file per method of a comparison)."""
    return path.with_name(f"{path.stem}-{tag}{path.suffix}")


def write(path: Path, fmt: str, payload: dict, operation: str) -> Path:
    """Write a ``plan`` or ``simulate`` payload as the service would answer it: CSV for a .csv
    path, else JSON of ``fmt``."""
    from application.answers import render

    data = render(payload, operation, fmt, "csv" if path.suffix.lower() == ".csv" else "json")
    try:
        path.write_bytes(data)
    except OSError as exc:
        raise CliError(f"cannot write {path}: {exc.strerror}") from None
    return path
