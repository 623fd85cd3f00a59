"""The paper's figures, one function each. They read datasets and never sample.

Each function is named after its entry in `figure_registry` and takes keyword
arguments: `stem` (the output path without extension; stem.pdf and stem.png are written),
and, as its entry asks, `responses` (response datasets), `state` (one sampled state),
`collapse` (the collapse result) and its configured parameters.

A case whose chains have not converged is still drawn, but with hollow markers and
'NOT CONVERGED' in its legend entry: never silently (the merge has already warned).
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from .analysis import (  # noqa: E402
    CENTRE_FROM_LAYER,
    centre_series,
    edge_series,
    force_source,
    interior_profile,
    richest_N,
    row_profile,
)
from .case import Case  # noqa: E402
from .geometry import SQRT3, Packing, layer_at  # noqa: E402
from .io import atomic_file  # noqa: E402

plt.rcParams.update({"font.size": 9, "axes.grid": True, "grid.alpha": 0.3, "savefig.dpi": 150,
                     "pdf.fonttype": 42, "svg.hashsalt": "hexresponse", "path.simplify": False})
METADATA = {"pdf": {"CreationDate": None, "ModDate": None, "Producer": "hexresponse"},
            "png": {"Software": "hexresponse"}}


def save(fig, stem) -> None:
    """Write stem.pdf and stem.png atomically (temporary file, then rename)."""
    stem = Path(stem)
    for ext in ("pdf", "png"):
        with atomic_file(stem.with_suffix(f".{ext}"), suffix=f".{ext}") as tmp:
            fig.savefig(tmp, format=ext, metadata=METADATA[ext], bbox_inches="tight")
    plt.close(fig)


def _style(ds: xr.Dataset, label: str, color) -> tuple[dict, str]:
    """Filled markers for a converged case; hollow, dotted and labelled otherwise."""
    ok = bool(int(ds.attrs.get("converged", 1)))
    style = dict(color=color, marker="o", ms=3.5, capsize=2, lw=1,
                 mfc=color if ok else "none", ls="-" if ok else ":")
    return style, label if ok else f"{label} (NOT CONVERGED)"


def _beta(beta: float, err: float) -> str:
    """A legend's width exponent, or that none was fitted (too few layers with a width)."""
    return f"β = {beta:.2f} ± {err:.2f}" if np.isfinite(beta) else "no β"


def _colours(n):
    return plt.cm.viridis(np.linspace(0.0, 0.85, max(n, 1)))


# --- Fig 1 -----------------------------------------------------------------------------
def fig1_model(state: xr.Dataset, stem) -> None:
    """The packing, its loads, and one sampled state with line width proportional to force."""
    case = Case.from_attrs(state.attrs)
    pk, f = case.packing, state["f"].values
    fig, ax = plt.subplots(figsize=(7, 7 * (pk.N + 2) * SQRT3 / 2 / (pk.P + 3)))
    ax.grid(False)
    for g in range(pk.n_grains):
        ax.add_patch(plt.Circle((pk.X[g], pk.y[g]), 0.5, fill=False, lw=0.4, color="0.6"))
    fmax = max(float(np.max(f[: len(pk.contacts)])), 1e-12)
    for c, (a, b) in enumerate(pk.contacts):
        if f[c] > 1e-9 * fmax:
            ax.plot([pk.X[a], pk.X[b]], [pk.y[a], pk.y[b]], color="k", lw=4.0 * f[c] / fmax, solid_capstyle="round")
    top, bottom = 0.7, -pk.N * SQRT3 / 2 - 0.7
    ax.annotate("", xy=(pk.X0, 0.5), xytext=(pk.X0, 2.2), arrowprops=dict(arrowstyle="-|>", color="C3", lw=2))
    ax.text(pk.X0 + 0.3, 1.6, "F", color="C3", fontsize=12)
    if case.p2 > 0:
        for j in range(pk.P):
            ax.annotate("", xy=(j, 0.5), xytext=(j, 1.2), arrowprops=dict(arrowstyle="-|>", color="C0", lw=0.8))
        ax.text(-1.0, 1.0, "$p_2$", color="C0")
    ax.plot([-0.5 - 0.3] * 2, [top, bottom], color="C0", lw=3)
    ax.text(-2.3, bottom / 2, "$p_1$\n→", color="C0", ha="center")
    right = pk.P - 0.5 + 0.3
    ax.plot([right] * 2, [top, bottom], color="0.3" if case.right_wall == "rigid" else "C0", lw=3)
    ax.text(right + 0.4, bottom / 2, "rigid" if case.right_wall == "rigid" else "←\n$p_1$", ha="left")
    ax.plot([-1, pk.P], [bottom + 0.2] * 2, color="0.3", lw=3)
    ax.set_aspect("equal")
    ax.set_xlim(-3, pk.P + 2)
    ax.set_ylim(bottom - 0.5, 2.6)
    ax.set_axis_off()
    ax.set_title(f"Fig. 1: N = {pk.N}, P = {pk.P}, $p_1$ = {case.p1:g}, $p_2$ = {case.p2:g}, F = {case.F:g}; "
                 "one sampled state, line width ∝ contact force")
    save(fig, stem)


