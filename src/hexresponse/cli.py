"""Command line: `python -m hexresponse {exact,sample,response}`."""
from __future__ import annotations

import argparse
import logging
import math
import os
import signal
import sys

from .case import Case, CaseError, one_line_warnings
from .cost import TooLargeCase, check_budget, estimate, layer_setting
from .exact import TooLargeForExact
from .feasibility import InfeasibleCase, check_feasible
from .grid import sampling_defaults
from .io import DamagedFile, write_atomic
from .samplers import SAMPLERS, SamplerError, check_sampler, default_sampler, sampling_problems

USER_ERRORS = (CaseError, InfeasibleCase, SamplerError, TooLargeForExact, TooLargeCase, DamagedFile)
INTERRUPTED = 130  # the exit code of a run stopped by SIGINT or SIGTERM (128 + SIGINT)


def _case_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("case")
    g.add_argument("--N", type=int, required=True, help="layers below the top one (N+1 layers in all)")
    g.add_argument("--P", type=int, default=None, help="grains in even layers, odd (default 2N+1)")
    g.add_argument("--p1", type=float, required=True, help="side pressure")
    g.add_argument("--p2", type=float, required=True, help="top pressure")
    g.add_argument("--F", type=float, required=True, help="point overload on grain (0, (P-1)/2)")
    g.add_argument("--right-wall", choices=("rigid", "piston"), default="rigid")
    g.add_argument("--mu", type=float, default=0.0,
                   help="Coulomb friction between grains, |t| <= mu n (default 0: frictionless); needs hitandrun")
    p.add_argument("--out", required=True, help="netCDF file to write (atomically)")


def _sampling_arguments(p: argparse.ArgumentParser) -> None:
    """The sampling options, with the config's defaults (`grid.sampling_defaults`)."""
    defaults = sampling_defaults()
    g = p.add_argument_group("sampling (defaults as in a config)")
    g.add_argument("--sampler", choices=SAMPLERS, default=None,
                   help="default: the fastest validated one for the case (the config's auto)")
    g.add_argument("--sweeps", type=int, default=defaults["sweeps"],
                   help="measured sweeps per chain (default %(default)s)")
    g.add_argument("--burn-in", type=int, default=defaults["burn_in"],
                   help="sweeps discarded first (default %(default)s)")
    g.add_argument("--batches", type=int, default=defaults["batches"],
                   help="batch means stored per chain, a multiple of 32 and at most --sweeps (default %(default)s)")
    g.add_argument("--seed", type=int, default=defaults["seed"], help="user seed (default %(default)s)")
    g.add_argument("--max-cpu-hours", type=_positive_hours, default=None, metavar="HOURS",
                   help="refuse, before sampling, a run whose estimate exceeds this many CPU hours, "
                        "chains and setup together (the config's limits.cpu_hours; default: no limit)")
    g.add_argument("--sideways-flow-layers", type=_positive_layers, default=defaults["sideways_flow_layers"],
                   metavar="N", help="at p2 = 0 with sliding friction above tan 30 degrees, the billiard flow runs up "
                                     "to this N, the chords alone past it (default %(default)s)")
    g.add_argument("--quiet", action="store_true", help="no progress on stderr")


def _positive_layers(text: str) -> int:
    try:
        layers = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if layers < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {layers}")
    return layers


def _positive_hours(text: str) -> float:
    try:
        hours = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not hours > 0 or math.isinf(hours):
        raise argparse.ArgumentTypeError(f"must be a positive finite number of hours, not {text}")
    return hours


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m hexresponse", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("exact", help="exact G of a tiny packing by the polytope centroid")
    _case_arguments(p)
    p = sub.add_parser("sample", help="run one chain and store its batch means")
    _case_arguments(p)
    _sampling_arguments(p)
    p.add_argument("--chain", type=int, default=0, help="chain index (selects the random stream)")
    p.add_argument("--unloaded", action="store_true", help="sample the same packing with F = 0 (baseline)")
    p = sub.add_parser("response", help="run C chains (and the F = 0 baseline where p2 > 0) and merge")
    _case_arguments(p)
    _sampling_arguments(p)
    p.add_argument("--chains", type=int, default=sampling_defaults()["chains"], help="default %(default)s")
    p = sub.add_parser("check-outputs", help="check that a pipeline run's outputs exist and are well-formed")
    p.add_argument("--config", required=True, help="the config the pipeline ran with")
    return parser


