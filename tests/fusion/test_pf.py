"""Particle-filter core: resamplers vs filterpy, weights, estimates, class == functions."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from filterpy import monte_carlo as fmc
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import pf
from tests.conftest import skip_or_fail

OURS = {
    "systematic": (pf.systematic_resample, fmc.systematic_resample),
    "stratified": (pf.stratified_resample, fmc.stratified_resample),
    "residual": (pf.residual_resample, fmc.residual_resample),
    "multinomial": (pf.multinomial_resample, fmc.multinomial_resample),
}


@pytest.fixture(params=["numpy", "numba"])
def backend(request: pytest.FixtureRequest):
    """Run the test with each implementation of the hot functions (numba: extra ``fast``)."""
    if request.param == "numba" and importlib.util.find_spec("numba") is None:
        skip_or_fail("numba not installed (pip install odofuse[fast])")
    previous = pf.set_backend(request.param)
    assert pf.backend() == request.param
    yield request.param
    pf.set_backend(previous)


def _weights(n: int, seed: int) -> np.ndarray:
    w = np.random.default_rng(seed).gamma(0.5, size=n)
    return w / w.sum()


def _count_stats(fn, w, trials, draw):
    counts = np.stack([np.bincount(draw(fn), minlength=len(w)) for _ in range(trials)])
    return counts.mean(axis=0), counts.var(axis=0)


@pytest.mark.parametrize("name", ["systematic", "stratified", "multinomial"])
def test_resampler_statistics_match_filterpy(name: str) -> None:
    ours, theirs = OURS[name]
    w = _weights(20, seed=1)
    rng = np.random.default_rng(0)
    np.random.seed(0)  # noqa: NPY002 - filterpy draws from the global generator
    m_o, v_o = _count_stats(ours, w, 3000, lambda f: f(w, rng))
    m_t, v_t = _count_stats(theirs, w, 3000, lambda f: f(w))
    n = len(w)
    # unbiased: expected copies = N w for both
    np.testing.assert_allclose(m_o, n * w, atol=0.12)
    np.testing.assert_allclose(m_o, m_t, atol=0.15)
    # the same variance of the copy counts (the scheme's signature)
    np.testing.assert_allclose(v_o, v_t, atol=0.12 + 0.15 * v_t.max())


def test_residual_statistics() -> None:
    """Residual: floor(N w) copies plus a multinomial over the residuals N w - floor(N w).

    filterpy 1.4.5's ``residual_resample`` computes the residual as ``w - floor(N w)`` (not
    ``N w - floor(N w)``), so its counts are biased; compare with the textbook law instead,
    and check filterpy's deterministic part is the same as ours.
    """
    w = _weights(20, seed=1)
    n = len(w)
    rng = np.random.default_rng(0)
    m_o, v_o = _count_stats(pf.residual_resample, w, 4000, lambda f: f(w, rng))
    floor = np.floor(n * w)
    k = n - floor.sum()
    r = (n * w - floor) / k
    np.testing.assert_allclose(m_o, n * w, atol=0.1)
    np.testing.assert_allclose(v_o, k * r * (1 - r), atol=0.03 + 0.1 * (k * r * (1 - r)).max())
    np.random.seed(0)  # noqa: NPY002 - filterpy uses the global generator
    theirs = np.bincount(fmc.residual_resample(w), minlength=n)
    assert np.all(theirs >= floor)


def test_variance_ordering() -> None:
    """Systematic/stratified/residual have lower copy-count variance than multinomial."""
    w = _weights(30, seed=3)
    rng = np.random.default_rng(1)
    var = {k: _count_stats(f, w, 1500, lambda g: g(w, rng))[1].sum() for k, (f, _) in
           OURS.items()}
    for k in ("systematic", "stratified", "residual"):
        assert var[k] < var["multinomial"]


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 200), seed=st.integers(0, 2**31 - 1))
def test_systematic_copies_are_floor_or_ceil(n: int, seed: int) -> None:
    w = _weights(n, seed)
    idx = pf.systematic_resample(w, np.random.default_rng(seed))
    copies = np.bincount(idx, minlength=n)
    assert len(idx) == n and copies.sum() == n
    assert np.all(copies >= np.floor(n * w) - 1e-9) and np.all(copies <= np.ceil(n * w) + 1e-9)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 200), seed=st.integers(0, 2**31 - 1))
def test_all_resamplers_valid_indexes(n: int, seed: int) -> None:
    w = _weights(n, seed)
    for name, (fn, _) in OURS.items():
        idx = fn(w, np.random.default_rng(seed))
        assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n, name
        assert np.all(w[idx] > 0), name  # never picks a zero-weight particle
    res = pf.residual_resample(w, np.random.default_rng(seed))
    assert np.all(np.bincount(res, minlength=n) >= np.floor(n * w))


def test_systematic_equals_searchsorted_definition() -> None:
    w = _weights(500, 7)
    u = np.random.default_rng(5).random()
    expected = np.searchsorted(np.cumsum(w) / w.sum(), (u + np.arange(500)) / 500, side="right")
    got = pf.systematic_resample(w, np.random.default_rng(5))
    np.testing.assert_array_equal(got, expected)


def test_zero_weights_never_chosen() -> None:
    w = np.array([0.0, 0.5, 0.0, 0.5, 0.0])
    for fn, _ in OURS.values():
        idx = fn(w, np.random.default_rng(0))
        assert set(idx.tolist()) <= {1, 3}


def test_log_likelihood_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 3))
    z = np.array([0.1, -0.2, 0.3])
    sig = np.array([0.5, 1.0, 2.0])
    expected = multivariate_normal(mean=z, cov=np.diag(sig**2)).logpdf(x)
    np.testing.assert_allclose(pf.log_likelihood_gaussian(x, z, sig), expected)


def test_log_likelihood_ignores_nan_components() -> None:
    x = np.random.default_rng(0).normal(size=(10, 2))
    full = pf.log_likelihood_gaussian(x[:, :1], np.array([0.3]), 0.7)
    part = pf.log_likelihood_gaussian(x, np.array([0.3, np.nan]), 0.7)
    np.testing.assert_allclose(full, part)


def test_normalise_and_ess() -> None:
    w = pf.normalise_log_weights(np.array([-1000.0, -1000.0, -1000.0 + np.log(2.0)]))
    np.testing.assert_allclose(w, [0.25, 0.25, 0.5])
    assert pf.effective_sample_size(np.full(8, 1 / 8)) == pytest.approx(8.0)
    assert pf.effective_sample_size(np.array([1.0, 0, 0])) == pytest.approx(1.0)
    np.testing.assert_allclose(pf.normalise_log_weights(np.full(4, -np.inf)), 0.25)
    np.testing.assert_allclose(pf.normalise_log_weights(np.array([np.nan, 0.0])), [0.0, 1.0])


def test_resample_if_needed_threshold() -> None:
    rng = np.random.default_rng(0)
    x = np.arange(4.0)[:, None]
    w = np.array([0.3, 0.3, 0.2, 0.2])  # ESS = 3.85
    same, w2, done = pf.resample_if_needed(x, w, rng, "systematic", ess_threshold=0.5)
    assert not done and same is x and w2 is w
    _, w3, done = pf.resample_if_needed(x, w, rng, "systematic", ess_threshold=1.0)
    assert done and np.allclose(w3, 0.25)
    with pytest.raises(ConfigError, match="systematic"):
        pf.resample_if_needed(x, w, rng, "bogus")


def test_estimate_mean_uses_circular_mean() -> None:
    a = np.array([[1.0, np.pi - 0.1], [3.0, -np.pi + 0.1]])
    est = pf.estimate_mean(a, np.array([0.5, 0.5]), angular_dims=[1])
    assert est[0] == pytest.approx(2.0)
    assert abs(abs(est[1]) - np.pi) < 1e-9  # a plain mean would give 0


def test_rotation_mean() -> None:
    from odofuse.core.geometry import rot_z

    R = rot_z(np.array([np.pi - 0.1, -np.pi + 0.1]))
    mean = pf.estimate_rotation_mean(R, np.array([0.5, 0.5]))
    np.testing.assert_allclose(mean, rot_z(np.array([np.pi]))[0], atol=1e-9)


def _functional_run(x0, steps, seed):
    rng = np.random.default_rng(seed)
    x, w = x0.copy(), np.full(len(x0), 1.0 / len(x0))
    out = []
    for motion, z in steps:
        x = pf.predict(x, motion, 0.1, rng)
        w = pf.normalise_log_weights(np.log(w) + pf.log_likelihood_gaussian(x, z, 0.3))
        x, w, _ = pf.resample_if_needed(x, w, rng, "stratified", 0.6)
        out.append(pf.estimate_mean(x, w, angular_dims=[2]))
    return np.array(out)


def test_class_and_functions_agree_step_by_step() -> None:
    rng = np.random.default_rng(11)
    x0 = rng.normal(size=(300, 3))
    steps = [(rng.normal(size=3) * 0.2, rng.normal(size=3)) for _ in range(25)]
    expected = _functional_run(x0, steps, seed=4)
    filt = pf.ParticleFilter(x0, np.random.default_rng(4), "stratified", 0.6, angular_dims=[2])
    for (motion, z), exp in zip(steps, expected):
        filt.predict(motion, 0.1)
        filt.update(z, 0.3)
        filt.resample()
        np.testing.assert_array_equal(filt.estimate(), exp)


def test_same_seed_same_output_and_other_seed_differs() -> None:
    rng = np.random.default_rng(2)
    x0 = rng.normal(size=(100, 3))
    steps = [(rng.normal(size=3), rng.normal(size=3)) for _ in range(10)]
    a, b = _functional_run(x0, steps, 9), _functional_run(x0, steps, 9)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, _functional_run(x0, steps, 10))


def test_one_particle_zero_noise_is_dead_reckoning() -> None:
    rng = np.random.default_rng(0)
    increments = rng.normal(size=(50, 3))
    filt = pf.ParticleFilter(np.zeros((1, 3)), np.random.default_rng(1))
    track = [filt.estimate()]
    for d in increments:
        filt.predict(d, 0.0)
        filt.update(rng.normal(size=3), 1.0)  # any measurement: one particle cannot move
        filt.resample()
        track.append(filt.estimate())
    expected = np.vstack([np.zeros(3), np.cumsum(increments, axis=0)])
    np.testing.assert_allclose(np.array(track), expected, atol=1e-12)


# --------------------------------------------------------------------------------------
# Reference implementation: the plain filter step the optimised functions replace, kept
# verbatim here so that the optimised functions can be pinned against it.
def _ref_predict(particles, motion, noise_std, rng):
    std = np.broadcast_to(np.asarray(noise_std, dtype=float), (particles.shape[1],))
    if not np.any(std > 0):
        return particles + motion
    out = rng.standard_normal(particles.shape)
    out *= std
    out += particles
    out += motion
    return out


def _ref_log_likelihood(particles, z, sigma):
    z = np.asarray(z, dtype=float)
    sig = np.broadcast_to(np.asarray(sigma, dtype=float), z.shape)
    use = np.isfinite(z)
    if not np.any(use):
        return np.zeros(len(particles))
    if np.all(use):
        r = particles - z
        r /= sig
    else:
        r = (particles[:, use] - z[use]) / sig[use]
    const = -0.5 * use.sum() * np.log(2.0 * np.pi) - np.log(sig[use]).sum()
    return const - 0.5 * np.einsum("ij,ij->i", r, r)


def _ref_normalise(log_w):
    log_w = np.asarray(log_w, dtype=float)
    finite = np.isfinite(log_w)
    if not np.any(finite):
        return np.full(len(log_w), 1.0 / len(log_w))
    w = np.exp(np.where(finite, log_w - log_w[finite].max(), -np.inf))
    return w / w.sum()


def _ref_cumsum(weights):
    c = np.cumsum(weights)
    c /= c[-1]
    c[-1] = 1.0
    return c


def _ref_systematic(weights, rng):
    n = len(weights)
    u = rng.random()
    below = np.clip(np.ceil(_ref_cumsum(weights) * n - u), 0, n).astype(np.int64)
    below[-1] = n
    return np.repeat(np.arange(n), np.diff(below, prepend=0))


def _ref_stratified(weights, rng):
    n = len(weights)
    return np.searchsorted(_ref_cumsum(weights), (rng.random(n) + np.arange(n)) / n,
                           side="right")


def _ref_multinomial(weights, rng):
    return np.searchsorted(_ref_cumsum(weights), rng.random(len(weights)), side="right")


def _ref_residual(weights, rng):
    w = np.asarray(weights, dtype=float)
    n = len(w)
    copies = np.floor(n * w).astype(np.int64)
    det = np.repeat(np.arange(n), copies)
    k = n - len(det)
    if k == 0:
        return det
    rest = np.searchsorted(_ref_cumsum(n * w - copies), rng.random(k), side="right")
    return np.concatenate([det, rest])


REF_RESAMPLERS = {"systematic": _ref_systematic, "stratified": _ref_stratified,
                  "residual": _ref_residual, "multinomial": _ref_multinomial}


def reference_step(x, w, motion, z, noise_std, sigma, rng, method="systematic",
                   ess_threshold=1.0):
    """One predict / weight / resample / estimate step of the reference implementation."""
    x = _ref_predict(x, motion, noise_std, rng)
    w = _ref_normalise(np.log(w) + _ref_log_likelihood(x, z, sigma))
    n = len(w)
    if not (ess_threshold < 1.0 and 1.0 / np.dot(w, w) >= ess_threshold * n):
        x, w = np.take(x, REF_RESAMPLERS[method](w, rng), axis=0), np.full(n, 1.0 / n)
    return x, w, w @ x


def optimised_step(x, w, motion, z, noise_std, sigma, rng, method="systematic",
                   ess_threshold=1.0):
    """The same step with the library's functions."""
    x = pf.predict(x, motion, noise_std, rng)
    w = pf.normalise_log_weights(np.log(w) + pf.log_likelihood_gaussian(x, z, sigma))
    x, w, _ = pf.resample_if_needed(x, w, rng, method, ess_threshold)
    return x, w, pf.estimate_mean(x, w)


