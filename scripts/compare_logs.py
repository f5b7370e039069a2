#!/usr/bin/env python3
"""Compares two powder logs record by record (decompressed), ignoring only what differs
between two builds of the same source: the `git_commit` metadata entry and the CRCs that
cover it. Used to show that a refactor leaves every log byte-identical in content.

    python3 scripts/compare_logs.py BEFORE.mcap AFTER.mcap

Exit 0 when equal, 1 with the first difference otherwise.
"""
import sys

from mcap.records import DataEnd, Footer, Metadata
from mcap.stream_reader import StreamReader


def records(path):
    with open(path, "rb") as f:
        for r in StreamReader(f, skip_magic=False, emit_chunks=False).records:
            if isinstance(r, Metadata):
                r.metadata = {k: v for k, v in r.metadata.items() if k != "git_commit"}
            if isinstance(r, DataEnd):
                r.data_section_crc = 0
            if isinstance(r, Footer):
                r.summary_crc = 0
            yield r


def main():
    a, b = sys.argv[1], sys.argv[2]
    n = 0
    ra, rb = records(a), records(b)
    while True:
        x, y = next(ra, None), next(rb, None)
        if x is None and y is None:
            print(f"compare_logs: {a} == {b} ({n} records)")
            return 0
        if x != y:
            def show(r):
                s = repr(r)
                return s if len(s) < 300 else s[:300] + "..."
            print(f"compare_logs: record {n} differs:\n  {show(x)}\n  {show(y)}")
            return 1
        n += 1


if __name__ == "__main__":
    sys.exit(main())