# --- Fig 2 -----------------------------------------------------------------------------
def fig2_grain_forces(stem) -> None:
    """Forces on grain (i, j): (a) top layer, (b) bulk, (c) bottom layer."""
    fig, axes = plt.subplots(1, 3, figsize=(8, 3))
    directions = {"F1": (-0.5, SQRT3 / 2), "F2": (0.5, SQRT3 / 2), "F3": (-1, 0), "F4": (1, 0),
                  "F5": (-0.5, -SQRT3 / 2), "F6": (0.5, -SQRT3 / 2)}
    panels = [("(a) i = 0", ["F3", "F4", "F5", "F6"], "top"), ("(b) 0 < i < N", list(directions), None),
              ("(c) i = N", ["F1", "F2", "F3", "F4"], "floor")]
    for ax, (title, labels, extra) in zip(axes, panels):
        ax.grid(False)
        ax.add_patch(plt.Circle((0, 0), 0.5, fill=False, lw=1.2))
        for name in labels:
            dx, dy = directions[name]
            # forces are compressive: drawn pointing into the grain from its contact
            ax.annotate("", xy=(0.5 * dx, 0.5 * dy), xytext=(1.1 * dx, 1.1 * dy),
                        arrowprops=dict(arrowstyle="-|>", lw=1.2, color="C0"))
            ax.text(1.3 * dx, 1.3 * dy, f"$F_{name[1]}^{{(i,j)}}$", ha="center", va="center")
        if extra == "top":
            ax.annotate("", xy=(0, 0.5), xytext=(0, 1.2), arrowprops=dict(arrowstyle="-|>", lw=1.5, color="C3"))
            ax.text(0.1, 1.3, r"$W_{ext}^{(j)} = p_2 + \delta_{j,j_0} F$", color="C3", ha="center")
        if extra == "floor":
            ax.annotate("", xy=(0, -0.5), xytext=(0, -1.2), arrowprops=dict(arrowstyle="-|>", lw=1.5, color="C2"))
            ax.text(0.1, -1.4, r"$W_{N,j}$ (floor)", color="C2", ha="center")
        ax.set_xlim(-1.7, 1.7)
        ax.set_ylim(-1.7, 1.7)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(title)
    fig.suptitle(r"Fig. 2: forces on grain (i, j); $F_m^{(i,j)} \geq 0$")
    save(fig, stem)


# --- Fig 3 -----------------------------------------------------------------------------
def fig3a_interior_scaling(responses: list[xr.Dataset], depths, stem) -> None:
    """N G(x, z) against x inside the triangle, at two depths, for every N."""
    responses = sorted(responses, key=lambda d: int(d.attrs["N"]))
    fig, axes = plt.subplots(1, len(depths), figsize=(3.6 * len(depths), 3.2), squeeze=False)
    for ax, z in zip(axes[0], depths):
        for ds, color in zip(responses, _colours(len(responses))):
            N = int(ds.attrs["N"])
            i = layer_at(z, N)
            if i is None:
                continue
            x, G, err = interior_profile(ds, i)
            style, label = _style(ds, f"N = {N}", color)
            ax.errorbar(x, N * G, yerr=N * err, label=label, **style)
        ax.set_xlabel("x = (X − X$_0$)/N")
        ax.set_ylabel("N G(x, z)")
        ax.set_title(f"z = {z:g}, |x| < z/2")
        ax.legend(fontsize=7)
    fig.suptitle(r"Fig. 3(a): interior scaling, $p_2 = 0$")
    fig.tight_layout()
    save(fig, stem)