@pytest.mark.parametrize("method", sorted(REF_RESAMPLERS))
@pytest.mark.parametrize("noise_std", [0.1, np.array([0.1, 0.2, 0.05])])
def test_same_seed_matches_reference_implementation(method, noise_std, backend) -> None:
    """Same seed: the optimised filter step reproduces the reference to 1e-12 (10^4
    particles, 40 steps, partial measurements included), the same resampled indexes, with
    numpy and with the numba kernels."""
    data = np.random.default_rng(3)
    x0 = data.normal(size=(10_000, 3))
    motion = np.array([1.0, 0.1, 0.0])
    zs = data.normal(size=(40, 3)) + np.arange(40)[:, None] * motion
    zs[7, 1] = np.nan  # a measurement with a missing component
    xa, wa, ra = x0.copy(), np.full(len(x0), 1e-4), np.random.default_rng(5)
    xb, wb, rb = x0.copy(), np.full(len(x0), 1e-4), np.random.default_rng(5)
    thr = 0.5 if method == "stratified" else 1.0
    for z in zs:
        xa, wa, ma = reference_step(xa, wa, motion, z, noise_std, 0.5, ra, method, thr)
        xb, wb, mb = optimised_step(xb, wb, motion, z, noise_std, 0.5, rb, method, thr)
        np.testing.assert_allclose(xb, xa, rtol=0, atol=1e-12)
        np.testing.assert_allclose(wb, wa, rtol=1e-12, atol=0)
        np.testing.assert_allclose(mb, ma, rtol=0, atol=1e-12)
    assert ra.random() == rb.random()  # the same number of draws


