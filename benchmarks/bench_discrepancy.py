"""Benchmark: time to diagnose a campaign of 5 runs × 20 s at 1 kHz (aim < 30 s on the course machine).

Stages: generating the synthetic campaign (forward simulation, not part of the diagnosis), loading
and validating it (CSV parsing + zero-phase derivatives), the diagnosis (residuals + every candidate
on every joint, greedy rounds), and writing the report. The last column compares each stage with the
measured time span (a ratio < 1 is faster than real time).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path


def main(quick: bool = False) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from scara.discrepancy.diagnose import diagnose
    from scara.discrepancy.report import write_report
    from scara.measurements import generate_campaign, load_campaign

    runs, duration = (2, 5.0) if quick else (5, 20.0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "campaign"
        t0 = time.perf_counter()
        truth = generate_campaign(folder, effect="coulomb_friction", joint="phi2", runs=runs, duration=duration, seed=3)
        rows.append(("generate (simulation, not timed by the aim)", time.perf_counter() - t0))
        t0 = time.perf_counter()
        campaign = load_campaign(folder)
        rows.append(("load + validate + derivatives", time.perf_counter() - t0))
        t0 = time.perf_counter()
        diag = diagnose(campaign, progress=True)
        rows.append(("diagnose (all candidates, greedy)", time.perf_counter() - t0))
        t0 = time.perf_counter()
        write_report(diag, Path(tmp) / "report", campaign_path=folder)
        rows.append(("write report (3 figures)", time.perf_counter() - t0))
    span = runs * duration
    total = sum(t for name, t in rows[1:])
    print(f"campaign: {runs} runs × {duration:g} s at 1 kHz ({span:g} s of data); hidden: coulomb_friction(phi2)")
    print(f"named: {diag.summary} (truth {truth['effect']}({truth['joint']}), F_c {truth['parameters']['F_c']:.4g})")
    print(f"{'stage':<46} {'time [s]':>9} {'time / data span':>17}")
    for name, t in rows:
        print(f"{name:<46} {t:>9.2f} {t / span:>17.3f}")
    print(f"{'load + diagnose + report':<46} {total:>9.2f} {total / span:>17.3f}   (aim < 30 s)")


if __name__ == "__main__":
    import sys

    main(quick="--quick" in sys.argv)
