"""What a case will cost, estimated before any job from its size alone.

Every estimate is a closed form in N and P (no packing is built), so a config with an
N = 2000 case is judged in microseconds. The forms follow what the jobs hold and do:
- a packing has n = (N + 1) P - floor((N + 1)/2) grains and about 3n forces;
- a chain stores `batches` batch means of W per grain; the merge holds every chain of the
  loaded and the unloaded packing at once;
- hit-and-run's direction set is dominated by its V modes, one per grain with a down-left
  contact, each along two lines to the floor and three rows: about n/4 modes of 2N + 5P
  entries; its setup finds ~3N dense boundary modes by block inverse iteration with one sparse factor;
- a Metropolis sweep updates every q of the triangle below the load, each over its cone;
- a hit-and-run sweep ends with a billiard flow (without friction, and with friction under
  pressure) whose reflections each update a column of the frame's Gram matrix, which the chain
  holds up to a limit, or pass over every force above it.
The coefficients were measured on the development machine (benchmarks/bench_scale.py;
docs/performance.md, "The cost model against measurement") and are rounded up: an estimate
is a budget.
"""
from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass

from .case import Case
from .feasibility import carries_load_sideways, light_cone_holds

BASE_MB = 300.0                  # python, numpy, numba, scipy, xarray loaded
BYTES_PER_ENTRY = 8.0
SPARSE_BYTES_PER_ENTRY = 20.0    # value, column index and the scipy copies made while stacking
# A hit-and-run chain holds its directions once more (the kernel's CSR, value and index) and,
# where it flows (`flows`), builds the billiard's frame from them: rows scaled, then by rows and by
# columns, with scipy's copies alive at the peak. Measured at N = 160 under pressure: 2977 MB
# for a pilot, against 1362 estimated for its system and directions (benchmarks/records/slurm_slice.json).
KERNEL_BYTES_PER_ENTRY = 16.0
FRAME_BYTES_PER_ENTRY = 60.0
# A flowing chain also holds its frame's Gram matrix D^T D, which makes a reflection cost a
# column of it rather than a pass over every force (`samplers.billiard._gram_flow`), up to
# GRAM_LIMIT_MB; above it the chain flows without. Its columns hold ~GRAM_COLUMN(N) non-zeros
# (990, 1857 and 4910 measured at N = 20, 40 and 80 under pressure, with the strips of N <= 40),
# each an int32 and a float64: 2.3 GB at N = 80 with those strips, for a flow 4.5x faster there.
GRAM_BYTES_PER_ENTRY = 12
GRAM_LIMIT_MB = 4096.0
GRAM_COLUMN = (300.0, 10.6, 1.4)
# From rows of this many grains the wall strips widen (`samplers.directions.strip_widths`; a test
# ties the two), and their long rows fill the Gram matrix's columns: 6982 non-zeros per column
# at N = 80 under pressure, against 4879 without them (1.43x), so the budget is 1.45x there.
WIDE_STRIPS_FROM_P = 96
WIDE_STRIP_GRAM_FACTOR = 1.45
# The coefficients below are budgets: fitted to the measurements of benchmarks/bench_scale.py
# (benchmarks/records/scale.json, which sets each estimate beside what it measures) and rounded up.
# CPU seconds per sweep, a + b N^c: metropolis updates ~N^2/4 q's, each over its cone; hit-and-run's
# V modes, ~n/4 of ~12N entries, make its chords ~N^3 in the limit
SWEEP_SECONDS = {"metropolis": (1.2e-4, 1.4e-9, 3.6), "hitandrun": (1e-3, 3.6e-7, 2.7)}
# frictionless hit-and-run adds its billiard flow: ~0.45 x 0.1 x 3n reflections per sweep under
# pressure; at p2 = 0 a contact reflects ~N times as often (`billiard.reflection_rate`) over half
# as many forces. With the Gram matrix (below GRAM_LIMIT_MB) a reflection costs a column of it,
# ~N^1.4, so ~N^3.4 a sweep under pressure in the limit and ~N^4.4 at p2 = 0 (the flow alone: 0.54,
# 5.0 and 41.5 ms a sweep at N = 20, 40 and 80 under pressure); without, a pass over the ~3n
# forces, so ~N^4 and ~N^5
GRAM_FLOW_SWEEP_SECONDS = (0.0, 6.0e-8, 3.1)
GRAM_FLOW_SWEEP_SECONDS_P2_ZERO = (0.0, 3.5e-9, 4.4)
FLOW_SWEEP_SECONDS = (0.0, 1.1e-8, 4.0)
FLOW_SWEEP_SECONDS_P2_ZERO = (0.0, 2.0e-9, 5.0)
# CPU seconds of the setup, a + b N^c: metropolis builds one state in q-coordinates; hit-and-run
# its V modes (one small sparse solve per grain) and boundary modes (block inverse iteration on
# ~3N vectors)
SETUP_SECONDS = {"metropolis": (0.7, 1.0e-6, 2.0), "hitandrun": (2.0, 7e-4, 2.7)}
# friction against frictionless hit-and-run: memory, seconds per sweep, setup seconds (two
# variables per contact, three rows per grain, and the hull's LP); rough, from N = 10 and 20
FRICTION_FACTORS = (2.0, 2.0, 10.0)
# At p2 = 0 above tan 30 degrees only linear programs find the frictional hull, and the setup
# grows as ~N^3.3: 8 and 72 CPU s at N = 10 and 20 for mu = 1, 21 and 207 s for mu = 1000, and
# still running after 20 min at N = 40 for both (benchmarks/records/friction_setup.json). This
# law, added to the setup's, budgets 48, 280 and 2500 s.
LP_HULL_SETUP_SECONDS = (0.0, 1.2e-2, 3.3)
# friction's flow against the frictionless one: twice the forces, each reflecting about twice as
# often (rounded up from N = 20 under pressure: benchmarks/records/friction_moves_N20.json)
FRICTION_FLOW_FACTOR = 4.0
# At p2 = 0 above tan 30 degrees the load that row 0 carries sideways decays along it, and the
# flow reflects off those small forces ever more often where they slide: e^(a + b N + c N^2) per
# force per unit flow time (`sliding_reflection_rate`), fitted per mu on N = 4 to 16 (and 18, 20
# at mu = 1) within 20% at every even N (record sideways_reflections): from 13.8 at N = 4 to
# 202 727 at N = 20 at mu = 1, whose exponent's slope grows from 0.47 a layer to 0.73, so a plain
# e^(b N) fitted on small N falls short at large N; from 8.7 to 55 (N = 16) at mu = 1.5, and 3.3
# to 5.2 at mu = 2, where e^(b N) bends less than the data and so overestimates past N = 16. The
# rate falls with mu at every N, so a mu between two measured ones takes the law of the smaller,
# and one below 1 (down to tan 30 degrees, not measured) that of mu = 1.
SLIDING_REFLECTIONS = ((1.0, (0.83, 0.411, 0.0079)), (1.5, (1.78, 0.148, 0.0)), (2.0, (1.17, 0.033, 0.0)))
LARGEST_EXPONENT = math.log(sys.float_info.max)
# At mu = 1 the flow runs up to SIDEWAYS_FLOW_LAYERS layers, and at any sliding mu where its
# budgeted sweep costs no more than that (`frictional_flows`): the largest N whose flowing chains
# can reach the quick preset's targets within its work cap. Four chains of 1024 sweeps give a bulk
# ESS of 278, 254, 201 and 211 at N = 10, 12, 14 and 16 (records flow_frame_N*_mu1), so ESS 400
# takes about 1600-2000 sweeps a chain; a sweep is 5.8e6 of the engine's work at N = 12 and 2.7e7
# at N = 14, and the cap of 9.6e9 allows 1657 and 357.
SIDEWAYS_FLOW_LAYERS = 12
# A sliding flow's sweep is its reflections, each a Gram column and a block-minimum search over the
# patches' sparse frame: 0.29-0.37 us per reflection from N = 12 to 20, chords included (record
# sideways_reflections); budgeted at SECONDS_PER_SLIDING_REFLECTION over FORCES_PER_GRAIN forces a
# grain (5.0 at N = 4 to 5.8 at N = 20: two cone edges of about three contacts a grain), with
# SIDEWAYS_FLOW_TIME the flow's time per sweep (`directions.WALL_FLOW`; a test ties the two).
SECONDS_PER_SLIDING_REFLECTION = 5.0e-7
FORCES_PER_GRAIN = 6.0
SIDEWAYS_FLOW_TIME = 0.1
# Without sliding (mu >= NO_SLIDING_MU) no contact of the tail reaches its cone's edge, and the flow
# reflects ~1-2.2 times per force per unit time at every N (mu = 3 to 1000, N = 4 to 16), so it
# runs at every N; its sweep is budgeted at NO_SLIDING_FLOW_FACTOR times the frictionless flow's
# under pressure, over the chords' budget: 2.4 and 5.0 ms a sweep at N = 10 and 20, where the
# patches' flow and the chords take 0.70 and 3.4 ms at mu = 1000 (records flow_frame_N10_mu1000
# and flow_frame_N20_mu1000). At mu = 1.5 and 2 the rate still grows with N, far more slowly
# (from 8.7 to 55 and from 3.3 to 5.2 between N = 4 and 16, against 14 to 12 751 at mu = 1):
# SLIDING_REFLECTIONS holds their laws (record sideways_reflections).
NO_SLIDING_MU = 3.0
NO_SLIDING_FLOW_FACTOR = 1.0
# CPU seconds per unit of an engine's work (`work_per_sweep`: the grain or contact updates it
# counts), which turns a max_work cap into CPU time: 15-122 ns for Metropolis (a sweep's fixed
# cost weighs most at N = 10) and 5.3-20 ns for hit-and-run over the 59 packings of the friction
# grid (benchmarks/bench_work_seconds.py, record work_seconds), rounded up.
WORK_SECONDS = {"metropolis": 2.0e-7, "hitandrun": 3.0e-8}


