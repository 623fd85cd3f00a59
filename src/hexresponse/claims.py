"""The paper's claims, each as a measured number with its error and a verdict.

Every row is computed from response datasets and the collapse result, so the findings page
(results/analysis/findings.md, copied to docs/findings.md) is regenerated with the data. A
verdict is one of:
- "holds": the number says what the paper says, at these sizes, beyond 3 standard errors
  where a difference is claimed and within them where an equality is claimed;
- "holds asymptotically": it holds for the N -> infinity limit of the fits, not at each N;
- "contradicted at these sizes": the data say otherwise;
- "not run": the config lacks the cases, or "unconverged inputs": the case's chains failed
  their diagnostics, so its error bars (and the verdict) are not to be trusted;
- "measured", for a question beyond the paper that claims no answer.

The physics of each measure is in its function's docstring. "Contrast" is the excess of a
lattice-direction grain over the next grain inward on its row: a one-grain-wide peak has a
large contrast, and an inner neighbour no higher than the grain beyond it.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import scipy.stats
import xarray as xr

from .analysis import (
    CENTRE_FROM_LAYER,
    centre_series,
    chi2_agreement,
    contrast,
    edge_series,
    richest_N,
    row_profile,
    width_fit_layers,
)
from .case import Case

SIGMAS = 3.0          # a claimed difference must exceed this many standard errors
P_VALUE_MIN = 1e-3    # a claimed equality (chi^2 test) must not be rejected at this level


@dataclass
class Finding:
    claim: str
    measure: str
    value: str
    case: str
    verdict: str
    note: str = ""


def _converged(*datasets: xr.Dataset) -> bool:
    return all(int(ds.attrs.get("converged", 1)) for ds in datasets)


def _name(ds: xr.Dataset) -> str:
    return Case.from_attrs(ds.attrs).name


def _verdict(ok: bool, *datasets: xr.Dataset, asymptotic: bool = False) -> str:
    verdict = ("holds asymptotically" if asymptotic else "holds") if ok else "contradicted at these sizes"
    return verdict if _converged(*datasets) else f"{verdict} (unconverged inputs)"


def _pm(value: float, err: float, digits: int = 4) -> str:
    return f"{value:.{digits}f} ± {err:.{digits}f}"


# --- p2 = 0 (Fig 3 and the collapse) ---------------------------------------------------------
SHOULDER_MAX = 0.1  # one grain wide: the next grain's own step is under a tenth of the peak's
ONE_GRAIN_WIDE = 1.5  # a second-moment width (grains) up to which a peak counts as about one grain wide


def double_peak(ds: xr.Dataset) -> Finding:
    """The two lattice directions carry one-grain-wide peaks: at z = 1/4 and 1/2, each edge
    grain exceeds its inner neighbour (contrast > 3σ), and the step from that neighbour to the
    next grain (the shoulder) is under SHOULDER_MAX of the contrast."""
    N = int(ds.attrs["N"])
    values, ok = [], True
    for i in sorted({max(N // 4, 2), N // 2}):
        for side in ("left", "right"):
            c, c_err, shoulder, _ = contrast(ds, i, side)
            ok &= c > SIGMAS * c_err and shoulder < SHOULDER_MAX * c
            values.append(f"i={i} {side}: {_pm(c, c_err)}" + (f" (shoulder {shoulder / c:.3f})" if c > 0 else ""))
    return Finding("double peak on the lattice directions, one grain wide",
                   "contrast G(edge) - G(first inner grain), at z = 1/4 and 1/2", "; ".join(values), _name(ds),
                   _verdict(ok, ds), f"shoulder: the first inner grain's step over the second, over the contrast; "
                   f"one grain wide if < {SHOULDER_MAX:g}")


def central_peak_with_depth(ds: xr.Dataset) -> Finding:
    """Deeper down the centre rises above the interior: G(x = 0) - G(x = -+z/4) grows with z."""
    N = int(ds.attrs["N"])
    z_c, G_c, e_c = centre_series(ds)
    out = []
    for i in (N // 4, N // 2, (3 * N) // 4):
        X, G, err = row_profile(ds, i)
        quarter = np.flatnonzero(np.abs(np.abs(X) - i / 4) <= 0.5 + 1e-9)
        ref, ref_err = float(G[quarter].mean()), float(np.sqrt(np.sum(err[quarter] ** 2))) / len(quarter)
        out.append((i, G_c[i - 1] - ref, float(np.hypot(e_c[i - 1], ref_err))))
    ok = out[-1][1] > SIGMAS * out[-1][2] and out[-1][1] > out[0][1]
    return Finding("a central peak appears with depth", "G(x = 0) - G(|x| = z/4) at z = 1/4, 1/2, 3/4",
                   "; ".join(f"i={i}: {_pm(v, e)}" for i, v, e in out), _name(ds), _verdict(ok, ds))


def bottom_central_maximum(ds: xr.Dataset) -> Finding:
    """At i = N only a central maximum: the row's largest G is at the centre, and the edge
    grains are no peaks (they do not exceed their inner neighbours)."""
    N = int(ds.attrs["N"])
    X, G, err = row_profile(ds, N)
    inside = np.abs(X) <= N / 2 + 1e-9
    at_max = float(np.abs(X[inside][np.argmax(G[inside])]))
    contrasts = [contrast(ds, N, side)[:2] for side in ("left", "right")]
    ok = at_max <= 0.5 and all(c < SIGMAS * e for c, e in contrasts)
    return Finding("only a central maximum at i = N", "|X - X0| of the maximum; edge contrasts at i = N",
                   f"|X - X0| = {at_max:g}; " + ", ".join(_pm(c, e) for c, e in contrasts), _name(ds),
                   _verdict(ok, ds))


def interior_one_over_N(collapse: dict, datasets: list[xr.Dataset]) -> Finding:
    """Interior G ~ N^-a with a = 1: the preferred fit of the collapse."""
    it = collapse["interior"]
    plain = next(f for f in it["models"] if f["model"] == "N^-a g" and f["subset"] == "all N")
    ok = abs(it["a"] - 1) <= SIGMAS * it["a_err"]
    asymptotic = ok and abs(plain["a"] - 1) > SIGMAS * plain["a_err"]
    used = [ds for ds in datasets if int(ds.attrs["N"]) in collapse["N"]]
    return Finding("interior ~ 1/N", f"a of the preferred fit ({it['preferred']}); without the correction",
                   f"a = {_pm(it['a'], it['a_err'])}; plain a = {_pm(plain['a'], plain['a_err'])}",
                   f"N = {collapse['N']}", _verdict(ok, *used, asymptotic=asymptotic),
                   f"chi^2/dof {it['chi2_dof']:.2f}; with (1 + d/N) the data prefer the correction"
                   if asymptotic else f"chi^2/dof {it['chi2_dof']:.2f}")


def edge_N_independent(collapse: dict, datasets: list[xr.Dataset]) -> Finding:
    """The edge stays fixed: G on the lattice direction at fixed z does not fall with N.
    Tested by one exponent b (G ~ N^-b, b = 0 claimed) and by the preferred model's limit h(z)."""
    edge = collapse["edge"]
    b = edge["power_law"]
    h = edge["at"].get("0.5", {})
    curve = zip(edge["curve"]["h"], edge["curve"]["h_err"])
    limit_positive = bool(edge["curve"]["h"]) and all(hz > SIGMAS * he for hz, he in curve)
    exact = abs(b["b"]) <= SIGMAS * b["b_err"]
    used = [ds for ds in datasets if int(ds.attrs["N"]) in collapse["N"]]
    return Finding("edge N-independent (Fig 3b)",
                   "one b of G ~ N^-b over the shared depths; h(1/2) of the preferred fit",
                   f"b = {_pm(b['b'], b['b_err'])}; h(1/2) = {_pm(h.get('h', np.nan), h.get('h_err', np.nan))} "
                   f"({edge['preferred']})", f"N = {collapse['N']}",
                   _verdict(exact or limit_positive, *used, asymptotic=not exact),
                   "G falls with N at fixed z, toward a finite limit h(z) > 0 at every shared z < 1"
                   if limit_positive and not exact else "")


