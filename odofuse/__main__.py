"""``python -m odofuse``: the Hydra application (run, report, evaluate or cache).

Exit codes: 0 done; 2 the input is wrong (a bad override, config value, missing or malformed
file: one line on stderr, ``odofuse: ERROR: ...``), also for a ``-m`` sweep in which a job
failed that way (the other jobs still run); 130 interrupted (Ctrl-C, one line); 1 a bug
(with its traceback).
"""

from __future__ import annotations

import os
import sys

from odofuse._resources import conf_dir

CONF_DIR = conf_dir()


def _input_error(exc: BaseException) -> bool:
    """Whether ``exc`` is Hydra's or OmegaConf's report of a bad override or config."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    return isinstance(exc, (HydraException, OmegaConfBaseException))


def main() -> None:
    """Entry point; Hydra parses the command line (overrides, ``-m`` sweeps)."""
    from odofuse._malloc import keep_heap_pad_at_start

    keep_heap_pad_at_start()  # this process and the ones it starts (render workers, jobs)
    import hydra

    from odofuse.pipeline.app import task
    from odofuse.pipeline.callbacks import LAST_SWEEP, SWEEP_DIR
    from odofuse.pipeline.config import register_configs
    from odofuse.pipeline.job_status import hydra_error_line, remove_leftovers

    register_configs()
    # Hydra prints a bad override as several lines (and exits 1); with HYDRA_FULL_ERROR it
    # raises instead, and the error becomes one line here. A user's own setting is kept.
    ours = "HYDRA_FULL_ERROR" not in os.environ
    if ours:
        os.environ["HYDRA_FULL_ERROR"] = "1"
    LAST_SWEEP.clear()
    SWEEP_DIR.clear()
    try:
        hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")(task)()
    except KeyboardInterrupt:
        print("odofuse: ERROR: interrupted", file=sys.stderr)
        raise SystemExit(130) from None
    except SystemExit as exc:
        # Hydra reports a bad override or config (unknown key, wrong type) with exit 1;
        # odofuse's own user errors exit 2: one code for "the input is wrong"
        if exc.code == 1:
            raise SystemExit(2) from exc
        raise
    except Exception as exc:
        if not ours or not _input_error(exc):
            raise
        print(f"odofuse: ERROR: {hydra_error_line(exc)}", file=sys.stderr)
        for sweep_dir in SWEEP_DIR:  # a sweep with a bad override: no job ran
            remove_leftovers(sweep_dir)
        raise SystemExit(2) from None
    finally:
        if ours:
            os.environ.pop("HYDRA_FULL_ERROR", None)
    if LAST_SWEEP and LAST_SWEEP[0].exit_code:
        outcome = LAST_SWEEP[0]
        for job, failure in outcome.failures:
            print(f"odofuse: ERROR: job {job} failed: {failure['error']}", file=sys.stderr)
        print(f"odofuse: ERROR: {len(outcome.failures)} of {outcome.n_jobs} jobs failed; the "
              f"others finished (summary in {outcome.sweep_dir})", file=sys.stderr)
        raise SystemExit(outcome.exit_code)


if __name__ == "__main__":
    sys.exit(main())
