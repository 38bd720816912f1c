#!/usr/bin/python3
"""Development check: compares the tables derived by gen_mc_tables.py with the decision logic and
tilings skimage ships (skimage/measure/_marching_cubes_lewiner_luts.py), case by case. Needs
Debian's python3-skimage; run with /usr/bin/python3 from the repository root. It reads skimage's
tables only to compare with ours; nothing is copied into the generated file.

For every configuration and every combination of face-test outcomes (and interior-test outcome)
it checks: the case number, the face numbers and signs passed to the face test, the interior
test's kind, sign and reference edge, the number of triangles, whether the interior vertex is
used, and that both tilings use exactly the crossing edges."""
import sys, os
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import gen_mc_tables as G
import skimage.measure._marching_cubes_lewiner as M
import skimage.measure._marching_cubes_lewiner_luts as L

def T(n): return M._to_array(getattr(L, n))
CASES = T('CASES')
LUT = {n: T(n) for n in dir(L) if n.isupper()}

def lewiner(idx, bits, inner):
    """Mimics the big switch: bits[k] = outcome of the k-th face test, inner = interior outcome.
    Returns (faces tested, interior (kind, s, edge) or None, tiling rows)."""
    case, cf = CASES[idx]
    t = lambda n, *k: LUT[n][(cf,) + k]
    if case == 0:
        return [], None, []
    def rows(name, n, sub=None):
        a = LUT[name][cf] if sub is None else LUT[name][cf][sub]
        return [tuple(a[3*i:3*i+3]) for i in range(n)]
    if case in (1, 2, 5, 8, 9, 11, 14):
        n = {1: 1, 2: 2, 5: 3, 8: 2, 9: 4, 11: 4, 14: 4}[case]
        return [], None, rows('TILING%d' % case, n)
    if case == 3:
        return [LUT['TEST3'][cf]], None, rows('TILING3_2', 4) if bits[0] else rows('TILING3_1', 2)
    if case == 4:
        return [], (1, LUT['TEST4'][cf], None), rows('TILING4_1', 2) if inner else rows('TILING4_2', 6)
    if case == 6:
        f = [t('TEST6', 0)]
        if bits[0]:
            return f, None, rows('TILING6_2', 5)
        return f, (2, t('TEST6', 1), t('TEST6', 2)), rows('TILING6_1_1', 3) if inner else rows('TILING6_1_2', 9)
    if case == 7:
        f = [t('TEST7', k) for k in range(3)]
        sub = bits[0] + 2 * bits[1] + 4 * bits[2]
        if sub == 0: return f, None, rows('TILING7_1', 3)
        if sub in (1, 2, 4): return f, None, rows('TILING7_2', 5, {1: 0, 2: 1, 4: 2}[sub])
        if sub in (3, 5, 6): return f, None, rows('TILING7_3', 9, {3: 0, 5: 1, 6: 2}[sub])
        return f, (2, t('TEST7', 3), t('TEST7', 4)), rows('TILING7_4_2', 9) if inner else rows('TILING7_4_1', 5)
    if case in (10, 12):
        nm = 'TEST%d' % case
        f = [t(nm, 0), t(nm, 1)]
        if bits[0]:
            return f, None, rows('TILING%d_1_1_' % case, 4) if bits[1] else rows('TILING%d_2' % case, 8)
        if bits[1]:
            return f, None, rows('TILING%d_2_' % case, 8)
        it = (1, t(nm, 2), None) if case == 10 else (2, t(nm, 2), t(nm, 3))
        return f, it, rows('TILING%d_1_1' % case, 4) if inner else rows('TILING%d_1_2' % case, 8)
    if case == 13:
        f = [t('TEST13', k) for k in range(6)]
        sub = LUT['SUBCONFIG13'][sum(b << k for k, b in enumerate(bits))]
        if sub == -1: return f, 'impossible', []
        if sub == 0: return f, None, rows('TILING13_1', 4)
        if 1 <= sub <= 6: return f, None, rows('TILING13_2', 6, sub - 1)
        if 7 <= sub <= 18: return f, None, rows('TILING13_3', 10, sub - 7)
        if 19 <= sub <= 22: return f, None, rows('TILING13_4', 12, sub - 19)
        if 23 <= sub <= 26:
            s = sub - 23
            it = (2, t('TEST13', 6), LUT['TILING13_5_1'][cf][s][0])
            return f, it, rows('TILING13_5_1', 6, s) if inner else rows('TILING13_5_2', 10, s)
        if 27 <= sub <= 38: return f, None, rows('TILING13_3_', 10, sub - 27)
        if 39 <= sub <= 44: return f, None, rows('TILING13_2_', 6, sub - 39)
        return f, None, rows('TILING13_1_', 4)
    raise AssertionError(case)

def main():
    bad = checked = 0
    def fail(*a):
        nonlocal bad
        bad += 1
        if bad < 30: print('MISMATCH', *a)
    for idx in range(1, 255):
        case, faces, fsign, states = G.build(idx)
        if case != CASES[idx][0]:
            fail(idx, 'case', case, CASES[idx][0])
        cross = set(G.crossings(idx))
        f0, _, _ = lewiner(idx, [0] * 6, 1)
        if sorted(abs(x) for x in f0) != faces or any((x > 0) != (fsign > 0) for x in f0):
            fail(idx, 'faces', f0, faces, fsign)
        nf = len(faces)
        for lbits in range(1 << nf):
            lb = [(lbits >> k) & 1 for k in range(nf)]
            mybits = sum(lb[k] << faces.index(abs(f0[k])) for k in range(nf))
            st = states[mybits]
            for inner in (1, 0):
                _, it, rows = lewiner(idx, lb, inner)
                checked += 1
                if it == 'impossible':
                    if not st['impossible']: fail(idx, lb, 'impossible expected')
                    continue
                if st['impossible']: fail(idx, lb, 'not impossible')
                if it is None:
                    if st['test'] != 0: fail(idx, lb, 'unexpected interior test')
                    tiles = st['tiles'][0]
                else:
                    kind, s, edge = it
                    mine = (1, None) if st['test'] == 1 else (2, st['test'] - 2) if st['test'] else (0, None)
                    if mine != (kind, edge if kind == 2 else None) or (s > 0) != (st['s'] > 0):
                        fail(idx, lb, 'interior', it, st['test'], st['s'])
                    tiles = st['tiles'][0 if inner else 1]
                tris, center = tiles
                lew_center = any(12 in r for r in rows)
                lew_edges = {v for r in rows for v in r if v != 12}
                my_edges = {v for r in tris for v in r if v != 12}
                if len(rows) != len(tris) or lew_center != center:
                    fail(idx, lb, inner, 'count/center', len(rows), len(tris), lew_center, center)
                if my_edges != cross:
                    fail(idx, lb, inner, 'our edges', sorted(my_edges), sorted(cross))
                if lew_edges != cross:
                    fail(idx, lb, inner, 'skimage edges', sorted(lew_edges), sorted(cross))
    print('%d (configuration, outcome) pairs checked, %d mismatches' % (checked, bad))
    return 1 if bad else 0

if __name__ == '__main__':
    sys.exit(main())
