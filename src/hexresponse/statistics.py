"""Error bars and convergence diagnostics from batch means of independent chains.

Conventions follow arviz (split R-hat; ESS by Geyer's initial monotone sequence on
chain-averaged autocorrelations) and emcee (integrated autocorrelation time tau in
sweeps, here by batch means: tau = batch_size * var(batch means) / var(W)).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RHAT_LIMIT = 1.01
ESS_LIMIT = 100.0


def split_rhat(draws: np.ndarray) -> np.ndarray:
    """Split R-hat of draws shaped (chains, draws, ...)."""
    draws = np.asarray(draws, dtype=float)
    n = draws.shape[1] // 2
    halves = np.concatenate([draws[:, :n], draws[:, -n:]], axis=0)
    chain_mean = halves.mean(axis=1)
    within = halves.var(axis=1, ddof=1).mean(axis=0)
    between = n * chain_mean.var(axis=0, ddof=1)
    var_hat = (n - 1) / n * within + between / n
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.sqrt(var_hat / within)


def _autocovariance(x: np.ndarray) -> np.ndarray:
    """Autocovariance along axis 1 of x (chains, draws), by FFT."""
    n = x.shape[1]
    centred = x - x.mean(axis=1, keepdims=True)
    size = 2 ** int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(centred, n=size, axis=1)
    acov = np.fft.irfft(spectrum * np.conjugate(spectrum), n=size, axis=1)[:, :n]
    return acov / n


def ess(draws: np.ndarray) -> float:
    """Effective sample size of a scalar series shaped (chains, draws), arviz/Stan style."""
    draws = np.asarray(draws, dtype=float)
    m, n = draws.shape
    acov = _autocovariance(draws)
    chain_var = acov[:, 0] * n / (n - 1)
    within = chain_var.mean()
    var_hat = within * (n - 1) / n
    if m > 1:
        var_hat += draws.mean(axis=1).var(ddof=1)
    if not var_hat > 0:
        return float("nan")
    rho = 1.0 - (within - acov.mean(axis=0)) / var_hat
    rho[0] = 1.0
    # Geyer: sum pairs while positive, made monotone
    pairs = rho[:-1:2] + rho[1::2] if n % 2 == 0 else rho[:-2:2] + rho[1:-1:2]
    total = 0.0
    previous = np.inf
    for p in pairs:
        if p <= 0:
            break
        p = min(p, previous)
        total += p
        previous = p
    tau = -1.0 + 2.0 * total
    return float(m * n / max(tau, 1.0 / np.log10(m * n)))


def ess_per_series(draws: np.ndarray) -> np.ndarray:
    """ESS of every column of draws shaped (chains, draws, k)."""
    return np.array([ess(draws[:, :, k]) for k in range(draws.shape[2])])


@dataclass
class ChainSummary:
    mean: np.ndarray
    err: np.ndarray          # one standard error of the mean
    err_within: np.ndarray   # from batch means within chains
    err_between: np.ndarray  # from the spread of chain means
    rhat: np.ndarray
    ess: np.ndarray          # effective number of independent sweeps, var(W) / err^2
    ess_batches: np.ndarray  # arviz-style ESS of the batch-means series
    tau: np.ndarray          # integrated autocorrelation time in sweeps (batch means)
    informative: np.ndarray  # grains whose W fluctuates at all


def summarise(batch_means: np.ndarray, W_var: np.ndarray, batch_size: int) -> ChainSummary:
    """Combine batch means (chains, batches, grains) and per-sweep variances (chains, grains).

    The error is the larger of the within-chain batch-means error and the spread of the
    chain means, so a slow mode that batch means miss still shows.
    """
    batch_means = np.asarray(batch_means, dtype=float)
    C, B, n_grains = batch_means.shape
    mean = batch_means.mean(axis=(0, 1))
    var_batches = batch_means.var(axis=1, ddof=1).mean(axis=0) if B > 1 else np.zeros(n_grains)
    err_within = np.sqrt(var_batches / (C * B))
    err_between = np.sqrt(batch_means.mean(axis=1).var(axis=0, ddof=1) / C) if C > 1 else np.zeros(n_grains)
    err = np.maximum(err_within, err_between)
    sigma2 = np.asarray(W_var, dtype=float).mean(axis=0)
    scale = max(float(np.abs(mean).max()), 1e-300)
    # sum(W^2)/n - mean^2 cancels to ~1e-16 * scale^2 for a constant W: such grains
    # (the top layer, forced values) carry no statistics
    informative = (sigma2 > (1e-6 * scale) ** 2) & (err > 1e-9 * scale)
    with np.errstate(invalid="ignore", divide="ignore"):
        tau = np.where(informative, batch_size * var_batches / sigma2, np.nan)
        ess_sweeps = np.where(informative, sigma2 / err ** 2, np.nan)
    rhat = np.full(n_grains, np.nan)
    ess_b = np.full(n_grains, np.nan)
    if C > 1 and B >= 4 and informative.any():
        rhat[informative] = split_rhat(batch_means[:, :, informative])
        ess_b[informative] = ess_per_series(batch_means[:, :, informative])
    return ChainSummary(mean, err, err_within, err_between, rhat, ess_sweeps, ess_b, tau, informative)


def converged(summary: ChainSummary) -> tuple[bool, float, float]:
    """(converged, rhat_max, ess_min) over the informative grains."""
    inf = summary.informative
    if not inf.any():
        return True, 1.0, float("inf")
    rhat_max = float(np.nanmax(summary.rhat[inf])) if np.isfinite(summary.rhat[inf]).any() else float("nan")
    has_ess = np.isfinite(summary.ess_batches[inf]).any()
    ess_min = float(np.nanmin(summary.ess_batches[inf])) if has_ess else float("nan")
    ok = bool(np.isfinite(rhat_max) and rhat_max <= RHAT_LIMIT and np.isfinite(ess_min) and ess_min >= ESS_LIMIT)
    return ok, rhat_max, ess_min


def response_and_error(W, W_err, W0, W0_err, F: float):
    """G = (W - W0)/F with its standard error (loaded and unloaded chains are independent)."""
    return (np.asarray(W) - np.asarray(W0)) / F, np.hypot(W_err, W0_err) / F
