"""``python -m graspxl_jax.bench <command> [options]``: every benchmark of the project (results
in docs/benchmarks.md). Commands: ``env`` (env step, MJX or native), ``generate`` (sequences/s
and Ray preprocessing), ``objects`` (the objects pipeline), ``clearance`` (objectives against
the table), ``profile`` (a GPU kernel profile of the env step)."""

import contextlib
import importlib
import sys

COMMANDS = ("env", "generate", "objects", "clearance", "profile")

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        print(f"usage: python -m graspxl_jax.bench {{{','.join(COMMANDS)}}} [options]")
        sys.exit(2)
    with contextlib.redirect_stdout(sys.stderr):  # MJX prints import notes: stdout is for JSON
        importlib.import_module("graspxl_jax.physics")  # the parsers import it too, later
        module = importlib.import_module(f"graspxl_jax.bench.{sys.argv[1]}")
    sys.exit(module.main(sys.argv[2:]))