def edge_above_interior(collapse: dict, datasets: list[xr.Dataset]) -> Finding:
    """As N -> infinity the edge stays above the interior at every z < 1: h(z) > 0 while the
    interior falls as 1/N. At finite N the centre line overtakes the edge below a depth z*(N)."""
    edge = collapse["edge"]
    h, h_err = np.array(edge["curve"]["h"]), np.array(edge["curve"]["h_err"])
    crossings, depths = [], []
    for ds in sorted(datasets, key=lambda d: int(d.attrs["N"])):
        if int(ds.attrs["N"]) not in collapse["N"]:
            continue
        layers, z, G, _ = edge_series(ds, "right")
        _, G_c, _ = centre_series(ds)
        below = np.flatnonzero((G < G_c) & (layers >= CENTRE_FROM_LAYER))
        crossings.append(f"N={int(ds.attrs['N'])}: z* = {z[below[0]]:.2f}" if below.size else
                         f"N={int(ds.attrs['N'])}: none")
        depths.append(z[below[0]] if below.size else 1.0)
    ok = bool(np.all(h > SIGMAS * h_err))
    used = [ds for ds in datasets if int(ds.attrs["N"]) in collapse["N"]]
    deepest = int(np.argmax(edge["curve"]["z"]))
    return Finding("the edge stays above the interior as N -> infinity, at every z < 1",
                   "h(z) at the deepest shared z; first depth where the centre exceeds the edge, per N",
                   f"h({edge['curve']['z'][deepest]:g}) = {_pm(h[deepest], h_err[deepest])}; " + ", ".join(crossings),
                   f"N = {collapse['N']}", _verdict(ok, *used, asymptotic=True),
                   "z* deepens with N, as a centre ~ g/N below a fixed edge h(z) implies"
                   if all(b >= a for a, b in zip(depths, depths[1:])) else "z* does not deepen with N")


