#!/usr/bin/env python3
"""Reads a sweep's outcomes.parquet with pyarrow (what pandas and polars use) and checks it
holds the values of the outcomes.csv beside it: the same columns in the same order, the
same rows, every empty CSV cell a null, numbers equal as f64 (NaN equal to NaN), text
equal. Usage: check_parquet.py DIR [DIR...]; exit 1 naming the first difference."""
import csv
import math
import sys

import pyarrow.parquet as pq


def same(cell, value):
    if cell == "":
        return value is None
    if value is None:
        return False
    if isinstance(value, bool):
        return False
    if isinstance(value, int):
        return str(value) == cell
    if isinstance(value, float):
        x = float(cell)
        return (math.isnan(x) and math.isnan(value)) or x == value
    return value == cell


def check(d):
    with open(f"{d}/outcomes.csv", newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    table = pq.read_table(f"{d}/outcomes.parquet")
    if table.column_names != head:
        sys.exit(f"{d}: columns {table.column_names} != CSV header {head}")
    if table.num_rows != len(body):
        sys.exit(f"{d}: {table.num_rows} rows != {len(body)} CSV rows")
    cols = table.to_pydict()
    nulls = numbers = 0
    for j, name in enumerate(head):
        for i, row in enumerate(body):
            v = cols[name][i]
            if not same(row[j], v):
                sys.exit(f"{d}: row {i} column {name}: CSV {row[j]!r} vs Parquet {v!r}")
            nulls += v is None
            numbers += isinstance(v, float)
    types = {str(t) for t in table.schema.types}
    print(f"{d}: {len(body)} rows x {len(head)} columns equal to the CSV "
          f"({numbers} numbers, {nulls} nulls; types {sorted(types)})")


for d in sys.argv[1:]:
    check(d)
