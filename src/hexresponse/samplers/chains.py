"""Run one chain of a sampler: burn-in, then sweeps accumulated into batch means of W."""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla

from ..case import Case
from ..feasibility import Hull, analyse
from ..geometry import SQRT3
from ..io import atomic_file
from ..qcoords import QMap
from . import hitandrun, metropolis

SAMPLERS = ("metropolis", "hitandrun")
BALANCE_TOLERANCE = 1e-9
CHUNK_WORK = 2e6   # grain updates per kernel call


class SamplerError(ValueError):
    """A sampler cannot run this case; the message says which one can."""


def default_sampler(case: Case) -> str:
    """The fastest validated sampler for the case (measured in docs/performance.md):
    the paper's Metropolis with p2 = 0, hit-and-run under pressure and for the piston."""
    return "metropolis" if case.right_wall == "rigid" and case.p2 == 0 else "hitandrun"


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

    @property
    def acceptance(self) -> float:
        total = self.accepted + self.rejected
        return self.accepted / total if total else float("nan")


class Progress:
    """Sweeps done, rate and ETA on stderr, at most every `every` seconds."""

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
        print(f"{self.label}: {done}/{self.total} sweeps, {rate:.0f} sweeps/s, ETA {eta:.0f} s",
              file=sys.stderr, flush=True)


def sampling_problems(sweeps: int, batches: int, burn_in: int, chains: int, min_chains: int = 1) -> list[str]:
    """What is wrong with these sampling settings (empty if nothing); one check for CLI and config."""
    problems = []
    if batches < 32:
        problems.append(f"batches must be >= 32, got {batches}")
    if sweeps < max(batches, 1):
        problems.append(f"sweeps ({sweeps}) must be at least batches ({batches})")
    if burn_in < 0:
        problems.append(f"burn_in must be >= 0, got {burn_in}")
    if chains < min_chains:
        problems.append(f"chains must be >= {min_chains}, got {chains}"
                        + (" (error bars need independent chains)" if min_chains > 1 else ""))
    return problems


def _accumulate_frozen(W, n_sweeps, batch_size, batch_sum, sum_sq) -> None:
    """A state with no move left (a polytope of dimension 0) still counts its sweeps."""
    if batch_size:
        batch_sum += n_sweeps * W
        sum_sq += n_sweeps * W ** 2


def _numba_seed(case: Case, seed: int, chain: int, stage: int = 0) -> int:
    return int(case.seed_sequence(seed, chain, stage).generate_state(1, np.uint32)[0])


class _MetropolisChain:
    def __init__(self, case: Case, hull, start: np.ndarray):
        if case.right_wall != "rigid":
            raise SamplerError(f"{case.describe()}: the metropolis sampler (the paper's single-q moves) "
                               "samples the rigid right wall only; use --sampler hitandrun for the piston wall")
        system = case.system
        pk = system.packing
        self.qmap = qmap = QMap(system)
        self.q = qmap.q_of(start)
        self.W, self.lateral = qmap.loads_and_laterals(self.q)
        scale = max(case.p1, case.p2, case.F)
        carries = self.W > 1e-12 * scale
        self.is_movable = np.isnan(qmap.q_fixed) & carries
        self.movable = np.flatnonzero(self.is_movable).astype(np.int64)
        self.args = (qmap.top_load, float(case.p1), qmap.row_start, qmap.upper_left, qmap.upper_right,
                     pk.layer_of.astype(np.int64), pk.column_of.astype(np.int64))
        self.case = case
        n, n_lat = pk.n_grains, len(self.lateral)
        self.scratch = (np.empty(n), np.empty(n_lat), np.empty(n), np.zeros(pk.N + 1, np.int64),
                        np.zeros(pk.N + 1, np.int64), np.zeros(pk.N + 1))
        self.counts = np.zeros(4, np.int64)
        self.max_drift = 0.0
        self.work_per_sweep = self.movable.size * pk.N
        # p2 = 0 and F/p1 <= sqrt3/2: the q are free on [0, 1] (SPEC section 2), so no lateral is checked;
        # every refresh verifies it
        self.check_laterals = not (case.p2 == 0 and case.F <= SQRT3 / 2 * case.p1)

    def sweep(self, n_sweeps, batch_size, batch_sum, sum_sq):
        if self.movable.size == 0:
            _accumulate_frozen(self.W, n_sweeps, batch_size, batch_sum, sum_sq)
            return
        drift = metropolis.run_sweeps(n_sweeps, batch_size, self.q, self.W, self.lateral, self.movable,
                                      self.is_movable, *self.args, self.check_laterals, batch_sum, sum_sq,
                                      self.counts, *self.scratch)
        self.max_drift = max(self.max_drift, drift)
        if self.lateral.min() < -BALANCE_TOLERANCE or self.counts[3]:
            raise RuntimeError(f"metropolis: a lateral force went negative in {self.case.describe()}")

    def tally(self):
        return int(self.counts[0]), int(self.counts[1] + self.counts[2]), int(self.counts[1])

    def state(self):
        return self.qmap.forces(self.q)


