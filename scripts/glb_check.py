#!/usr/bin/env python3
"""Read a glTF/GLB file with pygltflib (an outside reader) and report what it holds, as
JSON: the scene's triangles with every node's transform applied.

Usage: glb_check.py FILE.glb

Output (stdout):
  {"ok": bool, "error": text when not ok,
   "nodes": [{"name", "mesh", "matrix": 4×4 row-major world transform}, ...],
   "positions": number of vertices drawn, "triangles": number of triangles,
   "bbox": [[min x, y, z], [max x, y, z]] of the transformed positions,
   "area_3d": sum of the transformed triangles' areas,
   "area_uv": sum of the triangles' areas in TEXCOORD_0 (null without UVs),
   "uv_bbox": [[min u, v], [max u, v]] or null,
   "first_positions": the first 8 transformed positions, in file order}
Exit status: 0 when read ("ok" true), 3 when the file is read but a check fails (an
accessor out of range, a non-triangle primitive), 2 when it cannot be read.
"""
import json
import math
import struct
import sys


def matrix_of(node):
    import numpy as np
    if node.matrix:
        return np.array(node.matrix, dtype=float).reshape(4, 4).T  # column-major in glTF
    t = node.translation or [0.0, 0.0, 0.0]
    x, y, z, w = node.rotation or [0.0, 0.0, 0.0, 1.0]
    s = node.scale or [1.0, 1.0, 1.0]
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r @ np.diag(s)
    m[:3, 3] = t
    return m


def accessor(gltf, blob, index):
    import numpy as np
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    comps = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[acc.type]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16, 5121: np.uint8}[acc.componentType]
    size = np.dtype(dtype).itemsize * comps
    stride = view.byteStride or size
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    if start + stride * (acc.count - 1) + size > len(blob):
        raise ValueError("accessor %d runs past the buffer" % index)
    raw = np.frombuffer(blob, dtype=np.uint8, count=stride * (acc.count - 1) + size, offset=start)
    rows = np.lib.stride_tricks.as_strided(raw, shape=(acc.count, size), strides=(stride, 1))
    return np.frombuffer(rows.copy().tobytes(), dtype=dtype).reshape(acc.count, comps)


def main(argv):
    if len(argv) != 2:
        print(json.dumps({"ok": False, "error": "usage: glb_check.py FILE.glb"}))
        return 2
    try:
        import numpy as np
        from pygltflib import GLTF2
        gltf = GLTF2().load(argv[1])
        blob = gltf.binary_blob()
        if blob is None:
            raise ValueError("no binary buffer")
    except Exception as e:
        print(json.dumps({"ok": False, "error": "%s: %s" % (type(e).__name__, e)}))
        return 2
    try:
        report = scan(gltf, blob)
    except Exception as e:
        print(json.dumps({"ok": False, "error": "%s: %s" % (type(e).__name__, e)}))
        return 3
    print(json.dumps(report, indent=1))
    return 0


def scan(gltf, blob):
    import numpy as np
    nodes, pos_all, tri_area, uv_area, uv_all, n_tri = [], [], 0.0, 0.0, [], 0
    has_uv = True

    def visit(i, parent):
        nonlocal tri_area, uv_area, n_tri, has_uv
        node = gltf.nodes[i]
        m = parent @ matrix_of(node)
        nodes.append({"name": node.name, "mesh": node.mesh, "matrix": m.tolist()})
        if node.mesh is not None:
            for prim in gltf.meshes[node.mesh].primitives:
                if prim.mode not in (None, 4):
                    raise ValueError("primitive mode %s is not triangles" % prim.mode)
                p = accessor(gltf, blob, prim.attributes.POSITION).astype(float)
                p = (m[:3, :3] @ p.T).T + m[:3, 3]
                idx = accessor(gltf, blob, prim.indices).reshape(-1, 3).astype(np.int64)
                if idx.size and idx.max() >= len(p):
                    raise ValueError("index past the positions")
                a, b, c = p[idx[:, 0]], p[idx[:, 1]], p[idx[:, 2]]
                tri_area += 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
                n_tri += len(idx)
                pos_all.append(p)
                if prim.attributes.TEXCOORD_0 is None:
                    has_uv = False
                else:
                    uv = accessor(gltf, blob, prim.attributes.TEXCOORD_0).astype(float)
                    ua, ub, uc = uv[idx[:, 0]], uv[idx[:, 1]], uv[idx[:, 2]]
                    e, f = ub - ua, uc - ua
                    uv_area += 0.5 * np.abs(e[:, 0] * f[:, 1] - e[:, 1] * f[:, 0]).sum()
                    uv_all.append(uv)
        for c in node.children or []:
            visit(c, m)

    scene = gltf.scenes[gltf.scene or 0]
    for i in scene.nodes:
        visit(i, np.eye(4))
    pts = np.concatenate(pos_all) if pos_all else np.zeros((0, 3))
    uvs = np.concatenate(uv_all) if uv_all and has_uv else None
    return {
        "ok": True,
        "nodes": nodes,
        "positions": len(pts),
        "triangles": n_tri,
        "bbox": [pts.min(0).tolist(), pts.max(0).tolist()] if len(pts) else None,
        "area_3d": tri_area,
        "area_uv": uv_area if has_uv else None,
        "uv_bbox": [uvs.min(0).tolist(), uvs.max(0).tolist()] if uvs is not None and len(uvs) else None,
        "first_positions": pts[:8].tolist(),
    }


if __name__ == "__main__":
    sys.exit(main(sys.argv))