def _case(args, allow_zero_overload=False) -> Case:
    return Case.build(args.N, args.p1, args.p2, args.F, P=args.P, right_wall=args.right_wall,
                      allow_zero_overload=allow_zero_overload, mu=args.mu)


def _check_sampling(args, case: Case) -> None:
    problems = sampling_problems(args.sweeps, args.batches, args.burn_in, getattr(args, "chains", 1))
    if problems:
        raise CaseError(f"{case.describe()}: " + "; ".join(problems))


def _terminate(signum, frame):
    raise KeyboardInterrupt  # SIGTERM (snakemake, SLURM) unwinds like Ctrl-C: no partial file


def exit_interrupted() -> None:
    """Leave at once after an interrupt. Every output is written atomically, so nothing is
    pending but the streams; the interpreter's own teardown (numba's, mostly) takes 0.8 s here,
    which would miss the one second a stopped run is allowed."""
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(INTERRUPTED)


def _check_outputs(config_path: str) -> int:
    import yaml

    from .checks import check_outputs
    with open(config_path) as fh:
        problems = check_outputs(yaml.safe_load(fh))
    for problem in problems:
        print(f"bad output: {problem}", file=sys.stderr)
    print("outputs: all present and well-formed" if not problems else f"outputs: {len(problems)} problem(s)")
    return 1 if problems else 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s", stream=sys.stderr)
    one_line_warnings()
    signal.signal(signal.SIGTERM, _terminate)
    # a shell starts background jobs with SIGINT ignored; Ctrl-C or kill -INT must still stop a run cleanly
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from .chain_files import sample_chain
    from .merge import exact_dataset, merge_chains
    if args.command == "check-outputs":
        return _check_outputs(args.config)
    try:
        if args.command == "exact":
            case = _case(args)
            write_atomic(exact_dataset(case), args.out)
            return 0
        case = _case(args)
        _check_sampling(args, case)
        sampler = args.sampler or default_sampler(case)
        layers = args.sideways_flow_layers
        check_sampler(case, sampler, case.describe(), layers)
        burn_in = args.burn_in
        # before anything is built: an oversized case is refused by its estimate, in microseconds
        check_budget(estimate(case, sampler, getattr(args, "chains", 1), args.batches, args.sweeps + burn_in,
                              sideways_flow_layers=layers),
                     cpu_hours=args.max_cpu_hours, cpu_source="--max-cpu-hours")
        setting = layer_setting(case, layers)   # the layer limit, where it is a setting of the result
        options = setting or None
        targets = [case.unloaded()] if getattr(args, "unloaded", False) else [case]
        if args.command == "response" and case.p2 > 0:
            targets.append(case.unloaded())
        for target in targets:
            check_feasible(target.system)  # infeasible cases stop here, before any sampling
        if args.command == "sample":
            ds = sample_chain(targets[0], sampler, args.sweeps, burn_in, args.batches, args.seed, args.chain,
                              args.quiet, options=options)
            write_atomic(ds, args.out)
            return 0
        runs = [[sample_chain(t, sampler, args.sweeps, burn_in, args.batches, args.seed, c, args.quiet,
                              options=options) for c in range(args.chains)] for t in targets]
        config = {"sampler": sampler, "sweeps": args.sweeps, "burn_in": burn_in, "batches": args.batches,
                  "chains": args.chains, "seed": args.seed, **case.as_dict(), **setting}
        ds = merge_chains(case, runs[0], runs[1] if len(runs) > 1 else None, config=config)
        write_atomic(ds, args.out)
        return 0
    except USER_ERRORS as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted: no output written", file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
