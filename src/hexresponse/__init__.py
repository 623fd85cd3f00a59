"""hexresponse: response of a hexagonal granular packing in the uniform force ensemble."""
import os as _os
import platform as _platform

__version__ = "0.1.0"

BLAS_CORETYPE = "Haswell"   # OpenBLAS's AVX2 kernels, which every x86-64 CPU since 2013 runs


def runs_blas_coretype() -> bool:
    """Whether this CPU runs BLAS_CORETYPE's kernels: an x86-64 CPU with AVX2 (read from
    /proc/cpuinfo; False where that cannot be read)."""
    if _platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    try:
        with open("/proc/cpuinfo") as fh:
            return " avx2" in fh.read()
    except OSError:
        return False


def _pin_blas_kernels() -> None:
    """Fix OpenBLAS's kernels to BLAS_CORETYPE's on a CPU that runs them (`runs_blas_coretype`).

    OpenBLAS picks its kernels by CPU, and its AVX-512 kernels round otherwise than its AVX2
    ones: the hit-and-run direction set, and so every chain, would depend on the CPU that ran
    it (a cluster mixes CPU kinds). The variable takes effect only if set before numpy loads
    OpenBLAS, so it is set when the package is imported: the command line imports it first,
    and snakemake's jobs inherit the variable from the workflow, which imports the package.
    A script that imports numpy before hexresponse sets it itself. A value already set wins.
    """
    if runs_blas_coretype():
        _os.environ.setdefault("OPENBLAS_CORETYPE", BLAS_CORETYPE)


_pin_blas_kernels()
