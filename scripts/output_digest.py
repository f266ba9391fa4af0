#!/usr/bin/env python3
"""output_digest.py FOLDER — one line per output file under FOLDER: its path and a digest of
what it holds, leaving out what differs from run to run (timings, dates, absolute paths).

  OpenEXR   the header attributes but brdfkit:time_s, and the pixel chunks as stored (the
            writer is deterministic, so equal chunks are equal pixels);
  .bkt      the values as stored, and the JSON header without its timings and memory peaks;
  JSON      the document with every key that holds a time ("seconds", "time", "_s" suffixes,
            "date", "elapsed", "eta") and the value of "file"/"path"-like keys removed;
  other     the bytes, with the run's own folder replaced by "OUT".
Used by scripts/same_outputs.sh to show that a refactoring left every image and table bit
for bit as it was (docs/design.md#checking-a-refactoring).
"""
import hashlib
import json
import os
import re
import struct
import sys

VOLATILE_KEY = re.compile(r"(^|_)(seconds|time|times|timing|timings|date|elapsed|eta|wall|cpu|rate|per_s|"
                          r"rays_per_s|mrays|duration|started|finished|host|machine|load|memory|rss)($|_)|_s$|_ms$|_mb$")


def exr_digest(data):
    if data[:4] != b"\x76\x2f\x31\x01":
        return None
    h = hashlib.sha256()
    pos = 8
    while data[pos] != 0:
        name_end = data.index(b"\0", pos)
        name = data[pos:name_end]
        type_end = data.index(b"\0", name_end + 1)
        size = struct.unpack_from("<i", data, type_end + 1)[0]
        value = data[type_end + 5:type_end + 5 + size]
        if name != b"brdfkit:time_s":
            h.update(name + b"\0" + data[name_end + 1:type_end] + b"\0" + value)
        pos = type_end + 5 + size
    pos += 1
    # The offset table and chunks follow; offsets shift with the header's length, so hash the
    # chunks only (each: y (int32), size (int32), bytes).
    # Count of chunks is not needed: walk from the first chunk to the end of the file.
    first = struct.unpack_from("<Q", data, pos)[0]
    table_len = first - pos
    h.update(data[pos + table_len:])
    return h.hexdigest()


def scrub(node, run_dir):
    if isinstance(node, dict):
        return {k: scrub(v, run_dir) for k, v in node.items() if not VOLATILE_KEY.search(k.lower())}
    if isinstance(node, list):
        return [scrub(v, run_dir) for v in node]
    if isinstance(node, str):
        return node.replace(run_dir, "OUT")
    return node


def bkt_digest(data, run_dir):
    if data[:8] != b"\x89BKT\r\n\x1a\n":
        return None
    header_len = struct.unpack_from("<I", data, 12)[0]
    header = scrub(json.loads(data[16:16 + header_len]), run_dir)
    h = hashlib.sha256(json.dumps(header, sort_keys=True).encode())
    h.update(data[16 + header_len:-4])  # the value count and the values; the CRC covers the header
    return h.hexdigest()


def digest(path, run_dir):
    data = open(path, "rb").read()
    if path.endswith(".bkt"):
        d = bkt_digest(data, run_dir)
        if d:
            return "bkt " + d
    if path.endswith(".exr"):
        d = exr_digest(data)
        if d:
            return "exr-pixels " + d
    if path.endswith(".json"):
        try:
            doc = scrub(json.loads(data), run_dir)
            return "json " + hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()
        except ValueError:
            pass
    return "bytes " + hashlib.sha256(data.replace(run_dir.encode(), b"OUT")).hexdigest()


def main():
    root = os.path.abspath(sys.argv[1])
    skip = re.compile(sys.argv[2]) if len(sys.argv) > 2 else None
    for dirpath, _, names in sorted(os.walk(root)):
        for n in sorted(names):
            p = os.path.join(dirpath, n)
            rel = os.path.relpath(p, root)
            if skip and skip.search(rel):
                continue
            print(rel, digest(p, root))


if __name__ == "__main__":
    main()