def edge_extrapolates(collapse: dict, datasets: list[xr.Dataset]) -> Finding:
    """The thermodynamic limit, tested out of sample: h + c/N fitted on N <= 40 predicts the
    edge of every larger N within 3 standard errors (`analysis.edge_extrapolation`), and where
    that fit has a degree of freedom, its chi^2 does not reject it (p >= P_VALUE_MIN). The
    prediction's error is scaled by the fit's Birge ratio, so a model that misses the small N
    widens its own error bar: the chi^2 test is what says it is the wrong model."""
    tests = collapse.get("extrapolation", [])
    claim = "beyond the paper: the edge's fit from N <= 40 predicts larger N"
    measure = ("pull (measured - predicted) / error of G on the edge, per depth z and larger N; "
               "chi²/dof of the fit on N <= 40")
    if not tests:
        return Finding(claim, measure, "", "needs N > 40 (config/extended.yaml)", "not run")

    def fit_accepted(t) -> bool:
        dof = len(t["fitted_N"]) - 2
        return dof < 1 or scipy.stats.chi2.sf(t["fit_chi2_dof"] * dof, dof) >= P_VALUE_MIN

    ok = all(abs(t["pull"]) <= SIGMAS and fit_accepted(t) for t in tests)

    def fit_quality(t) -> str:
        return f", fit χ²/dof {t['fit_chi2_dof']:.2f}" if len(t["fitted_N"]) > 2 else ""

    value = "; ".join(f"z={t['z']:g}, N={t['N']}: {_pm(t['G'], t['G_err'])} against "
                      f"{_pm(t['predicted'], t['predicted_err'])} ({t['pull']:+.1f}σ{fit_quality(t)})"
                      for t in tests)
    used = [ds for ds in datasets if int(ds.attrs["N"]) in collapse["N"]]
    return Finding(claim, measure, value, f"N = {collapse['N']}", _verdict(ok, *used))


# --- boundary conditions (Fig 6) --------------------------------------------------------------
def independent_of_walls(fig6: list[xr.Dataset]) -> Finding:
    """The double peak survives both right walls: in every regime of Fig 6, both lattice
    directions have a positive contrast at z = 1/2 with the rigid and with the piston wall."""
    parts, ok = [], True
    for ds in sorted(fig6, key=lambda d: (float(d.attrs["p2"]), float(d.attrs["F"]), d.attrs["right_wall"])):
        i = int(ds.attrs["N"]) // 2
        cs = [contrast(ds, i, side) for side in ("left", "right")]
        ok &= all(c > SIGMAS * e for c, e, _, _ in cs)
        F_over_p = float(ds.attrs["F"]) / float(ds.attrs["p1"])
        parts.append(f"{ds.attrs['right_wall']} p2={float(ds.attrs['p2']):g} F/p1={F_over_p:g}: "
                     + "/".join(f"{c / e:.0f}σ" for c, e, _, _ in cs))
    return Finding("independent of boundary conditions", "left/right contrast at z = 1/2 in standard errors, per wall",
                   "; ".join(parts), "Fig 6 cases", _verdict(ok, *fig6))


ASYMMETRY_SIGMAS = 4.0  # the largest of ~N layer-wise differences: a wider bar than one test's


