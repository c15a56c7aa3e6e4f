#!/usr/bin/env python3
"""Build seaway's embedded land clip from Natural Earth (npm package `world-atlas`).

Natural Earth is public domain; world-atlas (ISC) packages it as TopoJSON. This script decodes
`land-10m.json`, clips every polygon ring to the default region plus a margin, simplifies it
(Douglas-Peucker) and writes `crates/seaway-core/data/land_default.json`:

    {"source": ..., "bbox_deg": [lon_min, lat_min, lon_max, lat_max], "rings": [[[lon, lat], ...], ...]}

Outer rings and holes are written alike; the point-in-land test uses the even-odd rule over the
rings of one polygon. Usage (run once; the output is committed):

    npm install world-atlas@2 --prefix /tmp/wa
    python3 tools/make_land_clip.py /tmp/wa/node_modules/world-atlas/land-10m.json
"""
import json
import sys

LON_MIN, LAT_MIN, LON_MAX, LAT_MAX = 74.0, 0.0, 90.0, 12.0  # region 76-88E, 2-10N plus 2 deg
TOLERANCE_DEG = 0.004  # about 0.24 nm: well under the 10-min step of a 15 kn ship (2.5 nm)


def decode_arcs(topo):
    sx, sy = topo["transform"]["scale"]
    tx, ty = topo["transform"]["translate"]
    arcs = []
    for arc in topo["arcs"]:
        x = y = 0
        pts = []
        for dx, dy in arc:
            x += dx
            y += dy
            pts.append((x * sx + tx, y * sy + ty))
        arcs.append(pts)
    return arcs


def ring_coords(ring, arcs):
    out = []
    for idx in ring:
        pts = arcs[idx] if idx >= 0 else list(reversed(arcs[~idx]))
        out.extend(pts if not out else pts[1:])
    return out


def clip(ring, inside, intersect):
    out = []
    for i, cur in enumerate(ring):
        prev = ring[i - 1]
        if inside(cur):
            if not inside(prev):
                out.append(intersect(prev, cur))
            out.append(cur)
        elif inside(prev):
            out.append(intersect(prev, cur))
    return out


def clip_box(ring):
    def ix(x):
        return lambda a, b: (x, a[1] + (b[1] - a[1]) * (x - a[0]) / (b[0] - a[0]))

    def iy(y):
        return lambda a, b: (a[0] + (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]), y)

    for inside, inter in (
        (lambda p: p[0] >= LON_MIN, ix(LON_MIN)),
        (lambda p: p[0] <= LON_MAX, ix(LON_MAX)),
        (lambda p: p[1] >= LAT_MIN, iy(LAT_MIN)),
        (lambda p: p[1] <= LAT_MAX, iy(LAT_MAX)),
    ):
        if not ring:
            break
        ring = clip(ring, inside, inter)
    return ring


def dp(points, tol):
    if len(points) < 3:
        return points
    a, b = points[0], points[-1]
    dx, dy = b[0] - a[0], b[1] - a[1]
    norm = (dx * dx + dy * dy) ** 0.5
    best, idx = -1.0, 0
    for i in range(1, len(points) - 1):
        p = points[i]
        if norm == 0:
            d = ((p[0] - a[0]) ** 2 + (p[1] - a[1]) ** 2) ** 0.5
        else:
            d = abs(dy * (p[0] - a[0]) - dx * (p[1] - a[1])) / norm
        if d > best:
            best, idx = d, i
    if best <= tol:
        return [a, b]
    return dp(points[: idx + 1], tol)[:-1] + dp(points[idx:], tol)


def main(path):
    topo = json.load(open(path))
    arcs = decode_arcs(topo)
    rings = []
    for geom in topo["objects"]["land"]["geometries"]:
        polys = geom["arcs"] if geom["type"] == "MultiPolygon" else [geom["arcs"]]
        for poly in polys:
            for ring in poly:
                pts = clip_box(ring_coords(ring, arcs))
                if len(pts) < 3:
                    continue
                simple = dp(pts + [pts[0]], TOLERANCE_DEG)[:-1]
                if len(simple) >= 3:
                    rings.append([[round(x, 4), round(y, 4)] for x, y in simple])
    doc = {
        "source": "Natural Earth 1:10m land (public domain), via npm world-atlas 2.0.2 land-10m.json; "
        "clipped and simplified by tools/make_land_clip.py",
        "bbox_deg": [LON_MIN, LAT_MIN, LON_MAX, LAT_MAX],
        "rings": rings,
    }
    out = "crates/seaway-core/data/land_default.json"
    with open(out, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    print(f"{len(rings)} rings, {sum(len(r) for r in rings)} points -> {out}")


if __name__ == "__main__":
    main(sys.argv[1])
