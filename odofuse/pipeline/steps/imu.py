"""The ``imu`` step: IMU dead reckoning from the initial state."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from odofuse.core.faults import (
    ImuFaults,
    apply_imu_faults,
)
from odofuse.core.imu import (
    ImuParams,
    causal_start_fixes,
    hold_filled_samples,
    imu_mounting,
    initial_fixes,
    run_dead_reckoning,
)
from odofuse.core.mounting import to_car_frame
from odofuse.data.sequence import Sequence
from odofuse.errors import MissingDataError
from odofuse.pipeline.artefacts import GpsTrack, ImuTrack
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.schema import to_params
from odofuse.pipeline.steps._common import (
    NO_ORIENTATION_TRUTH,
    filled_records,
    level_truth_of,
    step_rng,
    truth_has_orientation,
)

__all__ = ["imu_step"]


def imu_step(dataset: Sequence, gps: GpsTrack | None, cfg: Mapping[str, Any],
             ctx: StepContext) -> ImuTrack:
    """``imu``: rest bias, initial state from the stated source, dead reckoning."""
    params = to_params(ImuParams, cfg["imu"])
    filled = filled_records(dataset)
    samples = dataset.require_imu()
    if filled.any():
        samples = hold_filled_samples(samples, filled)
    samples = apply_imu_faults(samples, to_params(ImuFaults, cfg["faults.imu"]),
                               step_rng(cfg["seed"], "imu_faults"))
    gt = v_enu = None
    if params.init_source == "ground_truth":
        gt = level_truth_of(dataset)
        if gt is None:
            raise MissingDataError("imu.init_source=ground_truth: the dataset has no OXTS truth"
                                   + ("" if truth_has_orientation(dataset) else
                                      f" ({NO_ORIENTATION_TRUTH})"))
        v_enu = dataset.oxts.v_enu_mps if dataset.oxts is not None else None
    fixes = gps.fixes if gps is not None else None
    # the samples in the car frame (the frame of the tracks): given or estimated mounting
    mounting = imu_mounting(samples, params, fixes)
    samples = to_car_frame(samples, mounting)
    dr = run_dead_reckoning(samples, params, gps=fixes, ground_truth=gt, v_enu_mps=v_enu)
    dr = dataclasses.replace(dr, mounting=mounting)
    dr_gps = init_causal = None
    if fixes is not None and len(fixes) and params.init_source == "gps":
        dr_gps = dataclasses.replace(run_dead_reckoning(samples, params, gps=fixes,
                                                        fuses_gps=True), mounting=mounting)
        # the causal track of a model with GPS: the first align_window_s of fixes after the
        # first that shows a course (IMU alone's where that is the first fix; decision 0033)
        if len(causal_start_fixes(samples, fixes, params)) \
                != len(initial_fixes(samples, fixes, params.align_window_s)):
            init_causal = run_dead_reckoning(samples, params, gps=fixes, after_course=True).init
    return ImuTrack(samples, dr, filled if filled.any() else None, dr_gps, init_causal)