def _backend_run(backend: str, method: str, thr: float, noise_std, sigma, motion, n: int,
                 nan_at: int | None):
    """A functional filter run with one backend: every step's particles, weights and
    estimate, and the generator's next draw (the number of draws consumed)."""
    previous = pf.set_backend(backend)
    try:
        data = np.random.default_rng(3)
        x, w = data.normal(size=(n, 3)), np.full(n, 1.0 / n)
        zs = data.normal(size=(25, 3)) + np.arange(25)[:, None] * np.array([1.0, 0.1, 0.0])
        if nan_at is not None:
            zs[nan_at, 1] = np.nan
        rng, out = np.random.default_rng(7), []
        for z in zs:
            x = pf.predict(x, motion, noise_std, rng)
            w = pf.normalise_log_weights(np.log(w) + pf.log_likelihood_gaussian(x, z, sigma))
            x, w, done = pf.resample_if_needed(x, w, rng, method, thr)
            out.append((x.copy(), w.copy(), pf.estimate_mean(x, w), done))
        return out, rng.random()
    finally:
        pf.set_backend(previous)


@pytest.mark.parametrize(("method", "thr"), [("systematic", 1.0), ("systematic", 0.5),
                                             ("stratified", 0.5), ("residual", 1.0),
                                             ("multinomial", 0.7)])