def slides(mu: float) -> bool:
    """Whether the contacts of the sideways tail reach their cone's edge (mu < NO_SLIDING_MU), where
    the flow's reflections grow faster than e^(N/2) (`sliding_reflection_rate`); above, they stay
    flat in N."""
    return mu < NO_SLIDING_MU


def sliding_reflection_rate(N: int, mu: float = 1.0) -> float:
    """Reflections per force per unit flow time of the billiard flow at p2 = 0 where the contacts
    of the sideways tail slide (`slides`, above tan 30 degrees), for N layers at P = 2N + 1 and
    friction mu: they sit at their cone's edge, ever smaller down the tail (SLIDING_REFLECTIONS,
    the law of the largest measured mu up to `mu`). `samplers.billiard.reflection_rate` takes it
    for the engine's work. At mu = 1 past N ~ 270 it exceeds what a float holds, and is inf (so
    is any budget from it)."""
    a, b, c = SLIDING_REFLECTIONS[0][1]
    for measured_mu, law in SLIDING_REFLECTIONS[1:]:
        if measured_mu <= mu:
            a, b, c = law
    exponent = a + b * N + c * N * N
    return math.exp(exponent) if exponent < LARGEST_EXPONENT else math.inf


def sliding_flow_sweep_seconds(N: int, mu: float = 1.0) -> float:
    """The budgeted CPU seconds of one sweep's sliding flow at P = 2N + 1 and friction mu
    (`sliding_reflection_rate`): its reflections over FORCES_PER_GRAIN forces a grain for
    SIDEWAYS_FLOW_TIME, each SECONDS_PER_SLIDING_REFLECTION."""
    forces = FORCES_PER_GRAIN * n_grains(N, 2 * N + 1)
    return SECONDS_PER_SLIDING_REFLECTION * sliding_reflection_rate(N, mu) * forces * SIDEWAYS_FLOW_TIME


