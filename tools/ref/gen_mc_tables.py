#!/usr/bin/python3
"""Derives the Marching Cubes 33 tilings used by src/mc/mc.c and writes src/mc/mc_tables.c.

Run from the repository root:  /usr/bin/python3 tools/ref/gen_mc_tables.py > src/mc/mc_tables.c

Nothing here is copied from another implementation's tables. The tilings are derived from the
cube's topology:
  1. For a sign configuration (bit c set when corner c is above the level) and one decision per
     ambiguous face (four alternating corners: are the two positive corners joined across the
     face?), the isosurface meets each face in segments between the crossing points on its
     sign-changing edges. Segments are oriented with the positive side on their left seen from
     outside the cube; they chain into closed loops on the cube's surface.
  2. Each loop bounds a disk (polygon triangulated without chords that lie in a cube face, so
     a chord can never coincide with a neighbouring cube's edge), or two loops bound a tube
     when the interior test says the region of one sign passes through the cube's body.
  3. The counts Lewiner et al. (2003) published for each subcase are reproduced by two rules:
     a disk of 8 or more crossings is fanned around the cube's interior vertex (subcases 7.3,
     10.2, 12.2, 13.3, 13.4), and the 4+3 tube of subcase 6.1.2 carries the interior vertex.
Conventions of Lewiner's MC33 that a topological derivation cannot decide, learned from the
paper and its published implementation (they are choices among symmetric equivalents):
  - the case numbers 1..14 (one member of each class is listed in CASE_REPS);
  - which face-test outcome is called "true": the test asks whether the minority sign's corners
    are joined (positive corners when 4 or fewer corners are positive);
  - when the interior test runs (cases 4, 6.1, 7.4, 10.1, 12.1, 13.5), the sign of its
    argument, its reference edge (cases 6, 7, 12, 13) and which tiling its "true" selects.
tools/ref/check_mc_tables.py compares the result, case by case, with the tables skimage ships.
"""
import itertools, sys

P = [(0,0,0),(1,0,0),(1,1,0),(0,1,0),(0,0,1),(1,0,1),(1,1,1),(0,1,1)]
EDGES = [(0,1),(1,2),(2,3),(3,0),(4,5),(5,6),(6,7),(7,4),(0,4),(1,5),(2,6),(3,7)]
# Faces 1..6 as corner cycles (A, B, C, D); A is the corner the face test multiplies by.
FACES = {1:(0,4,5,1), 2:(1,5,6,2), 3:(2,6,7,3), 4:(3,7,4,0), 5:(0,3,2,1), 6:(4,7,6,5)}
NORMAL = {1:(0,-1,0), 2:(1,0,0), 3:(0,1,0), 4:(-1,0,0), 5:(0,0,-1), 6:(0,0,1)}
CASE_REPS = {1:{0}, 2:{0,1}, 3:{0,2}, 4:{2,4}, 5:{0,1,2}, 6:{0,2,4}, 7:{1,3,4}, 8:{0,1,2,3},
             9:{0,1,3,4}, 10:{2,3,4,5}, 11:{0,1,2,4}, 12:{1,2,3,4}, 13:{1,3,4,6}, 14:{0,2,3,4}}
CENTER = 12

def edge_of(a, b):
    for e, (x, y) in enumerate(EDGES):
        if (x, y) == (a, b) or (y, x) == (a, b):
            return e
    return None

def face_edges(f):
    c = FACES[f]
    return [edge_of(c[i], c[(i + 1) % 4]) for i in range(4)]

EDGE_FACES = [[f for f in FACES if e in face_edges(f)] for e in range(12)]

def common_face(u, v):
    return u != CENTER and v != CENTER and bool(set(EDGE_FACES[u]) & set(EDGE_FACES[v]))

def mid(e):
    if e == CENTER:
        return (0.5, 0.5, 0.5)
    a, b = EDGES[e]
    return tuple((P[a][i] + P[b][i]) / 2 for i in range(3))

def sub(a, b): return tuple(a[i] - b[i] for i in range(3))
def cross(a, b): return (a[1]*b[2]-a[2]*b[1], a[2]*b[0]-a[0]*b[2], a[0]*b[1]-a[1]*b[0])
def dot(a, b): return sum(a[i]*b[i] for i in range(3))
def area(u, v, w):
    c = cross(sub(mid(v), mid(u)), sub(mid(w), mid(u)))
    return dot(c, c) ** 0.5

