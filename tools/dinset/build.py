"""sdc dinset builder: four shape categories of watertight meshes for the deep-implicit-network
experiment (issue 13, item 5), standing in for ShapeNet's cars/planes/tables/cabinets.

Run through tools/dinset/build (which installs the Debian tools and builds the CGAL checker);
see docs/dinset.md. Every source is a KiCad part family of kicad-packages3d, converted and
cleaned by tools/dataset's pipeline (imported, not copied): gmsh tessellation, the closedness
filter and repair, the CGAL self-intersection filter (with the union repair of overlapping
shells), the EXCLUDE.tsv / evaluation-mesh / duplicate filters. Stages, cached under OUT/cache
and written atomically, so a rerun resumes:

  list      the category libraries' STEP files, minus EXCLUDE.tsv, in a fixed diversity order
  extract   only the selected files out of the .deb (cache/src)
  mesh      tools/dataset's per-item stage (cache/meshes, cache/items/<id>.json)
  filter    evaluation copies, evaluation-model families, geometric duplicates
  normalise OUT/meshes/<id>.off: bounding-box centre at the origin, half diagonal 0.5 - 1/32
            (the frame of `sdc sdf`'s default normalisation, docs/sdf.md)
  grids     optional (--grids 64): sdc sdf OUT/meshes/<id>.off (grids/<N>/<id>.npy; its
            normalisation of an already normalised mesh is the identity up to rounding)
  manifest  manifest.tsv, rejected.tsv, stats.json

Split: a shape's group (its model: the variants that differ in pitch, width, orientation or
mounting options) goes to test when sha1("dinset:" + group) mod 100 < --test-share, else train.
"""
import argparse
import os
import re
import sys
import time
from multiprocessing import Pool

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "tools", "dataset"))
import build as ds  # noqa: E402  (tools/dataset/build.py)
import meshutil  # noqa: E402

MARGIN = 1.0 / 32  # as sdc sdf's default: the mesh lies this far inside [-0.5, 0.5]^3


def _tok(stem, k):
    return "_".join(stem.split("_")[:k])


def _terminal_group(stem):
    """PhoenixContact_MSTBV_2,5_5-GF-5,08_1x05_P5.08mm_Vertical_ThreadedFlange_MountHole ->
    MSTBV_1x05: one series and position count; pitch (5.00/5.08) and flange options are variants."""
    t = stem.split("_")
    pos = next((x for x in t if re.fullmatch(r"\d+x\d+", x)), "")
    return t[1] + "_" + pos


# category -> (kicad library, group key of a file stem, ShapeNet analogue / what it is)
CATEGORIES = {
    "capacitor": ("Capacitor_THT", lambda s: _tok(s, 3),
                  "through-hole capacitors: film boxes, discs, axial and radial cans; group = "
                  "type and body size (C_Rect_L7.0mm)"),
    "dip": ("Package_DIP", lambda s: _tok(re.sub(r"^SM(?=DIP)", "", s), 1),
            "DIP ICs and sockets (a body on two rows of legs, 'tables'); group = pin count "
            "(DIP-8: every width, socket and SMD variant)"),
    "pinheader": ("Connector_PinHeader_2.54mm", lambda s: _tok(s, 2),
                  "2.54 mm pin headers, straight/angled/SMD; group = rows x pins (PinHeader_1x05)"),
    "terminal": ("Connector_Phoenix_MSTB", _terminal_group,
                 "Phoenix MSTB pluggable terminal blocks (boxes with cavities, 'cabinets'); "
                 "group = series and positions (MSTBV_1x05)"),
    "soic": ("Package_SO", lambda s: _tok(s, 1),
             "SO/SSOP/TSSOP gull-wing ICs (spare); group = package and pins (TSSOP-20)"),
}
DEFAULT_CATEGORIES = "capacitor,dip,pinheader,terminal"


def category_of(c, cats):
    lib = c["path"][len(ds.KICAD_ROOT):].split("/", 1)[0].replace(".3dshapes", "")
    for name in cats:
        if CATEGORIES[name][0] == lib:
            return name
    return None