def fig3b_edge_collapse(responses: list[xr.Dataset], collapse: dict, stem) -> None:
    """G on the lattice direction x = z/2 against z, every N, with the h(z) + c(z)/N fit."""
    responses = sorted(responses, key=lambda d: int(d.attrs["N"]))
    fig, ax = plt.subplots(figsize=(4.5, 3.4))
    for ds, color in zip(responses, _colours(len(responses))):
        _, z, G, err = edge_series(ds, "right")
        style, label = _style(ds, f"N = {int(ds.attrs['N'])}", color)
        ax.errorbar(z, G, yerr=err, label=label, **style)
    edge = collapse["edge"]
    z, h, h_err = map(np.array, (edge["curve"]["z"], edge["curve"]["h"], edge["curve"]["h_err"]))
    ax.fill_between(z, h - h_err, h + h_err, color="C3", alpha=0.25, lw=0)
    ax.plot(z, h, color="C3", lw=1.5, label=f"h(z), N → ∞ (fit {edge['preferred']})")
    b = edge["power_law"]
    ax.set_title(f"Fig. 3(b): edge, $p_2 = 0$; fit $N^{{-b}}$: b = {b['b']:.3f} ± {b['b_err']:.3f}", fontsize=8)
    ax.set_xlabel("z = i/N")
    ax.set_ylabel("G(x = z/2, z)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    save(fig, stem)


# --- Fig 5 -----------------------------------------------------------------------------
def fig5_thermodynamic_limit(responses: list[xr.Dataset], collapse: dict, stem) -> None:
    """(a) The edge h(z) = lim G on the lattice direction, with its band, over the edge data of
    every N and the centre line's G (dashed); (b) the centre line's N G against z."""
    responses = sorted(responses, key=lambda d: int(d.attrs["N"]))
    used = set(collapse["N"])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.6, 3.5))
    for ds, color in zip(responses, _colours(len(responses))):
        N = int(ds.attrs["N"])
        style, label = _style(ds, f"N = {N}" + ("" if N in used else ", not fitted"), color)
        _, z, G, err = edge_series(ds, "right")
        ax.errorbar(z, G, yerr=err, label=label, **style)
        zc, Gc, errc = (a[CENTRE_FROM_LAYER - 1:] for a in centre_series(ds))
        ax.plot(zc, Gc, color=color, ls="--", lw=0.8)
        bx.errorbar(zc, N * Gc, yerr=N * errc, label=label, **style)
    edge = collapse["edge"]
    z, h, h_err = map(np.array, (edge["curve"]["z"], edge["curve"]["h"], edge["curve"]["h_err"]))
    ax.fill_between(z, h - h_err, h + h_err, color="C3", alpha=0.3, lw=0)
    ax.plot(z, h, color="C3", lw=1.5, marker="s", ms=3, label=f"h(z), N → ∞ ({edge['preferred']})")
    ax.set_xlabel("z = i/N")
    ax.set_ylabel("G: edge x = z/2 (solid), centre x = 0 (dashed)")
    ax.set_yscale("log")
    ax.legend(fontsize=6)
    it = collapse["interior"]
    ax.set_title(f"(a) edge limit; interior a = {it['a']:.3f} ± {it['a_err']:.3f} ({it['preferred']})", fontsize=8)
    bx.set_xlabel("z = i/N")
    bx.set_ylabel("N G(x = 0, z)")
    bx.set_title(f"(b) the centre line collapses as 1/N (layers >= {CENTRE_FROM_LAYER})", fontsize=8)
    fig.suptitle(r"Fig. 5: the thermodynamic limit, $p_2 = 0$")
    fig.tight_layout()
    save(fig, stem)


