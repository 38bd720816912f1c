#!/usr/bin/python3
"""Table D (the paper's timings) from files the other steps wrote:
  pre-processing per shape: `sdc sdf` wall time per shape (bench/quality/run's
      OUT/grids/*/*.exact.npy.seconds), and for NDC also its ground-truth DC vertices
      (gt_times.csv of the supervised run: targets from the mesh, per shape and resolution);
  training per shape-iteration: the step times of log.csv (`seconds` column, one step = one
      augmented shape at one resolution), per run;
  inference per grid: `sdc mesh` extraction time per method (OUT/times-KEY.tsv, 1 thread).
usage: table_d.py --out out/quality --sdc-run models/sdc-default --ndc-run models/ndc-default
"""
import argparse, csv, glob, os, statistics


def med(v):
    return statistics.median(v) if v else float("nan")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--sdc-run", required=True)
    ap.add_argument("--ndc-run", required=True)
    a = ap.parse_args()
    rows = []
    for res in (64, 128):
        sdf = [float(open(f).read()) for f in glob.glob(os.path.join(a.out, "grids", "*-%d" % res,
                                                                        "*.exact.npy.seconds"))]
        rows.append(("pre-processing: exact SDF of the mesh (`sdc sdf`, 1 thread), %d^3" % res,
                     "%.3f s (median of %d shapes)" % (med(sdf), len(sdf))))
    gt = {}
    p = os.path.join(a.ndc_run, "gt_times.csv")
    if os.path.exists(p):
        for r in csv.DictReader(open(p)):
            gt.setdefault(r["res"], []).append(float(r["seconds"]))
    for res in sorted(gt, key=int):
        rows.append(("pre-processing, NDC only: ground-truth DC vertices (`sdc_ndc_targets_mesh`, "
                     "mesh read + BVH + targets, 1 thread), %s^3" % res,
                     "%.4f s (median of %d shapes)" % (med(gt[res]), len(gt[res]))))
    for name, run in (("SDC", a.sdc_run), ("NDC", a.ndc_run)):
        p = os.path.join(run, "log.csv")
        if not os.path.exists(p):
            continue
        r = [x for x in csv.DictReader(open(p)) if x.get("seconds") not in (None, "")]
        if len(r) > 1:
            dt = [float(r[i]["seconds"]) - float(r[i - 1]["seconds"]) for i in range(1, len(r))]
            rows.append(("training, %s: seconds per shape-iteration (one augmented 32^3 or 64^3 "
                         "grid, forward + loss + backward + Adam, 1 thread)" % name,
                         "%.3f s median, %.3f s mean over %d steps" % (med(dt), statistics.fmean(dt),
                                                                      len(dt))))
    for key in ("analytic-64", "analytic-128"):
        p = os.path.join(a.out, "times-%s.tsv" % key)
        if not os.path.exists(p):
            continue
        t = {}
        for line in open(p):
            s, i, m, ms = (line.rstrip("\n").split("\t") + [""] * 4)[:4]
            if ms:
                t.setdefault(m, []).append(float(ms))
        for m in ("mc", "dc", "ndc", "sdc"):
            if m in t:
                rows.append(("inference, %s, per %s^3 grid (`sdc mesh`, 1 thread, extraction only)"
                             % (m.upper(), key.split("-")[1]), "%.1f ms (median of %d grids)" %
                             (med(t[m]), len(t[m]))))
    print("| what | time |\n|---|---|")
    for w, v in rows:
        print("| %s | %s |" % (w, v))


if __name__ == "__main__":
    main()