def layer_limited(case: Case) -> bool:
    """Whether the flow's layer limit decides if `case`'s chains flow: at p2 = 0 with sliding
    friction above tan 30 degrees (`frictional_flows`)."""
    return carries_load_sideways(case.mu, case.p2) and slides(case.mu)


def layer_setting(case: Case, layers: int) -> dict:
    """The flow's layer limit as a setting of `case`'s result, {"sideways_flow_layers": layers},
    where it decides whether the chains flow (`layer_limited`), else empty: what a job's
    parameters, `samplers.prepare`'s options and a dataset's provenance hold."""
    return {"sideways_flow_layers": layers} if layer_limited(case) else {}


def frictional_flows(p2: float, mu: float, N: int, layers: int = SIDEWAYS_FLOW_LAYERS) -> bool:
    """Whether frictional hit-and-run flows: under pressure; and at p2 = 0 where the light cone
    breaks (mu >= tan 30 degrees: the top row carries load sideways, a mode no chord mixes), at
    every N without sliding (`slides`), and with it where its budgeted sweep costs no more than
    at N = `layers`, mu = 1 (the config's sampling.sideways_flow_layers, by default
    SIDEWAYS_FLOW_LAYERS, past which the reflections off the sliding contacts cost more than the
    quick preset's work cap allows): up to N = `layers` for mu <= 1, further where the contacts
    reflect less (`sliding_flow_sweep_seconds`). `samplers.directions.frictional_flow` takes its
    flow from this; docs/performance.md, friction."""
    if p2 > 0:
        return True
    if light_cone_holds(mu):
        return False
    return not slides(mu) or sliding_flow_sweep_seconds(N, mu) <= sliding_flow_sweep_seconds(layers)


