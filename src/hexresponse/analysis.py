"""Scaling collapse of the p2 = 0 response (docs/model.md, "Scaling collapse").

Every fit uses grains at exact layers: a depth z enters only for the N of which z = i/N is a
layer, and nothing is interpolated in z.
- Interior: N G(x, z) should collapse, G ~ N^-a g(x, z) with a = 1. At each depth z shared
  by the N used, the x of the smallest N's interior grid (|x| <= z/2 - 2/N_min, away from the
  one-grain-wide peaks) are grains of every N that is a multiple of it; log G is fitted by
  weighted least squares, with one a and one g per (x, z), without and with a common
  correction factor (1 + d/N), on all N and on N >= 20.
- Edge (x = +z/2, the right lattice direction): at each depth, G(N) is fitted as h + c/N,
  as h + c/N + d/N^2 and as the power law A N^-b (b = 0 is an N-independent edge). The
  models are compared on the depths that are layers of every N, by chi^2/dof and by
  AIC = chi^2 + 2 k (k fitted parameters); the preferred model (lowest AIC) gives h(z).
  One global b over those depths is the direct test of N-independence. The extrapolation
  test fits h + c/N on the N <= 40 alone and predicts every larger N (`edge_extrapolation`).
Every fitted parameter's error, and a prediction's, is scaled by the fit's Birge ratio
(`_birge`) where the fit has degrees of freedom left; chi^2 and AIC are those of the stated
errors.
Unconverged cases are left out while at least three converged N remain; otherwise all are
used and the result lists them under "unconverged_inputs".
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import scipy.optimize
import scipy.stats
import xarray as xr

from .case import Case
from .exact import exact_response
from .geometry import layer_at


def _wls(design: np.ndarray, y: np.ndarray, sigma: np.ndarray):
    """Weighted least squares: (coefficients, covariance, chi2, dof)."""
    w = 1.0 / sigma
    A = design * w[:, None]
    b = y * w
    coef, *_ = np.linalg.lstsq(A, b, rcond=None)
    cov = np.linalg.pinv(A.T @ A)
    chi2 = float(np.sum((A @ coef - b) ** 2))
    dof = max(len(y) - design.shape[1], 1)
    return coef, cov, chi2, dof


def _birge(chi2_dof: float) -> float:
    """The Birge ratio max(1, sqrt(chi^2/dof)), which scales a fit's parameter errors.

    A power law or an exponential is only approximately the data's form, and the errors of
    the points it is fitted to are small where the data are many (a constrained row): a fit
    whose chi^2/dof is well above 1 would otherwise quote an error from the points' stated
    errors, far below what their scatter about the fit implies. It does not cover a bias of
    the form itself (a parameter that drifts with the fit range). Errors are never scaled down.
    """
    return max(1.0, float(np.sqrt(chi2_dof))) if np.isfinite(chi2_dof) else 1.0


def edge_series(ds: xr.Dataset, side: str = "right") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """G along a lattice direction, X = X0 -+ i/2.

    Parameters
    ----------
    ds : xarray.Dataset
        A response dataset.
    side : {"left", "right"}

    Returns
    -------
    i, z, G, G_err : ndarray, shape (N,)
        Layers 1..N, their depth i/N, and G and its error on that direction.
    """
    pk = Case.from_attrs(ds.attrs).packing
    layers = np.arange(1, pk.N + 1)
    columns = pk.column_of[pk.edge_grains(side)]
    return layers, layers / pk.N, ds.G.values[layers, columns], ds.G_err.values[layers, columns]


def interior_profile(ds: xr.Dataset, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, G, G_err) of layer i strictly inside the triangle, |x| < z/2."""
    pk = Case.from_attrs(ds.attrs).packing
    columns = pk.column_of[pk.interior & (pk.layer_of == i)]
    return ds.x.values[i, columns], ds.G.values[i, columns], ds.G_err.values[i, columns]


CENTRE_FROM_LAYER = 4  # above it the centre line is within two grains of a lattice direction


def centre_series(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z, G, G_err) at the centre line x = 0, layers 1..N: the grain on it (even layers), or the
    mean of the two beside it (odd layers, X - X0 = -+1/2)."""
    pk = Case.from_attrs(ds.attrs).packing
    z, G, err = [], [], []
    for i in range(1, pk.N + 1):
        columns = pk.column_of[(pk.layer_of == i) & (np.abs(pk.X - pk.X0) <= 0.5 + 1e-9)]
        z.append(i / pk.N)
        G.append(float(np.mean(ds.G.values[i, columns])))
        err.append(float(np.sqrt(np.sum(ds.G_err.values[i, columns] ** 2))) / len(columns))
    return np.array(z), np.array(G), np.array(err)


def row_profile(ds: xr.Dataset, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(X - X0, G, G_err) of every grain of layer i."""
    pk = Case.from_attrs(ds.attrs).packing
    columns = pk.column_of[pk.layer_of == i]
    return pk.X[pk.layer_of == i] - pk.X0, ds.G.values[i, columns], ds.G_err.values[i, columns]


def contrast(ds: xr.Dataset, i: int, side: str) -> tuple[float, float, float, float]:
    """(edge - first inner, its error, first inner - second inner, its error) on layer i."""
    X, G, err = row_profile(ds, i)
    sign = -1 if side == "left" else 1
    at = {round(float(x) * 2): k for k, x in enumerate(X)}
    edge, inner1, inner2 = (at.get(sign * (i - 2 * s)) for s in range(3))
    if None in (edge, inner1, inner2):
        return np.nan, np.nan, np.nan, np.nan
    return (G[edge] - G[inner1], float(np.hypot(err[edge], err[inner1])),
            G[inner1] - G[inner2], float(np.hypot(err[inner1], err[inner2])))


def chi2_agreement(datasets: list[xr.Dataset], max_layer: int, halo: int = 2) -> tuple[float, int, float]:
    """chi^2 of the hypothesis that G(i, X - X0) is the same in every dataset, over layers
    1..max_layer and |X - X0| <= i/2 + halo: (chi^2, dof, p-value)."""
    chi2, dof = 0.0, 0
    for i in range(1, max_layer + 1):
        rows = [row_profile(ds, i) for ds in datasets]
        keys = set.intersection(*({round(float(x) * 2) for x in X if abs(x) <= i / 2 + halo} for X, _, _ in rows))
        for key in keys:
            values = np.array([G[np.flatnonzero(np.rint(X * 2) == key)[0]] for X, G, _ in rows])
            errors = np.array([e[np.flatnonzero(np.rint(X * 2) == key)[0]] for X, _, e in rows])
            if np.any(errors <= 0):
                continue
            w = 1 / errors ** 2
            mean = np.sum(w * values) / np.sum(w)
            chi2 += float(np.sum(w * (values - mean) ** 2))
            dof += len(values) - 1
    return chi2, dof, float(scipy.stats.chi2.sf(chi2, dof)) if dof else float("nan")


