#!/usr/bin/python3
"""Markdown tables from bench/quality/run's evaluation CSVs (one per method).

Means over the shapes that every method meshed and evaluated (status ok for all), per set.
Units as sdc eval prints them (the paper's): CD, ECD, LSD-P, p2s, edge-to-surface x 1e-3
(unsquared), NC and F1 in %, SI = self-intersecting triangles per mesh. ECD is averaged over the
shapes where it is defined for every method (both sides have edge points); the count is given.
"""
import argparse, csv, os, platform, statistics, subprocess, sys, tempfile

COLS = [("cd", "CD", "%.3f"), ("nc", "NC", "%.2f"), ("si", "SI", "%.1f"), ("ecd", "ECD", "%.2f"),
        ("lsd_p", "LSD-P", "%.3f"), ("f1", "F1", "%.2f"), ("p2s", "p2s", "%.3f"),
        ("edge_to_surface", "edge-p2s", "%.3f"), ("pred_vertices", "#V", "%.0f"),
        ("pred_triangles", "#T", "%.0f")]


def machine():
    cpu = "?"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return "%s, %d vCPU, %s" % (cpu, os.cpu_count() or 0, platform.platform(terse=True))


def main():
    ap = argparse.ArgumentParser()
    for k in ("out", "key", "methods", "sets", "samples", "seed", "res", "input"):
        ap.add_argument("--" + k, required=True)
    ap.add_argument("--results")
    a = ap.parse_args()
    methods = [m for m in a.methods.split(",") if m]
    rows = {}
    for m in methods:
        p = os.path.join(a.out, "eval-%s-%s.csv" % (a.key, m))
        if not os.path.exists(p):
            print("tables: no %s; method %s left out" % (p, m), file=sys.stderr)
            continue
        with open(p, newline="") as f:
            rows[m] = {r["name"]: r for r in csv.DictReader(f) if r["status"] == "ok"}
    methods = [m for m in methods if m in rows]
    times = {}
    tp = os.path.join(a.out, "times-%s.tsv" % a.key)
    if os.path.exists(tp):
        for line in open(tp):
            s, i, m, ms = (line.rstrip("\n").split("\t") + [""] * 4)[:4]
            if ms:
                times.setdefault((s, m), []).append(float(ms))
    lines = []
    for s in a.sets.split(","):
        names = None
        for m in methods:
            ns = {n for n in rows[m] if n.startswith(s + "-")}
            names = ns if names is None else names & ns
        names = sorted(names or [])
        allnames = {n for m in methods for n in rows[m] if n.startswith(s + "-")}
        if not names:
            continue
        ecd_names = [n for n in names if all(rows[m][n]["ecd"] != "" and rows[m][n]["ecd_case"] == "0"
                                             for m in methods)]
        lines.append("")
        lines.append("**%s set, %s SDF at %s^3**: %d shapes (of %d listed), %s samples per mesh, seed %s; "
                     "ECD over the %d shapes where every method's mesh and the GT have edge points." %
                     (s, a.input, a.res, len(names), len(allnames), a.samples, a.seed, len(ecd_names)))
        lines.append("")
        lines.append("| method | " + " | ".join(c[1] for c in COLS) + " | ms/grid (median) |")
        lines.append("|---|" + "---|" * (len(COLS) + 1))
        for m in methods:
            cells = []
            for key, _, fmt in COLS:
                use = ecd_names if key == "ecd" else names
                vals = [float(rows[m][n][key]) for n in use if rows[m][n][key] != ""]
                cells.append(fmt % statistics.fmean(vals) if vals else "-")
            t = times.get((s, m))
            cells.append("%.1f" % statistics.median(t) if t else "-")
            lines.append("| %s | %s |" % (m.upper(), " | ".join(cells)))
    lines.append("")
    lines.append("Machine: %s. Command: `bench/quality/run --res %s --input %s --sets %s --methods %s "
                 "--samples %s --seed %s`." % (machine(), a.res, a.input, a.sets, ",".join(methods),
                                               a.samples, a.seed))
    text = "\n".join(lines) + "\n"
    print(text)
    if a.results:
        begin = "<!-- quality:%s:begin -->" % a.key
        end = "<!-- quality:%s:end -->" % a.key
        doc = open(a.results).read()
        if begin in doc and end in doc:
            head, rest = doc.split(begin, 1)
            _, tail = rest.split(end, 1)
            doc = head + begin + "\n" + text + end + tail
        else:
            doc = doc.rstrip("\n") + "\n\n" + begin + "\n" + text + end + "\n"
        d = os.path.dirname(os.path.abspath(a.results))
        fd, tmp = tempfile.mkstemp(dir=d, prefix=".results.")
        with os.fdopen(fd, "w") as f:
            f.write(doc)
        os.replace(tmp, a.results)


if __name__ == "__main__":
    main()
