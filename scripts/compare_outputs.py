"""Compares two output folders of `torse fit` (used by scripts/compare-outputs):
report.json without its timings and paths, surface.step without its FILE_NAME line
(the time stamp), development.dxf without the GUIDs the DXF writer draws at random
and its header's dates,
report.html not at all (it embeds the report and the timings), the rest byte for byte.
Prints "same" or the differences, one line.

    python3 scripts/compare_outputs.py BASE_DIR NEW_DIR
"""
import json
import os
import re
import sys

GUID = re.compile(rb"^\{?[0-9A-Fa-f]{8}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{4}-[0-9A-Fa-f]{12}\}?\r?$")


def rc(d):
    try:
        return open(d + ".rc").read().strip()
    except OSError:
        return "?"


def norm(x, d):
    if isinstance(x, dict):
        return {k: norm(v, d) for k, v in x.items() if k not in ("timings", "input", "files")}
    if isinstance(x, list):
        return [norm(v, d) for v in x]
    if isinstance(x, str):
        return x.replace(d, "OUT")
    return x


def lines(path, drop):
    return [l for l in open(path, "rb").read().split(b"\n") if not drop(l)]


DXF_DATES = (b"$TDCREATE", b"$TDUCREATE", b"$TDUPDATE", b"$TDUUPDATE", b"$TDINDWG", b"$TDUSRTIMER")


def dxf_lines(path):
    """The DXF's lines without its GUIDs and the values of its date variables."""
    out, skip = [], 0
    for l in open(path, "rb").read().split(b"\n"):
        if skip:
            skip -= 1
            continue
        if l.strip() in DXF_DATES:
            skip = 2  # the group code and the value
            continue
        if not GUID.match(l):
            out.append(l)
    return out


def compare(a, b):
    diffs = []
    if rc(a) != rc(b):
        diffs.append("exit code %s -> %s" % (rc(a), rc(b)))
    names = sorted(set(os.listdir(a) if os.path.isdir(a) else []) | set(os.listdir(b) if os.path.isdir(b) else []))
    for n in names:
        pa, pb = os.path.join(a, n), os.path.join(b, n)
        if not (os.path.exists(pa) and os.path.exists(pb)):
            diffs.append("%s only in %s" % (n, "base" if os.path.exists(pa) else "new"))
            continue
        if n == "report.json":
            ja, jb = norm(json.load(open(pa)), a), norm(json.load(open(pb)), b)
            if ja != jb:
                keys = sorted(k for k in set(ja) | set(jb) if ja.get(k) != jb.get(k))
                diffs.append("report.json: " + ", ".join(keys))
            continue
        if n.endswith(".html"):
            continue
        if n.endswith(".step"):
            same = lines(pa, lambda l: l.startswith(b"FILE_NAME")) == lines(pb, lambda l: l.startswith(b"FILE_NAME"))
        elif n.endswith(".dxf"):
            same = dxf_lines(pa) == dxf_lines(pb)
        else:
            same = open(pa, "rb").read() == open(pb, "rb").read()
        if not same:
            diffs.append("%s (%d -> %d bytes)" % (n, os.path.getsize(pa), os.path.getsize(pb)))
    return "same" if not diffs else "; ".join(diffs)


if __name__ == "__main__":
    print(compare(sys.argv[1], sys.argv[2]))
