"""Regenerate docs/geometry.png: `.venv/bin/python docs/render_geometry.py`."""
from pathlib import Path

from hexresponse.figures import geometry_sketch
from hexresponse.geometry import Packing

geometry_sketch(Packing(3, 7), Path(__file__).with_name("geometry"))