def _largest_asymmetry(ds: xr.Dataset) -> tuple[float, int]:
    """The largest |G(right direction) - G(left direction)| over layers, in standard errors, and its layer.

    Mirror grains are correlated (anti-correlated near the top, where their loads sum to the
    overload), so the error of the difference is bounded by e_l + e_r, which holds for any
    correlation, rather than taken as hypot(e_l, e_r)."""
    layers, _, G_l, e_l = edge_series(ds, "left")
    _, _, G_r, e_r = edge_series(ds, "right")
    z = np.abs(G_r - G_l) / (e_l + e_r)
    k = int(np.nanargmax(z))
    return float(z[k]), int(layers[k])


def wall_asymmetry(fig6: list[xr.Dataset]) -> Finding:
    """The rigid wall breaks the mirror symmetry once laterals bind (p2 = 0 with F/p1 > sqrt3/2,
    or under pressure), and the piston keeps it: the largest right-minus-left difference of the
    lattice directions over the layers, per wall and regime."""
    constrained = [ds for ds in fig6 if float(ds.attrs["p2"]) > 0
                   or float(ds.attrs["F"]) / float(ds.attrs["p1"]) > np.sqrt(3) / 2]
    if not constrained:
        return Finding("the rigid wall is left-right asymmetric once constrained", "-", "-", "-", "not run")
    parts, rigid_ok, piston_ok = [], False, True
    for ds in sorted(constrained, key=lambda d: (float(d.attrs["p2"]), d.attrs["right_wall"])):
        z, layer = _largest_asymmetry(ds)
        F_over_p = float(ds.attrs["F"]) / float(ds.attrs["p1"])
        parts.append(f"{ds.attrs['right_wall']} p2={float(ds.attrs['p2']):g} F/p1={F_over_p:g}: {z:.1f}σ at i={layer}")
        if ds.attrs["right_wall"] == "rigid":
            rigid_ok |= z > ASYMMETRY_SIGMAS
        else:
            piston_ok &= z <= ASYMMETRY_SIGMAS
    return Finding("the rigid wall is left-right asymmetric once constrained; the piston is symmetric",
                   "largest |G(right direction) - G(left direction)| over the layers, in standard errors",
                   "; ".join(parts), "Fig 6 cases", _verdict(rigid_ok and piston_ok, *constrained),
                   f"asymmetric if > {ASYMMETRY_SIGMAS:g}σ")


def load_to_the_boundary(fig6: list[xr.Dataset]) -> Finding:
    """At p2 = 0, F/p1 > sqrt3/2 moves load to the boundary of the triangle: the share of the
    row's load on its two lattice-direction grains at z = 1/2 grows (rigid wall)."""
    rigid = sorted([ds for ds in fig6 if float(ds.attrs["p2"]) == 0 and ds.attrs["right_wall"] == "rigid"],
                   key=lambda d: float(d.attrs["F"]) / float(d.attrs["p1"]))
    if len(rigid) < 2:
        return Finding("F/p1 > sqrt3/2 at p2 = 0 moves load to the triangle's boundary", "-", "-", "-", "not run")
    shares = []
    for ds in (rigid[0], rigid[-1]):
        i = int(ds.attrs["N"]) // 2
        s, e = 0.0, 0.0
        for side in ("left", "right"):
            _, _, G, err = edge_series(ds, side)
            s, e = s + G[i - 1], e + err[i - 1] ** 2
        shares.append((float(ds.attrs["F"]) / float(ds.attrs["p1"]), s, float(np.sqrt(e))))
    (r0, s0, e0), (r1, s1, e1) = shares
    ok = s1 - s0 > SIGMAS * np.hypot(e0, e1)
    return Finding("F/p1 > sqrt3/2 at p2 = 0 moves load to the triangle's boundary",
                   "share of the row's load on its two lattice-direction grains at z = 1/2 (rigid wall)",
                   f"F/p1 = {r0:g}: {_pm(s0, e0)}; F/p1 = {r1:g}: {_pm(s1, e1)}",
                   f"{_name(rigid[0])}, {_name(rigid[-1])}", _verdict(ok, *rigid))


