"""``truth_quality``: the reference's own position accuracy, reported beside the errors."""

from __future__ import annotations

import numpy as np

from odofuse.core.standard_metrics import truth_quality


def test_truth_quality_flags_a_poor_reference() -> None:
    good = truth_quality(np.array([0.02, 0.03, np.nan, 0.05]))
    assert good["truth_pos_accuracy_max_m"] == 0.05 and good["n_truth_poor_frames"] == 0.0
    assert good["truth_pos_accuracy_median_m"] == 0.03
    poor = truth_quality(np.array([0.4, 0.4, 25.0, 30.0]), poor_m=1.0)
    assert poor["n_truth_poor_frames"] == 2.0 and poor["truth_poor_pct"] == 50.0
    assert poor["truth_pos_accuracy_max_m"] == 30.0
    unknown = truth_quality(None)
    assert all(np.isnan(v) for v in unknown.values())
