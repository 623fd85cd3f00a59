"""The billiard flow's frame, side by side, on one frictional case: which self-stresses the flow
runs over, and for how long a sweep.

Run by hand:  .venv/bin/python benchmarks/bench_flow_frame.py [--N 20] [--mu 1000]
                  [--regime "p2 = 0"] [--variants 1,1,2,3/0.1/16384 1,1,0,0/0.1/65536 ...]
                  [--setup FILE]
A variant is SCALES/TIME/SWEEPS[/ROWS]: the length of the frame's rows by kind (wheels, patches,
V, strips; `directions.FLOW_FRAME_SCALES`, where a length of 0 leaves that kind out of the flow,
which still moves it by its chords), the flow time per sweep, the sweeps a chain, and optionally
each row shortened by the typical size of its forces, their geometric mean or their smallest over
the median force ("geometric" or "smallest", `_flow_variants.typical_row_lengths`). The V and
strip rows span the packing, so with them the frame's Gram matrix is dense and a reflection
updates every force; without them it is sparse (`billiard.Gram`). Every variant runs 4 chains
from dispersed starts, side by side (`_flow_variants.compare`); give the cheaper ones more sweeps,
so that each gets a similar CPU time. It prints and records, per variant, the worst grain's
figures of merit, bulk ESS per CPU second and 1 / (error^2 x CPU seconds). --setup reads the
case's stored setup (a run's results/chains/<case>/setup.npz) instead of building it. Past
`cost.SIDEWAYS_FLOW_LAYERS` the case's own set has no flow, and the variants run it with
`directions.WALL_FLOW`'s persistence. The record is flow_frame_N<N>_mu<mu>, or --name.
"""
from __future__ import annotations

import argparse
import sys

from _flow_variants import CHAINS, COLUMNS, compare, setup_file
from _record import write_record
from _regimes import REGIMES

from hexresponse.case import Case
from hexresponse.samplers.directions import WALL_FLOW

DEFAULT_VARIANTS = ["1,1,2,3/0.1/16384", "1,1,0,0/0.1/65536", "1,1,0,0/0.3/65536"]


ROW_LENGTHS = ("geometric", "smallest")


def _variant(text: str) -> tuple[tuple[float, ...], float, int, str]:
    try:
        scales, time, sweeps, *rows = text.split("/")
        lengths = tuple(float(x) for x in scales.split(","))
        if len(lengths) != 4 or len(rows) > 1 or (rows and rows[0] not in ROW_LENGTHS):
            raise ValueError
        return lengths, float(time), int(sweeps), rows[0] if rows else ""
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not SCALES/TIME/SWEEPS[/ROWS], e.g. 1,1,2,3/0.1/16384 "
                                         f"or 1,1,0,0/0.1/1024/geometric (ROWS: {', '.join(ROW_LENGTHS)})") from None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--N", type=int, default=20)
    parser.add_argument("--mu", type=float, default=1000.0)
    parser.add_argument("--regime", choices=list(REGIMES), default="p2 = 0")
    parser.add_argument("--variants", nargs="+", type=_variant, default=[_variant(v) for v in DEFAULT_VARIANTS])
    parser.add_argument("--setup", help="the case's setup.npz from a run, instead of building it")
    parser.add_argument("--name", help="the record's name (default flow_frame_N<N>_mu<mu>)")
    args = parser.parse_args()
    case = Case.build(args.N, *REGIMES[args.regime], mu=args.mu)
    with setup_file(case, args.setup) as (path, directions):
        # past cost.SIDEWAYS_FLOW_LAYERS the case's own set has no flow: take the flow's persistence
        persistence = directions.flow[1] or WALL_FLOW[1]
        print(f"{case.describe()}: {CHAINS} chains per variant, default frame {directions.frame_scales}, "
              f"flow {directions.flow}", flush=True)
        variants = [({"frame_scales": lengths, "flow": (time, persistence), **({"row_lengths": how} if how else {})},
                     sweeps) for lengths, time, sweeps, how in args.variants]
        rows = compare(case, path, variants)
    table = [[",".join(f"{x:g}" for x in lengths) + (f" ({how})" if how else ""), time, sweeps, *row]
             for (lengths, time, sweeps, how), row in zip(args.variants, rows)]
    for row in table:
        print(row, flush=True)
    write_record(args.name or f"flow_frame_N{args.N}_mu{args.mu:g}",
                 ["frame lengths", "flow time", "sweeps", *COLUMNS], table,
                 f"The billiard flow's frame (row lengths of wheels, patches, V and strips; 0: not in the flow; "
                 "in brackets, rows shortened by the size of their forces) "
                 f"and its time per sweep at persistence {persistence:g}, {case.describe()}: {CHAINS} chains a "
                 "variant from dispersed starts, interleaved over two processes; the worst grain's figures of merit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
