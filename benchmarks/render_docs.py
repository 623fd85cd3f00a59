"""Render the generated parts of the docs: every record's table, between `<!-- record: NAME -->`
and `<!-- /record -->`, and config/README.md, the configuration reference, from the schema.

Run by hand (`make docs`) after a benchmark wrote its record:  .venv/bin/python benchmarks/render_docs.py
With --check it writes nothing and exits 1 where a rendered part and its source disagree
(tests/test_docs.py runs that).
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "benchmarks" / "records"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"(<!-- record: (?P<name>[\w.-]+) -->\n)(?P<body>.*?)(<!-- /record -->)", re.S)


def _cell(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "**NO**"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _markdown(columns: list, rows: list) -> list[str]:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    return lines + ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]


def table(record: dict) -> str:
    """A record as the markdown the docs show: its table and any further ones (`tables`: title,
    columns, rows), then where and how it was measured."""
    lines = _markdown(record["columns"], record["rows"])
    for extra in record.get("tables", ()):
        lines += ["", extra["title"] + ":", "", *_markdown(extra["columns"], extra["rows"])]
    m = record["machine"]
    caption = record["caption"].rstrip(".")
    # the date stays in the record: the docs describe the code, the record says when it was measured
    lines += ["", f"{caption}. Measured on {record['commit']}, {m['cores']} cores ({m['cpu']}), by "
                  f"`{record['command']}` (benchmarks/records/{record['name']}.json, which gives the date)."]
    return "\n".join(lines) + "\n"


def render(text: str) -> str:
    def fill(match):
        record = json.loads((RECORDS / f"{match['name']}.json").read_text())
        return match.group(1) + table(record) + match.group(4)
    return BLOCK.sub(fill, text)


SCHEMA = ROOT / "src" / "hexresponse" / "config.schema.yaml"
DEFAULTS = ROOT / "config" / "config.yaml"
CONFIG_REFERENCE = ROOT / "config" / "README.md"


BOUNDS = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}


def _type(node: dict) -> str:
    kind = node.get("type", "object" if "properties" in node else "")
    kind = " or ".join(kind) if isinstance(kind, list) else kind
    if "enum" in node:
        kind += ": " + ", ".join(map(str, node["enum"]))
    bounds = [f"{sign} {node[key]:g}" for key, sign in BOUNDS.items() if key in node]
    return kind + (f" ({', '.join(bounds)})" if bounds else "")


def _rows(node: dict, defs: dict, path: str, defaults, required=()):
    """(key, type, default, description) of `node` and every key below it, depth first."""
    if "$ref" in node:
        node = {**defs[node["$ref"].split("/")[-1]], **{k: v for k, v in node.items() if k != "$ref"}}
    if path:
        kind = _type(node) + (", required" if path.split(".")[-1] in required else "")
        default = "" if defaults is None or isinstance(defaults, (dict, list)) else json.dumps(defaults)
        text = " ".join(str(node.get("description", "")).split()).replace("|", "\\|")
        yield path, kind, default, text
    props = dict(node.get("properties", {}))
    if "items" in node:
        yield from _rows(node["items"], defs, path + "[]", None)
        return
    for key, child in props.items():
        sub = defaults.get(key) if isinstance(defaults, dict) else None
        yield from _rows(child, defs, f"{path}.{key}" if path else key, sub, node.get("required", ()))


def config_reference() -> str:
    """config/README.md: every key of the schema with its type, its value in config/config.yaml and
    its meaning."""
    schema = yaml.safe_load(SCHEMA.read_text())
    defaults = yaml.safe_load(DEFAULTS.read_text())
    defs = schema.get("$defs", {})
    settings = list(_rows(defs["settings"], defs, "", None))
    lines = ["# Configuration reference", "",
             "Generated from src/hexresponse/config.schema.yaml by `make docs`; do not edit by hand.",
             " ".join(str(schema["description"]).split()), "",
             "A case (an entry of `cases` or `extra_cases`) takes the keys below marked `cases[]`, and any",
             "sampling setting, which overrides `sampling` and the preset for that case. The default is the",
             "value in config/config.yaml (the paper grid), where it sets one.", "",
             "| key | type | default | meaning |", "|---|---|---|---|"]
    for key, kind, default, text in _rows(schema, defs, "", defaults):
        lines.append(f"| `{key}` | {kind} | {f'`{default}`' if default else ''} | {text} |")
    lines += ["", "Sampling settings (in `sampling`, in a preset, or on a case); the default is the schema's,",
              "which the command line (`python -m hexresponse`) takes too:", "",
              "| key | type | default | meaning |", "|---|---|---|---|"]
    default = {key: json.dumps(node.get("default")) for key, node in defs["settings"]["properties"].items()}
    lines += [f"| `{key}` | {kind} | `{default[key]}` | {text} |" for key, kind, _, text in settings]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--check", action="store_true", help="write nothing; exit 1 where a table is stale")
    args = parser.parse_args()
    stale = []
    for path in DOCS:
        text = path.read_text()
        rendered = render(text)
        if rendered != text:
            stale.append(path.relative_to(ROOT))
            if not args.check:
                path.write_text(rendered)
    reference = config_reference()
    if not CONFIG_REFERENCE.exists() or CONFIG_REFERENCE.read_text() != reference:
        stale.append(CONFIG_REFERENCE.relative_to(ROOT))
        if not args.check:
            CONFIG_REFERENCE.write_text(reference)
    if args.check and stale:
        print("stale record tables in: " + ", ".join(map(str, stale)) + " (run make docs)", file=sys.stderr)
        return 1
    print(("rendered: " + ", ".join(map(str, stale))) if stale else "every record table is current")
    return 0


if __name__ == "__main__":
    sys.exit(main())