def list_candidates(cache, cats, quota):
    """Candidates of the chosen categories in a fixed order: per category the dataset's diversity
    order (groups by hash, round-robin), capped at quota (0 = all); then round-robin over
    categories, so --limit N samples every category and a smaller N is a prefix of a larger."""
    ex = ds.load_exclude()
    ex_paths = []
    allk, nex = ds.list_kicad(cache, ex, ex_paths)
    per = {name: [] for name in cats}
    for c in allk:
        name = category_of(c, cats)
        if name is None:
            continue
        stem = os.path.splitext(os.path.basename(c["path"]))[0]
        c["family"] = c["group"]  # the dataset's family key: evaluation-model check
        c["group"] = name + ":" + CATEGORIES[name][1](stem)
        c["category"] = name
        per[name].append(c)
    ordered = {}
    for name, cs in per.items():
        o = ds.order_by_groups(cs)
        ordered[name] = o[:quota] if quota else o
    sel = ds.round_robin(ordered, cats)
    eval_families = set()
    for pkg, p in ex:
        if pkg == "kicad-packages3d" and p.startswith(ds.KICAD_ROOT):
            lib, fname = p[len(ds.KICAD_ROOT):].split("/", 1)
            eval_families.add(ds.kicad_group(lib, os.path.splitext(fname)[0]))
    return sel, per, nex, ex_paths, eval_families


def split_of(group, test_share):
    return "test" if ds.hkey("dinset:" + group) % 100 < test_share else "train"


def normalise_item(job):
    """job = (id, cache mesh, OUT mesh). Writes OUT/meshes/<id>.off in the normalised frame and
    checks that the written (rounded) mesh is still closed and oriented; returns (id, scale,
    translate, reason or "") with x' = scale * x + translate."""
    iid, src, dst = job
    v, f = meshutil.read_mesh(src)
    lo, hi = v.min(axis=0), v.max(axis=0)
    scale = (0.5 - MARGIN) / max(0.5 * float(np.linalg.norm(hi - lo)), 1e-300)
    translate = -scale * 0.5 * (lo + hi) + 0.0  # + 0.0: no "-0" in the manifest
    if not (os.path.exists(dst) and os.path.getmtime(dst) >= os.path.getmtime(src)):
        meshutil.write_off_atomic(dst, v * scale + translate, f)
    v2, f2 = meshutil.read_mesh(dst)
    info = meshutil.check_and_repair(v2, f2)[2]
    bad = "" if info["ok"] and not info.get("reoriented_triangles") and len(f2) == len(f) else \
        "normalised-mesh-" + (info["reason"] or "changed")
    return iid, scale, translate, bad


