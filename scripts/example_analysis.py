#!/usr/bin/env python3
"""Load a landshark sweep with polars, DuckDB and pyarrow, summarise it, and plot it.

    python scripts/example_analysis.py results/ci-coarse

Reads DIR/map.parquet and DIR/cells.parquet, prints how the grid points
split into regions and how often the simulated region agrees with the
paper's Lemmas 1-3, asks DuckDB which gait amplitudes drain or build
momentum, and writes DIR/example_analysis.png. Exits non-zero if the files
do not look like a landshark sweep.
"""

import json
import sys
from pathlib import Path

import duckdb
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import polars as pl  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402

COLORS = {
    "increasing": "#66bb6a",
    "decreasing": "#ef5350",
    "gait_dependent_plus": "#4287f5",
    "gait_dependent_minus": "#ffa726",
    "neutral": "#bdbdbd",
    "undetermined": "#ffffff",
}


def main(directory: str) -> int:
    d = Path(directory)
    missing = [f for f in ("cells.parquet", "map.parquet") if not (d / f).is_file()]
    if missing:
        print(f"{d} holds no {' or '.join(missing)}: give the --out DIR of a finished "
              f"`landshark sweep` (e.g. `landshark sweep sweeps/ci-coarse.toml --out {d}`)",
              file=sys.stderr)
        return 2
    cells = pl.read_parquet(d / "cells.parquet")
    grid = pl.read_parquet(d / "map.parquet")

    # The footer carries the spec that made the files.
    meta = duckdb.sql(
        f"SELECT decode(key) AS key, decode(value) AS value "
        f"FROM parquet_kv_metadata('{d / 'map.parquet'}')"
    ).fetchall()
    meta = dict(meta)
    print(f"sweep spec sha256 {meta['landshark.spec_sha256'][:12]}..., model {meta['landshark.model']}")
    # pyarrow (and pandas through it) see the same keys in the table's
    # schema, which a rewrite of the table keeps.
    schema_meta = pq.read_table(d / "map.parquet").schema.metadata or {}
    if schema_meta.get(b"landshark.spec", b"").decode() != meta["landshark.spec"]:
        print("map.parquet's Arrow schema does not carry its footer's landshark.spec",
              file=sys.stderr)
        return 1

    print(f"\n{grid.height} grid points, {cells.height} cells, "
          f"{cells.filter(pl.col('status') != 'ok').height} failed")
    counts = grid.group_by("region_empirical").agg(pl.len().alias("points")).sort("region_empirical")
    print(counts)
    agree = grid["agree"].mean()
    print(f"empirical region == analytic region for the |phi| range reached: {agree:.1%} of points")

    # DuckDB straight on the Parquet file: momentum change by amplitude and region.
    by_amp = duckdb.sql(
        f"""
        SELECT region_analytic, amplitude,
               avg(sign(delta_rho))      AS mean_sign_delta_rho,
               avg(frac_rho_dot_positive) AS frac_positive
        FROM '{d / 'cells.parquet'}'
        WHERE status = 'ok'
        GROUP BY region_analytic, amplitude
        ORDER BY region_analytic, amplitude
        """
    ).fetchall()
    print("\nregion_analytic        amplitude  mean sign(delta_rho)  frac rho_dot > 0")
    for region, amp, sign, frac in by_amp:
        print(f"{region:22s} {amp:9.3f}  {sign:+20.3f}  {frac:16.3f}")

    # Picture: the measured partition, log-log, with the analytic boundaries.
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5.2))
    for label, color in COLORS.items():
        sub = grid.filter(pl.col("region_empirical") == label)
        if sub.height:
            ax.scatter(sub["mass_ratio"], sub["length_ratio"], c=color, s=60, marker="s",
                       edgecolors="k", linewidths=0.3, label=label)
    bad = grid.filter(~pl.col("agree"))
    if bad.height:
        ax.scatter(bad["mass_ratio"], bad["length_ratio"], c="k", marker="x", label="disagrees")
    lo, hi = grid["mass_ratio"].min(), grid["mass_ratio"].max()
    ax.plot([lo, hi], [1, 1], "k-", lw=1.5, label="L2/L1 = 1")
    ax.plot([lo, hi], [1 / lo, 1 / hi], "k--", lw=1.5, label="M2 L2 = M1 L1")
    ax.set(xscale="log", yscale="log", xlabel="M2/M1", ylabel="L2/L1",
           title="Measured sign of rho_dot (landshark sweep)")
    ax.legend(fontsize=7, loc="lower left")
    ok = cells.filter(pl.col("status") == "ok")
    for amp in sorted(ok["amplitude"].unique()):
        sub = ok.filter(pl.col("amplitude") == amp)
        bx.scatter(sub["mass_ratio"] * sub["length_ratio"], sub["delta_rho"], s=6, label=f"a = {amp}")
    bx.set(xscale="log", yscale="symlog", xlabel="M2 L2 / (M1 L1)", ylabel="net change of rho",
           title="Momentum gained per cell")
    bx.axvline(1.0, color="k", lw=0.8)
    bx.legend(fontsize=7)
    fig.tight_layout()
    out = d / "example_analysis.png"
    fig.savefig(out, dpi=110)
    print(f"\nwrote {out}")

    problems = []
    if grid.height == 0 or cells.height == 0:
        problems.append("empty tables")
    if set(grid["region_empirical"].unique()) - set(COLORS):
        problems.append("unknown region labels")
    if not {"mass_ratio", "length_ratio", "lambda", "region_analytic", "region_analytic_in_range",
            "region_empirical", "agree", "critical_amplitude", "mean_net_dx"} <= set(grid.columns):
        problems.append("map.parquet lacks required columns")
    if problems:
        print("problems: " + json.dumps(problems), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
