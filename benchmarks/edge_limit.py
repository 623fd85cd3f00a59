"""The thermodynamic limit of the edge at p2 = 0, from N = 10 to 80: h(z), its models, and
whether the fit from N <= 40 predicts N = 60 and 80.

Run by hand:  .venv/bin/python benchmarks/edge_limit.py [--cores 2]
              .venv/bin/python benchmarks/edge_limit.py --from-run DIR --code REV
Runs the pipeline on config/extended.yaml for the scaling collapse and Fig 5 only, which need
only its p2 = 0 cases (N = 10, 20, 30, 40, 60 and 80 at p1 = 2, F = 1; ~10 min on 2 cores here),
not the N = 60 and 80 pressure cases that hold most of that grid's cost:

    snakemake -j2 --configfile config/extended.yaml <results>/analysis/collapse.json <Fig 5>

then reads its collapse.json and the response datasets and writes benchmarks/records/edge_limit.json:
- per reported depth z (1/4, 1/2, 3/4) and edge model: the N fitted, h (or b for A N^-b) with
  its error, chi^2/dof and AIC, and which model has the lowest AIC at that depth;
- the out-of-sample test: h + c/N on N <= 40 against G at N = 60 and 80, with the pulls;
- the interior exponent, the one global b, and every case's convergence.
With --from-run, nothing runs: DIR is the results folder of such a run made at commit REV.
docs/model.md ("Scaling collapse and the thermodynamic limit") renders it.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import xarray as xr
import yaml
from _record import ROOT, write_record

from hexresponse.layout import Layout

CONFIG = ROOT / "config" / "extended.yaml"
FIGURE = "fig5_thermodynamic_limit"
COLUMNS = ["z", "model", "N fitted", "h (b for A N^-b)", "error", "chi²/dof", "AIC", "AIC at this z"]


def _run(results: Path, cores: int) -> None:
    layout = Layout(str(results))
    targets = [layout.collapse("json"), layout.figure(FIGURE, "png")]
    command = [str(Path(sys.executable).with_name("snakemake")), f"-j{cores}", "--workflow-profile",
               "profiles/default", "--configfile", str(CONFIG), "--", *targets]
    print(" ".join(command), flush=True)
    subprocess.run(command, cwd=ROOT, check=True)


def _model_rows(collapse: dict, depths) -> list[list]:
    rows = []
    for d in collapse["edge"]["per_depth"]:
        if not any(abs(d["z"] - z) < 1e-9 for z in depths):
            continue
        lowest = min(d["fits"], key=lambda m: d["fits"][m]["aic"])
        for m, f in d["fits"].items():
            value, err = (f["b"], f["b_err"]) if m == "A N^-b" else (f["h"], f["h_err"])
            chi2_dof = round(f["chi2"] / f["dof"], 2) if f["dof"] > 0 else "no dof"
            rows.append([f"{d['z']:g}", m, " ".join(map(str, d["N_used"])), round(value, 5), round(err, 5),
                         chi2_dof, round(f["aic"], 2), "lowest" if m == lowest else ""])
    return rows


def _extrapolation_rows(collapse: dict) -> list[list]:
    return [[f"{t['z']:g}", t["N"], " ".join(map(str, t["fitted_N"])), round(t["G"], 5), round(t["G_err"], 5),
             round(t["predicted"], 5), round(t["predicted_err"], 5), round(t["pull"], 2),
             "no dof" if math.isnan(t["fit_chi2_dof"]) else round(t["fit_chi2_dof"], 2)]
            for t in collapse["extrapolation"]]


def _case_rows(results: Path, Ns) -> list[list]:
    """Convergence of the collapse's cases: the p2 = 0 rigid-wall datasets of p1 = 2, F = 1."""
    rows = []
    for path in Path(results, "response").glob("N*_p1-2_p2-0_F1_rigid.nc"):
        with xr.open_dataset(path) as ds:
            a = ds.attrs
        if int(a["N"]) in Ns:
            rows.append([int(a["N"]), bool(int(a["converged"])), round(float(a["rhat_max"]), 4),
                         round(float(a["ess_bulk_min"]), 1), int(a["sweeps"])])
    return sorted(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--from-run", type=Path, help="record this results folder of a run already made")
    parser.add_argument("--code", help="with --from-run: the commit that run was made at")
    args = parser.parse_args()
    if (args.from_run is None) != (args.code is None):
        parser.error("--from-run and --code go together")
    config = yaml.safe_load(CONFIG.read_text())
    results = args.from_run or ROOT / config["results_dir"]
    if args.from_run is None:
        _run(results, args.cores)
    collapse = json.loads(Path(Layout(str(results)).collapse("json")).read_text())
    depths = config["analysis"]["edge_depths"]
    interior, power = collapse["interior"], collapse["edge"]["power_law"]
    summary = (f"interior a = {interior['a']:.4f} ± {interior['a_err']:.4f} ({interior['preferred']}, "
               f"chi²/dof {interior['chi2_dof']:.2f}); one b over the shared depths {power['b']:.3f} ± "
               f"{power['b_err']:.3f} (chi²/dof {power['chi2_dof']:.0f}); preferred edge model on the shared "
               f"depths: {collapse['edge']['preferred']}")
    code = args.code or "this commit"
    write_record(
        "edge_limit", COLUMNS, _model_rows(collapse, depths),
        f"The edge G(x = z/2, z) at p2 = 0 (p1 = 2, F = 1, rigid wall), N = {collapse['N']}, from the "
        f"scaling collapse of config/extended.yaml run at {code} (results/extended/analysis/collapse.json): "
        f"each model fitted per depth, errors scaled by the Birge ratio where a fit has dof left, AIC = "
        f"chi² + 2k; {summary}",
        tables=[{"title": "Out of sample: h + c/N fitted on N <= 40, against the larger N",
                 "columns": ["z", "N", "N fitted", "G", "error", "predicted", "error", "pull", "fit chi²/dof"],
                 "rows": _extrapolation_rows(collapse)},
                {"title": "The cases", "columns": ["N", "converged", "R-hat max", "bulk ESS min", "sweeps per chain"],
                 "rows": _case_rows(results, collapse["N"])}])
    return 0


if __name__ == "__main__":
    sys.exit(main())