# --- pressure (Fig 4) -------------------------------------------------------------------------
def pressure_N_independent(fig4: list[xr.Dataset], F_over_p: float, max_layer: int = 15) -> Finding:
    """Under pressure G(i, X - X0) does not depend on N for N > i: chi^2 across N at one F/p,
    over layers i <= max_layer (<= the smallest N) and the grains within two of the lattice directions."""
    same = sorted([ds for ds in fig4 if abs(float(ds.attrs["F"]) / float(ds.attrs["p1"]) - F_over_p) < 1e-9],
                  key=lambda d: int(d.attrs["N"]))
    if len(same) < 2:
        return Finding("under pressure, independent of N for N > i", "-", "-", "-", "not run")
    layers = min(max_layer, min(int(ds.attrs["N"]) for ds in same) - 1)
    chi2, dof, p = chi2_agreement(same, layers)
    pairs = []
    for a, b in zip(same, same[1:]):
        c, d, q = chi2_agreement([a, b], layers)
        pairs.append((int(a.attrs["N"]), int(b.attrs["N"]), c / d, q))
    largest_agree = pairs[-1][3] >= P_VALUE_MIN
    ok = p >= P_VALUE_MIN or largest_agree
    return Finding("under pressure, independent of N for N > i",
                   f"chi^2 of one G(i, X - X0) for every N, layers 1..{layers}, F/p = {F_over_p:g}; "
                   "and for consecutive N",
                   f"all: chi^2/dof = {chi2:.1f}/{dof} = {chi2 / dof:.2f}, p = {p:.3g}; "
                   + ", ".join(f"N={a} vs {b}: {r:.2f} (p = {q:.2g})" for a, b, r, q in pairs),
                   f"N = {[int(ds.attrs['N']) for ds in same]}",
                   _verdict(ok, *same, asymptotic=p < P_VALUE_MIN),
                   "holds asymptotically: the largest two N agree, the smallest differs" if ok and p < P_VALUE_MIN
                   else "")


def width_independent(wide: xr.Dataset | None, narrow: xr.Dataset | None) -> Finding:
    """Under pressure the response does not depend on the width P at fixed N (P = 2N+1 against wider)."""
    if wide is None or narrow is None:
        return Finding("independent of the width P", "-", "-", "-", "not run")
    layers = min(15, int(wide.attrs["N"]) - 1)
    chi2, dof, p = chi2_agreement([narrow, wide], layers)
    return Finding("independent of the width P (under pressure)",
                   f"chi^2 of one G(i, X - X0) for P = {int(narrow.attrs['P'])} and {int(wide.attrs['P'])}, "
                   f"layers 1..{layers}",
                   f"chi^2/dof = {chi2:.1f}/{dof} = {chi2 / dof:.2f}, p = {p:.3g}",
                   f"{_name(narrow)}, {_name(wide)}", _verdict(p >= P_VALUE_MIN, wide, narrow))


def penetration_depth(ds: xr.Dataset) -> tuple[int, list[tuple[int, float, float]]]:
    """The deepest layer down to which the left lattice direction is a peak (contrast > 3 standard
    errors on every layer from the top), and the contrasts per layer."""
    N = int(ds.attrs["N"])
    rows = [(i, *contrast(ds, i, "left")[:2]) for i in range(2, N + 1)]
    depth = 1
    for i, c, e in rows:
        if not c > SIGMAS * e:
            break
        depth = i
    return depth, rows


def peaks_penetrate_deeper(fig4: list[xr.Dataset]) -> Finding:
    """Under pressure the peaks penetrate deeper with larger F/p: the penetration depth of the
    lattice-direction peak grows with F/p, at the largest N with every ratio."""
    def ratio(ds):
        return float(ds.attrs["F"]) / float(ds.attrs["p1"])

    N = richest_N((int(ds.attrs["N"]), ratio(ds)) for ds in fig4)
    cases = sorted((ds for ds in fig4 if int(ds.attrs["N"]) == N), key=ratio)
    depths = [(float(ds.attrs["F"]) / float(ds.attrs["p1"]), penetration_depth(ds)[0]) for ds in cases]
    values = [d for _, d in depths]
    ok = len(values) > 1 and all(b >= a for a, b in zip(values, values[1:])) and values[-1] > values[0]
    return Finding("peaks penetrate deeper as F/p grows",
                   "deepest layer with the left lattice direction a peak (contrast > 3σ on every layer above)",
                   ", ".join(f"F/p = {r:g}: i = {d}" for r, d in depths), f"N = {N}", _verdict(ok, *cases))


