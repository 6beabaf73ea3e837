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
    try:
        hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")(task)()
    except SystemExit as exc:
        # Hydra reports a bad override or config (unknown key, wrong type) with exit 1;
        # odofuse's own user errors exit 2: one code for "the input is wrong"
        if exc.code == 1:
            raise SystemExit(2) from exc
        raise


if __name__ == "__main__":
    sys.exit(main())