# ---- classification -------------------------------------------------------------------------
def rotations():
    mats = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = [[0]*3 for _ in range(3)]
            for r in range(3):
                m[r][perm[r]] = signs[r]
            det = (m[0][0]*(m[1][1]*m[2][2]-m[1][2]*m[2][1]) - m[0][1]*(m[1][0]*m[2][2]-m[1][2]*m[2][0])
                   + m[0][2]*(m[1][0]*m[2][1]-m[1][1]*m[2][0]))
            if det == 1:
                mats.append(m)
    perms = []
    for m in mats:
        pm = []
        for c in range(8):
            q = [P[c][i] - 0.5 for i in range(3)]
            r = tuple(int(round(sum(m[i][j]*q[j] for j in range(3)) + 0.5)) for i in range(3))
            pm.append(P.index(r))
        perms.append(pm)
    return perms

ROT = rotations()
assert len(ROT) == 24

def classify():
    case_of = [0] * 256
    for case, rep in CASE_REPS.items():
        for pm in ROT:
            s = sum(1 << pm[c] for c in rep)
            for idx in (s, 255 - s):
                assert case_of[idx] in (0, case)
                case_of[idx] = case
    assert all(case_of[i] for i in range(1, 255))
    return case_of

CASE_OF = classify()

# ---- loops on the cube surface --------------------------------------------------------------
def positive(idx, c): return (idx >> c) & 1

def crossings(idx):
    return [e for e, (a, b) in enumerate(EDGES) if positive(idx, a) != positive(idx, b)]

def ambiguous_faces(idx):
    out = []
    for f, c in FACES.items():
        s = [positive(idx, x) for x in c]
        if s[0] == s[2] and s[1] == s[3] and s[0] != s[1]:
            out.append(f)
    return out

def face_segments(idx, f, posjoined):
    """Oriented segments (e_from, e_to) of the level set on face f, positive side on the left."""
    c = FACES[f]
    es = face_edges(f)
    cr = [e for e in es if e in crossings(idx)]
    segs = []
    if len(cr) == 2:
        pairs = [(cr[0], cr[1], None)]
    elif len(cr) == 4:
        # cut off each corner of the sign that is not joined
        cut_sign = 0 if posjoined else 1
        pairs = []
        for i in range(4):
            if positive(idx, c[i]) == cut_sign:
                pairs.append((es[(i + 3) % 4], es[i], c[i]))
    else:
        return []
    n = NORMAL[f]
    for e1, e2, corner in pairs:
        # left of e1->e2 (seen from outside) must be the positive side
        probe = [corner] if corner is not None else [x for x in c if positive(idx, x)]
        x = probe[0]
        side = dot(cross(sub(mid(e2), mid(e1)), sub(P[x], mid(e1))), n)
        assert abs(side) > 1e-9
        if not positive(idx, x):
            side = -side
        segs.append((e1, e2) if side > 0 else (e2, e1))
    return segs

def loops_for(idx, pj):
    nxt = {}
    for f in FACES:
        for a, b in face_segments(idx, f, pj.get(f, True)):
            assert a not in nxt
            nxt[a] = b
    cr = crossings(idx)
    assert sorted(nxt) == sorted(cr) and sorted(nxt.values()) == sorted(cr)
    seen, loops = set(), []
    for e in sorted(cr):
        if e in seen:
            continue
        loop, x = [], e
        while x not in seen:
            seen.add(x)
            loop.append(x)
            x = nxt[x]
        loops.append(loop)
    return loops

def components(idx, pj):
    parent = list(range(8))
    def find(x):
        while parent[x] != x:
            x = parent[x]
        return x
    def union(a, b):
        parent[find(a)] = find(b)
    for a, b in EDGES:
        if positive(idx, a) == positive(idx, b):
            union(a, b)
    for f in ambiguous_faces(idx):
        c = FACES[f]
        want = 1 if pj[f] else 0
        if positive(idx, c[0]) == want:
            union(c[0], c[2])
        else:
            union(c[1], c[3])
    return [find(c) for c in range(8)]

# ---- tilings --------------------------------------------------------------------------------
def disk(loop):
    n = len(loop)
    if n >= 8:
        return [(CENTER, loop[i], loop[(i + 1) % n]) for i in range(n)], True
    INF = float('inf')
    def ok(i, j):
        return j - i == 1 or (i == 0 and j == n - 1) or not common_face(loop[i], loop[j])
    cost, split = {}, {}
    for gap in range(1, n):
        for i in range(n - gap):
            j = i + gap
            if gap == 1:
                cost[i, j] = 0.0
                continue
            best, bk = INF, None
            if ok(i, j):
                for k in range(i + 1, j):
                    c = cost[i, k] + cost[k, j] + area(loop[i], loop[k], loop[j])
                    if c < best - 1e-12:
                        best, bk = c, k
            cost[i, j], split[i, j] = best, bk
    assert cost[0, n - 1] < INF, loop
    tris = []
    def emit(i, j):
        if j - i < 2:
            return
        k = split[i, j]
        tris.append((loop[i], loop[k], loop[j]))
        emit(i, k)
        emit(k, j)
    emit(0, n - 1)
    return tris, False

