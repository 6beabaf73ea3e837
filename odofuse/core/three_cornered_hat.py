"""The error of an estimator without a reference: the three-cornered hat of three estimators."""

from __future__ import annotations

__all__ = ["three_cornered_hat"]


def three_cornered_hat(msd_xa: float, msd_xb: float, msd_ab: float) -> float:
    """Error variance of estimator X from the mean squared differences of three estimators.

    With independent zero-mean errors of variances ``s_x, s_a, s_b``, ``msd_xa = s_x + s_a``
    and so on, hence ``s_x = (msd_xa + msd_xb - msd_ab) / 2`` (the "three-cornered hat" of
    clock comparison). Correlated errors of X and A or B make it too small; a negative value
    (noise in the differences) is returned as 0.

    Parameters
    ----------
    msd_xa, msd_xb, msd_ab : mean squared differences X-A, X-B, A-B (any one unit squared),
        e.g. the mean of ``rpe(est_x, est_a)["trans_m"] ** 2`` over one-frame pairs.

    Returns
    -------
    Estimated variance of X's error, in the same unit squared, >= 0.
    """
    return max(0.0, 0.5 * (float(msd_xa) + float(msd_xb) - float(msd_ab)))
