#!/usr/bin/env python3
"""Compare the final tables of two sweep folders row for row.

    compare_tables.py REF_DIR OTHER_DIR

Checks runs.parquet and designs.parquet: same column names and types, same
number of rows, and every value equal (floats bit for bit, NaN equal to NaN),
in the same row order; and the same key-value metadata. Exit 0 when equal,
1 with the first differences listed otherwise.
"""

import math
import struct
import sys

import pyarrow.parquet as pq

TABLES = ("runs.parquet", "designs.parquet")


def same_value(a, b):
    if isinstance(a, float) and isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return True
        return struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


def compare(ref_path, other_path):
    problems = []
    ref = pq.read_table(ref_path)
    other = pq.read_table(other_path)
    if ref.schema.names != other.schema.names:
        problems.append(f"columns differ: {ref.schema.names} vs {other.schema.names}")
        return problems, ref.num_rows
    for name in ref.schema.names:
        t1, t2 = ref.schema.field(name).type, other.schema.field(name).type
        if t1 != t2:
            problems.append(f"column {name}: type {t1} vs {t2}")
    if ref.num_rows != other.num_rows:
        problems.append(f"{ref.num_rows} rows vs {other.num_rows}")
        return problems, ref.num_rows
    for name in ref.schema.names:
        a = ref.column(name).to_pylist()
        b = other.column(name).to_pylist()
        bad = [i for i, (x, y) in enumerate(zip(a, b)) if not same_value(x, y)]
        if bad:
            i = bad[0]
            problems.append(f"column {name}: {len(bad)} row(s) differ, first row {i}: {a[i]!r} vs {b[i]!r}")
    m1 = ref.schema.metadata or {}
    m2 = other.schema.metadata or {}
    for key in sorted(set(m1) | set(m2)):
        if m1.get(key) != m2.get(key):
            problems.append(f"metadata {key.decode(errors='replace')!r} differs")
    return problems, ref.num_rows


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    ref_dir, other_dir = sys.argv[1], sys.argv[2]
    failed = False
    for name in TABLES:
        problems, rows = compare(f"{ref_dir}/{name}", f"{other_dir}/{name}")
        if problems:
            failed = True
            print(f"{name}: DIFFERENT", file=sys.stderr)
            for p in problems[:20]:
                print(f"  {p}", file=sys.stderr)
        else:
            print(f"{name}: {rows} rows, identical")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