# --- Fig 4 -----------------------------------------------------------------------------
def fig4a_profiles(responses: list[xr.Dataset], layers, stem) -> None:
    """G(i, j) against X − X0 at four depths i, for every N (F/p = 10)."""
    responses = sorted(responses, key=lambda d: int(d.attrs["N"]))
    fig, axes = plt.subplots(1, len(layers), figsize=(2.9 * len(layers), 3.0), squeeze=False, sharey=True)
    for ax, i in zip(axes[0], layers):
        for ds, color in zip(responses, _colours(len(responses))):
            N = int(ds.attrs["N"])
            if i > N:
                continue
            X = ds.X.values[i] - float(ds.attrs["X0"])
            ok = np.isfinite(X) & (np.abs(X) <= i + 3)
            style, label = _style(ds, f"N = {N}", color)
            ax.errorbar(X[ok], ds.G.values[i][ok], yerr=ds.G_err.values[i][ok], label=label, **style)
        ax.set_title(f"i = {i}")
        ax.set_xlabel("X − X$_0$")
    axes[0][0].set_ylabel("G(i, j)")
    axes[0][0].legend(fontsize=7)
    F, p = float(responses[0].attrs["F"]), float(responses[0].attrs["p1"])
    fig.suptitle(f"Fig. 4(a): $p_1 = p_2 = p$ = {p:g}, F/p = {F / p:g}")
    fig.tight_layout()
    save(fig, stem)


def fig4b_lattice_direction(responses: list[xr.Dataset], stem) -> None:
    """G on the left lattice direction against i, for every F/p and N."""
    ratios = sorted({float(ds.attrs["F"]) / float(ds.attrs["p1"]) for ds in responses})
    Ns = sorted({int(ds.attrs["N"]) for ds in responses})
    markers = dict(zip(Ns, "osD^v"))
    fig, ax = plt.subplots(figsize=(4.8, 3.6))
    for ratio, color in zip(ratios, _colours(len(ratios))):
        for ds in sorted(responses, key=lambda d: int(d.attrs["N"])):
            if abs(float(ds.attrs["F"]) / float(ds.attrs["p1"]) - ratio) > 1e-9:
                continue
            N = int(ds.attrs["N"])
            i, _, G, err = edge_series(ds, "left")
            style, label = _style(ds, f"F/p = {ratio:g}, N = {N}", color)
            style["marker"] = markers[N]
            ax.errorbar(i, G, yerr=err, label=label, **style)
    ax.set_xlabel("i")
    ax.set_ylabel("G(i, j$_0$ − i/2)   (left lattice direction)")
    ax.axhline(0, color="0.5", lw=0.6)  # linear axis: a negative G must stay visible
    ax.set_title("Fig. 4(b): $p_1 = p_2 = p$")
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    save(fig, stem)


# --- Fig 6 -----------------------------------------------------------------------------
def _regime(ds: xr.Dataset) -> str:
    F, p1, p2 = (float(ds.attrs[k]) for k in ("F", "p1", "p2"))
    return f"$p_2$ = 0, F/$p_1$ = {F / p1:g}" if p2 == 0 else f"$p_1 = p_2$, F/p = {F / p1:g}"


def fig6_boundary_conditions(responses: list[xr.Dataset], stem) -> None:
    """Rigid against piston right wall, one column per regime: (top) G across the layer at
    z = 1/2; (bottom) G along the left and right lattice directions against depth."""
    regimes = {}
    for ds in responses:
        regimes.setdefault(_regime(ds), {})[ds.attrs["right_wall"]] = ds
    order = sorted(regimes, key=lambda r: (r.startswith("$p_1"), r))
    fig, axes = plt.subplots(2, len(order), figsize=(3.4 * len(order), 5.6), squeeze=False)
    walls = {"rigid": "C0", "piston": "C3"}
    for col, regime in enumerate(order):
        top, bottom = axes[0][col], axes[1][col]
        for wall, ds in sorted(regimes[regime].items()):
            color = walls[wall]
            N = int(ds.attrs["N"])
            i = N // 2
            X = ds.X.values[i] - float(ds.attrs["X0"])
            ok = np.isfinite(X) & (np.abs(X) <= i / 2 + 3)
            style, label = _style(ds, wall, color)
            top.errorbar(X[ok], ds.G.values[i][ok], yerr=ds.G_err.values[i][ok], label=label, **style)
            for side, ls in (("left", "-"), ("right", "--")):
                layers, _, G, err = edge_series(ds, side)
                style, label = _style(ds, f"{wall}, {side} direction", color)
                style["ls"] = ls if style["ls"] == "-" else ":"
                bottom.errorbar(layers, G, yerr=err, label=label, **style)
            top.set_title(f"{regime}, N = {N}", fontsize=8)
        for X in (-i / 2, i / 2):
            top.axvline(X, color="0.5", lw=0.6, ls=":")
        top.set_xlabel(f"X − X$_0$ at i = {i} (z = 1/2)")
        bottom.set_xlabel("i")
        bottom.set_yscale("log")
        top.legend(fontsize=6)
        bottom.legend(fontsize=6)
    axes[0][0].set_ylabel("G(i, j)")
    axes[1][0].set_ylabel("G on the lattice directions")
    fig.suptitle("Fig. 6: boundary conditions, rigid against piston right wall")
    fig.tight_layout()
    save(fig, stem)


