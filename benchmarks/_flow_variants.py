"""Variants of one case's hit-and-run directions, side by side: chains from dispersed starts,
every variant's chains interleaved over two processes, so that the machine's noise falls on all
alike, and the worst grain's figures of merit of each (bench_flow_persistence.py,
bench_flow_frame.py).

The setup is built once and read by the workers from a file; a run's stored setup
(results/chains/<case>/setup.npz) may stand in for it: above tan 30 degrees at p2 = 0 the hull's
linear programs take minutes.
"""
from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from functools import cache, lru_cache
from pathlib import Path

import numpy as np

from hexresponse.case import Case
from hexresponse.samplers import dispersed_start, load_setup, prepare, run_chain, save_setup
from hexresponse.samplers.directions import DirectionSet
from hexresponse.statistics import converged, summarise

CHAINS = 4
COLUMNS = ["ms/sweep", "R-hat max", "bulk ESS min", "W error max", "ESS per CPU s", "1/(err^2 CPU s)"]


@lru_cache(maxsize=1)
def _stored_setup(case: Case, path: str):
    """The setup at `path`, read once per worker process."""
    return load_setup(case, path)


@dataclasses.dataclass
class _RowLengths(DirectionSet):
    """A direction set whose flow frame has a length per row, not per kind."""

    row_lengths: np.ndarray | None = None

    def frame_row_scale(self) -> np.ndarray:
        return self.row_lengths


def typical_row_lengths(case: Case, setup, how: str) -> np.ndarray:
    """(frame_rows,) each frame row's length: its kind's, times min(1, s / median), s the geometric
    mean ("geometric") or the smallest ("smallest") of its forces' typical sizes. A force's size
    is the mean of the hull's interior point (where every force is of the loads' size) and the
    state after 128 sweeps from it (seed 1, chain 0: the same for every chain), which holds the
    small forces the chains hold."""
    d = setup.directions
    pos = np.flatnonzero(setup.hull.positive)
    state = run_chain(case, "hitandrun", 64, 64, 32, 1, 0, setup=setup).state
    f = 0.5 * (setup.hull.interior[pos] + state[pos])
    f = f / np.median(f)
    base = d.frame_row_scale()
    out = np.zeros(d.frame_rows)
    for r in np.flatnonzero(base):
        sizes = f[d.indices[d.indptr[r]:d.indptr[r + 1]]]
        size = np.exp(np.log(sizes).mean()) if how == "geometric" else sizes.min()
        out[r] = base[r] * min(1.0, size)
    return out


@cache
def _variant_setup(case: Case, path: str, changes: tuple):
    """The stored setup with the DirectionSet fields `changes` ((name, value) pairs), and where
    they hold ("row_lengths", "geometric" or "smallest") frame rows shortened so; built once per
    variant in a worker process, since its row lengths cost a short chain."""
    setup = _stored_setup(case, path)
    changes = dict(changes)
    how = changes.pop("row_lengths", None)
    directions = dataclasses.replace(setup.directions, **changes)
    if how:
        fields = {f.name: getattr(directions, f.name) for f in dataclasses.fields(DirectionSet)}
        lengths = typical_row_lengths(case, dataclasses.replace(setup, directions=directions), how)
        directions = _RowLengths(**fields, row_lengths=lengths)
    return dataclasses.replace(setup, directions=directions)


def _chain(args):
    """One chain of one variant, in a worker process (`_variant_setup`)."""
    case, path, changes, k, sweeps = args
    setup = _variant_setup(case, path, tuple(changes.items()))
    start = dispersed_start(case, setup.hull, 1, k)
    # at most 256 stored batches, and one sweep each for chains shorter than that
    r = run_chain(case, "hitandrun", sweeps, sweeps // 8, min(256, sweeps), 1, k, start=start, setup=setup)
    return r.batch_means, r.W_var, r.batch_size, r.cpu_seconds


@contextmanager
def setup_file(case: Case, setup_path: str | None) -> Iterator[tuple[str, object]]:
    """(path, directions) of the case's default setup: `setup_path` if given, else built once
    here into a temporary file that the workers read."""
    if setup_path:
        yield setup_path, load_setup(case, setup_path).directions
        return
    with tempfile.TemporaryDirectory() as tmp:
        setup = prepare(case, "hitandrun")
        path = str(Path(tmp) / "setup.npz")
        save_setup(setup, path)
        yield path, setup.directions


def compare(case: Case, setup_path: str, variants: list[tuple[dict, int]]) -> list[list]:
    """Run CHAINS chains of each variant, (changes to the DirectionSet's fields, sweeps a chain),
    over the setup at `setup_path`, each from a dispersed start with an eighth of its sweeps more
    as burn-in.

    Returns
    -------
    list of list
        One row per variant, as COLUMNS: CPU ms per sweep, the worst grain's R-hat and bulk ESS,
        the largest standard error of W, and the worst grain's bulk ESS per CPU second and
        1 / (error^2 x CPU seconds).
    """
    jobs = [(case, setup_path, changes, k, sweeps) for k in range(CHAINS) for changes, sweeps in variants]
    with ProcessPoolExecutor(2) as pool:
        runs = list(pool.map(_chain, jobs))
    rows = []
    for v, (_changes, sweeps) in enumerate(variants):
        mine = runs[v::len(variants)]
        cpu = sum(r[3] for r in mine)
        summary = summarise(np.stack([r[0] for r in mine]), np.stack([r[1] for r in mine]), mine[0][2])
        verdict = converged(summary)
        err = float(summary.err[summary.informative].max())
        rows.append([round(1e3 * cpu / (CHAINS * sweeps), 2), round(verdict.rhat_max, 4),
                     round(verdict.ess_bulk_min), float(f"{err:.3g}"), round(verdict.ess_bulk_min / cpu, 3),
                     float(f"{1 / (err ** 2 * cpu):.4g}")])
    return rows
