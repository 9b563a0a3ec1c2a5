"""Fast kurtogram (Antoni 2007): spectral kurtosis on a 1/3-binary tree of complex filters.

Reference: J. Antoni, "Fast computation of the kurtogram for the detection of transient faults",
Mechanical Systems and Signal Processing 21 (2007) 108-124.

The tree
--------
Level 0 is the raw (real) signal, band ``[0, fs/2]``. Every node at binary level ``k`` is a complex
signal at rate ``fs / 2**k`` whose spectrum occupies ``[0, +1/2]`` cycles/sample of its own rate
(it is analytic at its own rate). A node is split

* in two by the quasi-analytic low-pass ``h`` (centre 1/8) and high-pass ``g`` (centre 3/8),
  each followed by decimation by 2; the high branch is multiplied by ``(-1)**m`` so that it
  again occupies ``[0, 1/2]``. Children of node ``i`` are nodes ``2i`` and ``2i+1`` of level ``k+1``;
* in three by ``h1, h2, h3`` (centres 1/12, 3/12, 5/12) followed by decimation by 3. These are
  leaves at level ``k + log2(3)``: node ``i`` gives nodes ``3i, 3i+1, 3i+2``.

Node ``i`` at (possibly fractional) level ``l`` covers ``[i, i+1] * fs / 2**(l+1)``.
The kurtosis of a complex node is ``E|c|^4 / (E|c|^2)^2 - 2`` (0 for complex Gaussian noise),
of the real level-0 signal ``E x^4 / (E x^2)^2 - 3``. Filter transients are discarded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as ss

__all__ = ["Kurtogram", "fast_kurtogram", "max_kurtogram_level", "spectral_kurtosis_stat"]

_NB = 32  # binary prototype length - 1
_NT = 48  # ternary prototype length - 1


def _filters() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    n = np.arange(_NB + 1)
    p2 = ss.firwin(_NB + 1, 0.125, fs=1.0)  # half-band prototype: -6 dB at +-1/8
    h = p2 * np.exp(2j * np.pi * 0.125 * n)
    g = p2 * np.exp(2j * np.pi * 0.375 * n)
    m = np.arange(_NT + 1)
    p3 = ss.firwin(_NT + 1, 1.0 / 12.0, fs=1.0)  # third-band prototype: -6 dB at +-1/12
    h1 = p3 * np.exp(2j * np.pi * m / 12.0)
    h2 = p3 * np.exp(2j * np.pi * 3.0 * m / 12.0)
    h3 = p3 * np.exp(2j * np.pi * 5.0 * m / 12.0)
    return h, g, h1, h2, h3


_H, _G, _H1, _H2, _H3 = _filters()


def spectral_kurtosis_stat(c: np.ndarray, axis: int = -1) -> np.ndarray:
    """Kurtosis excess of (complex or real) samples along ``axis``: 0 for Gaussian noise.

    Complex: ``E|c|^4 / (E|c|^2)^2 - 2``; real: ``E c^4 / (E c^2)^2 - 3``. The mean is removed.
    """
    c = np.asarray(c)
    c = c - c.mean(axis=axis, keepdims=True)
    p = np.abs(c) ** 2
    e2 = p.mean(axis=axis)
    e4 = (p * p).mean(axis=axis)
    with np.errstate(invalid="ignore", divide="ignore"):
        k = e4 / (e2 * e2)
    k = np.where(e2 > 0, k, 2.0 if np.iscomplexobj(c) else 3.0)
    return k - (2.0 if np.iscomplexobj(c) else 3.0)


def max_kurtogram_level(n_samples: int) -> int:
    """Deepest default level for ``n_samples`` samples: ``log2(n) - 9``, at least 1.

    Antoni allows ``log2(n) - 7``; we stay two levels lower so that every node keeps >= ~512
    samples: the kurtosis estimate of a node of ``m`` complex samples has a standard deviation
    of roughly ``2 / sqrt(m)``, and the maximum over hundreds of deep, short nodes otherwise
    picks noise (seen on white noise: max 1.2 at 128 samples/node, 0.36 at 512).
    """
    return max(1, int(np.floor(np.log2(max(n_samples, 2)) - 9)))


@dataclass
class Kurtogram:
    """Result of :func:`fast_kurtogram`.

    Attributes
    ----------
    fs : sampling rate (Hz).
    levels : level of each row, shape (n_rows,), sorted (0, 1, 1.585, 2, 2.585, ...).
    kurtosis : list of arrays, row ``r`` has ``kurtosis[r].size`` bands of width
        ``fs / 2**(levels[r] + 1)`` Hz, lowest band first.
    level, band_hz, center_hz, bandwidth_hz, kurtosis_max : the selected (maximum) cell.
    """

    fs: float
    levels: np.ndarray
    kurtosis: list
    level: float
    band_hz: tuple[float, float]
    center_hz: float
    bandwidth_hz: float
    kurtosis_max: float

    def bandwidth_of(self, row: int) -> float:
        """Bandwidth (Hz) of the cells of row ``row``."""
        return self.fs / 2.0 ** (self.levels[row] + 1.0)

    def image(self) -> tuple[np.ndarray, np.ndarray]:
        """Kurtogram as a rectangular map for plotting.

        Returns ``(kmap, f_edges)``: ``kmap`` shape (n_rows, n_cols), each cell repeated over the
        finest grid, and ``f_edges`` the column edges in Hz, shape (n_cols + 1,).
        """
        n_cols = int(np.lcm.reduce([k.size for k in self.kurtosis]))
        kmap = np.vstack([np.repeat(k, n_cols // k.size) for k in self.kurtosis])
        return kmap, np.linspace(0.0, 0.5 * self.fs, n_cols + 1)

    def best(
        self,
        min_bandwidth_hz: float = 0.0,
        fmin_hz: float = 0.0,
        fmax_hz: float | None = None,
    ) -> tuple[float, tuple[float, float], float]:
        """Maximum-kurtosis cell among bands at least ``min_bandwidth_hz`` wide inside
        ``[fmin_hz, fmax_hz]``. Returns ``(level, (f_low, f_high), kurtosis)``; falls back to the
        widest row if nothing qualifies."""
        fmax_hz = 0.5 * self.fs if fmax_hz is None else fmax_hz
        best = (-np.inf, 0.0, (0.0, 0.5 * self.fs))
        for row, (lev, kr) in enumerate(zip(self.levels, self.kurtosis, strict=False)):
            bw = self.bandwidth_of(row)
            if bw < min_bandwidth_hz * (1 - 1e-9):
                continue
            lo = np.arange(kr.size) * bw
            ok = (lo >= fmin_hz - 1e-9) & (lo + bw <= fmax_hz + 1e-9)
            if not ok.any():
                continue
            j = np.flatnonzero(ok)[np.argmax(kr[ok])]
            if kr[j] > best[0]:
                best = (float(kr[j]), float(lev), (float(lo[j]), float(lo[j] + bw)))
        if not np.isfinite(best[0]):
            return 0.0, (0.0, 0.5 * self.fs), float(self.kurtosis[0][0])
        return best[1], best[2], best[0]


def _split2(c: np.ndarray) -> np.ndarray:
    """Binary split of nodes stacked along axis 0 (shape (n_nodes, n)) -> children (2*n_nodes, n//2)."""
    a = ss.lfilter(_H, 1.0, c, axis=-1)[:, 1::2]
    d = ss.lfilter(_G, 1.0, c, axis=-1)[:, 1::2]
    d = d * ((-1.0) ** np.arange(d.shape[-1]))
    out = np.empty((2 * c.shape[0], a.shape[-1]), dtype=complex)
    out[0::2] = a
    out[1::2] = d
    return out


def _split3_kurtosis(c: np.ndarray) -> np.ndarray:
    """Kurtosis of the ternary children of stacked nodes (shape (n_nodes, n)) -> (3*n_nodes,)."""
    skip = int(np.ceil(_H1.size / 3))
    ks = []
    for hh in (_H1, _H2, _H3):
        y = ss.lfilter(hh, 1.0, c, axis=-1)[:, 2::3][:, skip:]
        ks.append(spectral_kurtosis_stat(y, axis=-1))
    out = np.empty(3 * c.shape[0])
    for j in range(3):
        out[j::3] = ks[j]
    return out


def fast_kurtogram(
    x: np.ndarray,
    fs: float,
    nlevel: int | None = None,
    *,
    min_bandwidth_hz: float = 0.0,
    fmin_hz: float = 0.0,
    fmax_hz: float | None = None,
) -> Kurtogram:
    """Fast kurtogram of the real signal ``x`` (shape (n,)) sampled at ``fs`` Hz.

    ``nlevel`` is the deepest binary level (default :func:`max_kurtogram_level`, capped at 8);
    rows are levels ``0, 1, 1+log2(3)-1, 2, ...``. The selected band is the maximum-kurtosis
    cell with bandwidth >= ``min_bandwidth_hz`` lying inside ``[fmin_hz, fmax_hz]`` (use this to
    keep the band wide enough to hold the fault sidebands, e.g. 3-4 x BPFI).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1:
        raise ValueError("fast_kurtogram: x must be 1-D")
    n = x.size
    if nlevel is None:
        nlevel = min(8, max_kurtogram_level(n))
    nlevel = int(nlevel)
    if nlevel < 1 or n < 2 ** (nlevel + 1) * (_NT + 1):
        raise ValueError(f"fast_kurtogram: signal of {n} samples too short for {nlevel} levels")
    x = x - x.mean()
    rows: dict[float, np.ndarray] = {0.0: np.atleast_1d(spectral_kurtosis_stat(x))}
    nodes = x[None, :].astype(complex)
    # ternary split of the raw signal (level log2 3)
    rows[np.log2(3.0)] = _split3_kurtosis(nodes)
    skip = int(np.ceil(_H.size / 2))
    for k in range(1, nlevel + 1):
        nodes = _split2(nodes)[:, skip:]  # drop this level's filter start-up transient
        rows[float(k)] = spectral_kurtosis_stat(nodes, axis=-1)
        if k < nlevel:
            rows[k + np.log2(3.0)] = _split3_kurtosis(nodes)
    levels = np.array(sorted(rows))
    kurt = [np.asarray(rows[lv], dtype=float) for lv in levels]
    kg = Kurtogram(
        fs=float(fs),
        levels=levels,
        kurtosis=kurt,
        level=0.0,
        band_hz=(0.0, 0.5 * fs),
        center_hz=0.25 * fs,
        bandwidth_hz=0.5 * fs,
        kurtosis_max=float(kurt[0][0]),
    )
    lev, band, kmax = kg.best(min_bandwidth_hz, fmin_hz, fmax_hz)
    kg.level, kg.band_hz, kg.kurtosis_max = lev, band, kmax
    kg.center_hz = 0.5 * (band[0] + band[1])
    kg.bandwidth_hz = band[1] - band[0]
    return kg
