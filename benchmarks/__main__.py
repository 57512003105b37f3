"""Run every benchmark (``make bench``): each ``benchmarks/bench_*.py`` module's ``main()``.

Benchmarks print ratios against baselines measured in the same run (the machines are shared and
noisy: compare ratios, not absolute times). ``python -m benchmarks NAME`` runs those whose module
name contains NAME.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys
import time
from pathlib import Path


def main(argv: list[str]) -> int:
    here = Path(__file__).parent
    names = sorted(m.name for m in pkgutil.iter_modules([str(here)]) if m.name.startswith("bench_"))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    failed = []
    for name in names:
        print(f"== {name}", flush=True)
        t0 = time.perf_counter()
        module = importlib.import_module(f"benchmarks.{name}")
        ok = module.main()
        print(f"   ({time.perf_counter() - t0:.1f} s)", flush=True)
        if ok is False:
            failed.append(name)
    if failed:
        print(f"targets missed: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
