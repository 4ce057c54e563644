"""Run every benchmark (``bench_*.py``) and print its table: ``python benchmarks/run_all.py [--quick]``.

Each benchmark compares the workbench with the reference library in the same run and prints
ratios; nothing here asserts a timing.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import time
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (CI)")
    parser.add_argument("names", nargs="*", help="only benchmarks whose file name contains one of these")
    args = parser.parse_args(argv)
    here = Path(__file__).resolve().parent
    failed = []
    for path in sorted(here.glob("bench_*.py")):
        if args.names and not any(n in path.stem for n in args.names):
            continue
        print(f"\n=== {path.stem} ===", flush=True)
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        t0 = time.perf_counter()
        try:
            spec.loader.exec_module(module)
            module.main(quick=args.quick)
        except Exception as exc:  # report and keep going; the exit code tells
            failed.append(path.stem)
            print(f"benchmark {path.stem} failed: {exc!r}", flush=True)
        print(f"({path.stem} took {time.perf_counter() - t0:.1f} s)", flush=True)
    if failed:
        print(f"\nfailed benchmarks: {', '.join(failed)}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
