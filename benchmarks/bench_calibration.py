"""Calibration of the ground best estimate's sigmas: the ``ground-accuracy`` campaign (50
dispersed runs by default) on a LocalCluster, the normalized errors (estimate - truth) / sigma
per quantity (RMS and mean over the runs), and their histograms.

Usage: python benchmarks/bench_calibration.py [--spec NAME] [--runs N] [--workers N] [--out DIR]
Writes DIR/calibration.md (the table) and DIR/calibration.png (histograms), default
docs/figures; prints the table. The bounds: RMS in 0.7..1.4, mean within +-0.5. With
``--spec ground-accuracy-low`` (the low-spin end, 5-35 rpm to the 1 rpm coast) the files are
calibration-low.md and calibration-low.png.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from sdanc_ground.campaign.campaign import run_campaign  # noqa: E402
from sdanc_ground.campaign.outcome import CALIBRATED, calibration_table  # noqa: E402
from sdanc_ground.campaign.spec import load_spec  # noqa: E402


def markdown(table: pd.DataFrame) -> str:
    """The calibration table as a markdown table."""
    lines = ["| quantity | runs | RMS | mean | within bounds |", "|---|---|---|---|---|"]
    lines += [f"| {r.quantity} | {r.runs} | {r.rms:.2f} | {r.mean:+.2f} | "
              f"{'yes' if r.within else 'no'} |" for r in table.itertuples()]
    return "\n".join(lines)


def histograms(runs: pd.DataFrame, path: Path) -> None:
    """One histogram per quantity of the runs' mean and RMS normalized errors (unitless)."""
    ok = runs[runs["status"] == "ok"]
    fig, axes = plt.subplots(1, len(CALIBRATED), figsize=(4 * len(CALIBRATED), 3.2))
    for ax, (stem, what) in zip(axes, CALIBRATED.items(), strict=True):
        bins = np.linspace(-3.0, 3.0, 25)
        ax.hist(ok[f"nerr_{stem}_mean"].astype(float).dropna().clip(-3, 3), bins=bins,
                alpha=0.7, label="per-run mean")
        ax.hist(ok[f"nerr_{stem}_rms"].astype(float).dropna().clip(-3, 3), bins=bins,
                alpha=0.5, label="per-run RMS")
        ax.set_title(what)
        ax.set_xlabel("(estimate - truth) / sigma  [1]")
        ax.set_ylabel("runs [count]")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spec", default="ground-accuracy")
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = ap.parse_args()
    spec = load_spec(args.spec, runs=args.runs)
    stem = "calibration" + args.spec.removeprefix("ground-accuracy")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        result = run_campaign(spec, Path(tmp) / "c", workers=args.workers)
    runs = result.table
    table = calibration_table(runs)
    failed = int((runs["status"] != "ok").sum())
    args.out.mkdir(parents=True, exist_ok=True)
    histograms(runs, args.out / f"{stem}.png")
    text = (f"{args.spec}, {len(runs)} runs ({failed} failed), "
            f"{time.perf_counter() - t0:.0f} s on {args.workers} workers\n\n"
            + markdown(table) + "\n")
    (args.out / f"{stem}.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
