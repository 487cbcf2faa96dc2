"""``backhoe``: the command-line entry point (placeholder until the CLI lands)."""


def main(argv=None) -> int:
    raise SystemExit("backhoe: not built yet")