def _interp(x_new, x, y, err):
    """Linear interpolation with the error of the interpolated value (independent points)."""
    k = np.clip(np.searchsorted(x, x_new) - 1, 0, len(x) - 2)
    t = (x_new - x[k]) / (x[k + 1] - x[k])
    return (1 - t) * y[k] + t * y[k + 1], np.hypot((1 - t) * err[k], t * err[k + 1])


MIN_CONVERGED_SIZES = 3  # fewer converged N than this: fit them all, and say so


def _aic(chi2: float, k: int) -> float:
    """Akaike's criterion for Gaussian errors of known size: chi^2 + 2 k."""
    return float(chi2 + 2 * k)


# --- interior --------------------------------------------------------------------------
def _interior_points(by_N: dict, Ns: np.ndarray, depths) -> tuple[list, np.ndarray, np.ndarray, np.ndarray, list]:
    """The interior collapse data: (points (z, x), N per row, point per row, log G, its error),
    and the depths that are not a layer of every N."""
    points, rows_N, rows_p, ys, sigmas, skipped = [], [], [], [], [], []
    n_min = Ns.min()
    for z in depths:
        layers = {N: layer_at(z, N) for N in Ns}
        if any(i is None for i in layers.values()):
            skipped.append(z)
            continue
        x_ref, _, _ = interior_profile(by_N[n_min], layers[n_min])
        for xg in x_ref[np.abs(x_ref) <= z / 2 - 2.0 / n_min + 1e-9]:
            points.append((z, float(xg)))
            for N in Ns:
                x, G, err = interior_profile(by_N[N], layers[N])
                g, e = _interp(np.array([xg]), x, G, err)   # exact where N is a multiple of N_min
                rows_N.append(N)
                rows_p.append(len(points) - 1)
                ys.append(np.log(g[0]))
                sigmas.append(max(e[0] / g[0], 1e-12))
    return points, np.array(rows_N, float), np.array(rows_p, int), np.array(ys), np.array(sigmas), skipped


def _interior_fit(rows_N, rows_p, y, sigma, n_points: int, correction: bool) -> dict:
    """log G = -a log N + log g_p [+ log(1 + d/N)], by weighted least squares (d by profiling)."""
    def design(d: float | None) -> np.ndarray:
        cols = 1 + n_points + (d is not None)
        A = np.zeros((len(y), cols))
        A[:, 0] = -np.log(rows_N)
        A[np.arange(len(y)), 1 + rows_p] = 1.0
        if d is not None:
            A[:, -1] = 1.0 / (rows_N + d)            # d/dd of log(1 + d/N)
        return A

    base = design(None)
    if not correction:
        coef, cov, chi2, dof = _wls(base, y, sigma)
        return {"a": float(coef[0]), "a_err": _birge(chi2 / dof) * float(np.sqrt(cov[0, 0])), "chi2": chi2, "dof": dof,
                "chi2_dof": chi2 / dof, "k": base.shape[1], "aic": _aic(chi2, base.shape[1])}

    def chi2_at(d: float) -> float:
        return _wls(base, y - np.log1p(d / rows_N), sigma)[2]

    # A correction is |d| <~ N: beyond that (1 + d/N) ~ d/N replaces N^-a instead of correcting it,
    # and chi^2(d) has a second, spurious descent there. Scan the range, then refine the best.
    n_lo = rows_N.min()
    lo, hi = -0.9 * n_lo, float(n_lo)
    grid = np.linspace(lo, hi, 191)
    k_best = int(np.argmin([chi2_at(d) for d in grid]))
    bracket = (grid[max(k_best - 1, 0)], grid[min(k_best + 1, len(grid) - 1)])
    d = float(scipy.optimize.minimize_scalar(chi2_at, bounds=bracket, method="bounded",
                                             options={"xatol": 1e-10}).x)
    coef, _, chi2, _ = _wls(base, y - np.log1p(d / rows_N), sigma)
    A = design(d) / sigma[:, None]                   # Gauss-Newton covariance at the optimum
    cov = np.linalg.pinv(A.T @ A)
    k = A.shape[1]
    dof = max(len(y) - k, 1)
    birge = _birge(chi2 / dof)
    return {"a": float(coef[0]), "a_err": birge * float(np.sqrt(cov[0, 0])), "d": d,
            "d_err": birge * float(np.sqrt(cov[-1, -1])),
            "chi2": chi2, "dof": dof, "chi2_dof": chi2 / dof, "k": k, "aic": _aic(chi2, k),
            "at_bound": bool(min(d - lo, hi - d) < 1e-3 * n_lo)}


def interior_collapse(by_N: dict, depths, n_min_subset: int = 20) -> dict:
    """The interior exponent a: plain and with (1 + d/N), on all N and on N >= n_min_subset."""
    Ns = np.array(sorted(by_N))
    fits, out = [], {}
    for label, used in (("all N", Ns), (f"N >= {n_min_subset}", Ns[Ns >= n_min_subset])):
        if len(used) < 2:
            continue
        points, rows_N, rows_p, y, sigma, skipped = _interior_points(by_N, used, depths)
        if not points:
            if label == "all N":
                raise ValueError(f"the interior collapse found no grain inside the triangle at the depths "
                                 f"{list(depths)} shared by every N = {list(Ns)} (depths not shared: {skipped}); "
                                 "choose larger N or other depths")
            continue
        for correction in (False, True):
            if correction and len(used) < 3:
                continue
            fit = _interior_fit(rows_N, rows_p, y, sigma, len(points), correction)
            fits.append({"model": "N^-a g (1 + d/N)" if correction else "N^-a g", "N_used": used.tolist(),
                         "subset": label, **fit})
        if label == "all N":
            out = {"depths": [z for z in depths if z not in skipped], "depths_not_shared": skipped,
                   "n_points": len(points)}
    on_all = [f for f in fits if f["subset"] == "all N"]
    preferred = min(on_all, key=lambda f: f["aic"])
    return {**out, "a": preferred["a"], "a_err": preferred["a_err"], "chi2_dof": preferred["chi2_dof"],
            "dof": preferred["dof"], "preferred": preferred["model"], "models": fits}


# --- edge ------------------------------------------------------------------------------
EDGE_MODELS = ("h + c/N", "h + c/N + d/N^2", "A N^-b")


