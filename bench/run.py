"""Run every benchmark (bench/bench_*.py, each merges its own section into bench/results.json), then the
headline section ``summary`` and the performance guide's table (bench/summary.py --page)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

here = Path(__file__).resolve().parent
failed = []
for script in sorted(here.glob("bench_*.py")):
    print(f"== {script.name}", flush=True)
    if subprocess.call([sys.executable, str(script)]) != 0:
        failed.append(script.name)
print("== summary", flush=True)
if subprocess.call([sys.executable, str(here / "summary.py"), "--page"]) != 0:
    failed.append("summary.py")
if failed:
    print(f"failed: {failed}")
    sys.exit(1)
