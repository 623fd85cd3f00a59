"""Exact samplers of the uniform force ensemble, and one chain runner serving both."""
from .chains import SAMPLERS, ChainResult, SamplerError, default_sampler, run_chain, sampling_problems

__all__ = ["SAMPLERS", "ChainResult", "SamplerError", "default_sampler", "run_chain", "sampling_problems"]