def _edge_points(by_N: dict, z: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, G, G_err) on the right lattice direction at depth z, for the N of which z is a layer."""
    Ns, G, err = [], [], []
    for N in sorted(by_N):
        i = layer_at(z, N)
        if i is None:
            continue
        _, _, g, e = edge_series(by_N[N], "right")
        Ns.append(N)
        G.append(g[i - 1])
        err.append(e[i - 1])
    return np.array(Ns, float), np.array(G), np.array(err)


def _chi2_per_dof(chi2: float, dof: int) -> float:
    """chi^2/dof, NaN for a fit with no degree of freedom left (whose `_birge` is then 1)."""
    return chi2 / dof if dof > 0 else float("nan")


def _fit_edge_model(model: str, Ns, G, err) -> dict | None:
    """One edge model at one depth: parameters, errors, chi^2 (in G), dof and AIC, or None if
    too few N."""
    if model == "A N^-b":
        if len(Ns) < 2 or np.any(G <= 0):
            return None
        start, *_ = _wls(np.stack([np.ones_like(Ns), -np.log(Ns)], axis=1), np.log(G), err / G)

        def residual(p):
            return (np.exp(p[0]) * Ns ** -p[1] - G) / err

        fit = scipy.optimize.least_squares(residual, start, method="lm")
        J = fit.jac
        chi2, dof = float(np.sum(fit.fun ** 2)), len(Ns) - 2
        cov = np.linalg.pinv(J.T @ J) * _birge(_chi2_per_dof(chi2, dof)) ** 2
        A = float(np.exp(fit.x[0]))
        return {"A": A, "A_err": A * float(np.sqrt(cov[0, 0])), "b": float(fit.x[1]),
                "b_err": float(np.sqrt(cov[1, 1])), "chi2": chi2, "k": 2, "dof": dof, "aic": _aic(chi2, 2)}
    powers = {"h + c/N": (0, 1), "h + c/N + d/N^2": (0, 1, 2)}[model]
    if len(Ns) < len(powers):
        return None
    coef, cov, chi2, _ = _wls(np.stack([Ns ** -p for p in powers], axis=1), G, err)
    k, dof = len(powers), len(Ns) - len(powers)
    cov = cov * _birge(_chi2_per_dof(chi2, dof)) ** 2
    names = ("h", "c", "d")
    out = {"chi2": float(chi2), "k": k, "dof": dof, "aic": _aic(chi2, k)}
    for n, name in enumerate(names[:k]):
        out[name] = float(coef[n])
        out[f"{name}_err"] = float(np.sqrt(cov[n, n]))
    return out


def _limit(model: str, fit: dict) -> tuple[float, float]:
    """h(z) = lim G as N -> infinity under a model, with its error."""
    if model == "A N^-b":
        if abs(fit["b"]) < 2 * fit["b_err"]:        # b consistent with 0: the edge stays at A
            return fit["A"], fit["A_err"]
        return (0.0, 0.0) if fit["b"] > 0 else (np.inf, np.inf)
    return fit["h"], fit["h_err"]


def edge_collapse(by_N: dict, report_depths) -> dict:
    """The edge h(z): three models per depth, compared on the depths shared by every N."""
    Ns = np.array(sorted(by_N))
    n_min = int(Ns.min())
    # depths: every layer of the smallest N (shared by all N when they are multiples of it),
    # and the reported ones, which may be layers of fewer N
    shared = [round(i / n_min, 9) for i in range(1, n_min)]
    shared = [z for z in shared if all(layer_at(z, N) is not None for N in Ns)]
    depths = sorted(set(shared) | {float(z) for z in report_depths})
    per_depth = []
    for z in depths:
        N_used, G, err = _edge_points(by_N, z)
        fits = {m: f for m in EDGE_MODELS if (f := _fit_edge_model(m, N_used, G, err)) is not None}
        per_depth.append({"z": z, "N_used": N_used.astype(int).tolist(), "shared": z in shared, "fits": fits})
    totals = {}
    for m in EDGE_MODELS:
        rows = [d["fits"][m] for d in per_depth if d["shared"] and m in d["fits"]]
        if len(rows) != len(shared) or not rows:
            continue
        chi2 = sum(r["chi2"] for r in rows)
        k = sum(r["k"] for r in rows)
        dof = sum(r["dof"] for r in rows)
        totals[m] = {"chi2": chi2, "k": k, "dof": dof, "chi2_dof": chi2 / dof if dof > 0 else float("nan"),
                     "aic": _aic(chi2, k)}
    if not totals:
        raise ValueError(f"the edge fits need p2 = 0 cases with at least two N sharing a layer, got N = {list(Ns)}")
    preferred = min(totals, key=lambda m: totals[m]["aic"])

    def limit_at(d):
        model = preferred if preferred in d["fits"] else "h + c/N"
        if model not in d["fits"]:
            return model, float("nan"), float("nan")
        return (model, *_limit(model, d["fits"][model]))

    curve = [(d["z"], *limit_at(d)[1:]) for d in per_depth if d["shared"]]
    at = {}
    for d in per_depth:
        if any(abs(d["z"] - r) < 1e-9 for r in report_depths):
            model, h, h_err = limit_at(d)
            lin = d["fits"].get("h + c/N", {})
            at[f"{d['z']:g}"] = {"h": h, "h_err": h_err, "model": model, "N_used": d["N_used"],
                                 "c": lin.get("c", float("nan")), "c_err": lin.get("c_err", float("nan"))}
    # one b over every shared depth: the direct test of an N-independent edge
    design = np.zeros((len(shared) * len(Ns), 1 + len(shared)))
    y, sig = np.zeros(len(design)), np.zeros(len(design))
    for k, z in enumerate(shared):
        N_used, G, err = _edge_points(by_N, z)
        for a, N in enumerate(N_used):
            r = k * len(Ns) + a
            design[r, 0] = -np.log(N)
            design[r, 1 + k] = 1.0
            y[r], sig[r] = np.log(G[a]), err[a] / G[a]
    coef, cov, chi2, dof = _wls(design, y, sig)
    power = {"b": float(coef[0]), "b_err": _birge(chi2 / dof) * float(np.sqrt(cov[0, 0])), "chi2_dof": chi2 / dof,
             "dof": dof}
    return {"side": "right (x = +z/2)", "shared_depths": shared, "models": totals, "preferred": preferred,
            "per_depth": per_depth, "at": at, "power_law": power,
            "curve": {"z": [c[0] for c in curve], "h": [c[1] for c in curve], "h_err": [c[2] for c in curve]},
            "comparison": "exact layers only; models compared by AIC on the shared depths"}


EXTRAPOLATE_FROM_N = 40   # the sizes the paper's grid reaches; larger N test the fit's prediction


def edge_extrapolation(by_N: dict, report_depths, fit_N_max: int = EXTRAPOLATE_FROM_N) -> list[dict]:
    """Does the edge's N -> infinity fit hold beyond the sizes it was fitted on?

    At each reported depth, h + c/N is fitted on the N <= fit_N_max of which the depth is a
    layer, and predicts G at every larger such N; the pull is (measured - predicted) over the
    two errors in quadrature (the prediction's from the fit's covariance, scaled by its Birge
    ratio where three or more N are fitted).

    Parameters
    ----------
    by_N : dict
        N -> response dataset (p2 = 0).
    report_depths : sequence of float
        The depths z to test.
    fit_N_max : int
        The largest N the fit may use.

    Returns
    -------
    list of dict
        One per (depth, larger N) with a fit of at least two N: z, N, the N fitted, the fit's
        chi^2/dof (NaN with no degree of freedom), G measured and predicted with their errors,
        and the pull. Empty where no N exceeds fit_N_max.
    """
    out = []
    for z in report_depths:
        Ns, G, err = _edge_points(by_N, float(z))
        fit_on = Ns <= fit_N_max
        if fit_on.sum() < 2 or fit_on.all():
            continue
        design = np.stack([np.ones(fit_on.sum()), 1.0 / Ns[fit_on]], axis=1)
        coef, cov, chi2, _ = _wls(design, G[fit_on], err[fit_on])
        chi2_dof = _chi2_per_dof(chi2, int(fit_on.sum()) - 2)
        cov = cov * _birge(chi2_dof) ** 2
        for N, g, e in zip(Ns[~fit_on], G[~fit_on], err[~fit_on]):
            x = np.array([1.0, 1.0 / N])
            predicted, predicted_err = float(x @ coef), float(np.sqrt(x @ cov @ x))
            out.append({"z": float(z), "N": int(N), "fitted_N": Ns[fit_on].astype(int).tolist(),
                        "fit_chi2_dof": chi2_dof, "G": float(g),
                        "G_err": float(e), "predicted": predicted, "predicted_err": predicted_err,
                        "pull": (float(g) - predicted) / float(np.hypot(e, predicted_err))})
    return out


def collapse(datasets: list[xr.Dataset], interior_depths=(0.5, 0.8), edge_depths=(0.25, 0.5, 0.75)) -> dict:
    """The scaling collapse of the p2 = 0 response (the module docstring says how).

    Parameters
    ----------
    datasets : list of xarray.Dataset
        p2 = 0 response datasets of two or more N (one per N).
    interior_depths : sequence of float
        The depths z at which N G(x, z) is fitted for one exponent a.
    edge_depths : sequence of float
        The depths z at which h(z) is reported, and tested on larger N (`edge_extrapolation`).

    Returns
    -------
    dict
        "N" used (unconverged ones left out while 3 converged remain), "interior" (a, its error,
        every model's chi^2/dof and AIC), "edge" (the models per depth, the preferred one, h(z),
        one global power b), "extrapolation" and "method".

    Raises
    ------
    ValueError
        With fewer than two N.
    """
    by_N = {int(ds.attrs["N"]): ds for ds in datasets}
    if len(by_N) < 2:
        raise ValueError(f"the collapse needs p2 = 0 cases with at least two N, got N = {sorted(by_N)}")
    # an unconverged case's error bars are not to be trusted: leave it out while 3 N remain
    converged = {N: ds for N, ds in by_N.items() if int(ds.attrs.get("converged", 1))}
    used = converged if len(converged) >= MIN_CONVERGED_SIZES else by_N
    excluded = sorted(set(by_N) - set(used))
    return {"N": sorted(used), "N_excluded_unconverged": excluded,
            "unconverged_inputs": sorted(set(used) - set(converged)),
            "interior": interior_collapse(used, interior_depths), "edge": edge_collapse(used, edge_depths),
            "extrapolation": edge_extrapolation(used, edge_depths), "method": __doc__.strip()}


def collapse_table(result: dict) -> list[dict]:
    """Flat rows for the CSV twin of collapse.json: every fitted model, and h at the reported depths."""
    rows = []
    for f in result["interior"]["models"]:
        rows.append({"quantity": "interior a", "model": f["model"], "N_used": " ".join(map(str, f["N_used"])),
                     "z": "", "value": f["a"], "error": f["a_err"], "chi2_dof": f["chi2_dof"], "aic": f["aic"],
                     "preferred": f["model"] == result["interior"]["preferred"] and f["subset"] == "all N"})
    edge = result["edge"]
    for m, t in edge["models"].items():
        rows.append({"quantity": "edge model", "model": m, "N_used": " ".join(map(str, result["N"])), "z": "",
                     "value": t["chi2"], "error": "", "chi2_dof": t["chi2_dof"], "aic": t["aic"],
                     "preferred": m == edge["preferred"]})
    p = edge["power_law"]
    rows.append({"quantity": "edge b (one b, shared depths)", "model": "A(z) N^-b", "N_used": "", "z": "",
                 "value": p["b"], "error": p["b_err"], "chi2_dof": p["chi2_dof"], "aic": "", "preferred": ""})
    for z, v in edge["at"].items():
        rows.append({"quantity": "edge h(z)", "model": v["model"], "N_used": " ".join(map(str, v["N_used"])), "z": z,
                     "value": v["h"], "error": v["h_err"], "chi2_dof": "", "aic": "", "preferred": ""})
    return rows


def collapse_grains(packing, interior_depths, edge_depths) -> np.ndarray:
    """Mask of the grains whose G enters the collapse: the interior (|x| < z/2) of every
    interior depth that is a layer, and the right edge at the layers around each edge depth."""
    N = packing.N
    mask = np.zeros(packing.n_grains, dtype=bool)
    for z in interior_depths:
        i = layer_at(z, N)
        if i is not None:
            mask |= (packing.layer_of == i) & packing.interior
    for z in edge_depths:
        for i in {int(np.floor(z * N)), int(np.ceil(z * N))}:
            if 1 <= i <= N:
                mask[packing.grain_index(i, packing.edge_column(i, "right"))] = True
    return mask


# --- beyond the paper: how deep and how wide the peaks are under pressure ----------------------
PEAK_MODELS = ("A exp(-i/l)", "A i^-c", "A exp(-i/l) + B")
FIT_DEPTH = 0.75    # fit layers i <= 0.75 N: the floor bends the last layers (it takes q = 1/2)
WIDTH_WINDOW = 3    # grains either side of a lattice direction in the width's window


def _peak_model(model: str, i: np.ndarray, p: np.ndarray) -> np.ndarray:
    if model == "A exp(-i/l)":
        return p[0] * np.exp(-i / p[1])
    if model == "A i^-c":
        return p[0] * i ** -p[1]
    return p[0] * np.exp(-i / p[1]) + p[2]


def fit_peak_decay(i: np.ndarray, G: np.ndarray, err: np.ndarray) -> dict:
    """Fit G(i) on a lattice direction by the three PEAK_MODELS (weighted least squares).

    Parameters
    ----------
    i, G, err : array_like, shape (n,)
        Layers, G on the lattice direction there, and its errors.

    Returns
    -------
    dict
        "fits": per model its parameters, errors (scaled by the Birge ratio), chi^2/dof and AIC;
        "preferred": the model of lowest AIC (None where none could be fitted).
    """
    i, G, err = (np.asarray(a, float) for a in (i, G, err))
    positive = G > 0
    slope = np.polyfit(i[positive], np.log(G[positive]), 1)[0] if positive.sum() > 1 else -0.1
    l0 = -1.0 / slope if slope < 0 else float(i.max())
    starts = {"A exp(-i/l)": [G[0] * np.exp(i[0] / l0), l0], "A i^-c": [G[0] * i[0], 1.0],
              "A exp(-i/l) + B": [G[0] * np.exp(i[0] / l0), l0, 0.0]}
    names = {"A exp(-i/l)": ("A", "l"), "A i^-c": ("A", "c"), "A exp(-i/l) + B": ("A", "l", "B")}
    fits = {}
    for model in PEAK_MODELS:
        k = len(starts[model])
        if len(i) <= k:
            continue
        result = scipy.optimize.least_squares(lambda p, m=model: (_peak_model(m, i, p) - G) / err, starts[model],
                                              method="trf", x_scale="jac")
        cov = np.linalg.pinv(result.jac.T @ result.jac)
        chi2 = float(np.sum(result.fun ** 2))
        fit = {"chi2": chi2, "dof": len(i) - k, "chi2_dof": chi2 / (len(i) - k), "aic": _aic(chi2, k)}
        birge = _birge(fit["chi2_dof"])
        for n, (name, value) in enumerate(zip(names[model], result.x)):
            fit[name], fit[f"{name}_err"] = float(value), birge * float(np.sqrt(cov[n, n]))
        fits[model] = fit
    preferred = min(fits, key=lambda m: fits[m]["aic"]) if fits else None
    return {"fits": fits, "preferred": preferred, "layers": [int(i.min()), int(i.max())] if len(i) else []}


def peak_width(ds: xr.Dataset, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, width, width error) of the peak on a lattice direction, in grains: the second moment,
    about the direction, of G above a linear background through the window's two end grains,
    within WIDTH_WINDOW grains of it. A peak one grain wide gives about 0.5 or less; a diffusive
    one grows as sqrt(i), an elastic one as i. Only layers where the direction is still a peak
    (contrast > 3 standard errors) and whose window stays clear of the centre line count.
    The window trims a wider peak's tails: a Gaussian's width comes out 2% low at 0.87 grain, 5%
    at 1 grain and 19% at 1.4 grains (tests/test_analysis.py): beyond about a grain, a lower bound."""
    pk = Case.from_attrs(ds.attrs).packing
    sign = -1 if side == "left" else 1
    w = WIDTH_WINDOW
    out_i, out_w, out_e = [], [], []
    for i in range(2 * (w + 1), pk.N + 1):
        c, c_err, _, _ = contrast(ds, i, side)
        if not c > 3 * c_err:
            break                                  # the peak has merged into the background
        X, G, err = row_profile(ds, i)
        d = X - sign * i / 2
        window = np.abs(d) <= w + 1e-9
        if window.sum() < 2 * w + 1:
            break                                  # the window runs into a wall
        order = np.argsort(d[window])
        d, G, err = d[window][order], G[window][order], err[window][order]
        t = (d - d[0]) / (d[-1] - d[0])
        excess = G - ((1 - t) * G[0] + t * G[-1])
        positive = excess > 0
        total = excess[positive].sum()
        if total <= 0:
            break
        m2 = float(np.sum(excess[positive] * d[positive] ** 2) / total)
        # error by propagation from independent grain errors, through the excess and the background
        grad = np.where(positive, (d ** 2 - m2) / total, 0.0)
        grad_ends = -np.array([np.sum(grad * (1 - t)), np.sum(grad * t)])
        var = np.sum((grad * err) ** 2) + np.sum((grad_ends * err[[0, -1]]) ** 2)
        width = np.sqrt(m2)
        out_i.append(i)
        out_w.append(width)
        out_e.append(float(np.sqrt(var) / (2 * max(width, 1e-12))))
    return np.array(out_i, int), np.array(out_w), np.array(out_e)