# --- Fig 7 -----------------------------------------------------------------------------
def _decay_scale(decay: dict) -> tuple[str, float, float]:
    """The preferred decay model's length l (or exponent c) and its error."""
    fit = decay["fits"][decay["preferred"]]
    name = "l" if "l" in fit else "c"
    return name, fit[name], fit[f"{name}_err"]


def fig7_penetration(penetration: dict, stem) -> None:
    """(a) The decay length l of G on the lattice directions against F/p, per N and side;
    (b) the peak's width in grains against depth, per F/p, at the largest N with every ratio."""
    cases = penetration["cases"]
    Ns = sorted({c["N"] for c in cases})
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.6, 3.5))
    for N, color in zip(Ns, _colours(len(Ns))):
        for side, marker in (("left", "o"), ("right", "s")):
            rows = [(c["F_over_p"], *_decay_scale(c["sides"][side]["decay"]), c["converged"]) for c in cases
                    if c["N"] == N and c["sides"][side]["decay"]["preferred"]]
            rows = [r for r in rows if r[1] == "l"]
            if not rows:
                continue
            ok = all(r[4] for r in rows)
            F, _, l, err, _ = zip(*rows)
            ax.errorbar(F, l, yerr=err, color=color, marker=marker, ms=4, capsize=2, lw=1, ls="-" if ok else ":",
                        mfc=color if ok else "none",
                        label=f"N = {N}, {side}" + ("" if ok else " (NOT CONVERGED)"))
    ax.set_xlabel("F/p")
    ax.set_ylabel("decay length l (layers)")
    ax.set_title("(a) G on a lattice direction ~ A exp(−i/l) + B", fontsize=8)
    ax.legend(fontsize=6, ncol=2)
    N = richest_N((c["N"], c["F_over_p"]) for c in cases)
    ratios = sorted({c["F_over_p"] for c in cases if c["N"] == N})
    for ratio, color in zip(ratios, _colours(len(ratios))):
        c = next(c for c in cases if c["N"] == N and c["F_over_p"] == ratio)
        for side, ls in (("left", "-"), ("right", "--")):
            w = c["sides"][side]["width"]
            if not w["i"]:
                continue
            label = f"F/p = {ratio:g}, {side}: {_beta(w['beta'], w['beta_err'])}"
            bx.errorbar(w["i"], w["width"], yerr=w["err"], color=color, ls=ls if c["converged"] else ":", marker="o",
                        ms=3, capsize=2, lw=1, mfc=color if c["converged"] else "none",
                        label=label + ("" if c["converged"] else " (NOT CONVERGED)"))
    i = np.arange(2, N + 1)
    bx.plot(i, 0.5 * np.sqrt(i / i[0]), color="0.6", lw=0.8, ls=":", label="∝ √i (diffusive)")
    bx.set_xlabel("i")
    bx.set_ylabel("peak width (grains)")
    bx.set_title(f"(b) width while the direction is a peak, N = {N}", fontsize=8)
    bx.legend(fontsize=6)
    fig.suptitle("Fig. 7: how deep and how wide the peaks go, $p_1 = p_2 = p$")
    fig.tight_layout()
    save(fig, stem)