@pytest.mark.parametrize(("noise_std", "sigma", "per_particle", "n", "nan_at"), [
    (0.1, 0.5, False, 2000, 7),
    (np.array([0.1, 0.2, 0.05]), np.array([0.3, 0.5, 0.9]), False, 2000, None),
    (0.05, 0.4, True, 500, 3),
    (0.2, 0.5, False, 1, None),
])
def test_numba_and_numpy_backends_are_bit_identical(method, thr, noise_std, sigma,
                                                    per_particle, n, nan_at) -> None:
    """The compiled kernels give the numpy code's results exactly (particles, weights,
    estimates, resampling decisions and the generator's position), so the choice of backend
    never changes a result or a cache entry."""
    if importlib.util.find_spec("numba") is None:
        skip_or_fail("numba not installed (pip install odofuse[fast])")
    motion = (np.random.default_rng(1).normal(size=(n, 3)) if per_particle
              else np.array([1.0, 0.1, 0.0]))
    args = (method, thr, noise_std, sigma, motion, n, nan_at)
    (a, next_a), (b, next_b) = _backend_run("numpy", *args), _backend_run("numba", *args)
    for (xa, wa, ma, da), (xb, wb, mb, db) in zip(a, b):
        np.testing.assert_array_equal(xb, xa)
        np.testing.assert_array_equal(wb, wa)
        np.testing.assert_array_equal(mb, ma)
        assert da == db
    assert next_a == next_b
    assert n == 1 or any(d for *_, d in a)  # the resampler ran