def unmixed_caution(case: Case, layers: int = SIDEWAYS_FLOW_LAYERS) -> str | None:
    """Why no move of the sampler is known to mix `case`, or None: at p2 = 0 with sliding friction
    above tan 30 degrees past `layers` (`frictional_flows`), where the flow does not run and the
    chords alone leave the sideways load unmixed (at N = 20, mu = 1 the friction grid's chains stop
    at their work cap with R-hat 1.89, record grid_friction). Said before anything is sampled, by
    the config and the command line (`samplers.check_sampler`), so that the run's NOT CONVERGED
    comes as no surprise."""
    if not carries_load_sideways(case.mu, case.p2) or frictional_flows(case.p2, case.mu, case.N, layers):
        return None
    return (f"at p2 = 0 with sliding friction above tan 30 degrees (mu < {NO_SLIDING_MU:g}) the billiard flow runs "
            f"only where a sweep costs no more than at N = {layers}, mu = 1 (sideways_flow_layers; its reflections "
            f"off the sliding contacts grow faster than e^(N/2): a flowing sweep is budgeted at "
            f"{sliding_flow_sweep_seconds(case.N, case.mu):.3g} CPU s here, against "
            f"{sliding_flow_sweep_seconds(layers):.3g} there), and the chords alone do not mix the load the top row "
            "carries sideways: expect its chains to stop at their cap, NOT CONVERGED (docs/statistics.md, the slow "
            "modes)")


def flows(case: Case, sampler: str, layers: int = SIDEWAYS_FLOW_LAYERS) -> bool:
    """Whether the chains of `case` end each sweep with the billiard flow: hit-and-run without
    friction, and with friction where `frictional_flows` (with the layer limit `layers`)."""
    return sampler == "hitandrun" and (not case.mu or frictional_flows(case.p2, case.mu, case.N, layers))


def n_grains(N: int, P: int) -> int:
    return (N + 1) * P - (N + 1) // 2


def gram_mb(case: Case) -> float:
    """The estimated memory of the Gram matrix of a flowing hit-and-run chain's frame (its
    chain holds it up to GRAM_LIMIT_MB)."""
    friction = FRICTION_FACTORS[0] if case.mu else 1.0
    wide = WIDE_STRIP_GRAM_FACTOR if case.P >= WIDE_STRIPS_FROM_P else 1.0
    entries = wide * friction ** 2 * 3 * n_grains(case.N, case.P) * _power_law(GRAM_COLUMN, case.N)
    return entries * GRAM_BYTES_PER_ENTRY / 2 ** 20