def width_exponent(i: np.ndarray, width: np.ndarray, err: np.ndarray) -> dict:
    """width ~ W0 i^beta by weighted least squares in logs: beta ~ 0 for a propagating peak,
    1/2 for a diffusive one, 1 for an elastic one.

    Parameters
    ----------
    i, width, err : ndarray, shape (n,)
        Layers, the width there and its errors; points without a positive width and error are left out.

    Returns
    -------
    dict
        beta, beta_err (scaled by the Birge ratio, `_birge`), beta_err_stat (unscaled) and
        chi2_dof (NaN with fewer than three points), and W0.
    """
    keep = (width > 0) & (err > 0)
    if keep.sum() < 3:
        return {"beta": float("nan"), "beta_err": float("nan"), "beta_err_stat": float("nan"),
                "chi2_dof": float("nan")}
    coef, cov, chi2, dof = _wls(np.stack([np.ones(keep.sum()), np.log(i[keep])], axis=1), np.log(width[keep]),
                                err[keep] / width[keep])
    beta_err = float(np.sqrt(cov[1, 1]))
    return {"beta": float(coef[1]), "beta_err": _birge(chi2 / dof) * beta_err, "beta_err_stat": beta_err,
            "chi2_dof": chi2 / dof, "W0": float(np.exp(coef[0]))}


