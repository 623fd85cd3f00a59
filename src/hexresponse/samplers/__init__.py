"""Exact samplers of the uniform force ensemble, and one chain runner serving both.

Layout: `base` (the engine protocol, RNG seeding, errors), one module per engine with its
numba kernel (`metropolis`, `hitandrun`), the hit-and-run directions (`directions`) and its
billiard flow over them (`billiard`), a packing's stored setup (`setups`), and the runner (`chains`).
"""
from .base import SamplerError, SamplerInvariantError
from .chains import (
    SAMPLERS,
    ChainResult,
    check_sampler,
    default_sampler,
    dispersed_start,
    run_chain,
    sampling_problems,
)
from .setups import Setup, load_setup, prepare, save_setup, shares_directions

__all__ = ["SAMPLERS", "ChainResult", "SamplerError", "SamplerInvariantError", "Setup", "check_sampler",
           "default_sampler", "dispersed_start", "load_setup", "prepare", "run_chain", "sampling_problems",
           "save_setup", "shares_directions"]
