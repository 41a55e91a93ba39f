"""``python -m graspxl_jax.bench <env> [options]``."""

import sys

from graspxl_jax.bench import env

COMMANDS = {"env": env.main}

if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] not in COMMANDS:
        print(f"usage: python -m graspxl_jax.bench {{{','.join(COMMANDS)}}} [options]")
        sys.exit(2)
    sys.exit(COMMANDS[sys.argv[1]](sys.argv[2:]))
