"""A packing's setup: what every chain of it needs before its first sweep, computed once
(the hull and, for hit-and-run, the direction set) and stored as numpy .npz."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..case import Case
from ..cost import SIDEWAYS_FLOW_LAYERS
from ..feasibility import Hull, analyse
from ..io import atomic_file, check_version, reading
from ..layout import FORMAT_VERSION
from .base import SamplerError
from .directions import (
    FLOW_FRAME_SCALES,
    FLOW_RATES,
    WALL_FLOW,
    DirectionSet,
    direction_set,
    frictional_direction_set,
)


@dataclass
class Setup:
    """The hull and, for hitandrun, the direction set (about 10 CPU s at N = 40 under pressure)."""

    hull: Hull
    directions: DirectionSet | None = None


def shares_directions(case: Case, sampler: str, options: dict | None = None) -> bool:
    """Whether `case` may take its direction set from another packing of the same geometry:
    the frictionless set depends on the equilibrium matrix A and on which forces can be
    positive, not on the loads, so every F of one (N, P, p1, p2, wall) has the same set
    wherever the same forces can be positive (`prepare` checks that)."""
    return sampler == "hitandrun" and not case.mu and not options


def prepare(case: Case, sampler: str, options: dict | None = None, shared: Setup | None = None) -> Setup:
    """The setup of `case` for `sampler`: the hull and, for hit-and-run, the direction set.

    Parameters
    ----------
    case : Case
    sampler : str
        One of `SAMPLERS`.
    options : dict, optional
        The hit-and-run directions, for the benchmarks to measure each kind's gain: rates (the
        moves per direction per sweep by group); flow (the billiard's time per
        sweep and persistence), frame_scales (the length of each kind's rows in its frame),
        with_v_modes, with_local_modes and with_strip_modes (without friction); with friction
        with_global_modes and with_exchange_modes, and sideways_flow_layers, the flow's layer
        limit where the contacts slide (`cost.frictional_flows`; the pipeline's setting).
    shared : Setup, optional
        The setup of another load on the same geometry. It lends its direction set where
        `shares_directions` allows and the same forces can be positive (the V modes are most of
        a setup's time); the result is the same, bit for bit.

    Returns
    -------
    Setup
    """
    hull = analyse(case.system)
    directions = None
    options = options or {}
    if (shared is not None and shared.directions is not None and shares_directions(case, sampler, options)
            and np.array_equal(shared.hull.positive, hull.positive)):
        return Setup(hull, shared.directions)
    if sampler == "hitandrun" and case.mu:
        directions = frictional_direction_set(hull, options.get("with_global_modes", True),
                                              rates=options.get("rates"),
                                              with_exchange_modes=options.get("with_exchange_modes"),
                                              flow=options.get("flow"),
                                              sideways_flow_layers=options.get("sideways_flow_layers",
                                                                               SIDEWAYS_FLOW_LAYERS))
    elif sampler == "hitandrun":
        directions = direction_set(hull, options.get("with_v_modes", True), options.get("with_local_modes", True),
                                   options.get("with_strip_modes", True), options.get("rates", FLOW_RATES),
                                   options.get("flow", WALL_FLOW), options.get("frame_scales", FLOW_FRAME_SCALES))
    return Setup(hull, directions)


def save_setup(setup: Setup, path) -> None:
    """Write the setup atomically."""
    arrays = {"positive": setup.hull.positive, "interior": setup.hull.interior, "margin": setup.hull.margin,
              "format_version": FORMAT_VERSION}
    d = setup.directions
    if d is not None:
        arrays.update(indptr=d.indptr, indices=d.indices, values=d.values,
                      groups=np.array([d.n_wheels, d.n_patch, d.n_v, d.n_boundary, d.n_strip]),
                      rates=np.array(d.rates), flow=np.array(d.flow), frame_scales=np.array(d.frame_scales))
    with atomic_file(path, suffix=".npz") as tmp:
        np.savez(tmp, **arrays)


def load_setup(case: Case, path) -> Setup:
    """Read a setup written by `save_setup`; SamplerError if it belongs to another packing."""
    with reading(path), np.load(path) as z:
        check_version(path, z["format_version"] if "format_version" in z else None)
        hull = Hull(case.system, z["positive"], z["interior"], float(z["margin"]))
        directions = None
        if "groups" in z:
            directions = DirectionSet(z["indptr"], z["indices"], z["values"], *map(int, z["groups"]),
                                      tuple(map(float, z["rates"])), tuple(map(float, z["flow"])),
                                      tuple(map(float, z["frame_scales"])))
    if hull.positive.shape != (case.system.n_vars,):
        raise SamplerError(f"{case.describe()}: the setup file {path} belongs to another packing")
    return Setup(hull, directions)