def richest_N(pairs) -> int:
    """Of (N, F/p) pairs, the N with the most distinct ratios (the largest such N on a tie)."""
    ratios: dict[int, set] = {}
    for N, ratio in pairs:
        ratios.setdefault(int(N), set()).add(float(ratio))
    return max(ratios, key=lambda n: (len(ratios[n]), n))


def penetration(datasets: list[xr.Dataset]) -> dict:
    """How deep and how wide the lattice-direction peaks are under pressure.

    Parameters
    ----------
    datasets : list of xarray.Dataset
        Response datasets of the pressure cases (Fig 4b's group).

    Returns
    -------
    dict
        "cases", sorted by F/p1 and N: per lattice direction the decay fits of G with depth
        (`fit_peak_decay`, on layers up to FIT_DEPTH N), the preferred model and its length l (or
        exponent c), and the peak width against depth (`peak_width`) with its exponent.
    """
    cases = []
    for ds in sorted(datasets, key=lambda d: (float(d.attrs["F"]) / float(d.attrs["p1"]), int(d.attrs["N"]))):
        N = int(ds.attrs["N"])
        entry = {"case": Case.from_attrs(ds.attrs).name, "N": N, "converged": int(ds.attrs.get("converged", 1)),
                 "F_over_p": float(ds.attrs["F"]) / float(ds.attrs["p1"]), "sides": {}}
        for side in ("left", "right"):
            i, _, G, err = edge_series(ds, side)
            use = i <= max(int(FIT_DEPTH * N), 4)
            decay = fit_peak_decay(i[use], G[use], np.maximum(err[use], 1e-12))
            wi, w, we = peak_width(ds, side)
            entry["sides"][side] = {"decay": decay, "width": {"i": wi.tolist(), "width": w.tolist(), "err": we.tolist(),
                                                             **width_exponent(wi, w, we)}}
        cases.append(entry)
    return {"cases": cases, "models": list(PEAK_MODELS), "fit_depth": FIT_DEPTH, "width_window": WIDTH_WINDOW,
            "method": "G on each lattice direction against i <= 0.75 N, fitted by weighted least squares; "
                      "width: the second moment of G above a linear background, within 3 grains, while a peak"}


