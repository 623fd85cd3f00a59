"""Run one chain of a sampler: burn-in, then sweeps accumulated into batch means of W."""
from __future__ import annotations

import logging
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from ..case import Case, MixingCaution, SeedStage
from ..cost import SIDEWAYS_FLOW_LAYERS, unmixed_caution
from ..feasibility import Hull, dispersed_point
from ..forces import FORCE_BINS, force_classes, force_histogram
from .base import Engine, SamplerError, balance_scale, seed_kernel_rng
from .hitandrun import HitAndRunEngine
from .metropolis import MetropolisEngine, metropolis_caution, metropolis_refusal
from .setups import Setup, prepare

ENGINES = {"metropolis": MetropolisEngine, "hitandrun": HitAndRunEngine}
# the engine's own options; the rest of `options` go to prepare
ENGINE_OPTIONS = {"metropolis": ("proposal_scale", "proposal_rule"), "hitandrun": ()}
SAMPLERS = tuple(ENGINES)
CHUNK_WORK = 2e6   # grain updates per kernel call: about 0.1 s, so that progress is logged often
START_TOLERANCE = 1e-7  # relative imbalance a given start state may have

log = logging.getLogger(__name__)


def default_sampler(case: Case) -> str:
    """The fastest validated sampler for the case (measured in docs/performance.md):
    the paper's Metropolis with p2 = 0, hit-and-run under pressure, for the piston and with friction."""
    return "metropolis" if case.right_wall == "rigid" and case.p2 == 0 and not case.mu else "hitandrun"


def check_sampler(case: Case, sampler: str, label: str, sideways_flow_layers: int = SIDEWAYS_FLOW_LAYERS) -> None:
    """Refuse a sampler that cannot sample `case`, and warn where it is not known to mix it: one
    check for the CLI and the config.

    Parameters
    ----------
    case : Case
        What is to be sampled.
    sampler : str
        One of SAMPLERS.
    label : str
        What names the case in the messages ("config case #3 (...)", or the case's own description).
    sideways_flow_layers : int
        The flow's layer limit where the contacts slide (`cost.frictional_flows`).

    Raises
    ------
    SamplerError
        Where the sampler cannot sample the case (Metropolis with friction or the piston wall).

    Warns
    -----
    MixingCaution
        One per reason the chains are expected to stop NOT CONVERGED, on one line each.
    """
    if sampler == "metropolis" and (problem := metropolis_refusal(case)):
        raise SamplerError(f"{label}: {problem}")
    cautions = [metropolis_caution(case) if sampler == "metropolis" else None,
                unmixed_caution(case, sideways_flow_layers)]
    for caution in filter(None, cautions):
        warnings.warn(f"{label}: {caution}", MixingCaution, stacklevel=1)


@dataclass
class ChainResult:
    sampler: str
    sweeps: int
    burn_in: int
    batch_size: int
    batch_means: np.ndarray          # (n_batches, n_grains)
    W_var: np.ndarray                # per-sweep variance of W, per grain
    accepted: int
    rejected: int
    lateral_rejected: int
    wall_seconds: float
    cpu_seconds: float
    max_drift: float
    state: np.ndarray | None = None  # the last state, as a full force vector
    extra: dict = field(default_factory=dict)
    force_counts: np.ndarray | None = None   # (n_classes, FORCE_BINS + 1) histogram of f/<f>, production sweeps
    force_snapshots: int = 0                 # states it holds, one per kernel call

    @property
    def acceptance(self) -> float:
        total = self.accepted + self.rejected
        return self.accepted / total if total else float("nan")


class Progress:
    """Sweeps done, rate and ETA to the log, at most every `every` seconds."""

    def __init__(self, label: str, total: int, quiet: bool, every: float = 2.0):
        self.label, self.total, self.quiet, self.every = label, total, quiet, every
        self.start = self.last = time.perf_counter()

    def update(self, done: int) -> None:
        now = time.perf_counter()
        if self.quiet or (now - self.last < self.every and done < self.total):
            return
        self.last = now
        rate = done / max(now - self.start, 1e-9)
        eta = (self.total - done) / rate if rate > 0 else float("inf")
        log.info("%s: %d/%d sweeps, %.0f sweeps/s, ETA %.0f s", self.label, done, self.total, rate, eta)


