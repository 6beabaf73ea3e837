"""Particle filter core: pure, vectorised functions plus a thin :class:`ParticleFilter` class.

Particles are an ``(N, D)`` float array, weights an ``(N,)`` array summing to one. Every
stochastic function takes a ``numpy.random.Generator``. Following filterpy's design the class
only holds state and calls the functions, so both give identical results step by step
(``tests/fusion/test_pf.py``).

The hot functions (:func:`predict`, :func:`log_likelihood_gaussian`, the systematic
resampler) run compiled kernels (:mod:`odofuse.fusion.pf._numba`) when numba is installed
(extra ``fast``) and numpy otherwise; both give bit-identical results for the same seed
(:func:`set_backend` picks one). Their ``out=`` arguments let a filter reuse its buffers.

Modules: :mod:`~odofuse.fusion.pf.backend` (numba or numpy),
:mod:`~odofuse.fusion.pf.steps` (predict, likelihood, weights),
:mod:`~odofuse.fusion.pf.resampling` (the schemes), :mod:`~odofuse.fusion.pf.estimates`
(mean, spread) and :mod:`~odofuse.fusion.pf.filter` (the class).
"""

from odofuse.fusion.pf.backend import BACKENDS, backend, set_backend
from odofuse.fusion.pf.estimates import estimate_mean, estimate_rotation_mean, position_spread
from odofuse.fusion.pf.filter import ParticleFilter
from odofuse.fusion.pf.resampling import (
    RESAMPLERS,
    Resampler,
    get_resampler,
    multinomial_resample,
    resample_if_needed,
    residual_resample,
    stratified_resample,
    systematic_resample,
)
from odofuse.fusion.pf.steps import (
    effective_sample_size,
    log_likelihood_gaussian,
    normalise_log_weights,
    predict,
)

__all__ = [
    "BACKENDS",
    "set_backend",
    "backend",
    "predict",
    "log_likelihood_gaussian",
    "normalise_log_weights",
    "effective_sample_size",
    "systematic_resample",
    "stratified_resample",
    "residual_resample",
    "multinomial_resample",
    "RESAMPLERS",
    "Resampler",
    "get_resampler",
    "resample_if_needed",
    "estimate_mean",
    "estimate_rotation_mean",
    "position_spread",
    "ParticleFilter",
]
