"""Worst-grain mixing of hit-and-run against how often a sweep moves each kind of direction,
and against the billiard flow.

Run by hand:  .venv/bin/python benchmarks/bench_wall_mixing.py [N] [sweeps] [F] [variant,...]
              [--p1 P1] [--p2 P2] [--wall rigid|piston]
(N = 30, the flow variants: about 10 minutes). Case: p1 = p2 = 1, F = 10 (or F), rigid wall: the
wall's slow mode, and at large F/p the apex's. 4 chains burn in for 4000 sweeps from dispersed
starts (once, shared); then each variant continues them for `sweeps` (default 16 384) in 1024
batches, one variant after the other in this run, on the same seeds. Prints the largest
rank-normalised R-hat and the smallest bulk ESS over every grain, where they sit, the CPU per
sweep, the figure of merit (the worst grain's bulk ESS per CPU second) and its ratio to the first
variant's, and the flow's reflections per contact per unit flow time.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _record import write_record

from hexresponse.case import Case
from hexresponse.samplers import dispersed_start, prepare, run_chain
from hexresponse.samplers.directions import (
    FLOW_FRAME_SCALES,
    FLOW_RATES,
    NO_FLOW,
    ONCE_EACH_RATES,
    UNSCALED_FRAME,
    WALL_FLOW,
    WALL_RATES,
    DirectionSet,
)
from hexresponse.samplers.setups import Setup
from hexresponse.statistics import converged, summarise

parser = argparse.ArgumentParser()
parser.add_argument("N", type=int, nargs="?", default=30)
parser.add_argument("sweeps", type=int, nargs="?", default=16384)
parser.add_argument("F", type=float, nargs="?", default=10.0)
parser.add_argument("variants", nargs="?", help="a subset, by position in VARIANTS: 0,3,5")
parser.add_argument("--p1", type=float, default=1.0)
parser.add_argument("--p2", type=float, default=1.0)
parser.add_argument("--wall", default="rigid")
ARGS = parser.parse_args()
N, SWEEPS = ARGS.N, ARGS.sweeps
CASE = Case.build(N, ARGS.p1, ARGS.p2, ARGS.F, right_wall=ARGS.wall)
BURN_IN, SEED, CHAINS = 4000, 2026, 4


def _rates(v: float, strips: float) -> tuple[float, ...]:
    """(wheels, patches, V, strips, dense complement) moves per direction per sweep."""
    return ONCE_EACH_RATES[:2] + (v, strips) + ONCE_EACH_RATES[4:]


@dataclasses.dataclass
class _ShortFrame(DirectionSet):
    """A direction set whose flow frame holds only its first `frame_groups` groups (wheels,
    patches, V, strips): the rest move by chords alone."""

    frame_groups: int = 4

    @property
    def frame_rows(self) -> int:
        return sum(self.sizes[:self.frame_groups])


def _variant(rates, flow, frame_groups: int = 4, frame_scales=UNSCALED_FRAME):
    """(chord rates by group, billiard flow (time per sweep, persistence), groups in the frame,
    length of each frame group's rows in the flow)."""
    return rates, flow, frame_groups, frame_scales


B = FLOW_RATES[4]
VARIANTS = {"every direction once": _variant(ONCE_EACH_RATES, NO_FLOW),
            "V modes 1/4": _variant(_rates(0.25, 1.0), NO_FLOW),
            "strips 8x": _variant(_rates(1.0, 8.0), NO_FLOW),
            "V 1/4, strips 4x": _variant(_rates(0.25, 4.0), NO_FLOW),
            "V 1/4, strips 8x": _variant(_rates(0.25, 8.0), NO_FLOW),
            "V 1/2, strips 8x (WALL_RATES)": _variant(WALL_RATES, NO_FLOW),
            "V 1, strips 8x": _variant(_rates(1.0, 8.0), NO_FLOW),
            "WALL_RATES + flow 0.1": _variant(WALL_RATES, WALL_FLOW),
            "local chords + flow 0.1, frame unscaled": _variant(FLOW_RATES, WALL_FLOW),
            "local chords + flow 0.03": _variant(FLOW_RATES, (0.03, WALL_FLOW[1])),
            "local chords + flow 0.3": _variant(FLOW_RATES, (0.3, WALL_FLOW[1])),
            "local chords + flow 0.1, persistence 0": _variant(FLOW_RATES, (0.1, 0.0)),
            "local chords + flow 0.1, persistence 0.9": _variant(FLOW_RATES, (0.1, 0.9)),
            "frame without strips, strips chords 8": _variant((1, 1, 0, 8, B), WALL_FLOW, 3),
            "frame without strips, strips chords 1": _variant((1, 1, 0, 1, B), WALL_FLOW, 3),
            "frame wheels + patches, V 1/2, strips 8": _variant((1, 1, 0.5, 8, B), WALL_FLOW, 2),
            "strips x3 in the flow": _variant(FLOW_RATES, WALL_FLOW, 4, (1, 1, 1, 3)),
            "V x2, strips x3 in the flow (default)": _variant(FLOW_RATES, WALL_FLOW, 4, FLOW_FRAME_SCALES),
            "wheels and patches x1/2 in the flow": _variant(FLOW_RATES, WALL_FLOW, 4, (0.5, 0.5, 1, 1)),
            "wheels and patches x1/2, V x2, strips x3": _variant(FLOW_RATES, WALL_FLOW, 4, (0.5, 0.5, 2, 3)),
            "V x3, strips x4 in the flow": _variant(FLOW_RATES, WALL_FLOW, 4, (1, 1, 3, 4)),
            "V x2, strips x5 in the flow": _variant(FLOW_RATES, WALL_FLOW, 4, (1, 1, 2, 5)),
            "V x4, strips x6 in the flow": _variant(FLOW_RATES, WALL_FLOW, 4, (1, 1, 4, 6)),
            "flow over V x2, strips x3 only": _variant(FLOW_RATES, WALL_FLOW, 4, (0, 0, 2, 3)),
            "flow over V x2, strips x3; local chords 2": _variant((2, 2, 0, 0, B), WALL_FLOW, 4, (0, 0, 2, 3)),
            "flow 0.2 over V x2, strips x3 only": _variant(FLOW_RATES, (0.2, WALL_FLOW[1]), 4, (0, 0, 2, 3))}
if ARGS.variants:
    VARIANTS = {k: v for i, (k, v) in enumerate(VARIANTS.items()) if str(i) in ARGS.variants.split(",")}
SETUP = None


def _pilot(chain):
    start = dispersed_start(CASE, SETUP.hull, SEED, chain)
    return run_chain(CASE, "hitandrun", 32, BURN_IN, 32, SEED, chain, setup=SETUP, start=start).state


def _production(args):
    chain, start, (rates, flow, frame_groups, frame_scales) = args
    directions = dataclasses.replace(SETUP.directions, rates=rates, flow=flow, frame_scales=frame_scales)
    if frame_groups < 4:
        directions = _ShortFrame(**vars(directions), frame_groups=frame_groups)
    setup = Setup(SETUP.hull, directions)
    return run_chain(CASE, "hitandrun", SWEEPS, 0, 1024, SEED, chain, setup=setup, start=start, stage=1)


def main() -> int:
    global SETUP
    SETUP = prepare(CASE, "hitandrun")
    pk = CASE.packing
    with ProcessPoolExecutor(2) as pool:
        starts = list(pool.map(_pilot, range(CHAINS)))
    print(f"{CASE.describe()}: {BURN_IN} burn-in + {SWEEPS} sweeps x {CHAINS} chains per variant")
    print(f"{'variant':<40} {'rhat_max':>8} {'worst':>9} {'ESS min':>8} {'worst':>9} {'us/sweep':>9} {'FOM':>6} "
          f"{'x first':>8} {'reflections':>11}")
    first, table = None, []
    for name, variant in VARIANTS.items():
        with ProcessPoolExecutor(2) as pool:
            results = list(pool.map(_production, [(c, starts[c], variant) for c in range(CHAINS)]))
        s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                      results[0].batch_size)
        v = converged(s)
        cpu = sum(r.cpu_seconds for r in results)
        fom = v.ess_bulk_min / cpu
        flow_time = variant[1][0]
        reflections = sum(r.extra.get("flow_reflections", 0) for r in results) / max(
            CHAINS * SWEEPS * SETUP.hull.positive.sum() * flow_time, 1e-300)
        first = first or fom

        def ij(g):
            return f"({int(pk.layer_of[g])}, {int(pk.column_of[g])})"
        print(f"{name:<40} {v.rhat_max:8.4f} {ij(v.rhat_worst):>9} {v.ess_bulk_min:8.1f} {ij(v.ess_worst):>9} "
              f"{1e6 * cpu / (CHAINS * SWEEPS):9.0f} {fom:6.2f} {fom / first:8.2f} {reflections:11.3f}", flush=True)
        table.append([name, round(v.rhat_max, 4), ij(v.rhat_worst), round(v.ess_bulk_min, 1), ij(v.ess_worst),
                      round(1e6 * cpu / (CHAINS * SWEEPS)), round(fom, 2), round(fom / first, 2),
                      round(reflections, 3)])
    write_record("wall_mixing", ["variant", "R-hat max", "at", "ESS min", "at", "us/sweep", "FOM", "x first",
                                 "reflections per contact per unit time"], table,
                 f"Hit-and-run's move rates and billiard flow at {CASE.describe()}: {BURN_IN} burn-in + {SWEEPS} "
                 f"sweeps x {CHAINS} chains per variant, the same starts and seeds; FOM = the worst grain's bulk ESS "
                 "per CPU second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