class _KernelThread:
    """The one thread that runs a chain's kernels, so that the main thread stays free to take
    SIGINT and SIGTERM while a kernel runs (they release the GIL). On a signal it sets the
    kernels' stop flag, which they poll every sweep and every reflection of the flow, waits for
    the kernel to return (well within a second) and lets the KeyboardInterrupt go on. numba's
    generator is per thread, so the seeding runs here too."""

    POLL_SECONDS = 0.05

    def __init__(self):
        self.stop = np.zeros(1, np.uint8)
        self.pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="kernel")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.pool.shutdown(wait=True)

    def run(self, fn, *args):
        future = self.pool.submit(fn, *args)
        try:
            while True:
                try:
                    return future.result(timeout=self.POLL_SECONDS)
                except TimeoutError:
                    continue
        except KeyboardInterrupt:
            self.stop[0] = 1
            future.exception()  # wait for the kernel to see the flag
            raise


def _in_units(setup: Setup, case: Case, unit: float) -> Setup:
    """The setup of `case` in its loads' unit: the hull's interior point divided by it (exact)."""
    hull = setup.hull
    return Setup(Hull(case.system, hull.positive, hull.interior / unit, hull.margin / unit), setup.directions)


def dispersed_start(case: Case, hull: Hull, seed: int, chain: int) -> np.ndarray:
    """Chain `chain`'s start: a random state far from the centre (`feasibility.dispersed_point`),
    different per chain, so that R-hat sees a mode the burn-in did not forget.

    Parameters
    ----------
    case : Case
        The packing.
    hull : Hull
        Its hull (`Setup.hull`).
    seed, chain : int
        The user seed and the chain index; the stream is the chain's `SeedStage.START` one.

    Returns
    -------
    ndarray, shape (n_variables,)
        A balanced state with every positive force > 0.
    """
    return dispersed_point(hull, np.random.default_rng(case.seed_sequence(seed, chain, SeedStage.START)))


def sampling_problems(sweeps: int, batches: int, burn_in: int, chains: int, min_chains: int = 1) -> list[str]:
    """What is wrong with these sampling settings (empty if nothing); one check for CLI and config."""
    problems = []
    if batches < 32 or batches % 32:
        problems.append(f"batches must be a multiple of 32 (the coarse batches of the error), got {batches}")
    if sweeps < max(batches, 1):
        problems.append(f"sweeps ({sweeps}) must be at least batches ({batches})")
    if burn_in < 0:
        problems.append(f"burn_in must be >= 0, got {burn_in}")
    if chains < min_chains:
        problems.append(f"chains must be >= {min_chains}, got {chains}"
                        + (" (error bars need independent chains)" if min_chains > 1 else ""))
    return problems


