"""``python -m graspxl_jax.objects``: see `graspxl_jax.objects.cli`."""

import sys

from graspxl_jax.objects.cli import main

if __name__ == "__main__":  # not in spawned pool workers, which re-import this module
    sys.exit(main())
