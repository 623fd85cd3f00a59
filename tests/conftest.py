import numpy as np


def mirror(packing, values):
    """Per-grain values reflected about X0 (column j -> n_i - 1 - j in every row)."""
    out = np.empty_like(values)
    for i in range(packing.N + 1):
        s, e = packing.row_start[i], packing.row_start[i + 1]
        out[s:e] = values[s:e][::-1]
    return out