def penetration_length(penetration: dict) -> Finding:
    """Beyond the paper: the decay length l of G on the lattice directions (preferred model
    A exp(-i/l) + B) against F/p, at the largest N with every ratio; it should grow with F/p."""
    cases = penetration["cases"]
    N = richest_N((c["N"], c["F_over_p"]) for c in cases)
    parts, lengths, converged = [], [], True
    for c in sorted((c for c in cases if c["N"] == N), key=lambda c: c["F_over_p"]):
        converged &= bool(c["converged"])
        per_side = []
        for side in ("left", "right"):
            decay = c["sides"][side]["decay"]
            fit = decay["fits"].get(decay["preferred"] or "", {})
            if "l" in fit:
                per_side.append((fit["l"], fit["l_err"]))
        if per_side:
            l = float(np.mean([v for v, _ in per_side]))
            e = float(np.sqrt(np.sum([x ** 2 for _, x in per_side]))) / len(per_side)
            lengths.append((c["F_over_p"], l, e))
            parts.append(f"F/p = {c['F_over_p']:g}: l = {_pm(l, e, 2)}")
    ok = len(lengths) > 1 and all(b[1] - a[1] > SIGMAS * np.hypot(a[2], b[2]) for a, b in zip(lengths, lengths[1:]))
    preferred = {c["sides"][s]["decay"]["preferred"] for c in cases for s in c["sides"]}
    verdict = ("holds" if ok else "contradicted at these sizes") + ("" if converged else " (unconverged inputs)")
    return Finding("beyond the paper: the penetration length grows with F/p",
                   "decay length l of G on the lattice directions (mean of both), i <= 0.75 N",
                   "; ".join(parts), f"N = {N}", verdict,
                   "preferred model in every case: " + ", ".join(sorted(p for p in preferred if p)))


def peak_width_growth(penetration: dict) -> Finding:
    """Beyond the paper: how the peak's width grows with depth while it is a peak, width ~ i^beta:
    beta ~ 0 propagating, 1/2 diffusive, 1 elastic; and its width in grains where it fades."""
    parts, converged, widest = [], True, 0.0
    for c in sorted(penetration["cases"], key=lambda c: (c["N"], c["F_over_p"])):
        w = c["sides"]["left"]["width"]
        if len(w["i"]) >= 3:
            converged &= bool(c["converged"])
            widest = max(widest, max(w["width"]))
            parts.append(f"N={c['N']} F/p={c['F_over_p']:g}: β = {_pm(w['beta'], w['beta_err'], 2)}, "
                         f"width {w['width'][0]:.2f} at i={w['i'][0]} to {w['width'][-1]:.2f} at i={w['i'][-1]}")
    verdict = "measured" + ("" if converged else " (unconverged inputs)") if parts else "not run"
    return Finding("beyond the paper: the width of the peak against depth",
                   "second moment of G above a linear background within 3 grains of the left direction; β of "
                   "width ~ i^β, errors scaled by sqrt(χ²/dof)",
                   "; ".join(parts) or "-", "pressure cases", verdict,
                   "" if not parts else f"the widest is {widest:.2f} grains: "
                   + ("the peak stays about one grain wide while it fades" if widest <= ONE_GRAIN_WIDE
                      else "the peak spreads"))


GAUSSIAN_TAIL = 2.0   # the force-network-ensemble literature's alpha in 2D


def force_tail(force_distribution: dict) -> Finding:
    """Beyond the paper: the bulk tail P(f) ~ exp(-c f^alpha) per stress ratio p1/p2, against
    alpha ~ 2 reported for 2D force-network ensembles; anisotropy should broaden the tail (lower alpha)."""
    parts, converged = [], True
    for c in force_distribution["cases"]:
        fit = c["classes"]["bulk"]
        converged &= bool(c["converged"])
        if not np.isfinite(fit["alpha"]):
            parts.append(f"p1/p2 = {c['p1_over_p2']:g}: too few trusted bins ({fit['n_bins']}) to fit")
            continue
        orientations = ", ".join(f"{name.removeprefix('bulk_').replace('_', '-')} "
                                 f"{c['classes'][name]['alpha']:.2f} ± {c['classes'][name]['alpha_err']:.2f}"
                                 for name in ("bulk_horizontal", "bulk_down_left", "bulk_down_right"))
        parts.append(f"p1/p2 = {c['p1_over_p2']:g}: α = {_pm(fit['alpha'], fit['alpha_err'], 2)} "
                     f"(χ²/dof {fit['chi2_dof']:.1f}; by orientation {orientations}), "
                     f"c = {_pm(fit['c'], fit['c_err'], 2)}, f/<f> {fit['f_min']:g}-{fit['f_max']:g}, "
                     f"P trusted down to {fit['P_trusted_min']:.1e}")
    iso = min(force_distribution["cases"], key=lambda c: abs(np.log(c["p1_over_p2"])))["classes"]["bulk"]
    z = (iso["alpha"] - GAUSSIAN_TAIL) / iso["alpha_err"] if iso["alpha_err"] > 0 else np.nan  # NaN: no fit
    verdict = "measured" + ("" if converged else " (unconverged inputs)")
    return Finding("beyond the paper: the tail of the contact-force distribution",
                   "bulk P(f/<f>) = a exp(-c f^α), from the baseline chains; errors scaled by sqrt(χ²/dof)",
                   "; ".join(parts), "Fig 8 cases", verdict,
                   f"isotropic α - 2 = {iso['alpha'] - GAUSSIAN_TAIL:.2f} ({z:.1f}σ)" if np.isfinite(z) else "")