LOWER_FACES = {1, 4, 5}   # y=0, x=0, z=0

def rung_cost(u, v):
    """Extra cost of an internal edge u-v. An internal edge inside a cube face could coincide with
    one of the neighbouring cube's internal edges; disks never need one, tubes sometimes must
    (e.g. 7.4.2 around a corner). They are steered to the cube's upper faces where possible."""
    if not common_face(u, v):
        return 0.0
    shared = set(EDGE_FACES[u]) & set(EDGE_FACES[v])
    return 1e3 if shared & LOWER_FACES else 1e2

def tube(A, B, with_center):
    n, m = len(A), len(B)
    INF = float('inf')
    best = (INF, None)
    for s in range(m):
        b = lambda j: B[(s - j) % m]
        start = rung_cost(A[0], b(0))
        cost = {(0, 0): (start, None)}
        for i in range(n + 1):
            for j in range(m + 1):
                if (i, j) not in cost:
                    continue
                c0 = cost[i, j][0]
                # An annulus needs distinct rungs: start with an A-step, end with a B-step and
                # never come back to the start rung early (that would pinch the tube).
                if i < n and not (i + 1 == n and j == 0):
                    extra = 0.0 if (i + 1, j) == (n, m) else rung_cost(A[(i + 1) % n], b(j))
                    c = c0 + extra + area(A[i % n], A[(i + 1) % n], b(j))
                    if c < cost.get((i + 1, j), (INF,))[0] - 1e-12:
                        cost[i + 1, j] = (c, ('A', i, j))
                if j < m and (i, j) != (0, 0) and not (j + 1 == m and i < n):
                    extra = 0.0 if (i, j + 1) == (n, m) else rung_cost(A[i % n], b(j + 1))
                    c = c0 + extra + area(b(j + 1), b(j), A[i % n])
                    if c < cost.get((i, j + 1), (INF,))[0] - 1e-12:
                        cost[i, j + 1] = (c, ('B', i, j))
        if cost[n, m][0] < best[0] - 1e-12:
            tris, ij = [], (n, m)
            while ij != (0, 0):
                kind, i, j = cost[ij][1]
                if kind == 'A':
                    tris.append((A[i % n], A[(i + 1) % n], b(j)))
                else:
                    tris.append((b(j + 1), b(j), A[i % n]))
                ij = (i, j)
            best = (cost[n, m][0], tris[::-1])
    tris = best[1]
    if with_center:
        # the interior vertex splits the band's worst rung (one inside a face if there is one,
        # which removes it) or, failing that, its largest triangle; +2 triangles either way
        rungs = [(t[k], t[(k + 1) % 3]) for t in tris for k in range(3)
                 if (t[k] in A) != (t[(k + 1) % 3] in A)]
        worst = max(rungs, key=lambda r: (rung_cost(*r), area(r[0], r[1], CENTER), r))
        if rung_cost(*worst) > 0:
            u, v = worst
            out = []
            for t in tris:
                ks = [k for k in range(3) if {t[k], t[(k + 1) % 3]} == {u, v}]
                if ks:
                    k = ks[0]
                    x, y, z = t[k], t[(k + 1) % 3], t[(k + 2) % 3]
                    out += [(x, CENTER, z), (CENTER, y, z)]
                else:
                    out.append(t)
            tris = out
        else:
            k = max(range(len(tris)), key=lambda t: (area(*tris[t]), -t))
            u, v, w = tris[k]
            tris = tris[:k] + [(CENTER, u, v), (CENTER, v, w), (CENTER, w, u)] + tris[k + 1:]
    return tris

def tiling(loops, join=None, center_tube=False):
    tris, uses_center = [], False
    for L in loops:
        if join and (L is join[0] or L is join[1]):
            continue
        t, c = disk(L)
        tris += t
        uses_center |= c
    if join:
        tris += tube(join[0], join[1], center_tube)
        uses_center |= center_tube
    return tris, uses_center

def loop_sides(idx, loop, comp):
    a, b = EDGES[loop[0]]
    if positive(idx, a):
        return comp[a], comp[b]
    return comp[b], comp[a]

