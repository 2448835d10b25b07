"""Campaign throughput with 1 and 2 local workers and samples sent one by one or in chunks, side by side.

    python benchmarks/bench_campaign.py [--samples 8] [--duration 2.0] [--workers 1 2] [--chunks auto 1]
                                        [--rounds 1]

The campaign is ``examples/campaigns/paper_robustness.toml`` cut to
``--samples`` samples of ``--duration`` seconds (disturbance start drawn in
[0.2, 0.8] of the run), the same samples at every worker count. One sample is
run in this process first, so that no figure pays the numba cache load of this
process. ``--workers 1`` runs the samples in this process; more workers run a
process pool, whose start (forked workers, their first numba calls) is
inside the end-to-end time; a pool runs once per ``--chunks`` entry
(``auto``: :func:`uvms_pin.campaign.pool.chunk_size`; ``1``: one sample per
message, as before the samples were batched). With ``--rounds`` > 1 the
configurations alternate, round after round, and the medians are printed.

Printed per worker count: wall time and samples per second end to end, and the
steady rate once every worker has finished its first sample,
``(N - w) / (t_N - t_w)`` with ``t_k`` the time the k-th sample finished; then
the scaling ratios of the last worker count to the first. The summaries of
all runs are checked to be identical.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from uvms_pin.campaign import Campaign, run_campaign, run_sample

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "campaigns" / "paper_robustness.toml"


def measure(campaign: Campaign, workers: int, chunk) -> dict:
    """Run the campaign once; wall time, completion times and the summary."""
    stamps = []
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        result = run_campaign(campaign, workers=workers, out=Path(d) / "out", chunk=chunk,
                              progress=lambda done, total, rec: stamps.append(time.perf_counter() - t0))
        wall = time.perf_counter() - t0
    n, w = len(stamps), min(workers, len(stamps))
    steady = (n - w) / (stamps[-1] - stamps[w - 1]) if n > w and stamps[-1] > stamps[w - 1] else float("nan")
    return {"wall": wall, "rate": n / wall, "steady": steady, "first": stamps[0], "summary": result.summary}


def median_row(runs: list, workers: int, chunk) -> dict:
    """The median of each figure over the rounds of one configuration."""
    row = {k: statistics.median(r[k] for r in runs) for k in ("wall", "rate", "steady", "first")}
    return dict(row, workers=workers, chunk="-" if workers == 1 else ("auto" if chunk is None else chunk),
                summaries=[r["summary"] for r in runs])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated seconds per sample")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--chunks", nargs="+", default=["auto", "1"], help="chunk sizes of the pools ('auto' or N)")
    ap.add_argument("--rounds", type=int, default=1, help="rounds of every configuration, interleaved")
    args = ap.parse_args()
    d = args.duration
    campaign = Campaign.from_toml(EXAMPLE, samples=args.samples, set=[
        f"scenario.simulation.duration={d!r}", f"disturbance.start={{uniform = [{0.2 * d!r}, {0.8 * d!r}]}}"])
    print(f"{campaign!r}\n{args.samples} samples x {len(campaign.controllers)} controllers x {d:g} s simulated")
    run_sample(campaign, 0)                         # warm this process (numba cache, URDF)
    chunks = [None if c == "auto" else int(c) for c in args.chunks]
    configs = [(w, None) if w == 1 else (w, c) for w in args.workers for c in (chunks if w > 1 else [None])]
    runs: dict = {cfg: [] for cfg in configs}
    for _ in range(args.rounds):
        for cfg in configs:
            runs[cfg].append(measure(campaign, *cfg))
    rows = [median_row(runs[cfg], *cfg) for cfg in configs]
    print(f"\n{'workers':>7}  {'chunk':>5}  {'wall (s)':>8}  {'samples/s':>9}  {'steady samples/s':>16}  "
          f"{'first done (s)':>14}   (medians of {args.rounds} round(s))")
    for r in rows:
        print(f"{r['workers']:>7}  {r['chunk']:>5}  {r['wall']:>8.2f}  {r['rate']:>9.3f}  {r['steady']:>16.3f}  "
              f"{r['first']:>14.2f}")
    a, b = rows[0], rows[-1]
    print(f"\nscaling {a['workers']} -> {b['workers']} workers: end to end x{b['rate'] / a['rate']:.2f}, "
          f"steady x{b['steady'] / a['steady']:.2f}")
    first = json.dumps(a["summaries"][0])
    same = all(json.dumps(s) == first for r in rows for s in r["summaries"])
    print(f"identical summaries in every run: {same}")


if __name__ == "__main__":
    main()