def test_systematic_backends_agree_on_edge_weights(backend) -> None:
    """Zero weights, one dominant particle, unnormalised weights: valid, identical indexes."""
    cases = [np.array([0.0, 0.0, 1.0, 0.0]), np.array([1e-300, 1.0, 1e-300]),
             np.array([2.0, 1.0, 1.0]), _weights(1000, 4) * 7.0]
    for w in cases:
        got = pf.systematic_resample(w, np.random.default_rng(0))
        u = np.random.default_rng(0).random()
        expected = np.searchsorted(np.cumsum(w) / w.sum(), (u + np.arange(len(w))) / len(w),
                                   side="right")
        np.testing.assert_array_equal(got, expected)


def test_out_buffers_are_used_and_checked(backend) -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 3))
    buf, ll = np.empty_like(x), np.empty(50)
    assert pf.predict(x, np.zeros(3), 0.1, np.random.default_rng(1), out=buf) is buf
    np.testing.assert_array_equal(buf, pf.predict(x, np.zeros(3), 0.1,
                                                  np.random.default_rng(1)))
    assert pf.log_likelihood_gaussian(x, np.zeros(3), 0.5, out=ll) is ll
    with pytest.raises(FusionError, match="overlap"):
        pf.predict(x, np.zeros(3), 0.1, rng, out=x)
    with pytest.raises(FusionError, match=r"\(50, 3\)"):
        pf.predict(x, np.zeros(3), 0.1, rng, out=np.empty((49, 3)))
    with pytest.raises(FusionError, match=r"\(50,\)"):
        pf.log_likelihood_gaussian(x, np.zeros(3), 0.5, out=np.empty(49))
    with pytest.raises(FusionError, match="motion"):
        pf.predict(x, np.zeros((49, 3)), 0.1, rng)
    np.testing.assert_array_equal(pf.predict(x, 0.5, 0.1, np.random.default_rng(2)),
                                  pf.predict(x, np.full((1, 3), 0.5), 0.1,
                                             np.random.default_rng(2)))
    w = pf.normalise_log_weights(ll)
    res, _, done = pf.resample_if_needed(x, w, rng, out=buf)
    assert done and res is buf
    with pytest.raises(FusionError, match="overlap"):
        pf.resample_if_needed(x, w, rng, out=x[::-1])
    with pytest.raises(FusionError, match=r"\(50, 3\)"):
        pf.resample_if_needed(x, w, rng, out=np.empty((50, 2)))


def test_systematic_rejects_weights_without_a_positive_sum(backend) -> None:
    x = np.zeros((3, 2))
    for w in (np.zeros(3), np.array([0.5, np.nan, 0.5]), np.array([1.0, np.inf, 0.0])):
        with pytest.raises(FusionError, match="finite"):
            pf.systematic_resample(w, np.random.default_rng(0))
        with pytest.raises(FusionError, match="finite"):
            pf.resample_if_needed(x, w, np.random.default_rng(0))
    with pytest.raises(FusionError, match="3 particles, 2 weights"):
        pf.resample_if_needed(x, np.full(2, 0.5), np.random.default_rng(0))


def test_set_backend_rejects_unknown_names() -> None:
    with pytest.raises(ConfigError, match="numba"):
        pf.set_backend("cuda")
    assert pf.backend() in ("numpy", "numba")