def penetration_table(result: dict) -> list[dict]:
    """Flat rows for penetration.csv: one per case, side and model, and the width exponent."""
    rows = []
    for c in result["cases"]:
        for side, s in c["sides"].items():
            for model, f in s["decay"]["fits"].items():
                scale = "l" if "l" in f else "c"
                rows.append({"case": c["case"], "N": c["N"], "F_over_p": c["F_over_p"], "side": side,
                             "quantity": "decay", "model": model, "value": f[scale], "error": f[f"{scale}_err"],
                             "chi2_dof": f["chi2_dof"], "aic": f["aic"], "preferred": model == s["decay"]["preferred"],
                             "converged": c["converged"]})
            w = s["width"]
            rows.append({"case": c["case"], "N": c["N"], "F_over_p": c["F_over_p"], "side": side,
                         "quantity": "width exponent beta", "model": "W0 i^beta", "value": w["beta"],
                         "error": w["beta_err"], "chi2_dof": w["chi2_dof"], "aic": "", "preferred": "",
                         "converged": c["converged"]})
    return rows


# --- beyond the paper: the distribution of contact forces P(f) ----------------------------------
TAIL_FROM = 1.5      # f/<f> where the tail fit starts
TRUST_SIGMAS = 3.0   # a bin is trusted while P > 3 standard errors
ADEQUATE_FIT = 10.0  # chi^2/dof above this: the form does not describe the data (e.g. a two-peaked P)
# Errors of the decay, width and tail fits are scaled by the Birge ratio (`_birge`): the bins'
# errors come from a few chains, and the forms are only approximate.


def trusted_bins(P: np.ndarray, err: np.ndarray, f: np.ndarray, f_min: float = TAIL_FROM) -> np.ndarray:
    """Bins from f_min up to (not past) the first one whose P is not TRUST_SIGMAS errors above 0:
    beyond it the histogram is noise, and the fit must stop."""
    ok = np.isfinite(P) & np.isfinite(err) & (err > 0) & (P > TRUST_SIGMAS * err)
    use = np.zeros_like(ok)
    for k in np.flatnonzero(f >= f_min):
        if not ok[k]:
            break
        use[k] = True
    return use


def fit_force_tail(f: np.ndarray, P: np.ndarray, err: np.ndarray, f_min: float = TAIL_FROM) -> dict:
    """P(f) = a exp(-c f^alpha) on the trusted tail (weighted least squares in P): alpha and c
    with errors (scaled by the Birge ratio; alpha_err_stat unscaled), chi^2/dof, whether the form
    is adequate (chi^2/dof <= ADEQUATE_FIT), the f range fitted and the smallest P trusted."""
    use = trusted_bins(P, err, f, f_min)
    out = {"n_bins": int(use.sum()), "f_min": float(f_min)}
    if use.sum() < 5:
        return {**out, "alpha": float("nan"), "alpha_err": float("nan"), "c": float("nan"), "c_err": float("nan"),
                "chi2_dof": float("nan"), "f_max": float("nan"), "P_trusted_min": float("nan"), "adequate": False}
    x, y, s = f[use], P[use], err[use]
    start, *_ = _wls(np.stack([np.ones_like(x), -x ** 2], axis=1), np.log(y), s / y)   # a Gaussian tail to begin

    def residual(p):
        return (np.exp(p[0] - p[1] * x ** p[2]) - y) / s

    fit = scipy.optimize.least_squares(residual, [start[0], max(start[1], 1e-3), 2.0], method="trf",
                                       bounds=([-np.inf, 0.0, 0.1], [np.inf, np.inf, 10.0]), x_scale="jac")
    cov = np.linalg.pinv(fit.jac.T @ fit.jac)
    chi2_dof = float(np.sum(fit.fun ** 2)) / (len(x) - 3)
    birge = _birge(chi2_dof)
    return {**out, "a": float(np.exp(fit.x[0])), "c": float(fit.x[1]), "c_err": birge * float(np.sqrt(cov[1, 1])),
            "alpha": float(fit.x[2]), "alpha_err": birge * float(np.sqrt(cov[2, 2])),
            "alpha_err_stat": float(np.sqrt(cov[2, 2])), "chi2_dof": chi2_dof, "adequate": chi2_dof <= ADEQUATE_FIT,
            "f_max": float(x.max()), "P_trusted_min": float(y.min())}


def force_source(ds: xr.Dataset, name: str) -> str:
    """Which chains a class's P(f) comes from: the bulk classes from the baseline (F = 0) where
    there is one, since the overload's peaks run through the loaded packing's bulk; the
    contacts near the load from the loaded chains."""
    return "P_f0" if name != "near_load" and "P_f0" in ds else "P_f"


def force_distribution(datasets: list[xr.Dataset]) -> dict:
    """The tail of the contact-force distribution, per case and contact class.

    Parameters
    ----------
    datasets : list of xarray.Dataset
        Response datasets with P_f (Fig 8's group), one per p1/p2.

    Returns
    -------
    dict
        "cases", sorted by p1/p2: per contact class the tail fit of P(f) (`fit_force_tail`), and
        where the histogram stops being trustworthy; from the baseline chains under pressure.
    """
    cases = []
    for ds in sorted(datasets, key=lambda d: float(d.attrs["p1"]) / float(d.attrs["p2"])):
        f = ds["f"].values
        classes = {}
        for name in ds["force_class"].values:
            source = force_source(ds, str(name))
            P, err = ds[source].sel(force_class=name).values, ds[f"{source}_err"].sel(force_class=name).values
            classes[str(name)] = {**fit_force_tail(f, P, err),
                                  "chains": "baseline (F = 0)" if source == "P_f0" else "loaded"}
        cases.append({"case": Case.from_attrs(ds.attrs).name, "converged": int(ds.attrs.get("converged", 1)),
                      "p1_over_p2": float(ds.attrs["p1"]) / float(ds.attrs["p2"]), "classes": classes})
    return {"cases": cases, "tail_from": TAIL_FROM, "trust_sigmas": TRUST_SIGMAS,
            "method": "P(f/<f>) from the chains' snapshots (the bulk from the baseline's, near the load from the "
                      "loaded ones); P = a exp(-c f^alpha) fitted by weighted least squares on f/<f> >= 1.5, up to "
                      "the first bin whose P is not 3 standard errors above 0"}


