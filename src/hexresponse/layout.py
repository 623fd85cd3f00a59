"""Where every result lives, and what a response dataset holds.

The one owner of result paths: the workflow rules build their outputs from `Layout`
(with wildcard patterns as the default arguments), and the jobs and the output checker
use the same methods, so no path is spelled twice. The dataset schema (variables, their
CF long_name and units, required attributes) is here for the same reason: `io` writes it
and `checks` reads it.

Units: forces are in units of the side pressure's force unit (the unit of p1, p2 and F;
grains have unit diameter), written "force"; reduced quantities are dimensionless ("1").
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

# The version of every file the package writes (chain, pilot, summary, response and state
# datasets, setups). A file of another version is refused with one message (`io.OtherVersion`),
# and the sampling rules take it as a param, so a new version resamples. Bump it when what a
# file holds, or what its numbers mean, changes (CHANGELOG.md).
FORMAT_VERSION = 2

FORCE_UNIT = "force"   # the unit of p1, p2 and F, whatever it is
DIMENSIONLESS = "1"    # CF's unit of a pure number

# the coordinate that names a class of contacts, in chain files and response datasets
FORCE_CLASS_ATTRS = {"long_name": "class of contacts (forces.force_classes: region and orientation)",
                     "units": DIMENSIONLESS}

# name: (long_name, units) of every data variable and coordinate of a response dataset
RESPONSE_VARIABLES = {
    "G": ("response G(i,j) = (<W>_F - <W>_0)/F", DIMENSIONLESS),
    "G_err": ("one standard error of G", DIMENSIONLESS),
    "W": ("mean vertical force passed down, loaded", FORCE_UNIT),
    "W_err": ("one standard error of W", FORCE_UNIT),
    "W0": ("mean vertical force passed down, unloaded (F = 0)", FORCE_UNIT),
    "W0_err": ("one standard error of W0", FORCE_UNIT),
    "rhat": ("rank-normalised split R-hat of the batch means of W, loaded chains", DIMENSIONLESS),
    "ess": ("effective number of independent sweeps, var(W) / W_err^2", DIMENSIONLESS),
    "ess_bulk": ("bulk ESS of the batch means of W, loaded chains (rank-normalised)", DIMENSIONLESS),
    "ess_tail": ("tail ESS of the batch means of W, loaded chains (5% and 95% quantiles)", DIMENSIONLESS),
    "tau": ("integrated autocorrelation time of W by batch means, in sweeps", DIMENSIONLESS),
    "i": ("layer, 0 on top", DIMENSIONLESS),
    "j": ("column within the layer, 0 on the left", DIMENSIONLESS),
    "X": ("horizontal position X in grain diameters", DIMENSIONLESS),
    "x": ("reduced position (X - X0)/N", DIMENSIONLESS),
    "z": ("reduced depth i/N", DIMENSIONLESS),
}
REQUIRED_VARIABLES = ("G", "G_err", "W", "W_err", "W0", "W0_err", "X", "x", "z")
REQUIRED_ATTRS = ("N", "P", "p1", "p2", "F", "right_wall", "sampler", "sweeps", "chains", "seed",
                  "rhat_max", "ess_bulk_min", "hexresponse_version", "git_commit", "package_versions", "config",
                  "seeds", "Conventions", "title", "history", "source", "references")


@dataclass(frozen=True)
class Layout:
    """Every path of a pipeline run under `root` (config key results_dir)."""

    root: str = "results"

    def _path(self, *parts: str) -> str:
        return "/".join((self.root, *parts))

    # --- sampling: one folder per packing -------------------------------------------------
    def setup(self, packing: str = "{packing}") -> str:
        return self._path("chains", packing, "setup.npz")

    def pilots(self, packing: str = "{packing}") -> str:
        """The folder of a packing's pilots, where the setup's job writes them all."""
        return self._path("chains", packing, "pilots")

    def pilot(self, packing: str = "{packing}", chain="{chain}") -> str:
        """Chain `chain`'s pilot, where it is a job of its own (`cost.pilots_apart`)."""
        return self._path("chains", packing, f"pilot{chain}.nc")

    @staticmethod
    def pilot_in(pilots: str, chain) -> str:
        """Chain `chain`'s pilot in the folder `pilots`."""
        return f"{pilots}/pilot{chain}.nc"

    @staticmethod
    def pilot_files(pilots, chains: int) -> list[str]:
        """Every chain's pilot file, from a job's pilot inputs: one folder (`pilots`) or the
        `chains` files of the pilots' own jobs (`pilot`)."""
        pilots = [str(p) for p in ([pilots] if isinstance(pilots, (str, Path)) else pilots)]
        if len(pilots) == 1 and Path(pilots[0]).is_dir():
            return [Layout.pilot_in(pilots[0], c) for c in range(chains)]
        if len(pilots) != chains:
            raise ValueError(f"{len(pilots)} pilot files for {chains} chains: {pilots}")
        return pilots

    def chain(self, packing: str = "{packing}", chain="{chain}") -> str:
        return self._path("chains", packing, f"chain{chain}.nc")

    def extension_plan(self, packing: str = "{packing}") -> str:
        return self._path("chains", packing, "extension_plan.json")

    def production_summary(self, packing: str = "{packing}") -> str:
        return self._path("chains", packing, "production_summary.nc")

    def extension(self, packing: str = "{packing}", chain="{chain}") -> str:
        return self._path("chains", packing, f"extension{chain}.nc")

    def state(self) -> str:
        return self._path("state", "fig1_state.nc")

    # --- merged and analysed --------------------------------------------------------------
    def response(self, case: str = "{case}") -> str:
        return self._path("response", f"{case}.nc")

    def collapse(self, ext: str) -> str:
        return self._path("analysis", f"collapse.{ext}")

    def penetration(self, ext: str) -> str:
        """The decay length and width of the lattice-direction peaks under pressure."""
        return self._path("analysis", f"penetration.{ext}")

    def force_distribution(self, ext: str) -> str:
        """Tail fits of the contact-force distribution P(f), per case and contact class."""
        return self._path("analysis", f"force_distribution.{ext}")

    def friction(self, ext: str) -> str:
        """Fig 9's numbers: edge, contrast and peak width at z = 1/2 against mu."""
        return self._path("analysis", f"friction.{ext}")

    def friction_width(self, ext: str) -> str:
        """Fig 10's numbers: each friction case's width against depth, its exponent, the collapse."""
        return self._path("analysis", f"friction_width.{ext}")

    def findings(self, ext: str) -> str:
        """The paper's claims with numbers and verdicts (md: the page, json: the rows)."""
        return self._path("analysis", f"findings.{ext}")

    def convergence(self) -> str:
        return self._path("convergence.csv")

    def figure(self, name: str, ext: str) -> str:
        return self._path("figures", f"{name}.{ext}")

    # --- bookkeeping ----------------------------------------------------------------------
    def feasibility_cache(self) -> str:
        """Folder of the LP verdicts of cases no closed form decides (one small JSON per case)."""
        return self._path("cache", "feasibility")

    def log(self, stage: str, name: str) -> str:
        return self._path("logs", stage, f"{name}.log")

    def benchmark(self, stage: str, name: str) -> str:
        return self._path("benchmarks", stage, f"{name}.tsv")