# ---- per configuration ------------------------------------------------------------------------
def corner_faces(c):
    return sorted(f for f in FACES if c in FACES[f])

def opposite(c):
    return P.index(tuple(1 - x for x in P[c]))

def build(idx):
    case = CASE_OF[idx]
    faces = ambiguous_faces(idx)
    npos = bin(idx).count('1')
    fsign = 1 if npos <= 4 else -1
    minority = [c for c in range(8) if positive(idx, c) == (1 if fsign > 0 else 0)]
    states = []
    for bits in range(1 << len(faces)):
        true_ = {f: (bits >> k) & 1 for k, f in enumerate(faces)}
        pj = {f: bool(true_[f]) == (fsign > 0) for f in faces}
        loops = loops_for(idx, pj)
        comp = components(idx, pj)
        st = {'test': 0, 's': 0, 'tiles': None, 'impossible': False}
        interior = False
        if case == 4:
            interior = True
        elif case == 6:
            interior = not true_[faces[0]]
        elif case == 7:
            interior = all(true_.values())
        elif case in (10, 12):
            interior = not any(true_.values())
        elif case == 13:
            S = [f for f in faces if pj[f]]
            if len(S) == 3:
                apex = [c for c in range(8) if corner_faces(c) == sorted(S)]
                if not apex:
                    st['impossible'] = True
                elif not positive(idx, apex[0]):
                    interior = True
            elif len(S) in (2, 4):
                T = S if len(S) == 2 else [f for f in faces if not pj[f]]
                if not set(FACES[T[0]]) & set(FACES[T[1]]):
                    st['impossible'] = True
        if not interior:
            st['tiles'] = [tiling(loops)]
            check_closed(st['tiles'][0][0], loops)
            states.append(st)
            continue
        # the interior test: which region may pass through the body, and between which loops
        pos_comps = {comp[c] for c in range(8) if positive(idx, c)}
        neg_comps = {comp[c] for c in range(8) if not positive(idx, c)}
        R = 1 if len(pos_comps) == 2 else -1
        assert len(pos_comps if R > 0 else neg_comps) == 2
        def sides(L):
            p, q = loop_sides(idx, L, comp)
            return (p, q) if R > 0 else (q, p)
        region = sorted(pos_comps if R > 0 else neg_comps)
        cands = [(L1, L2) for L1 in loops for L2 in loops
                 if sides(L1)[0] == region[0] and sides(L2)[0] == region[1]
                 and sides(L1)[1] == sides(L2)[1]]
        assert len(cands) == 1, (idx, bits, loops)
        join = cands[0]
        center_tube = sorted(map(len, join)) == [3, 4]
        sep = tiling(loops)
        tub = tiling(loops, join, center_tube)
        check_closed(sep[0], loops)
        check_closed(tub[0], loops)
        true_is_tube = case == 7
        st['s'] = 1 if (not true_is_tube) == (R > 0) else -1
        # reference edge of the plane-section test
        if case in (4, 10):
            st['test'] = 1
        else:
            if case == 6:
                iso = [c for c in minority if not any(edge_of(c, d) is not None for d in minority if d != c)][0]
                if faces[0] in (5, 6):
                    e = [k for k, (a, b) in enumerate(EDGES) if b == iso and k < 8][0]
                else:
                    e = 8 + iso % 4
            elif case == 7:
                apex = [c for c in range(8) if corner_faces(c) == sorted(faces)][0]
                e = apex
            elif case == 12:
                e = edge_of(*sorted(set(FACES[faces[0]]) & set(FACES[faces[1]])))
            else:
                S = sorted(f for f in faces if pj[f])
                n_ = [c for c in range(8) if corner_faces(c) == S][0]
                p_ = opposite(n_)
                e = p_ if p_ >= 4 else (p_ + 3) % 4
            st['test'] = 2 + e
        st['tiles'] = [tub, sep] if true_is_tube else [sep, tub]   # [outcome true, outcome false]
        states.append(st)
    return case, faces, fsign, states

def check_closed(tris, loops):
    """Every internal edge twice in opposite directions, every loop edge once, in loop order."""
    d = {}
    for t in tris:
        assert len(set(t)) == 3
        for k in range(3):
            e = (t[k], t[(k + 1) % 3])
            d[e] = d.get(e, 0) + 1
    bound = {(L[i], L[(i + 1) % len(L)]) for L in loops for i in range(len(L))}
    for (u, v), c in d.items():
        assert c == 1, (tris, u, v)
        assert (u, v) in bound or d.get((v, u)) == 1, (tris, u, v)
    assert bound <= set(d)

