#!/usr/bin/env python3
"""A checksum of a Parquet table's contents, for checking that a refactor moved no bit.

    python3 scripts/column-checksum.py results/default/runs.parquet [more.parquet ...]

SHA-256 over the columns in order: each column is written alone as an Arrow IPC stream and
hashed, and the table's hash takes each column's name and hash. The file's metadata (which
holds the engine version and the job's text) and its Parquet encoding (row groups,
compression) do not enter, so two engine versions that compute the same numbers give the
same checksum. Needs pyarrow.
"""
import hashlib
import sys

import pyarrow as pa
import pyarrow.parquet as pq


def checksum(path):
    t = pq.read_table(path).combine_chunks().replace_schema_metadata(None)
    h = hashlib.sha256()
    for name in t.column_names:
        tab = pa.table({name: t.column(name)})
        sink = pa.BufferOutputStream()
        with pa.ipc.new_stream(sink, tab.schema) as w:
            w.write_table(tab)
        h.update(name.encode())
        h.update(hashlib.sha256(sink.getvalue().to_pybytes()).hexdigest().encode())
    return t.num_rows, t.num_columns, h.hexdigest()


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__.strip())
    for p in sys.argv[1:]:
        rows, cols, digest = checksum(p)
        print(f"{p}: {rows} rows, {cols} columns, sha256 of the columns {digest}")
