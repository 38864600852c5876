#!/usr/bin/env python3
"""Prints the per-stage timings of a torse report.json."""
import json, sys
r = json.load(open(sys.argv[1]))
for t in r.get("timings", []):
    print("%-12s %8.3f" % (t["stage"], t["seconds"]))
print("segments", [(s["kind"], s["samples"], s["control_planes"]) for s in r["segments"]], "max_dev", r["max_deviation"], "rms", r["rms_deviation"])
