"""Exact samplers of the uniform force ensemble, and one chain runner serving both.

Layout: `base` (the engine protocol, RNG seeding, errors), one module per engine with its
numba kernel (`metropolis`, `hitandrun`), the hit-and-run directions (`directions`) and its
billiard flow over them (`billiard`), a packing's stored setup (`setups`), and the runner (`chains`).
"""
from .base import SamplerError, SamplerInvariantError
from .chains import SAMPLERS, ChainResult, default_sampler, dispersed_start, run_chain, sampling_problems
from .metropolis import metropolis_caution, metropolis_refusal
from .setups import Setup, load_setup, prepare, save_setup, shares_directions

__all__ = ["SAMPLERS", "ChainResult", "SamplerError", "SamplerInvariantError", "Setup", "default_sampler",
           "dispersed_start", "load_setup", "metropolis_caution", "metropolis_refusal", "prepare", "run_chain",
           "sampling_problems", "save_setup", "shares_directions"]