# --- Fig 8 -----------------------------------------------------------------------------
def _force_panel(ax, ds: xr.Dataset, name: str, fit: dict, color, label: str) -> None:
    f = ds["f"].values
    source = force_source(ds, name)
    P, err = ds[source].sel(force_class=name).values, ds[f"{source}_err"].sel(force_class=name).values
    style, label = _style(ds, label, color)
    shown = np.isfinite(P) & (P > 0)
    ax.errorbar(f[shown], P[shown], yerr=err[shown], **{**style, "ms": 2.5, "ls": "none"}, label=label)
    if np.isfinite(fit["alpha"]) and fit["adequate"]:
        x = np.linspace(fit["f_min"], fit["f_max"], 50)
        ax.plot(x, fit["a"] * np.exp(-fit["c"] * x ** fit["alpha"]), color=color, lw=1,
                label=f"α = {fit['alpha']:.2f} ± {fit['alpha_err']:.2f}")
    elif np.isfinite(fit["alpha"]):
        ax.plot([], [], color=color, lw=0, label=f"no a exp(−c f^α) tail (χ²/dof {fit['chi2_dof']:.0f})")


def fig8_force_distribution(responses: list[xr.Dataset], force_distribution: dict, stem) -> None:
    """(a) P(f/<f>) in the bulk (from the baseline chains) on a log axis for each p1/p2, with the
    tail fits a exp(-c f^alpha) over the trusted bins; (b) the isotropic case's contact classes:
    near the load (loaded chains) and the bulk by orientation (baseline)."""
    fits = {c["case"]: c["classes"] for c in force_distribution["cases"]}
    responses = sorted(responses, key=lambda d: float(d.attrs["p1"]) / float(d.attrs["p2"]))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.6, 3.5), sharey=True)
    for ds, color in zip(responses, _colours(len(responses))):
        ratio = float(ds.attrs["p1"]) / float(ds.attrs["p2"])
        _force_panel(ax, ds, "bulk", fits[Case.from_attrs(ds.attrs).name]["bulk"], color, f"$p_1/p_2$ = {ratio:g}")
    iso = min(responses, key=lambda d: abs(np.log(float(d.attrs["p1"]) / float(d.attrs["p2"]))))
    classes = ("near_load", "bulk_horizontal", "bulk_down_left", "bulk_down_right")
    for name, color in zip(classes, ("C3", "C0", "C1", "C2")):
        _force_panel(bx, iso, name, fits[Case.from_attrs(iso.attrs).name][name], color, name.replace("_", " "))
    def measured(ds, name):
        return bool(np.isfinite(ds[force_source(ds, name)].sel(force_class=name).values).any())

    empty = {ax: not any(measured(ds, "bulk") for ds in responses),
             bx: not any(measured(iso, name) for name in classes)}
    for axis in (ax, bx):
        if empty[axis]:
            axis.text(0.5, 0.5, "no contacts in these classes at this size", transform=axis.transAxes,
                      ha="center", fontsize=8)
        axis.set_yscale("log")
        axis.set_xlabel("f / <f>")
        axis.legend(fontsize=6)
    ax.set_ylabel("P(f / <f>)")
    ax.set_title("(a) bulk (baseline F = 0 chains), per stress ratio", fontsize=8)
    bx.set_title(f"(b) contact classes, $p_1/p_2$ = {float(iso.attrs['p1']) / float(iso.attrs['p2']):g}", fontsize=8)
    fig.suptitle(f"Fig. 8: contact-force distribution, N = {int(responses[0].attrs['N'])}, "
                 f"F/$p_2$ = {float(responses[0].attrs['F']) / float(responses[0].attrs['p2']):g}")
    fig.tight_layout()
    save(fig, stem)


