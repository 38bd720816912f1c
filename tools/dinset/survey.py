"""Survey of Debian packages as sources of shape categories for the deep-implicit-network data.

usage: /usr/bin/python3 tools/dinset/survey.py [--cache DIR] [--only kicad,sh3d,...]

Prints, per package: version, .deb size, and candidate counts per category; for the
sweethome3d furniture catalogues also how many OBJs of each catalogue category pass the
dataset's closedness filter (tools/dataset/meshutil.check_and_repair, before the CGAL
self-intersection filter, so an upper bound of what tools/dataset keeps). Downloads with
`apt-get download` into CACHE/debs (reused by tools/dinset/build: same cache layout).
The numbers are in docs/dinset.md.
"""
import argparse
import collections
import os
import re
import sys
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "tools", "dataset"))
import build as ds  # noqa: E402  (tools/dataset/build.py: fetch, listing, extract helpers)
import meshutil  # noqa: E402


def deb_size_mb(deb):
    return os.path.getsize(deb) / 1e6


def count_by(paths, pattern, key):
    """Counter of key(match) over the paths that match the regex pattern."""
    c = collections.Counter()
    rx = re.compile(pattern, re.I)
    for p in paths:
        m = rx.search(p)
        if m:
            c[key(m)] += 1
    return c


def listed(cache, pkg):
    """(.deb, its file paths), downloading the package when it is not in the cache."""
    deb = ds.fetch_deb(cache, pkg)
    return deb, [p for _, p in ds.deb_listing(cache, deb)]


def show(pkg, deb, counts, top=12, note=""):
    print("## %s %s (%.0f MB .deb)%s" % (pkg, ds.deb_version(deb), deb_size_mb(deb), note))
    for k, n in counts.most_common(top):
        print("   %5d  %s" % (n, k))
    print("   %5d  total" % sum(counts.values()))


def sh3d_catalogue(cache):
    """Per catalogue category: OBJ entries and how many pass the closedness filter."""
    deb = ds.fetch_deb(cache, "sweethome3d-furniture")
    libs = [p for _, p in ds.deb_listing(cache, deb) if p.endswith(".sh3f")]
    root = ds.deb_extract(cache, deb, libs)
    total, closed = collections.Counter(), collections.Counter()
    for lp in libs:
        with zipfile.ZipFile(root + lp) as z:
            props = z.read("PluginFurnitureCatalog.properties").decode("latin-1")
            kv = dict(re.findall(r"^(\w+#\d+)=(.*)$", props, re.M))
            for k, model in kv.items():
                if not k.startswith("model#"):
                    continue
                cat = kv.get("category#" + k[6:], "?")
                member = model.lstrip("/")
                total[cat] += 1
                try:
                    v, f = meshutil.read_obj_bytes(z.read(member))
                    ok = meshutil.check_and_repair(v, f)[2]["ok"]
                except (KeyError, ValueError, IndexError):
                    ok = False
                closed[cat] += ok
    print("## sweethome3d-furniture %s (%.0f MB .deb): catalogue category: OBJs, closed" % (
        ds.deb_version(deb), deb_size_mb(deb)))
    for k, n in total.most_common():
        print("   %5d %5d  %s" % (n, closed[k], k))
    print("   %5d %5d  total" % (sum(total.values()), sum(closed.values())))


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cache", default=os.path.join(REPO, "data", "dinset", "cache"))
    ap.add_argument("--only", default="kicad,sh3d,flightgear,flightgear-base,torcs,stk,0ad",
                    help="sections to print (0ad: a 1.4 GB .deb with a 3.3 GB zip inside; flightgear-base: 1.3 GB)")
    a = ap.parse_args()
    cache = a.cache
    os.makedirs(os.path.join(cache, "debs"), exist_ok=True)

    only = a.only.split(",")
    for name in only:
        if name in LISTED:
            listed_section(cache, name)
        elif name in SCANNED:
            SCANNED[name](cache)
        else:
            sys.exit("survey: unknown section " + name)


# section -> (package, regex over its paths whose group(1) is the category, top, what is counted)
LISTED = {
    "kicad": ("kicad-packages3d", r"/3dmodels/([^/]+)\.3dshapes/[^/]+\.ste?p$", 25,
              "STEP models per library"),
    "flightgear": ("flightgear-data-models", r"/Models/([^/]+)/.*\.ac$", 12, ".ac per folder"),
    "torcs": ("torcs-data", r"/torcs/(cars|tracks)/[^/]+/(?:[^/]+/)?[^/]+\.acc?$", 12,
              ".ac/.acc files (cars: 17 folders, tracks: 38)"),
    "stk": ("supertuxkart-data", r"/supertuxkart/data/(karts)/[^/]+/kart\.xml$", 12,
            "karts (kart.xml)"),
}


def listed_section(cache, name):
    pkg, rx, top, what = LISTED[name]
    deb, paths = listed(cache, pkg)
    show(pkg, deb, count_by(paths, rx, lambda m: m.group(1)), top=top, note=": " + what)