def check_orientation():
    # one positive corner at the origin: the triangle's normal must point at the corner
    _, _, _, st = build(1)
    (t,), _ = st[0]['tiles'][0][0], None
    nrm = cross(sub(mid(t[1]), mid(t[0])), sub(mid(t[2]), mid(t[0])))
    assert dot(nrm, (-1, -1, -1)) > 0

def main():
    check_orientation()
    cfg, states, tris = [], [], []
    for idx in range(256):
        if idx in (0, 255):
            cfg.append((0, 0, [], 0, len(states)))
            states.append((0, 0, (0, 0), (0, 0), 0, 0))
            continue
        case, faces, fsign, sts = build(idx)
        cfg.append((case, len(faces), [fsign * f for f in faces], 0, len(states)))
        for st in sts:
            offs, cnts, cen = [], [], 0
            for k, (t, c) in enumerate(st['tiles']):
                offs.append(len(tris)); cnts.append(len(t)); tris += t
                cen |= (1 << k) if c else 0
            if len(offs) == 1:
                offs.append(offs[0]); cnts.append(cnts[0]); cen |= (cen & 1) << 1
            states.append((st['test'], st['s'], tuple(offs), tuple(cnts), cen, int(st['impossible'])))
    out = sys.stdout
    out.write('/* GENERATED by tools/ref/gen_mc_tables.py - do not edit.\n'
              ' * Marching Cubes 33 decision tables and tilings derived from cube topology (see the\n'
              ' * generator for the derivation and for the conventions that follow Lewiner et al. 2003).\n'
              ' * Corner c sits at (c&1 ^ (c>>1&1), c>>1&1, c>>2) in the cell frame (x fastest axis);\n'
              ' * local vertex ids 0..11 are the cube edges, 12 the interior vertex. */\n')
    out.write('#include "mc/mc_tables.h"\n\n')
    out.write('const sdc__mc_config sdc__mc_configs[256] = {\n')
    for idx, (case, nf, fs, _, s0) in enumerate(cfg):
        f6 = fs + [0] * (6 - len(fs))
        mask = sum(1 << e for e in crossings(idx)) if idx not in (0, 255) else 0
        out.write('    { %2d, %d, { %s }, %4d, 0x%03x }, /* %3d */\n'
                  % (case, nf, ', '.join('%2d' % x for x in f6), s0, mask, idx))
    out.write('};\n\n')
    out.write('const sdc__mc_state sdc__mc_states[%d] = {\n' % len(states))
    for i, (test, s, offs, cnts, cen, imp) in enumerate(states):
        out.write('    { %2d, %2d, %d, %d, { %4d, %4d }, { %2d, %2d } },\n'
                  % (test, s, cen, imp, offs[0], offs[1], cnts[0], cnts[1]))
    out.write('};\n\n')
    out.write('const unsigned char sdc__mc_tris[%d][3] = {\n' % len(tris))
    for i in range(0, len(tris), 6):
        out.write('    ' + ' '.join('{ %2d, %2d, %2d },' % t for t in tris[i:i + 6]) + '\n')
    out.write('};\n')
    # cube geometry the runtime needs (all derived from P, EDGES, FACES above)
    out.write('\nconst unsigned char sdc__mc_edge_corners[12][2] = {\n   ')
    out.write(''.join(' { %d, %d },' % e for e in EDGES) + '\n};\n')
    out.write('const unsigned char sdc__mc_face_corners[7][4] = {\n    { 0, 0, 0, 0 },')
    out.write(''.join(' { %d, %d, %d, %d },' % FACES[f] for f in range(1, 7)) + '\n};\n')
    out.write('const unsigned char sdc__mc_section[12][3][2] = {\n')
    for e, (a, b) in enumerate(EDGES):
        d = sub(P[b], P[a])
        axis = [i for i in range(3) if d[i]][0]
        par = []
        for x in range(8):
            if x == a:
                continue
            if P[x][axis] == P[a][axis]:
                y = tuple(P[x][i] + d[i] for i in range(3))
                diff = sum(P[x][i] != P[a][i] for i in range(3))
                par.append((diff, x, P.index(y)))
        par.sort(key=lambda t: (t[0] == 2, t[1]))
        (_, b0, b1), (_, d0, d1), (_, c0, c1) = par   # C is the edge diagonal to e
        out.write('    { { %d, %d }, { %d, %d }, { %d, %d } },\n' % (b0, b1, c0, c1, d0, d1))
    out.write('};\n')
    out.write('const size_t sdc__mc_nstates = %d, sdc__mc_ntris = %d;\n' % (len(states), len(tris)))

if __name__ == '__main__':
    main()
