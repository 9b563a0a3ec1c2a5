"""Damping ratio of the structural resonance excited by defect impacts.

Two estimators, both fed with the impacts found by :func:`find_impacts`:

* :func:`log_decrement_damping` - the paper's method: logarithmic decrement ``L`` over the
  ring-down after each impact, ``zeta = L / sqrt(4 pi^2 + L^2)``. The band-passed signal is
  interpolated (band-limited, x ``upsample``) before picking the ring-down peaks, so that it
  works at ~3.4 samples per cycle.
* :func:`fit_damped_sinusoid` - robust: all ring-downs are fitted jointly by
  ``y_i(t) = exp(-sigma t) (a_i cos(w t) + b_i sin(w t))`` (common ``sigma``, ``w``; own
  amplitude and phase per event, eliminated by variable projection) with
  ``scipy.optimize.least_squares``, seeded by a multi-segment matrix pencil. Because the tail of
  the previous ring-down has the same ``sigma`` and ``w``, overlapping ring-downs stay inside
  the model. The uncertainty is a delete-group jackknife over events (robust to coloured
  noise and model error), or the Jacobian (Gauss-Newton) standard error with few events.
  The jackknife refits minimise the same cost with a small 2-parameter Levenberg-Marquardt
  (:func:`_refit`) started at the full-data optimum instead of ``least_squares``: the same
  estimator and the same groups, only without the per-call overhead (a 25-event window on CWRU
  130 takes ~30 ms instead of ~70 ms; the jackknife values agree to < 1e-6 relative); the G
  delete-group refits run side by side as one batched minimisation (the same iterates).

``zeta = sigma / sqrt(sigma^2 + w^2)`` where ``w`` is the damped angular frequency; the
returned ``ringing_hz = w / (2 pi)``.

Each estimator's ``zeta_std`` is statistical only. On real records (CWRU at 12 kHz) the two estimators, and the
same estimator in two defensible bands, differ by far more (up to 2x), and a band holding two modes makes the
single-mode fit lock onto their mixture. :func:`damping_of_mode` / :func:`damping_by_mode` therefore report per
structural mode (:func:`find_modes`) the values of both estimators over a few bands around the mode
(:func:`mode_bands`) and a total uncertainty that covers them (:class:`ModeDamping`); docs/damping.md has the
measurements behind this.

Cost (docs/damping.md, "Cost"): :func:`damping_of_mode` band-passes ``x`` and takes its envelopes once per band
and shares them between the impact search and both estimators (:class:`_BandSignal`); the band-pass filters are
designed once per band (:func:`~bearing_sim_ros.analysis.envelope.bandpass`); the log decrement interpolates only
the spans it reads (:data:`LOGDEC_SPAN_PERIODS`). Every reported value is the same as computing each estimator
on its own (test/test_damping_shared.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import optimize
from scipy import signal as ss

from bearing_sim_ros.analysis.envelope import analytic_band, bandpass, check_band

__all__ = [
    "DampingEstimate",
    "find_impacts",
    "matrix_pencil",
    "log_decrement_damping",
    "fit_damped_sinusoid",
    "estimate_damping",
    "zeta_from_log_decrement",
    "ring_band",
    "DampingChoice",
    "ModeDamping",
    "find_modes",
    "mode_bands",
    "mode_in_band",
    "damping_of_mode",
    "damping_by_mode",
]


@dataclass
class DampingEstimate:
    """Damping estimate.

    zeta : damping ratio (dimensionless).
    zeta_std : standard error of ``zeta`` (1 sigma).
    ringing_hz : damped ringing frequency (Hz).
    n_events : number of ring-downs used.
    method : ``'log_decrement'`` or ``'damped_sinusoid_fit'`` (``'band_method_spread'``: a :class:`ModeDamping`).
    per_event : per-ring-down zeta values where the method has them (else empty).
    """

    zeta: float
    zeta_std: float
    ringing_hz: float
    n_events: int
    method: str
    per_event: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, float | int | str]:
        """The estimate without ``per_event`` as plain values (what ``bearing-sim analyze --json`` writes)."""
        return {
            "zeta": float(self.zeta),
            "zeta_std": float(self.zeta_std),
            "ringing_hz": float(self.ringing_hz),
            "n_events": int(self.n_events),
            "method": self.method,
        }


def zeta_from_log_decrement(L: np.ndarray | float) -> np.ndarray | float:
    """Damping ratio from the logarithmic decrement per cycle: ``L / sqrt(4 pi^2 + L^2)``."""
    return L / np.sqrt(4.0 * np.pi**2 + np.square(L))


def find_impacts(
    x: np.ndarray,
    fs: float,
    band_hz: tuple[float, float] | None = None,
    period_s: float | None = None,
    threshold: float = 3.5,
    max_events: int | None = None,
) -> np.ndarray:
    """Sample indices of the envelope peaks of the impacts in ``x`` (shape (n,)) at ``fs`` Hz.

    The envelope of the band-passed signal (``band_hz``, Hz; None = whole band) is searched for
    peaks higher than ``threshold`` x its median (3.5 x median is a 1e-3 exceedance level for
    Gaussian noise; if that finds fewer than 30 % of the impacts expected from ``period_s``, as
    with lightly damped overlapping ring-downs, half the 99th percentile is used) and spaced at least
    ``0.6 * period_s`` apart (``period_s``: expected fault period, e.g. 1/BPFO; default 1 ms). Returns int
    array, increasing, at most ``max_events`` (the tallest ones).
    """
    return _impacts_in_envelope(np.abs(analytic_band(x, fs, band_hz)), fs, period_s, threshold, max_events)


def _impacts_in_envelope(
    env: np.ndarray, fs: float, period_s: float | None, threshold: float = 3.5, max_events: int | None = None
) -> np.ndarray:
    """:func:`find_impacts` given the envelope ``env`` (its band's ``|analytic_band|``)."""
    dist = max(1, int(0.6 * (period_s if period_s else 1e-3) * fs))
    med = float(np.median(env))
    pk, props = ss.find_peaks(env, height=threshold * med, distance=dist)
    if period_s and pk.size < 0.3 * env.size / (period_s * fs):
        # heavily overlapping ring-downs keep the envelope up: the median is no noise level then
        pk, props = ss.find_peaks(env, height=0.5 * float(np.quantile(env, 0.99)), distance=dist)
    if max_events is not None and pk.size > max_events:
        keep = np.sort(np.argsort(props["peak_heights"])[::-1][:max_events])
        pk = pk[keep]
    return pk.astype(int)


def _welch_psd(x: np.ndarray, fs: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """``scipy.signal.welch(x, fs, nperseg=nperseg)`` at its defaults (periodic Hann window, 50 % overlap,
    constant detrend, one-sided density in x^2/Hz, mean over segments; ``nperseg <= x.size``), computed with one
    batched FFT: the same numbers without scipy's per-call overhead (the monitor calls it several times per
    window). Returns ``(f Hz, psd)``."""
    x = np.asarray(x, dtype=float)
    step = nperseg - nperseg // 2
    segs = np.lib.stride_tricks.sliding_window_view(x, nperseg)[::step]
    win = ss.get_window("hann", nperseg)
    spec = np.fft.rfft((segs - segs.mean(axis=1, keepdims=True)) * win, axis=1)
    p = np.mean(spec.real**2 + spec.imag**2, axis=0) / (fs * float(win @ win))
    if nperseg % 2:
        p[1:] *= 2.0
    else:
        p[1:-1] *= 2.0
    return np.fft.rfftfreq(nperseg, 1.0 / fs), p


def matrix_pencil(segments: list[np.ndarray], order: int = 2, pencil: int | None = None) -> np.ndarray:
    """Poles (complex, per sample) shared by several real segments: multi-segment matrix pencil.

    Each segment ``y`` (shape (n_i,)) gives a Hankel matrix with ``pencil + 1`` columns
    (default ``min(n_i) // 3``); the matrices are stacked, the ``order`` dominant right singular
    vectors kept and the shift-invariance solved. Returns ``order`` poles ``z`` with
    ``y[k] ~ sum c z**k``; ``s = fs * log(z)`` gives decay and frequency.
    """
    segs = [np.asarray(s, dtype=float) for s in segments if len(s) >= 2 * order + 2]
    if not segs:
        raise ValueError("matrix_pencil: segments too short")
    nmin = min(s.size for s in segs)
    L = pencil if pencil is not None else max(order, nmin // 3)
    L = min(L, nmin - 2)
    rows = [np.lib.stride_tricks.sliding_window_view(s, L + 1) for s in segs]
    # right singular vectors of the stacked Hankel matrix = eigenvectors of its Gram matrix
    C = sum(r.T @ r for r in rows)
    _, vecs = np.linalg.eigh(C)
    V = vecs[:, ::-1][:, :order]  # (L+1, order), dominant first
    phi = np.linalg.lstsq(V[:-1], V[1:], rcond=None)[0]
    return np.linalg.eigvals(phi)


def _dominant_pole(z: np.ndarray, fs: float, band_hz: tuple[float, float] | None) -> tuple[float, float]:
    s = fs * np.log(z.astype(complex))
    sig, w = -s.real, np.abs(s.imag)
    ok = (w > 0) & (sig > 0)
    if band_hz is not None:
        f = w / (2 * np.pi)
        inb = ok & (f >= band_hz[0]) & (f <= band_hz[1])
        ok = inb if inb.any() else ok
    if not ok.any():
        ok = w > 0
    j = np.flatnonzero(ok)[np.argmax(w[ok] * 0 + 1.0 / (1.0 + sig[ok] / np.maximum(w[ok], 1e-9)))]
    return float(max(sig[j], 1e-6 * w[j])), float(w[j])


def _stack(y: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Segments y[a:b] stacked into (n_seg, L_max) with a 0/1 mask of the same shape."""
    lens = ends - starts
    L = int(lens.max())
    Y = np.zeros((starts.size, L))
    M = np.zeros((starts.size, L))
    for i, (a, b) in enumerate(zip(starts, ends, strict=True)):
        Y[i, : b - a] = y[a:b]
        M[i, : b - a] = 1.0
    return Y, M


def _varpro_residual(theta: np.ndarray, Y: np.ndarray, M: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Residual of the joint fit with per-segment amplitudes projected out (closed-form 2x2 LS), raveled."""
    return _varpro_residuals(np.asarray(theta, dtype=float)[None, :], Y, M, t)[0].ravel()


def _fit(theta0: np.ndarray, Y: np.ndarray, M: np.ndarray, t: np.ndarray, fs: float):
    scale = np.array([max(theta0[0], 1.0), max(theta0[1], 1.0)])
    lo = np.array([1e-9, 1e-3])
    hi = np.array([np.inf, np.pi * fs])
    th = np.clip(theta0, lo * 1.0001, hi * 0.9999)
    return optimize.least_squares(
        _varpro_residual, th, args=(Y, M, t), x_scale=scale, bounds=(lo, hi), method="trf", xtol=1e-10, ftol=1e-10
    )


def _varpro_residuals(
    thetas: np.ndarray, Y: np.ndarray, M: np.ndarray, t: np.ndarray, W: np.ndarray | None = None
) -> np.ndarray:
    """Residuals of the joint fit (segments ``Y`` with mask ``M``, shape (n_seg, L); ``t`` (L,) in s) for ``K``
    parameter pairs ``(sigma 1/s, w rad/s)`` at once (``thetas`` shape (K, 2)), each segment's amplitudes
    projected out (closed-form 2x2 least squares). Segment ``i`` counts for pair ``k`` where ``W[k, i]`` is 1 (its
    residual is 0 elsewhere; None: every segment). Shape (K, n_seg, L)."""
    sig, w = thetas[:, :1], thetas[:, 1:]
    e = np.exp(-sig * t)
    b1, b2 = e * np.cos(w * t), e * np.sin(w * t)  # (K, L)
    g11, g12, g22 = (b1 * b1) @ M.T, (b1 * b2) @ M.T, (b2 * b2) @ M.T  # (K, n_seg)
    r1, r2 = b1 @ Y.T, b2 @ Y.T
    det = g11 * g22 - g12 * g12
    det = np.where(np.abs(det) > 1e-300, det, 1e-300)
    a = (g22 * r1 - g12 * r2) / det
    b = (g11 * r2 - g12 * r1) / det
    R = (Y[None] - a[:, :, None] * b1[:, None, :] - b[:, :, None] * b2[:, None, :]) * M[None]
    return R if W is None else np.where(W[:, :, None] > 0, R, 0.0)


def _refit(
    theta0: np.ndarray,
    Y: np.ndarray,
    M: np.ndarray,
    t: np.ndarray,
    fs: float,
    W: np.ndarray | None = None,
    max_iter: int = 40,
    xtol: float = 1e-8,
) -> np.ndarray:
    """Minimisers of the same variable-projection cost as :func:`_fit` over the segments ``W[k] == 1`` (shape
    (K, n_seg); None: all segments, K = 1), by a plain 2-parameter Levenberg-Marquardt (Marquardt-scaled,
    forward-difference Jacobian, same bounds) started at ``theta0``. Returns shape (K, 2).

    Used for the jackknife refits, which start next to their optimum: it reaches the same minimum as
    ``least_squares`` (agreement to ~1e-6 relative in ``zeta``) at a fraction of its per-call overhead. The K
    minimisations run side by side (each with its own damping ``lam`` and stopping test: the same iterates as K
    separate runs), so that a jackknife costs about as many array operations as one refit."""
    W = np.ones((1, Y.shape[0])) if W is None else np.asarray(W, dtype=float)
    K = W.shape[0]
    lo = np.array([1e-9, 1e-3]) * 1.0001
    hi = np.array([np.inf, np.pi * fs * 0.9999])
    th = np.tile(np.clip(np.asarray(theta0, dtype=float), lo, hi), (K, 1))
    R = _varpro_residuals(th, Y, M, t, W)
    cost = np.einsum("kij,kij->k", R, R)
    lam = np.full(K, 1e-3)
    active = np.ones(K, dtype=bool)
    for _ in range(max_iter):
        ia = np.flatnonzero(active)
        if ia.size == 0:
            break
        tha, Ra, Wa = th[ia], R[ia], W[ia]
        h = 1.5e-8 * np.maximum(np.abs(tha), 1.0)
        J = []
        for j in range(2):
            tp = tha.copy()
            tp[:, j] += h[:, j]
            J.append((_varpro_residuals(tp, Y, M, t, Wa) - Ra) / h[:, j, None, None])
        A00, A11, A01 = (np.einsum("kij,kij->k", J[u], J[v]) for u, v in ((0, 0), (1, 1), (0, 1)))
        g0, g1 = np.einsum("kij,kij->k", J[0], Ra), np.einsum("kij,kij->k", J[1], Ra)
        d0, d1 = np.maximum(A00, 1e-300), np.maximum(A11, 1e-300)
        la = lam[ia].copy()
        new, Rn, cn = tha.copy(), Ra.copy(), cost[ia].copy()
        accepted = np.zeros(ia.size, dtype=bool)
        gave_up = np.zeros(ia.size, dtype=bool)
        pend = np.arange(ia.size)
        while pend.size:
            lp = la[pend]
            a11, a22, a12 = A00[pend] + lp * d0[pend], A11[pend] + lp * d1[pend], A01[pend]
            det = a11 * a22 - a12 * a12
            pos = det > 0  # closed-form 2x2 solve of (A + lam diag(A)) step = -g, else a scaled gradient step
            dsafe = np.where(pos, det, 1.0)
            s0 = np.where(pos, -(a22 * g0[pend] - a12 * g1[pend]) / dsafe, -g0[pend] / (d0[pend] * (1.0 + lp)))
            s1 = np.where(pos, -(a11 * g1[pend] - a12 * g0[pend]) / dsafe, -g1[pend] / (d1[pend] * (1.0 + lp)))
            trial = np.clip(tha[pend] + np.stack([s0, s1], axis=1), lo, hi)
            Rt = _varpro_residuals(trial, Y, M, t, Wa[pend])
            ct = np.einsum("kij,kij->k", Rt, Rt)
            ok = ct <= cost[ia[pend]]
            acc = pend[ok]
            new[acc], Rn[acc], cn[acc], accepted[acc] = trial[ok], Rt[ok], ct[ok], True
            rej = pend[~ok]
            la[rej] *= 10.0
            gave_up[rej[la[rej] > 1e10]] = True  # no step lowers the cost: stays where it is
            pend = rej[la[rej] <= 1e10]
        acc = np.flatnonzero(accepted)
        small = np.all(np.abs(new[acc] - tha[acc]) <= xtol * (np.abs(tha[acc]) + xtol), axis=1)
        cost_old = cost[ia[acc]]
        th[ia[acc]], R[ia[acc]], cost[ia[acc]] = new[acc], Rn[acc], cn[acc]
        lam[ia[acc]] = np.maximum(la[acc] * 0.1, 1e-12)
        done = small | (cost_old - cn[acc] <= 1e-10 * cost_old)
        active[ia[acc[done]]] = False
        active[ia[gave_up]] = False
    return th


def _zeta(sig: float, w: float) -> float:
    return float(sig / np.hypot(sig, w))


def _windows(
    idx: np.ndarray,
    n: int,
    skip: int,
    guard: int,
    max_len: int,
    min_len: int,
    env: np.ndarray | None = None,
    floor: float = 0.0,
    rel: float = 0.15,
):
    """Fit windows after each impact: from peak + skip to the first of next impact - guard,
    peak + skip + max_len, and (with ``env``) the envelope falling below max(floor, rel*peak) (at most 0.3*peak).
    Returns ``(starts, ends)`` (int arrays) of the windows at least ``min_len`` long. All impacts at once."""
    idx = np.asarray(idx, dtype=int)
    a = idx + skip
    b = np.minimum(np.minimum(a + max_len, n), np.append(idx[1:] - guard, n))
    if env is not None and np.any(b > a):
        lim = np.minimum(np.maximum(floor, rel * env[idx]), 0.3 * env[idx])  # overlap keeps the 'floor' high
        span = b - a
        j = np.arange(int(span.max()))
        inside = j[None, :] < span[:, None]
        below = inside & (env[np.minimum(a[:, None] + j[None, :], n - 1)] < lim[:, None])
        b = np.where(below.any(axis=1), a + below.argmax(axis=1), b)
    keep = b - a >= min_len
    return a[keep], b[keep]


def fit_damped_sinusoid(
    x: np.ndarray,
    fs: float,
    impacts: np.ndarray,
    band_hz: tuple[float, float] | None = None,
    skip_s: float | None = None,
    max_window_s: float | None = None,
    n_groups: int = 10,
) -> DampingEstimate:
    """Joint damped-sinusoid least-squares fit of the ring-downs after ``impacts``.

    Parameters
    ----------
    x : signal, shape (n,); fs : sampling rate (Hz).
    impacts : sample indices of the impacts (envelope peaks, :func:`find_impacts`).
    band_hz : band-pass (Hz) applied first (zero-phase Butterworth), or None.
    skip_s : time skipped after each impact peak (default: 2 filter time constants + 1 sample: enough for
        the zero-phase band-pass transient, short enough to keep heavily damped ring-downs, zeta ~ 0.1).
    max_window_s : longest ring-down used (default 3 time constants ``3 / sigma`` of the seed);
        it is also capped at the median (over events) of where the envelope falls below
        max(2 x noise, 15 % of its peak) (at most 30 % of the peak), and ends before the next impact.
    n_groups : groups of the delete-group jackknife for ``zeta_std`` (with fewer than 6 events
        the Jacobian standard error is reported). Each delete-group refit is a full
        re-minimisation (not a one-step linearisation), done by :func:`_refit`.
    """
    return _fit_ringdowns(_band_signal(x, fs, band_hz), fs, impacts, skip_s, max_window_s, n_groups)


@dataclass
class _BandSignal:
    """What both estimators take from the signal in one band: ``band`` (Hz, checked; None = whole band), the
    band-passed signal ``y`` (zero-phase Butterworth; without a band the mean-removed signal), its envelope
    ``env = |analytic_band(y)|`` and that envelope's 10th percentile ``q10`` (noise level: Rayleigh 0.459 sigma).
    Computed once per band and shared by :func:`fit_damped_sinusoid` and :func:`log_decrement_damping`."""

    band: tuple[float, float] | None
    y: np.ndarray
    env: np.ndarray
    q10: float


def _band_signal(x: np.ndarray, fs: float, band_hz: tuple[float, float] | None) -> _BandSignal:
    x = np.asarray(x, dtype=float)
    band = check_band(band_hz, fs) if band_hz is not None else None
    y = bandpass(x, fs, band) if band is not None else x - x.mean()
    env = np.abs(analytic_band(y, fs))
    return _BandSignal(band, y, env, float(np.quantile(env, 0.10)))


def _fit_ringdowns(
    bs: _BandSignal,
    fs: float,
    impacts: np.ndarray,
    skip_s: float | None = None,
    max_window_s: float | None = None,
    n_groups: int = 10,
) -> DampingEstimate:
    """:func:`fit_damped_sinusoid` on the band signal ``bs``."""
    idx = np.unique(np.asarray(impacts, dtype=int))
    band, y, env = bs.band, bs.y, bs.env
    tau_f = 1.0 / (1.2 * max(band[1] - band[0], 1.0)) if band is not None else 0.0
    skip = int(np.ceil((2.0 * tau_f if skip_s is None else skip_s) * fs)) + 1
    guard = int(np.ceil(3.0 * tau_f * fs))
    spacing = int(np.median(np.diff(idx))) if idx.size > 1 else y.size
    min_len = 8
    floor = 2.0 * bs.q10 / 0.459  # 2 x Rayleigh sigma of the quietest part
    starts, ends = _windows(idx, y.size, skip, guard, spacing, min_len, env, floor)
    if starts.size == 0:
        raise ValueError("fit_damped_sinusoid: no ring-down long enough to fit")
    segs = [y[a:b] for a, b in zip(starts, ends, strict=True)]
    z = matrix_pencil(segs, order=2)
    sig0, w0 = _dominant_pole(z, fs, band)
    # window: about 3 time constants of the seed, within the event spacing
    max_len = int(min(spacing, (3.0 / sig0 if max_window_s is None else max_window_s) * fs))
    max_len = max(max_len, min_len)
    # common window length: the median of where each envelope falls below the floor (a per-event
    # data-dependent cut would bias the decay estimate)
    s_env, e_env = _windows(idx, y.size, skip, guard, max_len, min_len, env, floor)
    if s_env.size:
        max_len = max(min_len, int(np.median(e_env - s_env)))
    starts, ends = _windows(idx, y.size, skip, guard, max_len, min_len)
    Y, M = _stack(y, starts, ends)
    t = np.arange(Y.shape[1]) / fs
    res = _fit(np.array([sig0, w0]), Y, M, t, fs)
    sig, w = res.x
    zeta = _zeta(sig, w)
    n_ev = Y.shape[0]
    # Jacobian (Gauss-Newton) standard error
    m = int(M.sum())
    dof = max(m - 2 - 2 * n_ev, 1)
    s2 = float(res.fun @ res.fun) / dof
    try:
        cov = s2 * np.linalg.inv(res.jac.T @ res.jac)
        g = np.array([w * w, -sig * w]) / np.hypot(sig, w) ** 3  # d zeta / d (sig, w)
        zstd_jac = float(np.sqrt(max(g @ cov @ g, 0.0)))
    except np.linalg.LinAlgError:
        zstd_jac = float("nan")
    zstd = zstd_jac
    if n_ev >= 6:
        G = min(n_groups, n_ev)
        groups = np.arange(n_ev) % G
        th = _refit(res.x, Y, M, t, fs, (groups[None, :] != np.arange(G)[:, None]).astype(float))
        zs = th[:, 0] / np.hypot(th[:, 0], th[:, 1])
        zstd = float(np.sqrt((G - 1) / G * np.sum((zs - zs.mean()) ** 2)))
    return DampingEstimate(
        zeta=zeta, zeta_std=zstd, ringing_hz=float(w / (2 * np.pi)), n_events=n_ev, method="damped_sinusoid_fit"
    )


def log_decrement_damping(
    x: np.ndarray,
    fs: float,
    impacts: np.ndarray,
    band_hz: tuple[float, float] | None = None,
    upsample: int = 8,
    max_cycles: int = 12,
    min_cycles: int = 3,
    noise_factor: float = 3.0,
) -> DampingEstimate:
    """The paper's log-decrement estimate over the ring-down after each impact.

    For each impact the band-passed signal is interpolated ``upsample`` times (polyphase,
    band-limited), its positive peaks after the envelope maximum are picked (one per cycle),
    kept while they stay above ``noise_factor`` x the noise level (from the 10th percentile of
    the envelope; at least down to 30 % of the first peak, since with overlapping lightly
    damped ring-downs the envelope never shows the noise) and before
    the next impact (at most ``max_cycles``; peaks are looked for within :data:`LOGDEC_SPAN_PERIODS` ringing
    periods of the impact, and only there is the signal interpolated), and ``L`` is the least-squares slope of
    ``-ln(peak)`` versus cycle number. ``zeta = L / sqrt(4 pi^2 + L^2)`` per event; the
    estimate is the median over events with ``zeta_std = 1.2533 * 1.4826 * MAD / sqrt(n)``.
    """
    return _log_decrement(_band_signal(x, fs, band_hz), fs, impacts, upsample, max_cycles, min_cycles, noise_factor)


#: the log-decrement examines at most this many ringing periods (at the band's PSD peak) after each impact: its
#: at most ``max_cycles + 1`` (13) peaks, one per cycle, lie well inside; the rest of the span to the next impact
#: can only matter through the ``find_peaks`` distance rule, which acts within 0.7 periods
LOGDEC_SPAN_PERIODS = 40.0


def _upsample_spans(y: np.ndarray, up: int, starts: np.ndarray, ends: np.ndarray) -> list[np.ndarray]:
    """``scipy.signal.resample_poly(y, up, 1)[a * up : b * up]`` for each span ``(a, b)`` of ``starts``, ``ends``
    (input sample indices), computed in one call on the spans alone (each with a margin longer than the
    interpolation filter's half length, 10 input samples, and the zeros ``resample_poly`` pads beyond the ends of
    ``y``): the same values without interpolating the samples no span uses."""
    if up <= 1:
        return [y[a:b] for a, b in zip(starts, ends, strict=True)]
    m = 12
    n = y.size
    parts, offs, pos = [], [], 0
    for a, b in zip(starts, ends, strict=True):
        lo, hi = a - m, b + m
        piece = y[max(lo, 0) : min(hi, n)]
        if lo < 0 or hi > n:
            piece = np.concatenate([np.zeros(max(-lo, 0)), piece, np.zeros(max(hi - n, 0))])
        parts.append(piece)
        offs.append(pos + m)
        pos += piece.size
    yu = ss.resample_poly(np.concatenate(parts), up, 1)
    return [yu[o * up : (o + b - a) * up] for o, a, b in zip(offs, starts, ends, strict=True)]


def _log_decrement(
    bs: _BandSignal,
    fs: float,
    impacts: np.ndarray,
    upsample: int = 8,
    max_cycles: int = 12,
    min_cycles: int = 3,
    noise_factor: float = 3.0,
) -> DampingEstimate:
    """:func:`log_decrement_damping` on the band signal ``bs``."""
    idx = np.unique(np.asarray(impacts, dtype=int))
    y = bs.y
    up = int(max(1, upsample))
    fsu = fs * up
    # noise level from the lower tail of the envelope (Rayleigh: 10th percentile = 0.459 sigma),
    # which stays low even when lightly damped ring-downs overlap
    noise = noise_factor * bs.q10 / 0.459
    fr, pxx = _welch_psd(y, fs, min(y.size, 1024))
    f_ring = float(fr[1:][np.argmax(pxx[1:])])
    dist = max(1, int(0.7 * fsu / f_ring))
    # each ring-down: from its impact to the next one, at most LOGDEC_SPAN_PERIODS ringing periods (no more than
    # max_cycles + 1 peaks are used); only these spans are interpolated
    ends = np.minimum(np.append(idx[1:], y.size), idx + int(np.ceil(LOGDEC_SPAN_PERIODS * fs / f_ring)))
    keep = (ends - idx) * up >= 4 * up
    idx, ends = idx[keep], ends[keep]
    spans = _upsample_spans(y, up, idx, ends)
    zetas, periods = [], []
    for seg in spans:
        # one peak per cycle: maxima at least 0.7 ringing periods apart (ringing = PSD peak)
        pk, _ = ss.find_peaks(seg, distance=dist)
        if pk.size < min_cycles + 1:
            continue
        amps = seg[pk]
        if amps[0] <= 0:
            continue
        good = amps > min(noise, 0.3 * amps[0])
        stop = np.flatnonzero(~good)
        n_use = min(int(stop[0]) if stop.size else amps.size, max_cycles + 1)
        if n_use < min_cycles + 1:
            continue
        # least-squares slope of -ln(peak) over cycle number (np.polyfit's degree-1 fit, in closed form)
        cyc = np.arange(n_use) - 0.5 * (n_use - 1)
        slope = float(cyc @ -np.log(amps[:n_use])) / float(cyc @ cyc)
        if slope <= 0:
            continue
        zetas.append(float(zeta_from_log_decrement(slope)))
        periods.append(float(np.mean(np.diff(pk[:n_use]))) / fsu)
    per_event = np.asarray(zetas)
    if per_event.size == 0:
        return DampingEstimate(float("nan"), float("nan"), float("nan"), 0, "log_decrement")
    med = float(np.median(per_event))
    mad = float(np.median(np.abs(per_event - med))) * 1.4826
    se = 1.2533 * mad / np.sqrt(per_event.size) if per_event.size > 1 else float("nan")
    return DampingEstimate(
        zeta=med,
        zeta_std=float(se),
        ringing_hz=float(1.0 / np.median(periods)),
        n_events=int(per_event.size),
        method="log_decrement",
        per_event=per_event,
    )


def estimate_damping(
    x: np.ndarray,
    fs: float,
    band_hz: tuple[float, float] | None = None,
    period_s: float | None = None,
    method: str = "fit",
    impacts: np.ndarray | None = None,
    max_events: int | None = None,
) -> DampingEstimate:
    """Find the impacts (unless given) and estimate the damping ratio.

    ``method='fit'`` uses :func:`fit_damped_sinusoid`, ``'log_decrement'`` the paper's method.
    ``period_s`` is the expected fault period (1 / line frequency) for the impact spacing.
    """
    if impacts is None:
        impacts = find_impacts(x, fs, band_hz, period_s, max_events=max_events)
    if len(impacts) < 2:
        raise ValueError("estimate_damping: fewer than 2 impacts found")
    _check_method(method)
    return _estimate(_band_signal(x, fs, band_hz), fs, impacts, method)


def _check_method(method: str) -> None:
    if method not in ("fit", "log_decrement", "logdec"):
        raise ValueError(f"estimate_damping: unknown method {method!r} (use 'fit' or 'log_decrement')")


def _estimate(bs: _BandSignal, fs: float, impacts: np.ndarray, method: str) -> DampingEstimate:
    """:func:`estimate_damping` with the impacts given, on the band signal ``bs``."""
    _check_method(method)
    if method == "fit":
        return _fit_ringdowns(bs, fs, impacts)
    return _log_decrement(bs, fs, impacts)


def ring_band(x: np.ndarray, fs: float, f_min: float = 300.0) -> tuple[float, float]:
    """A band around the dominant resonance of ``x`` (Hz): the Welch-PSD peak above ``f_min``,
    from 0.55 to 1.65 times it (clipped below Nyquist)."""
    nper = min(4096, x.size)
    f, p = _welch_psd(x - np.mean(x), fs, nper)
    ok = f >= f_min
    if not ok.any():
        raise ValueError(f"ring_band: sampling rate {fs:g} Hz too low to hold a resonance above {f_min:g} Hz")
    f0 = float(f[ok][np.argmax(p[ok])])
    return (0.55 * f0, min(1.65 * f0, 0.45 * fs))


# ------------------------------------------------------------------------------------------------------------
# Per-mode damping over a set of bands and both estimators (issue 14: an uncertainty that covers the choice)

#: relative half-widths of the bands tried around each mode: ``f0 * (1 -+ h)``, clipped (see :func:`mode_bands`)
BAND_HALF_WIDTHS = (0.15, 0.25, 0.35)
#: the estimators every band is measured with
METHODS = ("fit", "log_decrement")
#: a choice measures the mode only if its ringing frequency is within this fraction of the mode's frequency
RINGING_TOLERANCE = 0.05


@dataclass
class DampingChoice:
    """One (band, method) measurement of one mode.

    band_hz : band-pass (Hz); method : ``'fit'`` or ``'log_decrement'``; zeta, zeta_std : the estimator's value
    and its own (statistical, 1 sigma) standard error; ringing_hz : its ringing frequency (Hz); n_events : ring-downs
    used; accepted : whether it counts for the mode (finite, above the measurable floor of :func:`damping_of_mode`,
    >= 6 events and ringing within :data:`RINGING_TOLERANCE` of the mode); reason : why not (empty when accepted).
    """

    band_hz: tuple[float, float]
    method: str
    zeta: float
    zeta_std: float
    ringing_hz: float
    n_events: int
    accepted: bool
    reason: str = ""

    def to_dict(self) -> dict[str, object]:
        """Plain values (``bearing-sim analyze --json``)."""
        return {
            "band_hz": [float(self.band_hz[0]), float(self.band_hz[1])],
            "method": self.method,
            "zeta": float(self.zeta),
            "zeta_std": float(self.zeta_std),
            "ringing_hz": float(self.ringing_hz),
            "n_events": int(self.n_events),
            "accepted": bool(self.accepted),
            "reason": self.reason,
        }


@dataclass
class ModeDamping(DampingEstimate):
    """Damping ratio of one structural mode with an uncertainty that covers the band and method choice.

    ``zeta`` is the midpoint of the accepted choices' range ``[zeta_low, zeta_high]`` and ``zeta_std`` the total
    uncertainty ``sqrt(((zeta_high - zeta_low) / 2)**2 + zeta_stat_std**2)`` with ``zeta_stat_std`` the largest
    statistical standard error of the accepted choices: ``zeta +- zeta_std`` contains every accepted choice's value
    (a range-type uncertainty, not a Gaussian 1 sigma). ``mode_hz`` : the mode's PSD peak (Hz); ``ringing_hz`` : the
    median ringing frequency of the accepted choices (Hz); ``band_hz`` : the union of the accepted choices' bands
    (Hz); ``n_events`` : the most ring-downs any accepted choice used; ``choices`` : every (band, method) tried;
    ``decay_range_db`` : how far (dB, median over the bands) the mean ring-down envelope peak stands above the band's
    floor (noise, stationary vibration and earlier tails: the envelope's lower tail as in
    :func:`log_decrement_damping`): how much decay the estimate rests on. On the fitted CWRU twin, whose modes'
    zeta is known, the interval missed it at 14.0 and 10.9 dB (0.0223 +- 0.0128 for 0.0373, 0.0095 +- 0.0015 for
    0.0158: both estimators read low) and held it with the twin's noise and background off (27.7 and 14.0 dB);
    docs/damping.md.
    """

    mode_hz: float = float("nan")
    band_hz: tuple[float, float] = (float("nan"), float("nan"))
    zeta_low: float = float("nan")
    zeta_high: float = float("nan")
    zeta_stat_std: float = float("nan")
    choices: list[DampingChoice] = field(default_factory=list)
    decay_range_db: float = float("nan")

    @property
    def n_accepted(self) -> int:
        """How many choices count for the mode."""
        return sum(c.accepted for c in self.choices)

    def to_dict(self) -> dict[str, object]:  # type: ignore[override]
        """Plain values with the per-choice values (``bearing-sim analyze --json``)."""
        out: dict[str, object] = dict(super().to_dict())
        out.update(
            {
                "mode_hz": float(self.mode_hz),
                "band_hz": [float(self.band_hz[0]), float(self.band_hz[1])],
                "zeta_low": float(self.zeta_low),
                "zeta_high": float(self.zeta_high),
                "zeta_stat_std": float(self.zeta_stat_std),
                "decay_range_db": float(self.decay_range_db),
                "n_accepted": self.n_accepted,
                "choices": [c.to_dict() for c in self.choices],
            }
        )
        return out


def find_modes(
    x: np.ndarray,
    fs: float,
    f_min: float = 1000.0,
    max_modes: int = 3,
    prominence_db: float = 6.0,
    highest_first: bool = False,
) -> np.ndarray:
    """Structural modes of ``x`` (shape (n,), ``fs`` Hz): frequencies (Hz, increasing) of the peaks of its Welch PSD.

    The PSD has a resolution of ~47 Hz at 12 kHz (segments of ``fs / 47`` samples, a power of 2), coarse enough to
    smear the fault-line comb (~100 Hz apart) into the resonance it excites. Peaks above ``f_min`` Hz and below
    0.45 ``fs`` with ``prominence_db`` dB of prominence, within 20 dB of the highest; at most ``max_modes``, the
    highest ones, in increasing frequency (``highest_first``: by decreasing PSD). Empty when there is none.
    """
    x = np.asarray(x, dtype=float)
    nper = int(min(x.size, 2 ** max(6, int(round(np.log2(fs / 47.0))))))
    f, p = _welch_psd(x - x.mean(), fs, nper)
    db = 10.0 * np.log10(np.maximum(p, 1e-300))
    ok = (f >= f_min) & (f <= 0.45 * fs)
    if not ok.any():
        return np.zeros(0)
    sub = np.where(ok, db, db[ok].min() - 100.0)
    pk, props = ss.find_peaks(sub, prominence=prominence_db)
    pk = pk[ok[pk]]
    if pk.size == 0:
        return np.zeros(0)
    pk = pk[db[pk] >= db[pk].max() - 20.0]
    pk = pk[np.argsort(db[pk])[::-1][:max_modes]]
    return f[pk].astype(float) if highest_first else np.sort(f[pk]).astype(float)


def mode_in_band(x: np.ndarray, fs: float, band_hz: tuple[float, float]) -> float:
    """The frequency (Hz) of the PSD maximum of ``x`` (``fs`` Hz) inside ``band_hz`` (Hz), at the resolution of
    :func:`find_modes`: the mode that an estimate in that band measures."""
    x = np.asarray(x, dtype=float)
    lo, hi = check_band(band_hz, fs)
    nper = int(min(x.size, 2 ** max(6, int(round(np.log2(fs / 47.0))))))
    f, p = _welch_psd(x - x.mean(), fs, nper)
    ok = (f >= lo) & (f <= min(hi, 0.45 * fs))
    if not ok.any():
        raise ValueError(f"mode_in_band: no PSD bin in {lo:g}-{hi:g} Hz")
    return float(f[ok][np.argmax(p[ok])])


def mode_bands(
    mode_hz: float,
    fs: float,
    others_hz: np.ndarray | list[float] | tuple[float, ...] = (),
    half_widths: tuple[float, ...] = BAND_HALF_WIDTHS,
) -> list[tuple[float, float]]:
    """The bands (Hz) tried around the mode at ``mode_hz``: ``mode_hz * (1 -+ h)`` for each ``h`` of ``half_widths``,
    each edge clipped at the midpoint to the nearest other mode on that side (``others_hz``) and the upper one at
    0.45 ``fs`` (below the anti-alias roll-off); a band whose edges both lie within 2 % of ``mode_hz`` of an earlier
    one's (as clipping makes them) is dropped."""
    lo_lim, hi_lim = 0.0, 0.45 * fs
    for o in np.asarray(others_hz, dtype=float):
        if o < mode_hz:
            lo_lim = max(lo_lim, 0.5 * (o + mode_hz))
        elif o > mode_hz:
            hi_lim = min(hi_lim, 0.5 * (o + mode_hz))
    bands: list[tuple[float, float]] = []
    for h in half_widths:
        b = (round(max(mode_hz * (1.0 - h), lo_lim), 1), round(min(mode_hz * (1.0 + h), hi_lim), 1))
        near = any(abs(b[0] - o[0]) <= 0.02 * mode_hz and abs(b[1] - o[1]) <= 0.02 * mode_hz for o in bands)
        if b[1] > b[0] and not near:
            bands.append(b)
    return bands


def damping_of_mode(
    x: np.ndarray,
    fs: float,
    mode_hz: float,
    period_s: float | None = None,
    others_hz: np.ndarray | list[float] | tuple[float, ...] = (),
    max_events: int | None = None,
    half_widths: tuple[float, ...] = BAND_HALF_WIDTHS,
    methods: tuple[str, ...] = METHODS,
) -> ModeDamping:
    """Damping ratio of the mode at ``mode_hz`` (Hz) of ``x`` (shape (n,), ``fs`` Hz) over the bands of
    :func:`mode_bands` and both estimators, with the total uncertainty of :class:`ModeDamping`.

    ``period_s``: the expected impact period (s, 1 / fault line); ``max_events``: at most this many (the tallest)
    impacts per band. A choice counts only if it measured this mode (ringing within :data:`RINGING_TOLERANCE`);
    nor if it is at most ``ln(1 / 0.8) / (2 pi mode_hz period_s)`` (the ring-down would decay by less than 20 % from
    one impact to the next: what a fit collapsing onto its zero-damping bound gives). Raises ``ValueError`` when no
    choice counts.
    """
    choices: list[DampingChoice] = []
    ranges: list[float] = []  # decay range (dB) per band
    # below this a ring-down decays by less than 20 % before the next impact: not measurable from ring-downs
    # (a fit that collapses towards its zero-damping bound ends up here)
    zeta_floor = max(1e-4, np.log(1.0 / 0.8) / (2.0 * np.pi * mode_hz * period_s)) if period_s else 1e-4
    x = np.asarray(x, dtype=float)
    for band in mode_bands(mode_hz, fs, others_hz, half_widths):
        # per band, computed once and shared by both estimators: the envelope of x in the band (impacts, decay
        # range) and the band-passed signal with its envelope (ring-downs)
        bs: _BandSignal | None = None
        try:
            env = np.abs(analytic_band(x, fs, band))
            impacts = _impacts_in_envelope(env, fs, period_s, max_events=max_events)
            if len(impacts):
                floor = float(np.quantile(env, 0.10)) / 0.459
                ranges.append(20.0 * np.log10(float(np.mean(env[impacts])) / max(floor, 1e-300)))
        except ValueError as exc:
            for m in methods:
                choices.append(DampingChoice(band, m, np.nan, np.nan, np.nan, 0, False, str(exc)))
            continue
        for m in methods:
            try:
                if len(impacts) < 2:
                    raise ValueError("fewer than 2 impacts found")
                _check_method(m)
                bs = _band_signal(x, fs, band) if bs is None else bs
                d = _estimate(bs, fs, impacts, m)
            except (ValueError, np.linalg.LinAlgError) as exc:
                choices.append(DampingChoice(band, m, np.nan, np.nan, np.nan, 0, False, str(exc).splitlines()[0]))
                continue
            reason = ""
            if not (np.isfinite(d.zeta) and d.zeta > zeta_floor):
                reason = f"no usable estimate (zeta not > {zeta_floor:.2g}: decays < 20 % between impacts)"
            elif d.n_events < 6:
                reason = f"{d.n_events} ring-downs (< 6)"
            elif abs(d.ringing_hz - mode_hz) > RINGING_TOLERANCE * mode_hz:
                reason = f"rings at {d.ringing_hz:.0f} Hz: not this mode (or a mixture with another)"
            choices.append(DampingChoice(band, m, d.zeta, d.zeta_std, d.ringing_hz, d.n_events, not reason, reason))
    acc = [c for c in choices if c.accepted]
    if not acc:
        why = "; ".join(sorted({c.reason for c in choices})) or "no band"
        raise ValueError(f"damping_of_mode: no usable estimate of the mode at {mode_hz:.0f} Hz ({why})")
    z = np.array([c.zeta for c in acc])
    se = np.array([c.zeta_std for c in acc])
    lo, hi = float(z.min()), float(z.max())
    stat = float(np.nanmax(se)) if np.isfinite(se).any() else 0.0
    half = 0.5 * (hi - lo)
    return ModeDamping(
        zeta=0.5 * (lo + hi),
        zeta_std=float(np.hypot(half, stat)),
        ringing_hz=float(np.median([c.ringing_hz for c in acc])),
        n_events=int(max(c.n_events for c in acc)),
        method="band_method_spread",
        mode_hz=float(mode_hz),
        band_hz=(min(c.band_hz[0] for c in acc), max(c.band_hz[1] for c in acc)),
        zeta_low=lo,
        zeta_high=hi,
        zeta_stat_std=stat,
        decay_range_db=float(np.median(ranges)) if ranges else float("nan"),
        choices=choices,
    )


def damping_by_mode(
    x: np.ndarray,
    fs: float,
    period_s: float | None = None,
    modes_hz: np.ndarray | list[float] | None = None,
    max_modes: int = 3,
    max_events: int | None = None,
    half_widths: tuple[float, ...] = BAND_HALF_WIDTHS,
) -> list[ModeDamping]:
    """:func:`damping_of_mode` for each mode of ``x`` (``modes_hz`` in Hz, default :func:`find_modes`), in order of
    frequency; modes without a usable estimate are left out. ``period_s``: expected impact period (s)."""
    modes = find_modes(x, fs, max_modes=max_modes) if modes_hz is None else np.unique(np.asarray(modes_hz, float))
    out = []
    for f0 in modes:
        try:
            out.append(damping_of_mode(x, fs, float(f0), period_s, modes[modes != f0], max_events, half_widths))
        except ValueError:
            continue
    return out