class _HitAndRunChain:
    def __init__(self, case: Case, hull, start: np.ndarray, directions: hitandrun.DirectionSet):
        system = case.system
        self.pos = np.flatnonzero(hull.positive)
        self.directions = directions
        self.group_start, self.group_moves = self.directions.groups()
        self.f = np.clip(start[self.pos], 0.0, None)
        self.n_vars = system.n_vars
        self.A = system.A[:, self.pos].tocsr()
        self.b = system.b
        W_map = system.W_map[:, self.pos].tocsr()
        W_map.sort_indices()
        self.W_map = W_map
        self.scale = max(case.p1, case.p2, case.F)
        self.counts = np.zeros(2, np.int64)
        self.max_drift = 0.0
        nnz = np.diff(self.directions.indptr)
        self.work_per_sweep = int(self.group_moves @ [nnz[a:b].mean() if b > a else 0.0
                                                      for a, b in zip(self.group_start, self.group_start[1:])]) + self.W_map.nnz

    def sweep(self, n_sweeps, batch_size, batch_sum, sum_sq):
        d = self.directions
        if d.n_wheels + d.n_patch + d.n_v + d.n_boundary == 0:
            _accumulate_frozen(self.W_map @ self.f, n_sweeps, batch_size, batch_sum, sum_sq)
            return
        hitandrun.run_sweeps(n_sweeps, batch_size, self.f, d.indptr, d.indices, d.values, self.group_start,
                             self.group_moves, self.W_map.indptr.astype(np.int64),
                             self.W_map.indices.astype(np.int64), self.W_map.data, batch_sum, sum_sq,
                             self.counts)
        residual = self.A @ self.f - self.b
        drift = float(np.abs(residual).max())
        self.max_drift = max(self.max_drift, drift)
        if drift > BALANCE_TOLERANCE * self.scale:
            # pull back onto the affine hull; round-off only, so the correction is tiny
            self.f -= spla.lsqr(self.A, residual, atol=1e-15, btol=1e-15)[0]
            np.clip(self.f, 0.0, None, out=self.f)

    def tally(self):
        return int(self.counts[0]), int(self.counts[1]), 0

    def state(self):
        full = np.zeros(self.n_vars)
        full[self.pos] = self.f
        return full

    @property
    def extra(self):
        d = self.directions
        return {"n_wheels": d.n_wheels, "n_patch_modes": d.n_patch, "n_v_modes": d.n_v,
                "n_complement_modes": d.n_boundary}


@dataclass
class Setup:
    """What a chain needs before its first sweep, computed once per packing: the LP's hull
    and, for hitandrun, the direction set (about a minute at N = 40 under pressure)."""

    hull: Hull
    directions: hitandrun.DirectionSet | None = None


def prepare(case: Case, sampler: str, options: dict | None = None) -> Setup:
    hull = analyse(case.system)
    directions = None
    if sampler == "hitandrun":
        options = options or {}
        directions = hitandrun.direction_set(hull, options.get("with_v_modes", True),
                                             options.get("with_local_modes", True))
    return Setup(hull, directions)


def save_setup(setup: Setup, path) -> None:
    """Write the setup atomically (numpy .npz)."""
    arrays = {"positive": setup.hull.positive, "interior": setup.hull.interior, "margin": setup.hull.margin}
    d = setup.directions
    if d is not None:
        arrays.update(indptr=d.indptr, indices=d.indices, values=d.values,
                      groups=np.array([d.n_wheels, d.n_patch, d.n_v, d.n_boundary]))
    with atomic_file(path, suffix=".npz") as tmp:
        np.savez(tmp, **arrays)


