"""The command line: datasets, clear refusals with exit status 2, no partial files."""
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

CASE = ["--N", "3", "--p1", "2", "--p2", "0", "--F", "1"]


def run(*args, **kw):
    return subprocess.run([sys.executable, "-m", "hexresponse", *args], capture_output=True, text=True, **kw)


@pytest.mark.parametrize("command", ["exact", "sample", "response"])
def test_help(command):
    out = run(command, "--help")
    assert out.returncode == 0 and "--right-wall" in out.stdout


def test_exact_dataset_layout(tmp_path):
    path = tmp_path / "exact.nc"
    out = run("exact", *CASE, "--out", str(path))
    assert out.returncode == 0, out.stderr
    ds = xr.open_dataset(path)
    for var in ("G", "G_err", "W", "W_err", "W0", "W0_err", "X", "x", "z"):
        assert var in ds.variables
    assert ds.G.dims == ("i", "j") and ds.sizes == {"i": 4, "j": 7}
    assert np.isnan(ds.G.values[1, 6]) and np.isnan(ds.X.values[3, 6])   # odd rows are one shorter
    assert float(np.nanmax(np.abs(ds.G_err.values))) == 0.0
    assert ds.G.values[3, 1] == pytest.approx(1 / 7, abs=1e-10)
    for attr in ("N", "P", "p1", "p2", "F", "right_wall", "sampler", "sweeps", "chains", "seed",
                 "rhat_max", "ess_bulk_min", "hexresponse_version", "git_commit", "package_versions"):
        assert attr in ds.attrs


def test_exact_in_the_qmodel_regime_writes_rationals(tmp_path):
    # dimension 10, beyond vertex enumeration: the q-model rationals answer instead
    path = tmp_path / "exact.nc"
    out = run("exact", "--N", "4", "--P", "9", "--p1", "1", "--p2", "0", "--F", "0.5", "--out", str(path))
    assert out.returncode == 0, out.stderr
    ds = xr.open_dataset(path)
    assert ds.attrs["exact_method"] == "qmodel"
    assert ds.G_rational.values[4, 2] == "1/11" and ds.G_rational.values[4, 0] == ""
    assert ds.G.values[4, 2] == pytest.approx(1 / 11, abs=1e-15)


SHORT = ("--sweeps", "320", "--batches", "32")  # a short chain, for inputs refused before it runs


@pytest.mark.parametrize("args,message", [
    (["exact", "--N", "3", "--P", "6", "--p1", "1", "--p2", "0", "--F", "1"], "P must be odd"),
    (["exact", "--N", "0", "--p1", "1", "--p2", "0", "--F", "1"], "N must be >= 1"),
    (["exact", "--N", "3", "--p1", "-1", "--p2", "0", "--F", "1"], "pressures must be >= 0"),
    (["exact", "--N", "3", "--p1", "1", "--p2", "0", "--F", "0"], "F must be > 0"),
    (["exact", "--N", "3", "--p1", "0", "--p2", "1", "--F", "1"], "infeasible"),
    (["response", "--N", "2", "--P", "3", "--p1", "0.1", "--p2", "0", "--F", "10", *SHORT], "infeasible"),
    (["sample", *CASE, "--right-wall", "piston", "--sampler", "metropolis", *SHORT], "hitandrun"),
    (["exact", "--N", "3", "--P", "7", "--p1", "1", "--p2", "1", "--F", "1"], "exceeds"),
    (["response", "--N", "2000", "--p1", "1", "--p2", "1", "--F", "10", *SHORT], "too large for this"),
    (["exact", "--N", "1", "--P", "3", "--p1", "1", "--p2", "0", "--F", "1", "--mu", "-0.1"], "mu must be >= 0"),
    (["exact", "--N", "1", "--P", "3", "--p1", "1", "--p2", "0", "--F", "1", "--mu", "nan"], "mu must be finite"),
    (["sample", *CASE, "--mu", "0.3", "--sampler", "metropolis", *SHORT], "cannot sample friction"),
    (["sample", *CASE, "--sweeps", "10000000000", "--batches", "32", "--max-cpu-hours", "1"],
     "above --max-cpu-hours = 1"),
])
def test_bad_input_exits_2_with_one_line_and_no_file(tmp_path, args, message):
    path = tmp_path / "out.nc"
    out = run(*args, "--out", str(path))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in out.stderr
    assert not path.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("hours", ["0", "-1", "nan", "inf", "soon"])
def test_a_cpu_limit_that_is_no_positive_number_is_refused(tmp_path, hours):
    out = run("sample", *CASE, *SHORT, "--max-cpu-hours", hours, "--out", str(tmp_path / "out.nc"))
    assert out.returncode == 2 and "argument --max-cpu-hours:" in out.stderr and "Traceback" not in out.stderr
    assert list(tmp_path.iterdir()) == []


