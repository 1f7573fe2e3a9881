#!/usr/bin/env python3
"""Analyst example: the ten best admissible designs of a qzs sweep by worst-case deflection.

    pip install duckdb
    qzs sweep jobs/small-sweep.toml --out out/small
    python3 scripts/analyst.py out/small

Reads DIR/designs.parquet (after `qzs reduce`), or, while a sweep is still
running, the committed chunks DIR/chunks/*.parquet (one row per run; the worst
case over f_p is then computed here). Schema: docs/output-schema.md.
"""

import argparse
import pathlib
import sys

try:
    import duckdb
except ImportError:
    sys.exit("this example needs DuckDB: pip install duckdb")

# Columns shown when the job has them: (column, header, unit factor, format).
SHOW = [
    ("theta0_deg", "theta0 [deg]", 1.0, "{:8.2f}"),
    ("beta_s", "beta_s [-]", 1.0, "{:8.3f}"),
    ("k_h_n_per_m", "k_h [kN/m]", 1e-3, "{:9.1f}"),
    ("k_v_n_per_m", "k_v [kN/m]", 1e-3, "{:9.1f}"),
    ("lambda_n_s_per_m", "lambda [kN s/m]", 1e-3, "{:8.2f}"),
    ("worst_max_defl_m", "worst defl [mm]", 1e3, "{:9.3f}"),
    ("fp_at_worst_max_defl_hz", "at f_p [Hz]", 1.0, "{:7.2f}"),
    ("worst_max_acc_m_s2", "worst acc [m/s2]", 1.0, "{:8.3f}"),
    ("worst_max_stroke_left_m", "stroke [mm]", 1e3, "{:8.2f}"),
    ("f1_hz", "f1 [Hz]", 1.0, "{:7.3f}"),
]


def designs_source(out: pathlib.Path) -> str:
    """A DuckDB relation with one row per design and the designs.parquet column names."""
    if (out / "designs.parquet").exists():
        return f"read_parquet('{out / 'designs.parquet'}')"
    chunks = out / "chunks"
    if not any(chunks.glob("*.parquet")):
        sys.exit(f"{out}: neither designs.parquet nor committed chunks (chunks/*.parquet)")
    # While the sweep runs: rebuild the needed design columns from the committed chunks.
    src = f"read_parquet('{chunks}/*.parquet')"
    cols = {r[0] for r in duckdb.sql(f"describe select * from {src}").fetchall()}
    axes = [c for c, *_ in SHOW if c in cols]
    keep = ", ".join(f"any_value({c}) as {c}" for c in axes)
    return f"""(select design_id, {keep},
                  max(max_defl_m) as worst_max_defl_m,
                  arg_min(fp_hz, (-max_defl_m, fp_hz)) as fp_at_worst_max_defl_hz,
                  max(max_acc_m_s2) as worst_max_acc_m_s2,
                  max(max_stroke_left_m) as worst_max_stroke_left_m,
                  any_value(static_frequencies_hz[1]) as f1_hz,
                  bool_and(static_left_admissible and static_right_admissible) as admissible,
                  bool_and(static_left_stable and static_right_stable) as stable,
                  bool_and(status = 'ok') as all_ok
                from {src} group by design_id)"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=pathlib.Path, help="sweep output directory")
    ap.add_argument("-n", type=int, default=10, help="how many designs (default 10)")
    args = ap.parse_args()
    src = designs_source(args.dir)
    cols = [r[0] for r in duckdb.sql(f"describe select * from {src}").fetchall()]
    show = [s for s in SHOW if s[0] in cols]
    query = f"""
        select design_id, {", ".join(c for c, *_ in show)}
        from {src}
        where admissible and stable and all_ok and worst_max_defl_m is not null
        order by worst_max_defl_m, design_id
        limit {args.n}"""
    rows = duckdb.sql(query).fetchall()
    total = duckdb.sql(f"select count(*) from {src}").fetchall()[0][0]
    print(f"{len(rows)} best of {total} designs (admissible, stable, every run ok) by worst-case mid-span deflection over f_p")
    headers = ["design"] + [h for _, h, _, _ in show]
    widths = [max(len(h), 9) for h in headers]
    print("  ".join(h.rjust(w) for h, w in zip(headers, widths)))
    for row in rows:
        cells = [str(row[0])]
        for (_, _, k, fmt), v in zip(show, row[1:]):
            cells.append("-" if v is None else fmt.format(v * k).strip())
        print("  ".join(c.rjust(w) for c, w in zip(cells, widths)))


if __name__ == "__main__":
    main()
