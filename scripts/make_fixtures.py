#!/usr/bin/env python3
"""Writes the hand-made mesh fixtures in fixtures/made/ (plain Python, no packages).

Each surface is developable (or deliberately not) with known geometry; the tests
state what a fit must achieve on each. Run from the repository root:
    python3 scripts/make_fixtures.py
"""
import math
import random
import os

OUT = os.path.join(os.path.dirname(__file__), "..", "fixtures", "made")


def write_grid(name, nu, nv, f, comment, noise=0.0, seed=1):
    rnd = random.Random(seed)
    pts = []
    for i in range(nu + 1):
        for j in range(nv + 1):
            p = f(i / nu, j / nv)
            if noise:
                p = tuple(c + rnd.gauss(0.0, noise) for c in p)
            pts.append(p)
    with open(os.path.join(OUT, name), "w") as fh:
        fh.write("# torse fixture: %s\n" % comment)
        for p in pts:
            fh.write("v %.12g %.12g %.12g\n" % p)
        for i in range(nu):
            for j in range(nv):
                a = i * (nv + 1) + j + 1
                b = a + nv + 1
                fh.write("f %d %d %d\nf %d %d %d\n" % (a, b, b + 1, a, b + 1, a + 1))


def cone(u, v, half=math.radians(20), x0=40.0, x1=100.0, turn=math.pi):
    x = x0 + (x1 - x0) * u
    r = x * math.tan(half)
    phi = turn * v
    return (x, r * math.cos(phi), r * math.sin(phi))


def cylinder(u, v, r=20.0, length=80.0, turn=math.radians(150)):
    phi = turn * v
    return (length * u, r * math.cos(phi), r * math.sin(phi))


def helix_tangent(u, v, r=20.0, h=8.0, s0=0.0, s1=1.5, l0=6.0, l1=30.0):
    s = s0 + (s1 - s0) * v
    lam = l0 + (l1 - l0) * u
    c = (r * math.cos(s), r * math.sin(s), h * s)
    d = (-r * math.sin(s), r * math.cos(s), h)
    n = math.sqrt(sum(x * x for x in d))
    return tuple(c[k] + lam * d[k] / n for k in range(3))


def wavy(u, v):
    x = 60.0 * u
    y = 60.0 * v
    return (x, y, 10.0 * math.sin(y / 10.0))


def bracket(u, v, leg1=50.0, r=8.0, leg2=40.0, width=60.0):
    # profile arc length parameter along leg1, bend (90°), leg2; extruded along x
    total = leg1 + r * math.pi / 2 + leg2
    s = total * v
    x = width * u
    if s <= leg1:
        return (x, s, 0.0)
    if s <= leg1 + r * math.pi / 2:
        a = (s - leg1) / r
        return (x, leg1 + r * math.sin(a), r - r * math.cos(a))
    return (x, leg1 + r, r + (s - leg1 - r * math.pi / 2))


def hypar(u, v):
    x = -20 + 40 * u
    y = -20 + 40 * v
    return (x, y, x * y / 20.0)


def main():
    os.makedirs(OUT, exist_ok=True)
    write_grid("cone.obj", 30, 90, cone, "cone, apex at origin, axis x, half-angle 20 deg, x in [40,100], 180 deg of turning")
    write_grid("cylinder.obj", 40, 75, cylinder, "cylinder r=20 along x, length 80, 150 deg of arc")
    write_grid("helix_tangent.obj", 30, 90, helix_tangent, "tangent surface of the helix (20 cos s, 20 sin s, 8 s), s in [0,1.5], ruling distance 6..30 from the edge")
    write_grid("wavy_cylinder.obj", 30, 120, wavy, "z = 10 sin(y/10) extruded along x, x,y in [0,60]: inflection generators at y = 10*pi")
    diag = math.sqrt(60 ** 2 + (2 * 100 * math.tan(math.radians(20))) ** 2 + (100 * math.tan(math.radians(20))) ** 2)
    write_grid("noisy_cone.obj", 30, 90, cone, "the cone with gaussian noise sigma = 1e-3 of the bbox diagonal", noise=1e-3 * diag, seed=7)
    write_grid("bracket.obj", 30, 180, bracket, "L bracket: leg 50, 90 deg bend r=8, leg 40, width 60 (zero thickness); flat length 50+4*pi+40")
    write_grid("hypar.obj", 30, 30, hypar, "hyperbolic paraboloid z = xy/20 on [-20,20]^2: ruled, NOT developable")


if __name__ == "__main__":
    main()