def force_distribution_table(result: dict) -> list[dict]:
    """Flat rows for force_distribution.csv: one per case and contact class."""
    return [{"case": c["case"], "p1_over_p2": c["p1_over_p2"], "force_class": name, "alpha": v["alpha"],
             "alpha_err": v["alpha_err"], "c": v["c"], "c_err": v["c_err"], "chi2_dof": v["chi2_dof"],
             "f_fitted": f"{v['f_min']:g}-{v['f_max']:g}", "P_trusted_min": v["P_trusted_min"],
             "chains": v["chains"], "converged": c["converged"]}
            for c in result["cases"] for name, v in c["classes"].items()]


def _regime(case: Case) -> str:
    """The friction analyses' name of a case's regime."""
    return "pressure" if case.p2 > 0 else "p2 = 0"


FRICTION_DEPTH = 0.5  # the layer where Fig 9's edge, contrast and width are compared


def friction(datasets: list[xr.Dataset], depth: float = FRICTION_DEPTH) -> dict:
    """Per friction case (Fig 9's group), at the layer of depth z: G on the two lattice
    directions (their mean, with the mean of their errors: mirror grains are correlated, and
    that bound holds for any correlation), the peak contrast (edge - first inner grain), the
    peak width (`peak_width`, NaN where the direction is no longer a peak there) and G on the
    centre line. Cases sorted by regime, then mu."""
    cases = []
    for ds in sorted(datasets, key=lambda d: (float(d.attrs["p2"]) > 0, float(d.attrs.get("mu", 0.0)))):
        case = Case.from_attrs(ds.attrs)
        i = layer_at(depth, case.N)
        if i is None:
            raise ValueError(f"{case.describe()}: z = {depth} is not a layer of N = {case.N}")
        edges, contrasts, widths = [], [], []
        for side in ("left", "right"):
            _, _, G_edge, err_edge = edge_series(ds, side)  # layers 1..N
            edges.append((float(G_edge[i - 1]), float(err_edge[i - 1])))
            contrasts.append(contrast(ds, i, side)[:2])
            wi, w, we = peak_width(ds, side)
            hit = np.flatnonzero(wi == i)
            widths.append((float(w[hit[0]]), float(we[hit[0]])) if hit.size else (np.nan, np.nan))
        X, G, err = row_profile(ds, i)
        centre = np.flatnonzero(np.abs(X) < 1e-9)
        cases.append({
            "case": case.name, "N": case.N, "mu": case.mu, "p1": case.p1, "p2": case.p2, "F": case.F,
            "regime": _regime(case), "layer": i,
            "converged": int(ds.attrs.get("converged", 1)),
            "edge": float(np.mean([e[0] for e in edges])), "edge_err": float(np.mean([e[1] for e in edges])),
            "contrast": float(np.mean([c[0] for c in contrasts])),
            "contrast_err": float(np.mean([c[1] for c in contrasts])),
            "width": float(np.mean([w[0] for w in widths])), "width_err": float(np.mean([w[1] for w in widths])),
            "centre": float(G[centre[0]]) if centre.size else np.nan,
            "centre_err": float(err[centre[0]]) if centre.size else np.nan,
        })
    return {"cases": cases, "depth": depth,
            "method": "at the layer of depth z: G on both lattice directions (mean), edge minus first inner grain, "
                      "peak width as in the penetration analysis (3-grain window), G on the centre line"}


def friction_table(result: dict) -> list[dict]:
    """Flat rows for friction.csv: one per case."""
    return [dict(c) for c in result["cases"]]


# --- friction: how the response widens with depth ----------------------------------------------
PICTURES = {"diffusive": 0.5, "elastic": 1.0}   # the width exponent of each single-peak picture
LIMIT_MU = 0.01        # a friction coefficient up to which a case stands for the limit mu -> 0+
# the tiny packings whose exact centroids show the limit, per regime (the loads that fit them)
LIMIT_EXACT = {"p2 = 0": {"N": 2, "P": 5, "p1": 2.0, "p2": 0.0, "F": 1.0},
               "pressure": {"N": 1, "P": 3, "p1": 1.0, "p2": 1.0, "F": 1.0}}
SIGMAS_PEAK = 3.0      # a lattice-direction peak remains where its contrast exceeds this many errors
WIDTH_FROM_LAYER = 2   # the top layers are the load's own neighbourhood, not yet a spread


def width_fit_layers(N: int) -> tuple[int, int]:
    """The layers (first, last) on which the width exponent is fitted at N: from WIDTH_FROM_LAYER
    to FIT_DEPTH N (the floor bends the last layers)."""
    return WIDTH_FROM_LAYER, int(FIT_DEPTH * N)


