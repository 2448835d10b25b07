"""Campaign throughput with 1 and 2 local workers, side by side in one run.

    python benchmarks/bench_campaign.py [--samples 8] [--duration 2.0] [--workers 1 2]

The campaign is ``examples/campaigns/paper_robustness.toml`` cut to
``--samples`` samples of ``--duration`` seconds (disturbance start drawn in
[0.2, 0.8] of the run), the same samples at every worker count. One sample is
run in this process first, so that no figure pays the numba cache load of this
process. ``--workers 1`` runs the samples in this process; more workers run a
process pool, whose start (a fresh interpreter per worker, its imports and its
first numba calls, about 1-2 s) is inside the end-to-end time.

Printed per worker count: wall time and samples per second end to end, and the
steady rate once every worker has finished its first sample,
``(N - w) / (t_N - t_w)`` with ``t_k`` the time the k-th sample finished; then
the scaling ratios of the last worker count to the first. The numbers of the
runs are checked to be identical.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from uvms_pin.campaign import Campaign, run_campaign, run_sample

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "campaigns" / "paper_robustness.toml"


def measure(campaign: Campaign, workers: int) -> dict:
    """Run the campaign once; wall time, completion times and the summary."""
    stamps = []
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        result = run_campaign(campaign, workers=workers, out=Path(d) / "out",
                              progress=lambda done, total, rec: stamps.append(time.perf_counter() - t0))
        wall = time.perf_counter() - t0
    n, w = len(stamps), min(workers, len(stamps))
    steady = (n - w) / (stamps[-1] - stamps[w - 1]) if n > w and stamps[-1] > stamps[w - 1] else float("nan")
    return {"workers": workers, "wall": wall, "rate": n / wall, "steady": steady,
            "first": stamps[0], "summary": result.summary}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per sample")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    d = args.duration
    campaign = Campaign.from_toml(EXAMPLE, samples=args.samples, set=[
        f"scenario.simulation.duration={d!r}", f"disturbance.start={{uniform = [{0.2 * d!r}, {0.8 * d!r}]}}"])
    print(f"{campaign!r}\n{args.samples} samples x {len(campaign.controllers)} controllers x {d:g} s simulated")
    run_sample(campaign, 0)                         # warm this process (numba cache, URDF)
    rows = [measure(campaign, w) for w in args.workers]
    print(f"\n{'workers':>7}  {'wall (s)':>8}  {'samples/s':>9}  {'steady samples/s':>16}  {'first done (s)':>14}")
    for r in rows:
        print(f"{r['workers']:>7}  {r['wall']:>8.2f}  {r['rate']:>9.3f}  {r['steady']:>16.3f}  {r['first']:>14.2f}")
    a, b = rows[0], rows[-1]
    print(f"\nscaling {a['workers']} -> {b['workers']} workers: end to end x{b['rate'] / a['rate']:.2f}, "
          f"steady x{b['steady'] / a['steady']:.2f}")
    same = all(json.dumps(r["summary"]) == json.dumps(a["summary"]) for r in rows)
    print(f"identical summaries at every worker count: {same}")


if __name__ == "__main__":
    main()