def test_the_flows_layer_limit_is_an_option_recorded_where_it_decides(tmp_path):
    """At p2 = 0 with sliding friction above tan 30 degrees the flow runs up to --sideways-flow-layers:
    below that N the run warns it will not mix; the response's provenance names the limit."""
    path = tmp_path / "response.nc"
    out = run("response", *CASE, "--mu", "1", *SHORT, "--chains", "2", "--quiet", "--sideways-flow-layers", "2",
              "--out", str(path))
    assert out.returncode == 0, out.stderr
    assert "no more than at N = 2, mu = 1 (sideways_flow_layers" in out.stderr
    assert "sideways_flow_layers" in str(xr.open_dataset(path).attrs)
    bad = run("sample", *CASE, *SHORT, "--sideways-flow-layers", "0", "--out", str(tmp_path / "bad.nc"))
    assert bad.returncode == 2 and "argument --sideways-flow-layers:" in bad.stderr
    assert not (tmp_path / "bad.nc").exists()


def test_a_run_within_its_cpu_limit_runs(tmp_path):
    path = tmp_path / "chain.nc"
    out = run("sample", *CASE, *SHORT, "--quiet", "--max-cpu-hours", "1", "--out", str(path))
    assert out.returncode == 0, out.stderr
    assert path.exists()


def test_metropolis_under_pressure_runs_with_a_warning(tmp_path):
    """Metropolis can sample a pressure case but does not mix there: the run goes on, and says so."""
    path = tmp_path / "chain.nc"
    out = run("sample", "--N", "2", "--P", "5", "--p1", "1", "--p2", "1", "--F", "3", "--sampler", "metropolis",
              *SHORT, "--quiet", "--out", str(path))
    assert out.returncode == 0, out.stderr
    assert "does not mix under top pressure" in out.stderr and path.exists()
    # one line, naming the case, without the package's source line echoed under it
    caution = [line for line in out.stderr.splitlines() if "does not mix" in line]
    assert len(caution) == 1 and caution[0].startswith("MixingCaution: case N=2, P=5, p1=1, p2=1, F=3")
    assert "warnings.warn" not in out.stderr


def test_the_cli_warns_where_no_move_mixes_a_frictional_case(tmp_path):
    """The config's caution for sliding friction above tan 30 degrees past the flow's reach comes
    from the CLI too (the same check), before the case is costed; an absurd chain count then
    stops it in the budget, before any LP, so the test stays cheap."""
    path = tmp_path / "out.nc"
    out = run("response", "--N", "13", "--p1", "2", "--p2", "0", "--F", "1", "--mu", "1", "--chains", "10000000",
              "--sweeps", "32", "--batches", "32", "--out", str(path))
    assert out.returncode == 2 and not path.exists()
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 2 and "Traceback" not in out.stderr
    assert lines[0].startswith("MixingCaution: case N=13, P=27, p1=2, p2=0, F=1, right_wall=rigid, mu=1: ")
    assert "billiard flow runs only where a sweep costs no more than at N = 12, mu = 1" in lines[0]
    assert lines[1].startswith("error: case N=13") and "too large for this machine" in lines[1]
    # below the flow's reach the same case flows, and nothing is said
    out = run("response", "--N", "12", "--p1", "2", "--p2", "0", "--F", "1", "--mu", "1", "--chains", "10000000",
              "--sweeps", "32", "--batches", "32", "--out", str(path))
    assert out.returncode == 2 and "MixingCaution" not in out.stderr


def test_response_is_bit_identical_for_the_same_seed(tmp_path):
    args = ["response", "--N", "3", "--P", "5", "--p1", "1", "--p2", "1", "--F", "2", "--sweeps", "640",
            "--chains", "2", "--batches", "32", "--seed", "7", "--quiet"]
    a, b = tmp_path / "a.nc", tmp_path / "b.nc"
    assert run(*args, "--out", str(a)).returncode == 0
    assert run(*args, "--out", str(b)).returncode == 0
    ga, gb = xr.open_dataset(a), xr.open_dataset(b)
    assert ga.G.values.tobytes() == gb.G.values.tobytes()
    assert ga.G_err.values.tobytes() == gb.G_err.values.tobytes()
    assert ga.attrs["seeds"] == gb.attrs["seeds"]
    assert "W0" in ga and float(ga.W0.sum()) > 0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_sample_leaves_no_file(tmp_path, sig):
    path = tmp_path / "chain.nc"
    proc = subprocess.Popen([sys.executable, "-m", "hexresponse", "sample", "--N", "20", "--p1", "1", "--p2", "1",
                             "--F", "10", "--sweeps", "10000000", "--out", str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(8)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "interrupted" in err
    assert list(tmp_path.iterdir()) == []
