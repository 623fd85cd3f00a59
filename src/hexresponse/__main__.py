import sys

from .cli import INTERRUPTED, exit_interrupted, main

code = main()
if code == INTERRUPTED:
    exit_interrupted()
sys.exit(code)
