#!/usr/bin/env python3
"""Whole-run benchmark of `torse fit`, with libigl LSCM and SciPy's least-squares
spline fit side by side. Run through `scripts/bench`, which makes the venv.

For each size a cone sector mesh (examples/make_mesh.rs) goes through `torse fit`
under /usr/bin/time -v: wall time, peak memory, and the stage times torse writes in
report.json. Each size runs `--repeat` times (default 5), each run after the previous
one's files are on disk (`sync`); the median run is reported, and all its walls are
kept in bench.json (`wall_runs_s`). On the peer mesh libigl's LSCM flattens the same OBJ in its own process,
and SciPy's make_lsq_spline fits a curve problem of the fit's size (m samples, n
coefficients, two coordinates, cubic) against torse's F3 assembly and solve. Each row
gives the bytes torse wrote (all outputs). The CAD rows run `torse fit` on shared STEP
models (box_sides, featuretype) beside OpenCASCADE reading and meshing them
(scripts/bench_occ.py, in the venv of scripts/pyenv.sh), `--repeat` runs each, medians.

Length distortion is the relative error of triangle edge lengths, flat against 3D,
over all edges: torse's flat coordinates are the texture coordinates of surface.glb
(the development); LSCM's conformal map has a free scale, which is fitted by least
squares before measuring. "vs fitted" compares with the fitted surface's points
(torse's tessellation: its vertices lie on the fitted surface, its edges are chords
of it to the chord tolerance, shorter than the distances along the surface that the
development keeps by up to (8/3)(δ/L)² for an edge of length L), "vs true" with the
noise-free cone: for torse each vertex's nearest point on the exact cone (apex at the
origin, axis x, half-angle 20°, as examples/make_mesh.rs makes it), for LSCM the
noise-free mesh of the same grid."""
import argparse
import datetime
import json
import os
import platform
import re
import struct
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REL = os.path.join(ROOT, "target", "release")
OUT = os.path.join(ROOT, "target", "bench")

STAGES = {
    "import": ["read"],
    "estimate": ["weld", "estimate"],
    "segment": ["segment", "samples"],
    "fit": ["fit"],
    # the isometry check ("develop_check") runs beside the writers, inside "write"
    "develop": ["report", "develop"],
    # the files are written side by side: "write" is their wall time (older reports
    # wrote them one after another and have only the write_* entries)
    "export": ["tessellate", "write"],

}


def timed(cmd):
    """Runs cmd under /usr/bin/time -v: (wall s, peak MiB, stdout, returncode)."""
    r = subprocess.run(["/usr/bin/time", "-v"] + cmd, capture_output=True, text=True)
    wall = rss = None
    for line in r.stderr.splitlines():
        line = line.strip()
        if line.startswith("Elapsed (wall clock)"):
            v = line.split(": ", 1)[1].split(":")
            wall = sum(float(x) * 60 ** i for i, x in enumerate(reversed(v)))
        elif line.startswith("Maximum resident set size"):
            rss = int(line.split(": ", 1)[1]) / 1024.0
    if r.returncode != 0:
        sys.stderr.write(r.stderr[-2000:])
    return wall, rss, r.stdout, r.returncode


def mesh(n, noise=0.0):
    path = os.path.join(OUT, "cone_%d_%g.obj" % (n, noise))
    if not os.path.exists(path):
        subprocess.run([os.path.join(REL, "examples", "make_mesh"), path, str(n), str(noise)], check=True)
    return path