def geometry_sketch(packing: Packing, stem) -> None:
    """docs/ drawing: grain labels (i, j), contacts, walls and F1..F6 on one bulk grain."""
    pk = packing
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    ax.grid(False)
    for g in range(pk.n_grains):
        ax.add_patch(plt.Circle((pk.X[g], pk.y[g]), 0.5, fill=False, lw=0.6, color="0.5"))
        ax.text(pk.X[g], pk.y[g], f"{pk.layer_of[g]},{pk.column_of[g]}", ha="center", va="center", fontsize=6)
    for (a, b) in pk.contacts:
        ax.plot([pk.X[a], pk.X[b]], [pk.y[a], pk.y[b]], color="C0", lw=0.5, alpha=0.5)
    g = pk.grain_index(2, 2)
    for k, name in enumerate(("F1", "F2", "F3", "F4", "F5", "F6")):
        h = pk.neighbours[g, k]
        mid = ((pk.X[g] + pk.X[h]) / 2, (pk.y[g] + pk.y[h]) / 2)
        ax.text(*mid, name, color="C3", fontsize=7, ha="center", va="center",
                bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none"))
    bottom = -pk.N * SQRT3 / 2 - 0.6
    ax.plot([-0.75] * 2, [0.6, bottom], color="C0", lw=3)
    ax.text(-1.0, bottom / 2, "piston $p_1$", rotation=90, ha="right", va="center", fontsize=7)
    ax.plot([pk.P - 0.25] * 2, [0.6, bottom], color="0.3", lw=3)
    ax.text(pk.P, bottom / 2, "rigid or piston", rotation=90, ha="left", va="center", fontsize=7)
    ax.plot([-0.75, pk.P - 0.25], [bottom] * 2, color="0.3", lw=3)
    ax.annotate("", xy=(pk.X0, 0.5), xytext=(pk.X0, 1.4), arrowprops=dict(arrowstyle="-|>", color="C3"))
    ax.text(pk.X0 + 0.2, 1.2, "$p_2 + F$", color="C3", fontsize=7)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_xlim(-1.6, pk.P + 0.8)
    ax.set_ylim(bottom - 0.4, 1.6)
    ax.set_title(f"N = {pk.N}, P = {pk.P}: layers i = 0..N, grains labelled i,j", fontsize=8)
    save(fig, stem)


def _against_mu(ax, cases: list[dict], key: str, mu: np.ndarray, converged: np.ndarray, color: str,
                label: str) -> None:
    """cases' `key` (with its `key`_err) against mu: one line with error bars, the marker of each
    case filled where it converged and hollow where it did not."""
    value = np.array([c[key] for c in cases], float)
    ax.errorbar(mu, value, yerr=[c[f"{key}_err"] for c in cases], color=color, marker="o", ms=3.5, capsize=2,
                lw=1, label=label)
    ax.plot(mu[~converged], value[~converged], "o", ms=3.5, color=color, mfc="white", zorder=3)


def fig9_friction(responses: list[xr.Dataset], friction: dict, stem) -> None:
    """Friction, one row per regime (p2 = 0; pressure): G across the layers z = 1/4, 1/2 and 3/4
    for each mu, and at z = 1/2 against mu the peak width (grains) and G on the lattice
    directions and on the centre line."""
    rows = {c["case"]: c for c in friction["cases"]}
    regimes = ("p2 = 0", "pressure")
    fig, axes = plt.subplots(2, 4, figsize=(11.5, 5.6))
    for r, regime in enumerate(regimes):
        group = sorted((ds for ds in responses if rows[Case.from_attrs(ds.attrs).name]["regime"] == regime),
                       key=lambda d: float(d.attrs.get("mu", 0.0)))
        colours = _colours(len(group))
        for k, z in enumerate((0.25, 0.5, 0.75)):
            ax = axes[r, k]
            for ds, color in zip(group, colours):
                N = int(ds.attrs["N"])
                i = layer_at(z, N)
                style, label = _style(ds, f"μ = {float(ds.attrs.get('mu', 0.0)):g}", color)
                X, G, err = row_profile(ds, i)
                ax.errorbar(X / N, G, yerr=err, label=label, **{**style, "ms": 2.5})
            ax.set_title(f"{regime}: z = {z:g}", fontsize=8)
            ax.set_xlabel("x = (X − X0)/N")
            if k == 0:
                ax.set_ylabel("G")
        ax = axes[r, 3]
        cases = [rows[Case.from_attrs(ds.attrs).name] for ds in group]
        mu = np.array([c["mu"] for c in cases])
        converged = np.array([bool(c["converged"]) for c in cases])
        ax.set_xlabel("μ")
        ax.set_ylabel("G at z = 1/2")
        _against_mu(ax, cases, "edge", mu, converged, "C0", "G on the lattice directions")
        _against_mu(ax, cases, "centre", mu, converged, "C2", "G on the centre line")
        twin = ax.twinx()
        _against_mu(twin, cases, "width", mu, converged, "C3", "peak width (grains)")
        twin.set_ylabel("peak width (grains)", color="C3")
        twin.grid(False)
        handles = ax.get_legend_handles_labels()[0] + twin.get_legend_handles_labels()[0]
        unconverged = ", ".join(f"{m:g}" for m in mu[~converged])
        title = f"NOT CONVERGED (hollow): μ = {unconverged}" if unconverged else None
        ax.legend(handles, [h.get_label() for h in handles], fontsize=6, title=title, title_fontsize=6)
        ax.set_title(f"{regime}: against μ, z = 1/2", fontsize=8)
    axes[0, 0].legend(fontsize=6)
    axes[1, 0].legend(fontsize=6)
    N = int(responses[0].attrs["N"])
    fig.suptitle(f"Fig. 9: does friction broaden the peaks? N = {N}, rigid wall (walls and floor frictionless)")
    fig.tight_layout()
    save(fig, stem)



# --- Fig 10 ----------------------------------------------------------------------------
def fig10_friction_width(responses: list[xr.Dataset], friction_width: dict, stem) -> None:
    """How friction's response widens with depth, one panel per regime: the row width sigma(i)
    (`analysis.response_width`) against the layer i, log-log, for every mu at the largest N,
    with slopes 1/2 (diffusive) and 1 (elastic, or two propagating peaks) drawn; and sigma/N
    against z = i/N for every N and mu (a collapse puts the N on one curve)."""
    cases = friction_width["cases"]
    regimes = ("p2 = 0", "pressure")
    fig, axes = plt.subplots(2, 2, figsize=(9.5, 7.2))
    for r, regime in enumerate(regimes):
        mine = [c for c in cases if c["regime"] == regime]
        if not mine:
            for ax in axes[r]:
                ax.set_visible(False)
            continue
        N_max = max(c["N"] for c in mine)
        mus = sorted({c["mu"] for c in mine})
        colours = dict(zip(mus, _colours(len(mus))))
        ax = axes[r, 0]
        for c in (c for c in mine if c["N"] == N_max):
            i, w, e = np.array(c["layers"]), np.array(c["width"]), np.array(c["width_err"])
            ok = bool(c["converged"])
            label = f"μ = {c['mu']:g}: {_beta(c['beta'], c['beta_err'])}" + ("" if ok else " (NOT CONVERGED)")
            ax.errorbar(i, w, yerr=e, color=colours[c["mu"]], marker="o", ms=3, lw=1, capsize=1.5,
                        mfc=colours[c["mu"]] if ok else "none", ls="-" if ok else ":", label=label)
        i_ref = np.array([2.0, float(N_max)])
        # the reference slopes end at the widest width (a case may have none: `response_width`)
        top = max((max(c["width"]) for c in mine if c["N"] == N_max and c["width"]), default=1.0)
        for slope, style in ((0.5, "--"), (1.0, "-.")):
            ax.plot(i_ref, top * (i_ref / N_max) ** slope, "k" + style, lw=0.8, label=f"slope {slope:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("layer i")
        ax.set_ylabel("width σ (grains)")
        ax.set_title(f"{regime}: N = {N_max}", fontsize=9)
        ax.legend(fontsize=6)
        ax = axes[r, 1]
        markers = dict(zip(sorted({c["N"] for c in mine}), "osD^v"))
        for c in mine:
            i, w, e = np.array(c["layers"]), np.array(c["width"]), np.array(c["width_err"])
            ax.errorbar(i / c["N"], w / c["N"], yerr=e / c["N"], color=colours[c["mu"]], marker=markers[c["N"]],
                        ms=2.5, lw=0.8, capsize=1, ls="-", mfc=colours[c["mu"]] if c["converged"] else "none",
                        label=f"N = {c['N']}, μ = {c['mu']:g}")
        ax.set_xlabel("z = i/N")
        ax.set_ylabel("σ / N")
        ax.set_title(f"{regime}: collapse at fixed z", fontsize=9)
        ax.legend(fontsize=5, ncol=2)
    fig.suptitle("Fig. 10: the response's width against depth, with friction (rigid wall)")
    fig.tight_layout()
    save(fig, stem)
