"""Billiard flow kernel benchmark: the flow of an earlier commit (and its Gram flow, where it has
one), today's `billiard._flow` and today's `billiard._gram_flow` (over the frame's Gram matrix,
what a chain runs below cost.GRAM_LIMIT_MB), side by side in one run, from the same forces and
velocities.

Run by hand:  .venv/bin/python benchmarks/bench_flow.py [--against REV] [--N 20 40 80] [--runs 20]
Case: p1 = p2 = 1, F = 10, rigid wall, the default direction set and frame. A chain from the
interior point burns in for 50 sweeps; from its state and velocity, each kernel makes `runs`
flow runs (a partial refresh, then one run of the default flow time), on the same kernel seed.
The kernels alternate, five times each, so machine noise hits them alike. Prints CPU
microseconds per run (each timing; the fastest counts, as noise can only slow a run), per
reflection, the speed-up over the first kernel, and the largest difference of the final forces
from the first kernel's, relative to the largest force: 0 where they agree to the bit (a change
of the search only), rounding where the same steps are added in another order (the Gram flow).
"""
from __future__ import annotations

import argparse
import inspect
import sys
import time

import numba
import numpy as np
from _record import write_record
from _revision import sampler_module

from hexresponse.case import Case
from hexresponse.samplers import prepare
from hexresponse.samplers.base import seed_kernel_rng
from hexresponse.samplers.billiard import _flow, _gram_flow, _refresh, gram
from hexresponse.samplers.hitandrun import HitAndRunEngine


def _gram_runner(gram_flow, G):
    """`_runner` for a Gram flow kernel over the Gram matrix G of the frame."""
    @numba.njit
    def with_gram(f, fr, u, w, flow_time, stop):
        return gram_flow(f, fr, G, u, w, flow_time, stop)
    return _runner(with_gram)


def _runner(flow_kernel):
    """n flow runs of `flow_kernel`, with the stop flag where the kernel takes one (kernels from
    before the stop flag do not)."""
    if "stop" in inspect.signature(flow_kernel.py_func).parameters:
        stop = np.zeros(1, np.uint8)

        @numba.njit
        def runs(f, fr, u, w, flow_time, persistence, n):
            reflections = 0
            for _ in range(n):
                _refresh(fr, u, w, persistence)
                reflections += flow_kernel(f, fr, u, w, flow_time, stop)
            return reflections
        return runs

    @numba.njit
    def runs_without_stop(f, fr, u, w, flow_time, persistence, n):
        reflections = 0
        for _ in range(n):
            _refresh(fr, u, w, persistence)
            reflections += flow_kernel(f, fr, u, w, flow_time)
        return reflections
    return runs_without_stop


def _time(runner, case, state, n_runs: int) -> tuple[float, int, np.ndarray]:
    f, fr, u, w, flow_time, persistence = state
    f, u, w = f.copy(), u.copy(), w.copy()
    seed_kernel_rng(case, 7, 0)
    cpu0 = time.process_time()
    reflections = runner(f, fr, u, w, flow_time, persistence, n_runs)
    return time.process_time() - cpu0, reflections, f


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--against", default="707beff", help="the earlier commit (default: before the Gram flow)")
    parser.add_argument("--N", type=int, nargs="+", default=[20, 40, 80])
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args()
    earlier = sampler_module("billiard", args.against)
    plain = {f"flow at {args.against}": _runner(earlier._flow), "flow today": _runner(_flow)}
    print(f"p1 = p2 = 1, F = 10, rigid; {args.runs} flow runs per timing, kernels interleaved 5 times")
    print(f"{'N':>3} {'forces':>7} {'kernel':<22} {'us/run (5 timings)':>34} {'refl/run':>8} {'us/refl':>8} "
          f"{'force diff':>10} {'speed-up':>8}")
    table = []
    for N in args.N:
        case = Case.build(N, 1.0, 1.0, 10.0)
        setup = prepare(case, "hitandrun")
        engine = HitAndRunEngine(case, setup, setup.hull.interior)
        seed_kernel_rng(case, 1, 0)
        n = case.packing.n_grains
        engine.sweep(50, 0, np.zeros((1, n)), np.zeros(n))
        fr, u, w, flow_time, persistence = engine.flow
        G = engine.gram if engine.gram is not None else gram(fr)  # the chain's own, where it holds one
        kernels = dict(plain)
        if hasattr(earlier, "_gram_flow"):  # a commit with the Gram flow: its kernel on today's G
            kernels[f"gram flow at {args.against}"] = _gram_runner(earlier._gram_flow, G)
        kernels["gram flow today"] = _gram_runner(_gram_flow, G)
        state = (engine.f, fr, u, w, flow_time, persistence)
        for runner in kernels.values():
            _time(runner, case, state, 2)  # compile
        timings = {name: [] for name in kernels}
        for _ in range(5):
            for name, runner in kernels.items():
                timings[name].append(_time(runner, case, state, args.runs))
        base_f = next(iter(timings.values()))[0][2]
        base = None
        for name, runs in timings.items():
            us = [1e6 * cpu / args.runs for cpu, _, _ in runs]
            med = min(us)
            base = base or med
            reflections = runs[0][1] / args.runs
            diff = max(float(np.abs(f - base_f).max()) for _, _, f in runs) / float(np.abs(base_f).max())
            print(f"{N:>3} {len(engine.f):>7} {name:<22} {', '.join(f'{x:.0f}' for x in us):>34} {reflections:>8.0f} "
                  f"{med / reflections:>8.1f} {diff:>10.1e} {base / med:>7.2f}x")
            table.append([N, len(engine.f), name, round(med), round(reflections), round(med / reflections, 1),
                          float(f"{diff:.1e}"), round(base / med, 2)])
    write_record("flow_kernel", ["N", "forces", "kernel", "us per run (fastest of 5)", "reflections per run",
                                 "us per reflection", "force difference", "speed-up"], table,
                 f"The billiard flow kernels against that of {args.against}, p1 = p2 = 1, F = 10, rigid, "
                 f"{args.runs} flow runs per timing, kernels interleaved; force difference: the largest from "
                 f"the first kernel's final forces, over the largest force")
    return 0


if __name__ == "__main__":
    sys.exit(main())
