"""For the kernel benchmarks: a sampler module as it was at an earlier commit, importable beside today's."""
from __future__ import annotations

import importlib
import importlib.util
import subprocess
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sampler_module(name: str, rev: str | None):
    """`hexresponse.samplers.<name>` today (rev None), or as `git show REV` has it, imported as
    `hexresponse.samplers.<name>_then` (same package, so it uses today's tables and helpers)."""
    if rev is None:
        return importlib.import_module(f"hexresponse.samplers.{name}")
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:src/hexresponse/samplers/{name}.py"],
                          capture_output=True, text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / f"{name}_then.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(f"hexresponse.samplers.{name}_then", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
