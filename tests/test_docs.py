"""The docs quote measurements only from records: every rendered table matches its record."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_record_table_in_the_docs_matches_its_record():
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "render_docs.py"), "--check"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


def test_every_record_says_when_where_and_how_it_was_measured():
    for path in (ROOT / "benchmarks" / "records").glob("*.json"):
        record = json.loads(path.read_text())
        for key in ("date", "commit", "machine", "command", "columns", "rows", "caption"):
            assert key in record, f"{path.name} has no {key}"
        assert {"cores", "cpu"} <= set(record["machine"])
        assert all(len(row) == len(record["columns"]) for row in record["rows"]), path.name


def test_a_stale_table_is_caught(tmp_path):
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import render_docs
    records = sorted((ROOT / "benchmarks" / "records").glob("*.json"))
    assert records, "no records"
    name = records[0].stem
    text = f"<!-- record: {name} -->\n| stale |\n<!-- /record -->\n"
    assert render_docs.render(text) != text
    assert render_docs.render(render_docs.render(text)) == render_docs.render(text)
