"""Height of the cavity above the inlet of an injection run, from its particle table alone.

    python docs/examples/cavity_roof.py RUN_DIR [RUN_DIR ...] [--x0 0.12] [--half-width 0.005]

For every recorded step: the lowest crystal centre (y, m) among the crystals whose centre lies within
`half-width` of x0 (the inlet's centre line). A cavity above the inlet lifts it; when the column is
empty the cavity has reached the top of the bed (printed as "top"). Reads only the columns it needs
(step, time, x, y) with Polars' lazy scan.
"""

import argparse
import pathlib

import polars as pl


def roof(run: pathlib.Path, x0: float, half_width: float) -> pl.DataFrame:
    table = pl.scan_parquet(str(run / "particles" / "*.parquet")).select("step", "time", "x", "y")
    steps = table.select("step", "time").unique().collect()
    lowest = (
        table.filter((pl.col("x") - x0).abs() <= half_width)
        .group_by("step")
        .agg(pl.col("y").min().alias("roof"))
        .collect()
    )
    return steps.join(lowest, on="step", how="left").sort("step")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=pathlib.Path)
    parser.add_argument("--x0", type=float, default=0.12)
    parser.add_argument("--half-width", type=float, default=0.005)
    parser.add_argument("--every", type=int, default=10, help="print every n-th recorded step")
    args = parser.parse_args()
    tables = [roof(r, args.x0, args.half_width) for r in args.runs]
    print("time (s)  " + "  ".join(f"{r.name:>28}" for r in args.runs))
    for i in range(0, tables[0].height, args.every):
        t = tables[0]["time"][i]
        cells = []
        for table in tables:
            value = table["roof"][i] if i < table.height else None
            cells.append(f"{'top' if value is None else f'{value:.4f} m':>28}")
        print(f"{t:8.3f}  " + "  ".join(cells))


if __name__ == "__main__":
    main()
