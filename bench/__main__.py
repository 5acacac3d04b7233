"""Run every benchmark script in bench/ in turn (``python -m bench`` or ``make bench``)."""

import runpy
import sys
from pathlib import Path

for script in sorted(Path(__file__).parent.glob("*.py")):
    if script.name.startswith("_"):
        continue
    print(f"== {script.name}", flush=True)
    sys.argv = [str(script)]
    runpy.run_path(str(script), run_name="__main__")
    print()