def load_setup(case: Case, path) -> Setup:
    with np.load(path) as z:
        hull = Hull(case.system, z["positive"], z["interior"], float(z["margin"]))
        directions = None
        if "groups" in z:
            directions = hitandrun.DirectionSet(z["indptr"], z["indices"], z["values"], *map(int, z["groups"]))
    if hull.positive.shape != (case.system.n_vars,):
        raise SamplerError(f"{case.describe()}: the setup file {path} belongs to another packing")
    return Setup(hull, directions)


def run_chain(case: Case, sampler: str, sweeps: int, burn_in: int, n_batches: int, seed: int,
              chain: int, quiet: bool = True, label: str | None = None, options: dict | None = None,
              start: np.ndarray | None = None, stage: int = 0, setup: Setup | None = None) -> ChainResult:
    """Burn in, then `sweeps` sweeps split into `n_batches` batches of W means.

    The chain starts from the LP centre, or from `start` (a full force vector, e.g. the
    last state of a pilot chain, continued with the seed stream of `stage`). `setup` (from
    `prepare`) skips the LP and the direction set.
    `options` choose the hit-and-run directions (with_v_modes, with_local_modes; see `prepare`):
    the benchmark uses them to measure each ingredient's gain."""
    if sampler not in SAMPLERS:
        raise SamplerError(f"{case.describe()}: unknown sampler {sampler!r}; choose one of {', '.join(SAMPLERS)}")
    if n_batches < 1 or sweeps < n_batches:
        raise SamplerError(f"{case.describe()}: need sweeps >= batches >= 1, got sweeps={sweeps}, batches={n_batches}")
    setup0 = time.process_time()
    setup = setup or prepare(case, sampler, options)
    hull = setup.hull
    if start is None:
        start = hull.interior
    elif start.shape != hull.interior.shape or np.abs(case.system.A @ start - case.system.b).max() > 1e-7 * max(case.p1, case.p2, case.F):
        raise SamplerError(f"{case.describe()}: the start state does not balance this packing")
    engine = (_MetropolisChain(case, hull, start) if sampler == "metropolis"
              else _HitAndRunChain(case, hull, start, setup.directions))
    setup_seconds = time.process_time() - setup0
    metropolis.seed_generator(_numba_seed(case, seed, chain, stage))  # numba's generator, apart from numpy's
    batch_size = sweeps // n_batches
    n_grains = case.packing.n_grains
    batch_sum = np.zeros((n_batches, n_grains))
    sum_sq = np.zeros(n_grains)
    progress = Progress(label or f"{case.describe()} [{sampler}, chain {chain}]", burn_in + batch_size * n_batches, quiet)
    wall0, cpu0 = time.perf_counter(), time.process_time()
    # Kernels return to Python every `chunk` sweeps (about 0.1 s), so that Ctrl-C and
    # SIGTERM land promptly. The chunk depends on the case only: results stay bit-identical.
    chunk = max(1, int(CHUNK_WORK // max(engine.work_per_sweep, 1)))
    done = 0
    while done < burn_in:
        step = min(chunk, burn_in - done)
        engine.sweep(step, 0, batch_sum[:1], sum_sq)
        done += step
        progress.update(done)
    for b in range(n_batches):
        left = batch_size
        while left:
            step = min(chunk, left)
            engine.sweep(step, step, batch_sum[b:b + 1], sum_sq)
            left -= step
            done += step
            progress.update(done)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    total = batch_size * n_batches
    batch_means = batch_sum / batch_size
    mean = batch_means.mean(axis=0)
    W_var = np.clip(sum_sq / total - mean ** 2, 0.0, None)
    accepted, rejected, lateral = engine.tally()
    return ChainResult(sampler, total, burn_in, batch_size, batch_means, W_var, accepted, rejected, lateral,
                       wall, cpu, engine.max_drift, engine.state(),
                       {"setup_cpu_seconds": setup_seconds, **getattr(engine, "extra", {})})