# --- beyond the paper: friction against depth and N ----------------------------------------
def friction_widening(friction_width: dict, regime: str) -> Finding:
    """How the response widens with depth under friction, per mu at the largest N: the exponent
    beta of the row width sigma ~ i^beta, and the picture it fits (diffusive 1/2; elastic 1; two
    peaks that propagate along the lattice directions, also sigma ~ i, told apart by their
    contrast). A measurement, not a claim of the paper."""
    mine = [c for c in friction_width["cases"] if c["regime"] == regime]
    claim = f"beyond the paper: how friction's response widens with depth ({regime})"
    measure = ("β of the row width σ ~ i^β (fit layers; errors scaled by sqrt(χ²/dof)), and the picture within "
               "3 errors")
    if not mine:
        return Finding(claim, measure, "", "needs figures.fig10 (config/friction.yaml)", "not run")
    N_max = max(c["N"] for c in mine)
    top = sorted((c for c in mine if c["N"] == N_max), key=lambda c: c["mu"])
    value = "; ".join(_widening_entry(c) for c in top)
    converged = all(c["converged"] for c in top)
    return Finding(claim, measure, value, f"N = {N_max}", "measured" + ("" if converged else " (unconverged inputs)"),
                   _against_elastic(top))


def _widening_entry(case: dict) -> str:
    """One mu's beta, its fit layers and picture, or on how few layers a width was found; loud if
    unconverged."""
    if np.isfinite(case["beta"]):
        fit = (f"β = {_pm(case['beta'], case['beta_err'], 3)} (i {case['fit_layers'][0]}-{case['fit_layers'][-1]}), "
               f"{case['picture']}")
    else:
        lo, hi = width_fit_layers(case["N"])
        found = sum(lo <= i <= hi for i in case["layers"])
        fit = (f"no β: a width on {found} of layers {lo}-{hi}, where a fit needs 3 (on the others G's second "
               "moment about the load is not positive, from its negative values)")
    return f"μ={case['mu']:g}: {fit}" + ("" if case["converged"] else " (NOT CONVERGED)")


def _against_elastic(cases: list[dict]) -> str:
    """Which way friction moves beta, against the elastic picture (beta = 1) that frictional
    packings of deformable disks approach (Goldenberg & Goldhirsch, Nature 435, 188 (2005);
    the single elastic-like peak of disordered photoelastic packings, Geng et al., PRL 87,
    035506 (2001)): beta at the largest mu against mu = 0, in errors of their difference."""
    fitted = [c for c in cases if c["fit_layers"] and np.isfinite(c["beta"])]
    zero = [c for c in fitted if c["mu"] == 0]
    if not zero or fitted[-1]["mu"] == 0:
        return ""
    a, b = zero[0], fitted[-1]
    shift, err = b["beta"] - a["beta"], float(np.hypot(a["beta_err"], b["beta_err"]))
    z = shift / err
    if abs(z) <= SIGMAS:
        trend = "leaves β where it is"
    else:
        trend = (("raises β, towards" if z > 0 else "lowers β, away from")
                 + " the elastic β = 1 of frictional experiments")
    return f"μ = {b['mu']:g} against μ = 0: Δβ = {_pm(shift, err, 3)} ({z:+.1f}σ); friction {trend}"


def friction_collapse(friction_width: dict, regime: str) -> Finding:
    """Whether the width profile at fixed z = i/N collapses with N: sigma/N at the depths shared
    by every N, its chi^2 about the weighted mean per mu (a collapse: p >= 1e-3)."""
    mine = [c for c in friction_width["collapse"] if c["regime"] == regime]
    claim = f"beyond the paper: the width at fixed z = i/N collapses with N ({regime})"
    measure = "χ² of σ/N across N at the shared depths, per μ"
    if not mine:
        return Finding(claim, measure, "", "needs two or more N in figures.fig10", "not run")
    ok = all(c["p_value"] >= P_VALUE_MIN for c in mine)
    cases = [c for c in friction_width["cases"] if c["regime"] == regime]
    unconverged = {c["mu"] for c in cases if not c["converged"]}
    value = "; ".join(f"μ={c['mu']:g}: χ²/dof = {c['chi2']:.1f}/{c['dof']} (p = {c['p_value']:.2g})"
                      + (" (NOT CONVERGED inputs)" if c["mu"] in unconverged else "") for c in mine)
    verdict = "holds" if ok else "contradicted at these sizes"
    return Finding(claim, measure, value, f"N = {sorted({c['N'] for c in cases})}",
                   verdict + (" (unconverged inputs)" if unconverged else ""))