def machine_memory_mb() -> float:
    """This machine's physical memory (inf where the system does not tell)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 20
    except (ValueError, OSError, AttributeError):
        return float("inf")


def hours_text(hours: float) -> str:
    """CPU hours as a message gives them: with thousands separators, and past a million in
    powers of ten (a sliding flow at large N asks for some 1e174)."""
    return f"{hours:,.1f}" if hours < 1e6 else f"{hours:.3g}"


@dataclass(frozen=True)
class CostEstimate:
    """The budget of one packing: memory of its largest job, and CPU time."""

    case: Case
    sampler: str
    setup_mb: float
    chain_mb: float
    merge_mb: float
    setup_seconds: float
    sweep_seconds: float
    chain_seconds: float      # the longest chain the plan allows (max_sweeps and max_work, or sweeps)
    chains: int

    @property
    def peak_mb(self) -> float:
        return max(self.setup_mb, self.chain_mb, self.merge_mb)

    @property
    def cpu_hours(self) -> float:
        return (self.setup_seconds + self.chains * self.chain_seconds) / 3600

    def describe(self) -> str:
        return (f"peak memory {self.peak_mb:,.0f} MB (setup {self.setup_mb:,.0f}, chain {self.chain_mb:,.0f}, "
                f"merge {self.merge_mb:,.0f}), setup {self.setup_seconds:,.0f} s, {1e3 * self.sweep_seconds:.3g} ms "
                f"per sweep, up to {hours_text(self.cpu_hours)} CPU hours")


def estimate(case: Case, sampler: str, chains: int, batches: int, longest_chain: int,
             max_work: float | None = None, uncapped_sweeps: int = 0,
             sideways_flow_layers: int = SIDEWAYS_FLOW_LAYERS) -> CostEstimate:
    """The estimate for `case` sampled by `sampler` with `chains` chains of at most
    `longest_chain` sweeps, storing `batches` batch means each; with `max_work`, the sweeps past
    `uncapped_sweeps` (the pilot and the floor, which run whatever the cap) do at most that much
    of the engine's work, WORK_SECONDS[sampler] CPU seconds a unit. The billiard flow runs where
    `flows` says, with the layer limit `sideways_flow_layers`."""
    flowing = flows(case, sampler, sideways_flow_layers)
    N, P = case.N, case.P
    n = n_grains(N, P)
    mb = 1.0 / 2 ** 20
    friction = FRICTION_FACTORS if case.mu else (1.0, 1.0, 1.0)
    system_mb = friction[0] * 3 * n * 6 * SPARSE_BYTES_PER_ENTRY * mb          # A, W_map and their transposes
    if sampler == "hitandrun":
        v_entries = (n / 4) * (2 * N + 5 * P)
        block = 4 * (3 * N + 16) * 3 * n * BYTES_PER_ENTRY         # the iterated block and its copies
        factor = 3 * n * 8 * P * BYTES_PER_ENTRY                     # the inverse iteration's factor: bandwidth ~ 8P
        directions_mb = friction[0] * (v_entries * SPARSE_BYTES_PER_ENTRY * mb + 3 * N * 3 * n * BYTES_PER_ENTRY * mb)
        setup_mb = BASE_MB + system_mb + directions_mb + friction[0] * (block + factor) * mb
    else:
        directions_mb = 0.0
        setup_mb = BASE_MB + system_mb
    batch_mb = batches * n * BYTES_PER_ENTRY * mb
    chain_mb = BASE_MB + system_mb + directions_mb + 3 * batch_mb
    if sampler == "hitandrun":
        per_entry = KERNEL_BYTES_PER_ENTRY + (FRAME_BYTES_PER_ENTRY if flowing else 0.0)
        chain_mb += friction[0] * v_entries * per_entry * mb
        if flowing:
            chain_mb += min(gram_mb(case), GRAM_LIMIT_MB)
    packings = 2 if case.p2 > 0 else 1
    merge_mb = BASE_MB + 2 * packings * chains * batch_mb
    sweep_seconds = friction[1] * _power_law(SWEEP_SECONDS[sampler], N) * (P / (2 * N + 1))
    if flowing:
        if carries_load_sideways(case.mu, case.p2):   # flowing there means above tan 30 degrees
            flow_seconds = (sliding_flow_sweep_seconds(N, case.mu) if slides(case.mu)
                            else NO_SLIDING_FLOW_FACTOR * _power_law(GRAM_FLOW_SWEEP_SECONDS, N))
        else:
            if gram_mb(case) <= GRAM_LIMIT_MB:
                flow = GRAM_FLOW_SWEEP_SECONDS if case.p2 > 0 else GRAM_FLOW_SWEEP_SECONDS_P2_ZERO
            else:
                flow = FLOW_SWEEP_SECONDS if case.p2 > 0 else FLOW_SWEEP_SECONDS_P2_ZERO
            flow_seconds = (FRICTION_FLOW_FACTOR if case.mu else 1.0) * _power_law(flow, N)
        sweep_seconds += flow_seconds * (P / (2 * N + 1)) ** 2
    chain_seconds = sweep_seconds * longest_chain
    if max_work:
        chain_seconds = min(chain_seconds, sweep_seconds * uncapped_sweeps + max_work * WORK_SECONDS[sampler])
    setup_seconds = friction[2] * _power_law(SETUP_SECONDS[sampler], N)
    if carries_load_sideways(case.mu, case.p2):
        setup_seconds += _power_law(LP_HULL_SETUP_SECONDS, N)
    return CostEstimate(case, sampler, setup_mb, chain_mb, merge_mb, setup_seconds, sweep_seconds,
                        chain_seconds, chains)


# A packing's pilots run in its setup's job when together they take less than this (estimated;
# config key scheduling.pilots_apart_seconds): a job's start-up (~1.5 s) is then much of a
# pilot's time. Longer ones run as jobs of their own, side by side: on two cores the loaded
# packing's setup then waits for its baseline's setup only, and on a cluster a pilot of
# N = 160 is one job, not an eighth of one.
PILOTS_APART_SECONDS = 120.0


def pilots_apart(cost: CostEstimate, burn_in: int, limit: float = PILOTS_APART_SECONDS) -> bool:
    """Whether the packing of `cost` runs each chain's pilot of `burn_in` sweeps as a job of its
    own: where together they are estimated above `limit` CPU seconds."""
    return cost.chains * burn_in * cost.sweep_seconds > limit


def setup_job_seconds(cost: CostEstimate, burn_in: int, limit: float = PILOTS_APART_SECONDS) -> float:
    """The estimated CPU seconds of the packing's setup job: the setup, then every chain's pilot
    of `burn_in` sweeps unless they are jobs of their own (`pilots_apart` at `limit`)."""
    pilots = 0 if pilots_apart(cost, burn_in, limit) else cost.chains
    return cost.setup_seconds + pilots * burn_in * cost.sweep_seconds


def _power_law(law: tuple[float, float, float], N: int) -> float:
    a, b, c = law
    return a + b * N ** c


class TooLargeCase(ValueError):
    """A case whose estimate exceeds a budget; the message names the case, the estimate and the limit."""

    def __init__(self, message: str, cost: CostEstimate, limit: float):
        super().__init__(message)
        self.cost = cost
        self.limit = limit


def check_budget(cost: CostEstimate, memory_mb: float | None = None, cpu_hours: float | None = None,
                 label: str | None = None, memory_source: str = "the memory limit",
                 cpu_source: str = "the CPU limit") -> CostEstimate:
    """Raise TooLargeCase if the estimate's peak memory exceeds memory_mb (default: 90% of this
    machine's) or its CPU time exceeds cpu_hours; return the estimate otherwise. The sources
    name where each limit comes from, for the message."""
    label = label or cost.case.describe()
    if memory_mb is None:
        memory_mb, memory_source = 0.9 * machine_memory_mb(), "90% of this machine's memory"
    if cost.peak_mb > memory_mb:
        raise TooLargeCase(f"{label} is too large for this machine: its estimated peak memory is "
                           f"{cost.peak_mb:,.0f} MB, above the limit of {memory_mb:,.0f} MB ({memory_source}); "
                           f"estimate: {cost.describe()}", cost, memory_mb)
    if cpu_hours is not None and cost.cpu_hours > cpu_hours:
        raise TooLargeCase(f"{label} may need {hours_text(cost.cpu_hours)} CPU hours, above {cpu_source} = "
                           f"{cpu_hours:g}; estimate: {cost.describe()}", cost, cpu_hours)
    return cost
