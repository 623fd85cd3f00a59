"""Scaling collapse of the p2 = 0 response (docs/model.md, "Scaling collapse").

- Interior: N G(x, z) should collapse, G ~ N^-a g(x, z) with a = 1. At each shared
  depth z (a layer of every N), N G is interpolated linearly in x onto the interior
  grid of the smallest N (|x| <= z/2 - 2/N_min, away from the one-grain-wide peaks);
  log G = -a log N + log g(x, z) is fitted by weighted least squares with one a and
  one g per (x, z).
- Edge (x = +z/2, the right lattice direction): G along the edge is interpolated
  linearly in z between layers, and fitted both as N^-b h(z) and as h(z) + c(z)/N.
Each fit reports its chi^2/dof. Depths shared by every N are used exactly; the edge
is interpolated, and the output says so.
"""
from __future__ import annotations

import numpy as np
import xarray as xr

from .case import Case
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


def edge_series(ds: xr.Dataset, side: str = "right") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(i, z, G, G_err) on a lattice direction X = X0 -+ i/2 (side "left" or "right"), layers 1..N."""
    pk = Case.from_attrs(ds.attrs).packing
    layers = np.arange(1, pk.N + 1)
    columns = pk.column_of[pk.edge_grains(side)]
    return layers, layers / pk.N, ds.G.values[layers, columns], ds.G_err.values[layers, columns]


def interior_profile(ds: xr.Dataset, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, G, G_err) of layer i strictly inside the triangle, |x| < z/2."""
    pk = Case.from_attrs(ds.attrs).packing
    columns = pk.column_of[pk.interior & (pk.layer_of == i)]
    return ds.x.values[i, columns], ds.G.values[i, columns], ds.G_err.values[i, columns]


def _interp(x_new, x, y, err):
    """Linear interpolation with the error of the interpolated value (independent points)."""
    k = np.clip(np.searchsorted(x, x_new) - 1, 0, len(x) - 2)
    t = (x_new - x[k]) / (x[k + 1] - x[k])
    return (1 - t) * y[k] + t * y[k + 1], np.hypot((1 - t) * err[k], t * err[k + 1])