def friction_limit(friction_width: dict) -> Finding:
    """Whether friction's mu -> 0+ limit is the frictionless ensemble, per regime: the sampled G at
    a tiny mu against mu = 0 over every grain (`analysis.friction_limit`), beside the exact
    centroids of a tiny packing. A measurement: the limit weighs the frictionless states by their
    tangential thickness, so it may differ (p < P_VALUE_MIN) or not."""
    claim = "beyond the paper: friction's limit μ -> 0+ against the frictionless ensemble"
    measure = "χ² of G at a tiny μ against μ = 0 over every grain, and the exact G on layer 1 of a tiny packing"
    entries = friction_width.get("limit", [])
    if not entries:
        return Finding(claim, measure, "", "needs figures.fig10.limit (config/friction.yaml)", "not run")
    parts, notes = [], []
    for e in entries:
        ex = e["exact"]
        small, zero = ex["layer_1_G"][f"{e['mu']:g}"], ex["layer_1_G"]["0"]
        exact = ("the same" if np.allclose(small, zero, atol=1e-4)
                 else f"{', '.join(f'{g:.4f}' for g in small)} against {', '.join(f'{g:.4f}' for g in zero)}")
        parts.append(f"{e['regime']}, N={e['N']}, μ={e['mu']:g}: χ²/dof = {e['chi2']:.1f}/{e['dof']} "
                     f"(p = {e['p_value']:.2g}), largest {e['largest_z']:.1f}σ at (i, j) = {tuple(e['largest_at'])}; "
                     f"exact N={ex['N']}, P={ex['P']}, p1={ex['p1']:g}, p2={ex['p2']:g}, F={ex['F']:g}: {exact}")
        notes.append(f"{e['regime']}: {'differs' if e['p_value'] < P_VALUE_MIN else 'the same within errors'}")
    converged = all(e["converged"] for e in entries)
    return Finding(claim, measure, "; ".join(parts), ", ".join(" against ".join(e["cases"]) for e in entries),
                   "measured" + ("" if converged else " (unconverged inputs)"), "; ".join(notes))


def findings(fig3: list[xr.Dataset], fig4: list[xr.Dataset], fig6: list[xr.Dataset], collapse: dict,
             profile_F_over_p: float, width: tuple[xr.Dataset, xr.Dataset] | None = None,
             penetration: dict | None = None, force_distribution: dict | None = None,
             friction_width: dict | None = None) -> list[dict]:
    """Every row of the findings page, in the paper's order."""
    used = [ds for ds in fig3 if int(ds.attrs["N"]) in collapse["N"]]
    largest = max(used, key=lambda d: int(d.attrs["N"]))
    rows = [double_peak(largest), central_peak_with_depth(largest), bottom_central_maximum(largest),
            interior_one_over_N(collapse, fig3), edge_N_independent(collapse, fig3),
            edge_above_interior(collapse, fig3), edge_extrapolates(collapse, fig3),
            independent_of_walls(fig6), wall_asymmetry(fig6), pressure_N_independent(fig4, profile_F_over_p),
            width_independent(*(width or (None, None))), peaks_penetrate_deeper(fig4), load_to_the_boundary(fig6)]
    if penetration is not None:
        rows += [penetration_length(penetration), peak_width_growth(penetration)]
    if force_distribution is not None:
        rows.append(force_tail(force_distribution))
    if friction_width is not None:
        rows += [f(friction_width, regime) for regime in ("p2 = 0", "pressure")
                 for f in (friction_widening, friction_collapse)]
        rows.append(friction_limit(friction_width))
    return [asdict(r) for r in rows]


def findings_markdown(rows: list[dict], header: str) -> str:
    """The findings page: one table row per claim."""
    lines = [header, "", "| claim | measure | value | case | verdict |", "|---|---|---|---|---|"]
    def cell(text: str) -> str:
        return str(text).replace("|", "\\|")   # |x| would split the table's cells

    for r in rows:
        note = f" ({r['note']})" if r["note"] else ""
        lines.append(f"| {cell(r['claim'])} | {cell(r['measure'] + note)} | {cell(r['value'])} | {cell(r['case'])} "
                     f"| **{cell(r['verdict'])}** |")
    return "\n".join(lines) + "\n"