def read_obj(path):
    import numpy as np
    v, f = [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                v.append(line[2:])
            elif line.startswith("f "):
                f.append(line[2:])
    V = np.array(" ".join(v).split(), dtype=float).reshape(-1, 3)
    F = np.array(" ".join(f).split(), dtype=np.int64).reshape(-1, 3) - 1
    return V, F


def read_obj_uv(path):
    """Positions, texture coordinates and triangles of an OBJ written by torse
    (every corner v/vt/vn with one index)."""
    import numpy as np
    v, vt, f = [], [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                v.append(line[2:])
            elif line.startswith("vt "):
                vt.append(line[3:])
            elif line.startswith("f "):
                f.append(line[2:].replace("/", " "))
    V = np.array(" ".join(v).split(), dtype=float).reshape(-1, 3)
    T = np.array(" ".join(vt).split(), dtype=float).reshape(-1, 2)
    C = np.array(" ".join(f).split(), dtype=np.int64).reshape(-1, 3, 3)
    if not (C[:, :, 0] == C[:, :, 1]).all():
        raise SystemExit("%s: corners with different v and vt indices" % path)
    return V, T, C[:, :, 0] - 1


def read_glb(path):
    """Positions, texture coordinates and triangles of all primitives of a GLB."""
    import numpy as np
    data = open(path, "rb").read()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    bin0 = 20 + jlen + 8
    ctype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}
    width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}

    def acc(i):
        a = doc["accessors"][i]
        bv = doc["bufferViews"][a["bufferView"]]
        off = bin0 + bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        w = width[a["type"]]
        arr = np.frombuffer(data, dtype=ctype[a["componentType"]], count=a["count"] * w, offset=off)
        return arr.reshape(a["count"], w) if w > 1 else arr

    P, T, F, base = [], [], [], 0
    for m in doc["meshes"]:
        for pr in m["primitives"]:
            p = acc(pr["attributes"]["POSITION"]).astype(float)
            P.append(p)
            T.append(acc(pr["attributes"]["TEXCOORD_0"]).astype(float))
            F.append(acc(pr["indices"]).astype(np.int64).reshape(-1, 3) + base)
            base += len(p)
    return np.vstack(P), np.vstack(T), np.vstack(F)