def main():
    ap = argparse.ArgumentParser(prog="tools/dinset/build", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=os.path.join(REPO, "data", "dinset"))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--limit", type=int, default=0,
                    help="only the first N candidates (round-robin over categories): a quick "
                         "run; the per-category minimum counts are then not required")
    ap.add_argument("--categories", default=DEFAULT_CATEGORIES,
                    help="comma list of " + ",".join(CATEGORIES))
    ap.add_argument("--quota", type=int, default=0,
                    help="at most N candidates per category (0 = all)")
    ap.add_argument("--test-share", type=int, default=20,
                    help="percent of the groups (by hash) that go to test")
    ap.add_argument("--min-train", type=int, default=100)
    ap.add_argument("--min-test", type=int, default=20)
    ap.add_argument("--grids", default="", help="also write sdc sdf grids at these resolutions "
                                                "(e.g. 64 or 32,64)")
    ap.add_argument("--curv", type=int, default=24, help="gmsh elements per 2*pi of curvature")
    ap.add_argument("--timeout", type=int, default=300, help="seconds per conversion")
    ap.add_argument("--selfx", default="", help="CGAL self-intersection checker binary")
    ap.add_argument("--sdc", default=os.path.join(REPO, "build", "release", "sdc"))
    ap.add_argument("--retry-rejected", action="store_true",
                    help="redo items that were rejected in an earlier run")
    a = ap.parse_args()
    cats = [c for c in a.categories.split(",") if c]
    bad = [c for c in cats if c not in CATEGORIES]
    if bad or not cats:
        sys.exit("dinset: unknown category %s (known: %s)" % (",".join(bad) or "''",
                                                              ",".join(CATEGORIES)))
    res = [int(x) for x in a.grids.split(",") if x]
    out = os.path.abspath(a.out)
    cache, lockf = ds.prepare_out(out, "dinset")
    os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
    T0 = time.time()
    timing = {}

    # ---- list + extract
    t = time.time()
    sel, per, nex, ex_paths, eval_families = list_candidates(cache, cats, a.quota)
    if a.limit:
        sel = sel[:a.limit]
    ds.log("list: %s; selected %d; EXCLUDE.tsv entries skipped (kicad): %d" % (
        ", ".join("%s %d" % (n, len(per[n])) for n in cats), len(sel), nex))
    timing["list"] = time.time() - t
    t = time.time()
    deb = sel[0]["deb"] if sel else None
    if deb:
        root = ds.deb_extract(cache, deb, [c["path"] for c in sel] + [p for _, _, p in ex_paths])
        for c in sel:
            c["local"] = root + c["path"]
        ex_sha = {ds.sha1_file(root + p): p for _, _, p in ex_paths if os.path.exists(root + p)}
    else:
        ex_sha = {}
    timing["extract"] = time.time() - t

    # ---- mesh stage (tools/dataset's, records in OUT/cache/items)
    selfx = a.selfx or os.path.join(cache, "bin", "selfx")
    if not os.access(selfx, os.X_OK):
        sys.exit("dinset: no CGAL self-intersection checker at %s (run tools/dinset/build, "
                 "which compiles it)" % selfx)
    ds.CFG.update(sdc=a.sdc, cache=cache, out=out, curv=a.curv, timeout=a.timeout, selfx=selfx,
                  selfx_timeout=600, rec_version=2)
    if a.retry_rejected:
        for c in sel:
            rp = os.path.join(cache, "items", c["id"] + ".json")
            r = ds.read_json(rp)
            if r and r.get("status") != "ok":
                os.remove(rp)
    t = time.time()
    recs = []
    byid = {c["id"]: c for c in sel}
    pr = ds.Progress("mesh", len(sel))
    with Pool(a.jobs, initializer=ds.CFG.update, initargs=(dict(ds.CFG),)) as pool:
        for rec in pool.imap_unordered(ds.mesh_item, sel, chunksize=1):
            c = byid[rec["id"]]
            rec.update(group=c["group"], category=c["category"], family=c["family"])
            recs.append(rec)
            pr.step(rec["status"] if rec["status"] == "ok" else "rej")
    timing["mesh"] = time.time() - t

    # ---- filters shared with tools/dataset, then the split
    ds.global_filters(recs, sel, ex_sha, eval_families, group_of=lambda r: r["family"])
    kept = [r for r in recs if r["status"] == "ok"]
    for r in kept:
        r["split"] = split_of(r["group"], a.test_share)

    # ---- normalised meshes
    t = time.time()
    jobs = [(r["id"], os.path.join(out, r["mesh"]), os.path.join(out, "meshes", r["id"] + ".off"))
            for r in kept]
    xf = {}
    with Pool(a.jobs) as pool:
        for iid, s, tr, bad in pool.imap_unordered(normalise_item, jobs, chunksize=4):
            xf[iid] = (s, tr)
            if bad:
                r = next(r for r in kept if r["id"] == iid)
                r.update(status="rejected", reason=bad)
                os.remove(os.path.join(out, "meshes", iid + ".off"))
    kept = [r for r in kept if r["status"] == "ok"]
    timing["normalise"] = time.time() - t

    # ---- optional grids
    t = time.time()
    failed = []
    if res:
        if not ds.sdc_works(a.sdc):
            sys.exit("dinset: --grids needs '%s sdf' (build it: make)" % a.sdc)
        ds.CFG.update(sdf_timeout=1800, sdf_threads=1)
        gjobs = [(r["id"], os.path.join("meshes", r["id"] + ".off"), n) for r in kept for n in res]
        pr = ds.Progress("sdf", len(gjobs))
        with Pool(a.jobs, initializer=ds.CFG.update, initargs=(dict(ds.CFG),)) as pool:
            for iid, n, st, dt, err in pool.imap_unordered(ds.sdf_item, gjobs, chunksize=1):
                pr.step(st)
                if st in ("failed", "timeout"):
                    failed.append("%s at %d: %s %s" % (iid, n, st, err))
    timing["grids"] = time.time() - t

    # ---- manifest, rejections, stats
    cols = ["id", "category", "split", "group", "package", "package_version", "path", "licence",
            "triangles", "vertices", "components", "repairs", "scale", "translate", "mesh"] + \
        ["grid_%d" % n for n in res]
    lines = ["\t".join(cols)]
    missing = 0
    for r in sorted(kept, key=lambda r: (r["category"], r["id"])):
        s, tr = xf[r["id"]]
        row = [r["id"], r["category"], r["split"], r["group"], r["package"], r["version_pkg"],
               r["path"], r["licence"], str(r["triangles"]), str(r["vertices"]),
               str(r["components"]), r.get("repairs", ""), "%.17g" % s,
               ",".join("%.17g" % x for x in tr), os.path.join("meshes", r["id"] + ".off")]
        for n in res:
            g = os.path.join("grids", str(n), r["id"] + ".npy")
            ok = os.path.exists(os.path.join(out, g))
            row.append(g if ok else "")
            missing += not ok
        lines.append("\t".join(row))
    meshutil.atomic_write(os.path.join(out, "manifest.tsv"), ("\n".join(lines) + "\n").encode())
    ds.write_rejected(os.path.join(out, "rejected.tsv"), recs, "category")
    counts = {n: {"candidates": len(per[n]), "selected": 0, "train": 0, "test": 0,
                  "groups_train": set(), "groups_test": set(), "filters": {}} for n in cats}
    for r in recs:
        d = counts[r["category"]]
        d["selected"] += 1
        if r["status"] == "ok":
            d[r["split"]] += 1
            d["groups_" + r["split"]].add(r["group"])
        else:
            d["filters"][r["reason"]] = d["filters"].get(r["reason"], 0) + 1
    for d in counts.values():
        for k in ("groups_train", "groups_test"):
            d[k] = len(d[k])
    stats = {"categories": counts, "kept": len(kept), "grids_missing": missing,
             "excluded_by_EXCLUDE_tsv": nex, "test_share_percent": a.test_share,
             "seconds_total": time.time() - T0, "stage_seconds_wall": timing,
             "limit": a.limit, "quota": a.quota}
    ds.atomic_json(os.path.join(out, "stats.json"), stats)
    for n in cats:
        d = counts[n]
        ds.log("%-10s candidates %4d selected %4d  train %4d (%d groups)  test %3d (%d groups)  "
               "rejected %s" % (n, d["candidates"], d["selected"], d["train"], d["groups_train"],
                                d["test"], d["groups_test"],
                                ", ".join("%s %d" % kv for kv in sorted(d["filters"].items()))
                                or "none"))
    ds.log("done: %d kept, %.0fs; %s" % (len(kept), time.time() - T0,
                                          os.path.join(out, "manifest.tsv")))
    rc = 0
    for msg in failed:
        ds.log("dinset: sdf failed: " + msg)
    if missing:
        ds.log("dinset: error: %d grids missing (rerun the same command)" % missing)
        rc = 3
    short = [n for n in cats if counts[n]["train"] < a.min_train or counts[n]["test"] < a.min_test]
    if short and not a.limit:
        ds.log("dinset: error: below %d train / %d test: %s (use more candidates: --quota 0, or "
               "another category)" % (a.min_train, a.min_test, ", ".join(
                   "%s %d/%d" % (n, counts[n]["train"], counts[n]["test"]) for n in short)))
        rc = rc or 4
    return rc


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (OSError, ds.subprocess.CalledProcessError) as e:
        sys.exit("dinset: error: %s" % e)