def response_width(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(i, sigma, sigma error) per layer: the standard deviation of the response across the
    row about the load's column, sigma^2 = sum G (X - X0)^2 / sum G, in grain diameters.

    It is the measure of the photoelastic experiments (the width of the response to a point
    force against depth): a diffusive response widens as sqrt(i), an elastic one as i, and two
    peaks that propagate along the lattice directions also as i (sigma ~ i/2), so the exponent
    alone does not tell those two apart; the contrast of the lattice-direction grains does
    (`friction_width`). The error propagates every grain's error as if independent. A row whose
    second moment is not positive has no width, and is left out: G takes negative values there,
    from the noise of unconverged chains or, at p2 = 0 without sliding (mu = 1000), from the load
    that the overload takes off the grains beside the walls (-0.65 on row 0 at N = 10).
    """
    pk = Case.from_attrs(ds.attrs).packing
    layers, sigma, sigma_err = [], [], []
    for i in range(1, pk.N + 1):
        X, G, err = row_profile(ds, i)
        total = G.sum()
        if not total > 0:
            continue
        m2 = float(np.sum(G * X ** 2) / total)
        if not m2 > 0:
            continue
        grad = (X ** 2 - m2) / total
        s = np.sqrt(m2)
        layers.append(i)
        sigma.append(s)
        sigma_err.append(float(np.sqrt(np.sum((grad * err) ** 2)) / (2 * s)))
    return np.array(layers, int), np.array(sigma), np.array(sigma_err)


def _picture(beta: float, beta_err: float, double_peak: bool) -> str:
    """Which picture the width exponent is within 3 errors of (the double peak picks
    propagating over elastic at beta ~ 1); "none" where it is within 3 errors of none."""
    if double_peak:
        return "propagating (two lattice-direction peaks)"
    near = [name for name, b in PICTURES.items() if abs(beta - b) <= 3 * beta_err]
    return " or ".join(near) if near else "none"


def friction_width(datasets: list[xr.Dataset], depth: float = FRICTION_DEPTH) -> dict:
    """How the response widens with depth, per friction case, and whether it collapses with N.

    Parameters
    ----------
    datasets : list of xarray.Dataset
        Response datasets of one or more N, each regime and mu (Fig 10's group).
    depth : float
        The depth z at which the lattice-direction contrast says whether two peaks remain.

    Returns
    -------
    dict
        "cases": per case its sigma(i) (`response_width`), the exponent beta of sigma ~ i^beta
        fitted on layers WIDTH_FROM_LAYER..FIT_DEPTH N, the lattice-direction peaks' own width
        exponent while they exist, whether two peaks remain at z = depth (contrast > 3 errors on
        both sides) and the picture the numbers fit. "collapse": per (regime, mu) with two or more
        N, sigma/N at the depths that are layers of every N, and the chi^2 of their spread about
        the weighted mean (a collapse: p-value >= 1e-3). "limit": `friction_limit`.
    """
    cases = []
    for ds in sorted(datasets, key=lambda d: (float(d.attrs["p2"]) > 0, float(d.attrs.get("mu", 0.0)),
                                              int(d.attrs["N"]))):
        case = Case.from_attrs(ds.attrs)
        i, sigma, err = response_width(ds)
        first, last = width_fit_layers(case.N)
        fit_on = (i >= first) & (i <= last)
        fit = width_exponent(i[fit_on], sigma[fit_on], err[fit_on])
        layer = layer_at(depth, case.N)
        double = layer is not None and all(c > SIGMAS_PEAK * e for c, e, _, _ in
                                           (contrast(ds, layer, side) for side in ("left", "right")))
        peaks = [width_exponent(*peak_width(ds, side)) for side in ("left", "right")]
        fitted = [p for p in peaks if np.isfinite(p["beta"])]   # a side whose peak is gone has none
        peak_beta = float(np.mean([p["beta"] for p in fitted])) if fitted else float("nan")
        peak_err = float(np.mean([p["beta_err"] for p in fitted])) if fitted else float("nan")
        cases.append({"case": case.name, "N": case.N, "mu": case.mu,
                      "regime": _regime(case),
                      "converged": int(ds.attrs.get("converged", 1)), "layers": i.tolist(),
                      "width": sigma.tolist(), "width_err": err.tolist(),
                      "fit_layers": [int(i[fit_on].min()), int(i[fit_on].max())] if fit_on.any() else [],
                      "beta": fit["beta"], "beta_err": fit["beta_err"], "chi2_dof": fit["chi2_dof"],
                      "double_peak": bool(double), "peak_beta": peak_beta, "peak_beta_err": peak_err,
                      "picture": _picture(fit["beta"], fit["beta_err"], double)})
    collapse = []
    for regime in ("p2 = 0", "pressure"):
        for mu in sorted({c["mu"] for c in cases if c["regime"] == regime}):
            mine = [c for c in cases if c["regime"] == regime and c["mu"] == mu]
            Ns = sorted(c["N"] for c in mine)
            if len(Ns) < 2:
                continue
            depths = [round(k / Ns[0], 9) for k in range(1, Ns[0] + 1)]
            # the depths that are a layer of every N, where every case has a width
            depths = [z for z in depths if all(layer_at(z, c["N"]) in c["layers"] for c in mine)
                      and WIDTH_FROM_LAYER <= z * Ns[0] <= FIT_DEPTH * Ns[0]]
            chi2, dof, rows = 0.0, 0, []
            for z in depths:
                values = []
                for c in mine:
                    k = c["layers"].index(layer_at(z, c["N"]))
                    values.append((c["width"][k] / c["N"], c["width_err"][k] / c["N"]))
                v, e = np.array(values).T
                w = 1 / e ** 2
                mean = float(np.sum(w * v) / np.sum(w))
                chi2 += float(np.sum(((v - mean) / e) ** 2))
                dof += len(v) - 1
                rows.append({"z": z, "width_over_N": v.tolist(), "err": e.tolist()})
            if dof:
                collapse.append({"regime": regime, "mu": mu, "N": Ns, "depths": rows, "chi2": chi2, "dof": dof,
                                 "p_value": float(scipy.stats.chi2.sf(chi2, dof))})
    return {"cases": cases, "collapse": collapse, "limit": friction_limit(datasets), "depth": depth,
            "method": "sigma(i)^2 = sum G (X - X0)^2 / sum G per row; sigma ~ i^beta fitted in logs on layers "
                      f"{WIDTH_FROM_LAYER}..{FIT_DEPTH} N; two peaks remain where both lattice-direction contrasts "
                      f"exceed 3 errors at z = {depth}; collapse: chi^2 of sigma/N across N at shared depths"}


def friction_width_table(result: dict) -> list[dict]:
    """Flat rows for friction_width.csv: one per case, without the per-layer series."""
    return [{k: v for k, v in c.items() if k not in ("layers", "width", "width_err")} for c in result["cases"]]


def friction_limit(datasets: list[xr.Dataset]) -> list[dict]:
    """The limit mu -> 0+ against the frictionless ensemble, per regime and N that has both a
    case with 0 < mu <= LIMIT_MU and one with mu = 0.

    As mu -> 0 the frictional polytope is a slab about the frictionless one whose thickness, the
    tangential freedom ~mu n of every contact, varies from state to state; its uniform measure
    weighs the frictionless states by that thickness, so its limit need not be the frictionless
    response (docs/model.md). Each entry gives the sampled comparison over every grain
    (`chi2_agreement`, all layers) with the largest difference in standard errors, and the exact
    centroids of a tiny packing in the same regime (LIMIT_EXACT) at both mu.
    """
    out = []
    for ds in datasets:
        case = Case.from_attrs(ds.attrs)
        if not 0 < case.mu <= LIMIT_MU:
            continue
        partner = next((d for d in datasets if Case.from_attrs(d.attrs) == replace(case, mu=0.0)), None)
        if partner is None:
            continue
        chi2, dof, p = chi2_agreement([partner, ds], case.N, halo=case.N)
        with np.errstate(divide="ignore", invalid="ignore"):   # forced-zero grains and the grid's gaps
            diff = np.abs(ds.G.values - partner.G.values) / np.hypot(ds.G_err.values, partner.G_err.values)
        diff = np.where(np.isfinite(diff), diff, 0.0)
        i, j = np.unravel_index(int(np.argmax(diff)), diff.shape)
        regime = _regime(case)
        tiny = Case.build(**LIMIT_EXACT[regime])
        exact = {f"{mu:g}": exact_response(tiny.packing, tiny.loads, "centroid", mu=mu)["G"][
            tiny.packing.layer_of == 1].round(4).tolist() for mu in (0.0, case.mu)}
        out.append({"regime": regime, "N": case.N, "mu": case.mu, "cases": [replace(case, mu=0.0).name, case.name],
                    "converged": int(ds.attrs.get("converged", 1)) and int(partner.attrs.get("converged", 1)),
                    "chi2": chi2, "dof": dof, "p_value": p, "largest_z": float(diff[i, j]),
                    "largest_at": [int(i), int(j)], "exact": {**LIMIT_EXACT[regime], "layer_1_G": exact}})
    return out