def edge_error(flat, V3, F, scale_free=False):
    """Relative edge-length error (max, rms) of a flat map against 3D positions."""
    import numpy as np
    E = np.vstack([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    E = np.unique(np.sort(E, axis=1), axis=0)
    l3 = np.linalg.norm(V3[E[:, 0]] - V3[E[:, 1]], axis=1)
    l2 = np.linalg.norm(flat[E[:, 0]] - flat[E[:, 1]], axis=1)
    ok = l3 > 0
    l3, l2 = l3[ok], l2[ok]
    if scale_free:
        l2 = l2 * (l2 @ l3) / (l2 @ l2)
    r = np.abs(l2 - l3) / l3
    return float(r.max()), float(np.sqrt((r * r).mean()))


def torse_run(n, noise, keep):
    obj = mesh(n, noise)
    out = os.path.join(OUT, "fit_%d_%g" % (n, noise))
    cmd = [os.path.join(REL, "torse"), "fit", obj, "-o", out]
    if noise > 0:
        # noise of amplitude `noise` of the diagonal needs a tolerance above it
        import numpy as np
        V, _ = read_obj(obj)
        cmd += ["--tolerance", repr(3 * noise * float(np.linalg.norm(V.max(0) - V.min(0))))]
    wall, rss, _, rc = timed(cmd)
    row = {"vertices": n, "noise": noise, "wall_s": wall, "peak_mib": rss, "status": "ok" if rc == 0 else "exit %d" % rc}
    row["output_bytes"] = output_bytes(out) if rc == 0 else None
    rep = os.path.join(out, "report.json")
    if os.path.exists(rep):
        r = json.load(open(rep))
        t = {x["stage"]: x["seconds"] for x in r.get("timings", [])}
        if "write" not in t:
            t["write"] = sum(v for k, v in t.items() if k.startswith("write_"))
        row["stages"] = {k: sum(t.get(s, 0.0) for s in v) for k, v in STAGES.items()}
        row["stage_detail"] = t
        row["max_deviation"] = r.get("max_deviation")
        row["rms_deviation"] = r.get("rms_deviation")
        row["bbox_diagonal"] = r.get("bbox_diagonal")
        row["segments"] = len(r.get("segments", []))
    if keep and rc == 0:
        import numpy as np
        # surface.obj keeps full precision (surface.glb is f32, too coarse for 1e-6)
        P, UV, F = read_obj_uv(os.path.join(out, "surface.obj"))
        row["edge_error_vs_fitted"] = edge_error(UV, P, F)
        row["edge_error_vs_true"] = edge_error(UV, on_true_cone(P), F)
    return row


def output_bytes(folder):
    """The bytes of all files torse wrote in `folder`."""
    return sum(os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder) if os.path.isfile(os.path.join(folder, f)))


CAD_MODELS = [os.path.join(ROOT, "..", "shared", "models", "trimesh", f) for f in ("box_sides.STEP", "featuretype.STEP")]


def occ_python():
    """The python of scripts/pyenv.sh's venv (cadquery-ocp), made on first use."""
    return subprocess.run(["bash", os.path.join(ROOT, "scripts", "pyenv.sh")], capture_output=True, text=True, check=True).stdout.strip()


def cad_rows(repeat):
    """`torse fit` on each CAD model against OpenCASCADE reading and meshing it
    (scripts/bench_occ.py), `repeat` runs each, medians."""
    py = occ_python()
    rows = []
    for path in CAD_MODELS:
        if not os.path.exists(path):
            continue
        name = os.path.basename(path)
        out = os.path.join(OUT, "cad_" + os.path.splitext(name)[0])
        t_runs, o_runs = [], []
        for _ in range(max(1, repeat)):
            os.sync()
            time.sleep(0.5)
            wall, rss, _, rc = timed([os.path.join(REL, "torse"), "fit", path, "-o", out])
            r = {"wall_s": wall, "peak_mib": rss, "status": "ok" if rc == 0 else "exit %d" % rc}
            if rc == 0:
                r["output_bytes"] = output_bytes(out)
                rep = json.load(open(os.path.join(out, "report.json")))
                r["stages"] = {x["stage"]: x["seconds"] for x in rep.get("timings", [])}
                r["faces"] = len(rep.get("segments", []))
            t_runs.append(r)
            wall, rss, stdout, rc = timed([py, os.path.join(ROOT, "scripts", "bench_occ.py"), path])
            o = {"wall_s": wall, "peak_mib": rss, "status": "ok" if rc == 0 else "exit %d" % rc}
            if rc == 0:
                o.update(json.loads(stdout.strip().splitlines()[-1]))
            o_runs.append(o)
        med = lambda runs, key: sorted(runs, key=lambda r: r.get(key) or float("inf"))[len(runs) // 2]
        t, o = med(t_runs, "wall_s"), med(o_runs, "wall_s")
        row = {"model": name, "input_bytes": os.path.getsize(path), "torse": t, "occ": o,
               "torse_wall_runs_s": sorted(r["wall_s"] for r in t_runs),
               "occ_wall_runs_s": sorted(r["wall_s"] for r in o_runs),
               "occ_read_mesh_runs_s": sorted(r["read_mesh_s"] for r in o_runs if "read_mesh_s" in r)}
        m = row["occ_read_mesh_runs_s"]
        row["occ_read_mesh_median_s"] = m[len(m) // 2] if m else None
        rows.append(row)
    return rows


def on_true_cone(P):
    """The nearest points of the benchmark's exact cone (examples/make_mesh.rs: apex
    at the origin, axis x, half-angle 20°) to the points P: in the half-plane of each
    point through the axis, its foot on the generator."""
    import numpy as np
    a = np.radians(20.0)
    x, rho = P[:, 0], np.hypot(P[:, 1], P[:, 2])
    s = x * np.cos(a) + rho * np.sin(a)
    scale = np.where(rho > 0, s * np.sin(a) / np.where(rho > 0, rho, 1.0), 0.0)
    return np.column_stack([s * np.cos(a), P[:, 1] * scale, P[:, 2] * scale])


def lscm_peer(path, outnpy):
    """Child process: read the OBJ with libigl and flatten it by LSCM."""
    import igl
    import numpy as np
    t0 = time.perf_counter()
    V, _, _, F, _, _ = igl.readOBJ(path)
    V = np.ascontiguousarray(V, dtype=float)
    F = np.ascontiguousarray(F, dtype=np.int64)
    t1 = time.perf_counter()
    b = igl.boundary_loop(F)
    fixed = np.array([b[0], b[len(b) // 2]], dtype=np.int64)
    bc = np.array([[0.0, 0.0], [1.0, 0.0]])
    uv = igl.lscm(V, F, fixed, bc)[0]
    t2 = time.perf_counter()
    np.save(outnpy, uv)
    print(json.dumps({"read_s": t1 - t0, "lscm_s": t2 - t1}))


def lscm_run(n, noise):
    import numpy as np
    obj = mesh(n, noise)
    npy = os.path.join(OUT, "lscm_%d_%g.npy" % (n, noise))
    wall, rss, out, rc = timed([sys.executable, os.path.abspath(__file__), "--lscm-child", obj, npy])
    row = {"vertices": n, "noise": noise, "wall_s": wall, "peak_mib": rss, "status": "ok" if rc == 0 else "exit %d" % rc}
    if rc == 0:
        row.update(json.loads(out.strip().splitlines()[-1]))
        V, F = read_obj(obj)
        Vt, _ = read_obj(mesh(n, 0.0))
        uv = np.load(npy)
        row["edge_error_vs_input"] = edge_error(uv, V, F, scale_free=True)
        row["edge_error_vs_true"] = edge_error(uv, Vt, F, scale_free=True)
    return row


def spline_peer(m, n):
    """Child process: SciPy make_lsq_spline on the curve problem of fit_time."""
    import numpy as np
    from scipy.interpolate import make_lsq_spline
    t = -0.7 + 1.4 * (np.arange(m) + 0.5) / m
    y = np.column_stack([np.arccos(t), -np.sqrt(1 - t * t)])
    k = 3
    inner = np.linspace(-0.7, 0.7, n - k + 1)
    knots = np.concatenate([[inner[0]] * k, inner, [inner[-1]] * k])
    reps = max(3, min(200, 2_000_000 // m))
    best = float("inf")
    for _ in range(reps):
        a = time.perf_counter()
        s = make_lsq_spline(t, y, knots, k=k)
        best = min(best, time.perf_counter() - a)
    assert s.c.shape == (n, 2)
    print(json.dumps({"samples": m, "coefficients": n, "seconds": best}))


def fit_compare(m, n):
    _, rss_t, out_t, rc_t = timed([os.path.join(REL, "examples", "fit_time"), str(m), str(n)])
    _, rss_s, out_s, rc_s = timed([sys.executable, os.path.abspath(__file__), "--spline-child", str(m), str(n)])
    row = {"samples": m, "control_planes": n}
    if rc_t == 0:
        # fit_time reports the fit's own peak (before its bandwidth probe's buffer)
        row["torse"] = json.loads(out_t.strip().splitlines()[-1])
        row["torse"]["process_peak_mib"] = rss_t
    if rc_s == 0:
        row["scipy"] = json.loads(out_s.strip().splitlines()[-1])
        row["scipy"]["peak_mib"] = rss_s
    if rc_t == 0 and rc_s == 0:
        row["scipy_over_torse"] = row["scipy"]["seconds"] / row["torse"]["seconds"]
    return row


def machine():
    cpu = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        mem = next(int(l.split()[1]) for l in open("/proc/meminfo") if l.startswith("MemTotal")) / 2 ** 20
    except (OSError, StopIteration):
        mem = 0.0
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem, 1), "os": platform.platform(),
            "load_before": os.getloadavg()[0]}


def fmt(x, spec="%.2f"):
    return "-" if x is None else spec % x


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10000,100000,1000000")
    ap.add_argument("--peer-size", type=int, default=1000000)
    ap.add_argument("--no-peers", action="store_true")
    ap.add_argument("--repeat", type=int, default=5, help="runs of torse per size; the median run is reported")
    ap.add_argument("--fit-sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--peer-repeat", type=int, default=0, help="runs of LSCM at the peer size (default: --repeat)")
    ap.add_argument("--no-cad", action="store_true", help="leave out the CAD rows (OpenCASCADE side by side)")
    ap.add_argument("--lscm-child", nargs=2)
    ap.add_argument("--spline-child", nargs=2, type=int)
    a = ap.parse_args()
    if a.lscm_child:
        return lscm_peer(*a.lscm_child)
    if a.spline_child:
        return spline_peer(*a.spline_child)
    os.makedirs(OUT, exist_ok=True)
    res = {"date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"), "machine": machine(),
           "torse": [], "peers": {}}
    sizes = [int(float(s)) for s in a.sizes.split(",") if s]
    for n in sizes:
        # the machine is noisy: several runs, each after the previous run's files
        # reached the disk; the median run is the row, all walls are kept
        runs = []
        for i in range(max(1, a.repeat)):
            os.sync()
            time.sleep(1.0)
            runs.append(torse_run(n, 0.0, keep=i == 0 and not a.no_peers and n == a.peer_size))
        walls = sorted(r["wall_s"] for r in runs)
        row = sorted(runs, key=lambda r: r["wall_s"])[len(runs) // 2]
        for k in ("edge_error_vs_fitted", "edge_error_vs_true"):
            if k in runs[0]:
                row[k] = runs[0][k]
        row["wall_runs_s"] = walls
        res["torse"].append(row)
    if not a.no_peers:
        res["torse_noisy"] = torse_run(3844, 1e-3, keep=True)
        # LSCM runs as often as torse does (its edge errors are the first run's)
        runs = [lscm_run(a.peer_size, 0.0) for _ in range(max(1, a.peer_repeat if a.peer_repeat else a.repeat))]
        ok = [r for r in runs if r.get("wall_s") is not None]
        row = sorted(ok, key=lambda r: r["wall_s"])[len(ok) // 2] if ok else runs[0]
        for k in ("edge_error_vs_input", "edge_error_vs_true"):
            if k in runs[0]:
                row[k] = runs[0][k]
        row["wall_runs_s"] = sorted(r["wall_s"] for r in ok)
        res["peers"]["lscm"] = row
        res["peers"]["lscm_noisy"] = lscm_run(3844, 1e-3)
        res["peers"]["spline_fit"] = [fit_compare(int(float(m)), 40) for m in a.fit_sizes.split(",") if m]
    if not a.no_cad:
        res["cad"] = cad_rows(a.repeat)
    res["machine"]["load_after"] = os.getloadavg()[0]

    hdr = "%10s %8s %8s %9s | %7s %7s %7s %7s %7s %7s | %9s %s" % (
        "vertices", "wall s", "peak MiB", "out MB", "import", "estim", "segm", "fit", "develop", "export", "max dev", "status")
    print(hdr)
    print("-" * len(hdr))
    for r in res["torse"] + ([res["torse_noisy"]] if "torse_noisy" in res else []):
        st = r.get("stages", {})
        print("%10d %8s %8s %9s | %7s %7s %7s %7s %7s %7s | %9s %s%s" % (
            r["vertices"], fmt(r["wall_s"]), fmt(r["peak_mib"], "%.0f"),
            fmt(r["output_bytes"] / 1e6 if r.get("output_bytes") is not None else None, "%.1f"), *(fmt(st.get(k)) for k in STAGES),
            fmt(r.get("max_deviation"), "%.2e"), r["status"], " (noise %g)" % r["noise"] if r["noise"] else ""))
    for r in res["torse"]:
        w = r.get("wall_runs_s", [])
        if len(w) > 1:
            print("%10d wall over %d runs: min %.2f, median %.2f, max %.2f s" % (r["vertices"], len(w), w[0], w[len(w) // 2], w[-1]))
    if res["peers"]:
        print()
        print("%-28s %8s %8s %9s %22s %22s" % ("flattening", "wall s", "peak MiB", "vs torse", "edge err vs true max/rms", "edge err vs fit max/rms"))
        big = next((r for r in res["torse"] if r["vertices"] == a.peer_size), None)
        noisy = res.get("torse_noisy")
        for name, t, p in [("torse %d" % a.peer_size, big, None), ("libigl LSCM %d" % a.peer_size, big, res["peers"]["lscm"]),
                           ("torse 3844 noisy", noisy, None), ("libigl LSCM 3844 noisy", noisy, res["peers"]["lscm_noisy"])]:
            if t is None:
                continue
            r = p or t
            ratio = (p["wall_s"] / t["wall_s"]) if p and p.get("wall_s") and t.get("wall_s") else None
            et = r.get("edge_error_vs_true")
            ef = r.get("edge_error_vs_fitted") or r.get("edge_error_vs_input")
            print("%-28s %8s %8s %9s %22s %22s" % (
                name, fmt(r.get("wall_s")), fmt(r.get("peak_mib"), "%.0f"), ("%.1fx" % ratio) if ratio else "",
                "%.1e / %.1e" % tuple(et) if et else "-", "%.1e / %.1e" % tuple(ef) if ef else "-"))
        print()
        print("%10s %12s %12s %12s %9s %12s %12s" % ("fit m", "torse s", "bound s", "torse/bound", "SciPy s", "SciPy/torse", "MiB t / S"))
        for r in res["peers"]["spline_fit"]:
            t, s = r.get("torse", {}), r.get("scipy", {})
            print("%10d %12s %12s %12s %9s %12s %12s" % (
                r["samples"], fmt(t.get("seconds"), "%.2e"), fmt(t.get("bandwidth_bound_seconds"), "%.2e"),
                fmt(t.get("ratio_to_bound"), "%.1f"), fmt(s.get("seconds"), "%.2e"), fmt(r.get("scipy_over_torse"), "%.1f"),
                "%s / %s" % (fmt(t.get("peak_mib"), "%.0f"), fmt(s.get("peak_mib"), "%.0f"))))
    if res.get("cad"):
        print()
        print("%-18s %8s | %8s %8s %8s | %8s %10s %8s | %8s %8s" % (
            "CAD model", "in KB", "torse s", "peak MiB", "out KB", "OCC s", "read+mesh", "peak MiB", "vs OCC", "vs r+m"))
        for r in res["cad"]:
            t, o = r["torse"], r["occ"]
            ratio = lambda d: ("%.2fx" % (t["wall_s"] / d)) if d and t.get("wall_s") else "-"
            print("%-18s %8.0f | %8s %8s %8s | %8s %10s %8s | %8s %8s" % (
                r["model"], r["input_bytes"] / 1e3, fmt(t.get("wall_s")), fmt(t.get("peak_mib"), "%.0f"),
                fmt(t["output_bytes"] / 1e3 if t.get("output_bytes") else None, "%.0f"), fmt(o.get("wall_s")),
                fmt(r.get("occ_read_mesh_median_s")), fmt(o.get("peak_mib"), "%.0f"), ratio(o.get("wall_s")), ratio(r.get("occ_read_mesh_median_s"))))
        print("(torse: `torse fit`, all outputs; OCC s: the whole OpenCASCADE process, Python and OCP's import included;")
        print(" read+mesh: STEPControl_Reader and BRepMesh_IncrementalMesh at 1e-3 of the diagonal, inside the process; medians)")
    print()
    m = res["machine"]
    print("machine: %s, %s cores, %.0f GiB; load %.1f before, %.1f after" % (m["cpu"], m["cores"], m["memory_gib"], m["load_before"], m["load_after"]))
    path = os.path.join(OUT, "bench.json")
    with open(path + ".tmp", "w") as fh:
        json.dump(res, fh, indent=1)
    os.replace(path + ".tmp", path)
    print("wrote", os.path.relpath(path, ROOT))


if __name__ == "__main__":
    main()