def collapse(datasets: list[xr.Dataset], interior_depths=(0.5, 0.8), edge_depths=(0.25, 0.5, 0.75)) -> dict:
    """Fit the interior exponent a and the edge exponent b from p2 = 0 datasets of several N."""
    by_N = {int(ds.attrs["N"]): ds for ds in datasets}
    Ns = np.array(sorted(by_N))
    if len(Ns) < 2:
        raise ValueError(f"the collapse needs p2 = 0 cases with at least two N, got N = {list(Ns)}")
    result: dict = {"N": Ns.tolist(), "interior": {}, "edge": {}, "method": __doc__.strip()}

    # interior: one a, one log g per (x, z)
    rows, ys, sigmas, points, skipped = [], [], [], [], []
    n_min = Ns.min()
    for z in interior_depths:
        layers = {N: layer_at(z, N) for N in Ns}
        if any(i is None for i in layers.values()):
            skipped.append(z)
            continue
        x_ref, _, _ = interior_profile(by_N[n_min], layers[n_min])
        grid = x_ref[np.abs(x_ref) <= z / 2 - 2.0 / n_min + 1e-9]
        for xg in grid:
            points.append((z, float(xg)))
            for N in Ns:
                x, G, err = interior_profile(by_N[N], layers[N])
                g, e = _interp(np.array([xg]), x, G, err)
                rows.append((N, len(points) - 1))
                ys.append(np.log(g[0]))
                sigmas.append(max(e[0] / g[0], 1e-12))
    if not points:
        raise ValueError(f"the interior collapse found no grain inside the triangle at the depths "
                         f"{list(interior_depths)} shared by every N = {list(Ns)} (depths not shared: {skipped}); "
                         "choose larger N or other depths")
    design = np.zeros((len(ys), 1 + len(points)))
    for r, (N, p) in enumerate(rows):
        design[r, 0] = -np.log(N)
        design[r, 1 + p] = 1.0
    coef, cov, chi2, dof = _wls(design, np.array(ys), np.array(sigmas))
    result["interior"] = {"a": float(coef[0]), "a_err": float(np.sqrt(cov[0, 0])), "chi2_dof": chi2 / dof,
                          "dof": dof, "depths": [z for z in interior_depths if z not in skipped],
                          "depths_not_shared": skipped, "n_points": len(points)}

    # edge: interpolate along z; fit N^-b h(z), and h(z) + c(z)/N
    z_grid = np.array(sorted(set(edge_depths) | set(np.round(np.linspace(0.1, 0.9, 17), 6))))
    values = {}
    for N in Ns:
        _, z, G, err = edge_series(by_N[N], "right")
        values[N] = _interp(z_grid, z, G, err)
    design = np.zeros((len(Ns) * len(z_grid), 1 + len(z_grid)))
    y = np.zeros(len(design))
    s = np.zeros(len(design))
    for a, N in enumerate(Ns):
        for k in range(len(z_grid)):
            r = a * len(z_grid) + k
            design[r, 0] = -np.log(N)
            design[r, 1 + k] = 1.0
            y[r] = np.log(values[N][0][k])
            s[r] = values[N][1][k] / values[N][0][k]
    coef, cov, chi2, dof = _wls(design, y, s)
    power = {"b": float(coef[0]), "b_err": float(np.sqrt(cov[0, 0])), "chi2_dof": chi2 / dof, "dof": dof}
    h, h_err, c, c_err, chi2_lin, dof_lin = [], [], [], [], 0.0, 0
    for k in range(len(z_grid)):
        design_k = np.stack([np.ones(len(Ns)), 1.0 / Ns], axis=1)
        yk = np.array([values[N][0][k] for N in Ns])
        sk = np.array([values[N][1][k] for N in Ns])
        ck, covk, chik, dofk = _wls(design_k, yk, sk)
        h.append(ck[0])
        h_err.append(np.sqrt(covk[0, 0]))
        c.append(ck[1])
        c_err.append(np.sqrt(covk[1, 1]))
        chi2_lin += chik
        dof_lin += len(Ns) - 2
    linear = {"chi2_dof": chi2_lin / max(dof_lin, 1), "dof": dof_lin,
              "z": z_grid.tolist(), "h": list(map(float, h)), "h_err": list(map(float, h_err)),
              "c": list(map(float, c)), "c_err": list(map(float, c_err)),
              "at": {f"{zk:g}": {"h": float(h[k]), "h_err": float(h_err[k]), "c": float(c[k]), "c_err": float(c_err[k])}
                     for k, zk in enumerate(z_grid) if any(abs(zk - e) < 1e-9 for e in edge_depths)}}
    result["edge"] = {"power_law": power, "h_plus_c_over_N": linear, "side": "right (x = +z/2)",
                      "comparison": "linear interpolation in z along the edge"}
    return result


def collapse_table(result: dict) -> list[dict]:
    """Flat rows for the CSV twin of collapse.json."""
    rows = []
    if result["interior"]:
        it = result["interior"]
        rows.append({"quantity": "interior a", "value": it["a"], "error": it["a_err"], "chi2_dof": it["chi2_dof"],
                     "z": ""})
    p = result["edge"]["power_law"]
    rows.append({"quantity": "edge b", "value": p["b"], "error": p["b_err"], "chi2_dof": p["chi2_dof"], "z": ""})
    lin = result["edge"]["h_plus_c_over_N"]
    for z, v in lin["at"].items():
        for name in ("h", "c"):
            rows.append({"quantity": f"edge {name}(z)", "value": v[name], "error": v[f"{name}_err"],
                         "chi2_dof": lin["chi2_dof"], "z": z})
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
