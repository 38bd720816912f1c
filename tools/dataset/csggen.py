"""Seeded generator of random CSG parts for OpenSCAD (boxes, cylinders, spheres; union,
difference, intersection; no fillets). part_scad(seed) always returns the same program."""
import random

FN = 32  # facets of a full circle


def _num(x):
    return "%.3f" % x


def _prim(r, scale):
    """A random primitive roughly of size `scale`, centred near the origin."""
    k = r.random()
    if k < 0.45:
        s = [scale * r.uniform(0.3, 1.0) for _ in range(3)]
        return "cube([%s,%s,%s], center=true)" % tuple(_num(x) for x in s)
    if k < 0.85:
        h = scale * r.uniform(0.3, 1.0)
        r1 = scale * r.uniform(0.15, 0.5)
        r2 = r1 if r.random() < 0.7 else scale * r.uniform(0.05, 0.5)
        fn = r.choice([6, 8, 12, FN, FN])
        return "cylinder(h=%s, r1=%s, r2=%s, center=true, $fn=%d)" % (_num(h), _num(r1), _num(r2), fn)
    return "sphere(r=%s, $fn=%d)" % (_num(scale * r.uniform(0.2, 0.5)), r.choice([16, 24, FN]))


def _place(r, body, spread, axis_aligned):
    t = [r.uniform(-spread, spread) for _ in range(3)]
    if axis_aligned:
        rot = [r.choice([0, 90]) for _ in range(3)]
    else:
        rot = [r.choice([0, 0, 90, 45, r.uniform(0, 360)]) for _ in range(3)]
    return "translate([%s,%s,%s]) rotate([%s,%s,%s]) %s" % (
        tuple(_num(x) for x in t) + tuple(_num(x) for x in rot) + (body,))


def _pattern(r, body, n, pitch):
    """n copies of body along x (a row of holes or bosses)."""
    start = -0.5 * pitch * (n - 1)
    return "union() { %s }" % " ".join(
        "translate([%s,0,0]) %s;" % (_num(start + i * pitch), body) for i in range(n))


def part_scad(seed):
    r = random.Random(seed)
    axis_aligned = r.random() < 0.6
    base = _prim(r, 1.0)
    expr = base
    nops = r.randint(2, 6)
    for _ in range(nops):
        op = r.choices(["union", "difference", "intersection"], weights=[4, 5, 1])[0]
        scale = r.uniform(0.3, 0.8) if op != "intersection" else r.uniform(0.9, 1.4)
        other = _prim(r, scale)
        if op == "difference" and r.random() < 0.3:
            n = r.randint(2, 4)
            other = _pattern(r, other, n, scale * r.uniform(0.6, 1.1))
        spread = 0.35 if op != "intersection" else 0.15
        other = _place(r, other, spread, axis_aligned)
        expr = "%s() { %s; %s; }" % (op, expr, other)
    return "// sdc dataset CSG part, seed %d (tools/dataset/csggen.py)\n%s;\n" % (seed, expr)


if __name__ == "__main__":
    import sys
    print(part_scad(int(sys.argv[1]) if len(sys.argv) > 1 else 0))