def chunk_sweeps(engine: Engine) -> int:
    """The sweeps of one kernel call: about CHUNK_WORK grain updates. It depends on the case only,
    so the P(f) snapshots taken between calls, like everything else, are bit-identical."""
    return max(1, int(CHUNK_WORK // max(engine.work_per_sweep, 1)))


def run_chain(case: Case, sampler: str, sweeps: int, burn_in: int, n_batches: int, seed: int,
              chain: int, quiet: bool = True, label: str | None = None, options: dict | None = None,
              start: np.ndarray | None = None, stage: int = 0, setup: Setup | None = None) -> ChainResult:
    """Burn in, then `sweeps` sweeps split into `n_batches` batches of W means.

    Parameters
    ----------
    case : Case
        What to sample.
    sampler : str
        One of `SAMPLERS`.
    sweeps, burn_in : int
        Measured sweeps, and sweeps discarded before them.
    n_batches : int
        Batch means stored (sweeps // n_batches sweeps each).
    seed, chain : int
        The user seed and the chain index: with the case and `stage`, they make the chain's
        SeedSequence (`Case.seed_sequence`).
    quiet : bool
        No progress on stderr.
    label : str, optional
        The progress line's name for the chain.
    options : dict, optional
        Go to `prepare`, except the engine's own (`ENGINE_OPTIONS`: metropolis's proposal_scale and proposal_rule).
    start : ndarray, shape (n_vars,), optional
        A full force vector to start from (a pilot's last state); default the hull's interior point.
    stage : int
        The seed stage (`case.SeedStage`) of the stream.
    setup : Setup, optional
        From `prepare`; skips the hull and the direction set.

    Returns
    -------
    ChainResult
        Batch means (n_batches, n_grains), per-sweep variance, last state, acceptance, CPU and
        wall seconds, contact-force counts, and the engine's own figures in `extra`.

    Raises
    ------
    SamplerError
        For an unknown sampler, sweeps < n_batches, or a start that does not balance the case.
    """
    if sampler not in ENGINES:
        raise SamplerError(f"{case.describe()}: unknown sampler {sampler!r}; choose one of {', '.join(SAMPLERS)}")
    if n_batches < 1 or sweeps < n_batches:
        raise SamplerError(f"{case.describe()}: need sweeps >= batches >= 1, got sweeps={sweeps}, batches={n_batches}")
    setup0 = time.process_time()
    setup = setup or prepare(case, sampler, options)
    if start is None:
        start = setup.hull.interior
    elif (start.shape != setup.hull.interior.shape
          or np.abs(case.system.A @ start - case.system.b).max()
          > START_TOLERANCE * balance_scale(abs(case.system.A), start, max(case.p1, case.p2, case.F))):
        raise SamplerError(f"{case.describe()}: the start state does not balance this packing")
    # the engine runs on the case in its loads' unit; W and the state are scaled back at the end
    unit = case.unit
    in_units = case.in_units()
    engine_options = {k: v for k, v in (options or {}).items() if k in ENGINE_OPTIONS[sampler]}
    with _KernelThread() as kernel:
        engine: Engine = ENGINES[sampler](in_units, _in_units(setup, in_units, unit), start / unit,
                                          stop=kernel.stop, **engine_options)
        setup_seconds = time.process_time() - setup0
        kernel.run(seed_kernel_rng, case, seed, chain, stage)
        batch_size = sweeps // n_batches
        n_grains = case.packing.n_grains
        batch_sum = np.zeros((n_batches, n_grains))
        sum_sq = np.zeros(n_grains)
        progress = Progress(label or f"{case.describe()} [{sampler}, chain {chain}]",
                            burn_in + batch_size * n_batches, quiet)
        wall0, cpu0 = time.perf_counter(), time.process_time()
        chunk = chunk_sweeps(engine)
        done = 0
        while done < burn_in:
            step = min(chunk, burn_in - done)
            kernel.run(engine.sweep, step, 0, batch_sum[:1], sum_sq)
            done += step
            progress.update(done)
        # P(f): one snapshot of the contact forces after every production kernel call
        classes = force_classes(case.packing)
        force_counts = np.zeros((classes.shape[0], FORCE_BINS + 1), dtype=np.int64)
        snapshots = 0
        for b in range(n_batches):
            left = batch_size
            while left:
                step = min(chunk, left)
                kernel.run(engine.sweep, step, step, batch_sum[b:b + 1], sum_sq)
                force_histogram(in_units.system.normal_forces(engine.state()), classes, force_counts)
                snapshots += 1
                left -= step
                done += step
                progress.update(done)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    total = batch_size * n_batches
    batch_means = batch_sum / batch_size
    mean = batch_means.mean(axis=0)
    W_var = np.clip(sum_sq / total - mean ** 2, 0.0, None)
    accepted, rejected, lateral = engine.tally()
    return ChainResult(sampler, total, burn_in, batch_size, batch_means * unit, W_var * unit ** 2, accepted,
                       rejected, lateral, wall, cpu, engine.max_drift * unit, engine.state() * unit,
                       {"setup_cpu_seconds": setup_seconds, "work_per_sweep": int(engine.work_per_sweep),
                        **engine.extra}, force_counts, snapshots)
