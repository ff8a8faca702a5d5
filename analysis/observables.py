"""Ensemble observables with standard errors, one implementation for every engine.

Samples arrive as per-batch sums (a batch is a group of independent trajectories: DSMC
batches, MD replicas or tracer groups). Every estimate is a smooth function of batch
means; its standard error is the delete-one-batch jackknife, which carries the
correlations between output times and between numerator and denominator of a ratio.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.special import gammainc


def jackknife(sums: dict, counts, estimator):
    """Estimate and jackknife standard error of estimator(means) from per-batch sums.

    sums: {name: array (B, ...)} of sums over each batch's samples; counts: (B,) samples
    per batch; estimator: function of {name: mean array} returning an array or scalar.
    """
    counts = np.asarray(counts, dtype=float)
    n_batches = counts.shape[0]
    total_n = counts.sum()
    totals = {k: np.asarray(v, dtype=float).sum(axis=0) for k, v in sums.items()}
    full = np.asarray(estimator({k: v / total_n for k, v in totals.items()}), dtype=float)
    if n_batches < 2:
        return full, np.full_like(full, np.nan)
    loo = np.array([np.asarray(estimator({k: (totals[k] - np.asarray(v, dtype=float)[b]) / (total_n - counts[b])
                                          for k, v in sums.items()}), dtype=float)
                    for b in range(n_batches)])
    err = np.sqrt((n_batches - 1) / n_batches * np.sum((loo - loo.mean(axis=0)) ** 2, axis=0))
    return full, err


def temperature(mean_v2, mass, d):
    """Kinetic temperature m⟨v²⟩/d (k_B = 1)."""
    return mass * np.asarray(mean_v2) / d


def reduced_fourth_moment(mean_v2, mean_v4, d):
    """d⟨v⁴⟩/((d+2)⟨v²⟩²): 1 for a Gaussian, 1 + a₂ for the Sonine HCS gas."""
    return d * np.asarray(mean_v4) / ((d + 2) * np.asarray(mean_v2) ** 2)


def late_mask(x, fraction=0.5):
    """Output times in the last part of the run: x ≥ fraction·max(x)."""
    x = np.asarray(x, dtype=float)
    return x >= fraction * x.max()


def plateau(y, mask):
    """Mean of a series over the masked (late) output times."""
    return float(np.mean(np.asarray(y)[..., mask], axis=-1))


def diffusion_coefficient(t, msd, mask, d):
    """Least-squares slope of the MSD over the masked times, divided by 2d (D = slope/2d)."""
    t = np.asarray(t, dtype=float)[mask]
    y = np.asarray(msd, dtype=float)[mask]
    if t.size < 2:
        return float("nan")
    slope = np.polyfit(t, y, 1)[0]
    return float(slope / (2 * d))


def speed_distribution(speeds, d, bins=30, c_max=3.0):
    """Speed histogram normalised by the Gaussian of the sample's own temperature.

    Speeds are scaled by the thermal speed (2T/m)^½ = (2⟨v²⟩/d)^½, so c = |v|/(2T/m)^½
    and the Gaussian is φ_M(c) = π^(−d/2) e^(−c²). Returns bin edges in c, the ratio
    F/F_M per bin (observed counts over Gaussian-expected counts) and its Poisson error.
    """
    speeds = np.asarray(speeds, dtype=float)
    n = speeds.size
    scale = math.sqrt(2 * np.mean(speeds**2) / d)
    c = speeds / scale
    edges = np.linspace(0.0, c_max, bins + 1)
    counts, _ = np.histogram(c, bins=edges)
    expected = n * np.diff(gammainc(d / 2, edges**2))
    ratio = counts / expected
    return edges, ratio, np.sqrt(counts) / expected


def collision_clock(time_grid, gas_temperature, times):
    """∫₀ᵗ (T_g)^½ dt' (trapezoid on the history grid) at `times`: the clock in which a gas of
    the measured temperature history collides at a constant rate (= time at T_g = 1)."""
    root = np.sqrt(np.asarray(gas_temperature, dtype=float))
    grid = np.asarray(time_grid, dtype=float)
    cum = np.concatenate([[0.0], np.cumsum(np.diff(grid) * 0.5 * (root[1:] + root[:-1]))])
    return np.interp(times, grid, cum)


def msd_time_origins(positions, max_lag=None):
    """Per-trajectory MSD averaged over every time origin, by FFT (O(F log F) per trajectory).

    positions: (K, F, d), frames equally spaced in a clock in which the displacements are
    stationary (in the HCS: collision-count time, after the tracer has relaxed). Returns
    (K, L) for lags 0 … L−1 frames, L = max_lag + 1 (default F): MSD(m) = Σ_k |r_{k+m} − r_k|²/(F − m),
    split as Σ|r_k|² terms (cumulative sums) minus twice the autocorrelation (FFT).
    """
    x = np.asarray(positions, dtype=float)
    if x.ndim != 3 or x.shape[1] < 2:
        raise ValueError(f"positions must be (trajectories, frames >= 2, dimension); got shape {x.shape}")
    k, f, _ = x.shape
    lags = f if max_lag is None else min(int(max_lag) + 1, f)
    x = x - x[:, :1]                                      # the MSD does not depend on the origin of r
    d2 = np.sum(x**2, axis=-1)                            # (K, F)
    n_fft = 1 << (2 * f - 1).bit_length()
    spectrum = np.fft.rfft(x, n=n_fft, axis=1)
    auto = np.fft.irfft(np.sum(spectrum * spectrum.conj(), axis=-1).real, n=n_fft, axis=1)[:, :lags]
    head, tail = np.cumsum(d2, axis=1), np.cumsum(d2[:, ::-1], axis=1)
    removed = np.concatenate([np.zeros((k, 1)), head[:, :lags - 1] + tail[:, :lags - 1]], axis=1)
    pairs = f - np.arange(lags)
    return (2 * d2.sum(axis=1, keepdims=True) - removed - 2 * auto) / pairs


def homogeneity(positions, velocities, lo, hi, particles_per_cell=20):
    """Coarse-grained flow energy and density fluctuations of a gas against a homogeneous state.

    positions, velocities: (N, d) in a periodic box [lo, hi). flow_ratio: Σ_cells N_c|u_c|² /
    Σ_i |v_i − ū|², divided by its homogeneous value (cells/N); density_ratio: Var(N_c)/⟨N_c⟩
    (Poisson: ≈ 1). Both ≫ 1 mean vortices or clusters. Returns {cells, flow_ratio, density_ratio}.
    """
    x, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    n, d = x.shape
    lo, hi = np.asarray(lo, dtype=float)[:d], np.asarray(hi, dtype=float)[:d]
    m = max(2, int((n / particles_per_cell) ** (1.0 / d)))
    cell = np.floor((x - lo) / (hi - lo) * m).astype(int) % m
    index = np.ravel_multi_index(tuple(cell.T), (m,) * d)
    cells = m**d
    counts = np.bincount(index, minlength=cells).astype(float)
    v = v - v.mean(axis=0)
    mom = np.stack([np.bincount(index, weights=v[:, k], minlength=cells) for k in range(d)], axis=1)
    occupied = counts > 0
    flow = np.sum(np.sum(mom[occupied] ** 2, axis=1) / counts[occupied])
    thermal = np.sum(v**2)
    return {"cells": cells, "flow_ratio": float(flow / thermal / (cells / n)) if thermal > 0 else math.inf,
            "density_ratio": float(counts.var() / counts.mean())}
