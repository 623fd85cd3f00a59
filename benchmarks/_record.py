"""Records: what a benchmark or a full run measured, as data (benchmarks/records/<name>.json).

A record holds the date, the commit, the machine (cores, CPU model), the command and the
numbers, as rows of one table. The docs quote records only through `render_docs.py`, which
writes each record's table between markers in the docs; a test checks the two agree.
"""
from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "benchmarks" / "records"


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    return {"cores": os.cpu_count(), "cpu": _cpu_model(), "system": platform.platform()}


def commit() -> str:
    out = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    # the records themselves are not the code measured: one run's record must not mark the next dirty
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "--untracked-files=no", "--",
                            ".", ":!benchmarks/records"], capture_output=True, text=True).stdout.strip()
    return out.stdout.strip() + ("+dirty" if dirty else "") if out.returncode == 0 else "unknown"


def write_record(name: str, columns: list[str], rows: list[list], caption: str, **extra) -> Path:
    """Write benchmarks/records/<name>.json (atomically) and return its path."""
    record = {"name": name, "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
              "commit": commit(), "machine": machine(), "command": " ".join(["python", *sys.argv]),
              "caption": caption, "columns": columns, "rows": rows, **extra}
    RECORDS.mkdir(parents=True, exist_ok=True)
    path = RECORDS / f"{name}.json"
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    os.replace(tmp, path)
    return path


def with_recorded_rows(name: str, rows: list[list], key_columns: int) -> list[list]:
    """`rows` and the rows of benchmarks/records/<name>.json whose first `key_columns` values no
    row of `rows` has: what a benchmark run with --add keeps of its earlier runs."""
    path = RECORDS / f"{name}.json"
    if not path.exists():
        return list(rows)
    new = {tuple(r[:key_columns]) for r in rows}
    return [r for r in json.loads(path.read_text())["rows"] if tuple(r[:key_columns]) not in new] + list(rows)
