"""``python -m odofuse``: the Hydra application (run, report or evaluate)."""

from __future__ import annotations

import sys

from odofuse._resources import conf_dir

CONF_DIR = conf_dir()


def main() -> None:
    """Entry point; Hydra parses the command line (overrides, ``-m`` sweeps)."""
    import hydra

    from odofuse.pipeline.app import task
    from odofuse.pipeline.config import register_configs

    register_configs()
    hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")(task)()


if __name__ == "__main__":
    sys.exit(main())