def read_pmd(data):
    """Vertices and triangles of a 0 A.D. PMD v4 mesh (art/meshes/*.dae.cached.pmd): header
    'PSMD', version, size; V; UV sets; V x (pos 3f, normal 3f, UV sets x 2f, 4 bone bytes,
    4 weights); F; F x 3 uint16."""
    import numpy as np
    import struct
    magic, ver, _ = struct.unpack_from("<4sII", data, 0)
    if magic != b"PSMD" or ver != 4:
        raise ValueError("not a PMD v4")
    nv, nuv = struct.unpack_from("<II", data, 12)
    stride = 4 * (3 + 3 + 2 * nuv) + 4 + 16
    raw = np.frombuffer(data, np.uint8, nv * stride, 20).reshape(nv, stride)
    v = raw[:, :12].copy().view("<f4").astype(np.float64)
    o = 20 + nv * stride
    nf = struct.unpack_from("<I", data, o)[0]
    f = np.frombuffer(data, "<u2", 3 * nf, o + 4).reshape(nf, 3).astype(np.int64)
    return v, f


def read_ac(text):
    """Vertices and triangles of an AC3D file (OBJECT/loc/rot/numvert/numsurf/kids; polygon
    surfaces only, fan-triangulated; each object's loc and rot applied down the hierarchy)."""
    import numpy as np
    tok = text.split("\n")
    verts, faces = [], []
    i = 0

    def obj(R, T):
        nonlocal i
        loc, rot, base, kids = np.zeros(3), np.eye(3), None, 0
        while i < len(tok):
            w = tok[i].split()
            i += 1
            if not w:
                continue
            if w[0] == "loc":
                loc = np.array([float(x) for x in w[1:4]])
            elif w[0] == "rot":
                rot = np.array([float(x) for x in w[1:10]]).reshape(3, 3)
            elif w[0] == "numvert":
                n = int(w[1])
                p = np.array([[float(x) for x in tok[i + k].split()[:3]] for k in range(n)])
                i += n
                R2, T2 = R @ rot, R @ loc + T
                base = len(verts)
                verts.extend((p @ R2.T + T2) if n else [])
            elif w[0] == "SURF":
                flags = int(w[1], 0)
                while not tok[i].startswith("refs"):
                    i += 1
                k = int(tok[i].split()[1])
                idx = [int(tok[i + 1 + j].split()[0]) + base for j in range(k)]
                i += 1 + k
                if flags & 0xF == 0 and k >= 3:
                    faces.extend((idx[0], idx[j], idx[j + 1]) for j in range(1, k - 1))
            elif w[0] == "kids":
                kids = int(w[1])
                for _ in range(kids):
                    while i < len(tok) and not tok[i].startswith("OBJECT"):
                        i += 1
                    i += 1
                    obj(R @ rot, R @ loc + T)
                return

    while i < len(tok):
        if tok[i].startswith("OBJECT"):
            i += 1
            obj(np.eye(3), np.zeros(3))
        else:
            i += 1
    return np.array(verts, dtype=np.float64).reshape(-1, 3), np.array(faces, np.int64).reshape(-1, 3)


def flightgear_base(cache):
    """Static aircraft, ships and vehicles of flightgear-data-base: .ac files, closed ones."""
    deb = ds.fetch_deb(cache, "flightgear-data-base")
    rx = re.compile(r"/Scenery/Models/(Aircraft|Maritime|Transport)/.*\.ac$")
    paths = [p for _, p in ds.deb_listing(cache, deb) if rx.search(p)]
    root = ds.deb_extract(cache, deb, paths)
    total, closed = collections.Counter(), collections.Counter()
    for p in paths:
        cat = rx.search(p).group(1)
        total[cat] += 1
        try:
            with open(root + p, encoding="latin-1") as fh:
                v, f = read_ac(fh.read())
            closed[cat] += meshutil.check_and_repair(v, f)[2]["ok"]
        except (ValueError, IndexError):
            pass
    print("## flightgear-data-base %s (%.0f MB .deb): Scenery/Models .ac: files, closed" % (
        ds.deb_version(deb), deb_size_mb(deb)))
    for k, n in total.most_common():
        print("   %5d %5d  %s" % (n, closed[k], k))


def zeroad(cache):
    deb = ds.fetch_deb(cache, "0ad-data")
    zp = "/usr/share/games/0ad/mods/public/public.zip"
    root = ds.deb_extract(cache, deb, [zp])
    total, closed = collections.Counter(), collections.Counter()
    with zipfile.ZipFile(root + zp) as z:
        for m in z.namelist():
            r = re.match(r"art/meshes/([^/]+/[^/]+)/[^/]+\.pmd$", m) or \
                re.match(r"art/meshes/([^/]+)/[^/]+\.pmd$", m)
            if not r:
                continue
            total[r.group(1)] += 1
            try:
                # welded by position only: PMD splits vertices at normal/UV seams
                v, f = read_pmd(z.read(m))
                closed[r.group(1)] += meshutil.check_and_repair(v, f)[2]["ok"]
            except (ValueError, IndexError):
                pass
    print("## 0ad-data %s (%.0f MB .deb): public.zip art/meshes/**.pmd per folder: meshes, "
          "closed" % (ds.deb_version(deb), deb_size_mb(deb)))
    for k, n in total.most_common(20):
        print("   %5d %5d  %s" % (n, closed[k], k))
    print("   %5d %5d  total" % (sum(total.values()), sum(closed.values())))

SCANNED = {"sh3d": sh3d_catalogue, "flightgear-base": flightgear_base, "0ad": zeroad}

if __name__ == "__main__":
    main()
