#!/usr/bin/python3
"""Markdown tables from bench/quality/run's evaluation CSVs (one per method).

Means over the shapes that every method meshed and evaluated (status ok for all), per set, each
set three times: all shapes, the sharp ones and the smooth ones. A shape is sharp when at least
--sharp-frac of its GT samples are edge points (eval's edge_gt / --samples); edge_gt depends only
on the GT mesh, the sample count and the seed, so the split is the same for every method.
Units as sdc eval prints them (the paper's): CD, ECD, LSD-P, LSD-A, p2s, LSD-A edge x 1e-3
(unsquared), NC and F1 in %, SI = self-intersecting triangles per mesh. LSD-A = GT samples to the
predicted surface (eval's lsd_a); LSD-A edge = GT sharp-edge samples to the predicted surface
(eval's edge_to_surface, undefined where the GT has no edge points). ECD is averaged over the
shapes where it is defined for every method (both sides have edge points); the count is given.
"""
import argparse, csv, os, platform, statistics, subprocess, sys, tempfile

COLS = [("cd", "CD", "%.3f"), ("nc", "NC", "%.2f"), ("si", "SI", "%.1f"), ("ecd", "ECD", "%.2f"),
        ("lsd_p", "LSD-P", "%.3f"), ("lsd_a", "LSD-A", "%.3f"), ("f1", "F1", "%.2f"),
        ("p2s", "p2s", "%.3f"), ("edge_to_surface", "LSD-A edge", "%.3f"),
        ("pred_vertices", "#V", "%.0f"), ("pred_triangles", "#T", "%.0f")]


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


def label(m):
    """sdc-refine -> SDC-REFINE; sdc@STEM-HASH8 (run --model-sdc) -> SDC (STEM-HASH8)."""
    base, _, model = m.partition("@")
    return base.upper() + (" (%s)" % model if model else "")


def sharp_of(rows, methods, names, samples, frac):
    """name -> True if the GT is sharp: edge_gt >= frac * samples. edge_gt is a property of the
    GT (given the sample count and seed), the same in every method's CSV; should they disagree,
    that is reported and the largest is used."""
    out = {}
    for n in names:
        vals = {rows[m][n]["edge_gt"] for m in methods
                if n in rows[m] and rows[m][n]["edge_gt"] != ""}
        if len(vals) > 1:
            print("tables: %s: edge_gt differs between methods (%s); using the largest" %
                  (n, ", ".join(sorted(vals))), file=sys.stderr)
        if vals:
            out[n] = max(int(float(v)) for v in vals) >= frac * samples
    return out


def ms_of(out, key, times, name, m):
    """Meshing time of one shape: times-KEY.tsv of the last run, else the mesh's cached .ms."""
    if (name, m) in times:
        return times[(name, m)]
    try:
        return float(open(os.path.join(out, "meshes", key, m, name + ".ply.ms")).read())
    except (OSError, ValueError):
        return None


def main():
    ap = argparse.ArgumentParser()
    for k in ("out", "key", "methods", "sets", "samples", "seed", "res", "input"):
        ap.add_argument("--" + k, required=True)
    ap.add_argument("--results")
    ap.add_argument("--sharp-frac", type=float, default=0.002)
    ap.add_argument("--command", help="the command line quoted under the tables")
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
    times = {}  # (shape name, method) -> ms
    tp = os.path.join(a.out, "times-%s.tsv" % a.key)
    if os.path.exists(tp):
        for line in open(tp):
            s, i, m, ms = (line.rstrip("\n").split("\t") + [""] * 4)[:4]
            if ms:
                times[("%s-%s" % (s, i), m)] = float(ms)
    samples = int(a.samples)
    if samples != 100000:
        print("tables: --sharp-frac %g was chosen at 100000 samples; edge points are found less "
              "often with fewer samples (20000 gives 3-6x fewer)" % a.sharp_frac, file=sys.stderr)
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
        sharp = sharp_of(rows, methods, names, samples, a.sharp_frac)
        subsets = [("all shapes", names),
                   ("sharp shapes", [n for n in names if sharp.get(n)]),
                   ("smooth shapes", [n for n in names if n in sharp and not sharp[n]])]
        nsharp, nsmooth = len(subsets[1][1]), len(subsets[2][1])
        for what, use_names in subsets:
            lines.append("")
            head = "**%s set, %s SDF at %s^3, %s**: %d shapes" % (s, a.input, a.res, what,
                                                                   len(use_names))
            if what == "all shapes":
                head += (" (of %d listed; %d sharp and %d smooth: sharp = GT edge points >= %g %% "
                         "of the GT samples)" % (len(allnames), nsharp, nsmooth,
                                                 100 * a.sharp_frac))
            else:
                head += " (GT edge points %s %g %% of the GT samples)" % (
                    ">=" if what.startswith("sharp") else "<", 100 * a.sharp_frac)
            if not use_names:
                lines.append(head + ".")
                continue
            ecd_names = [n for n in use_names
                         if all(rows[m][n]["ecd"] != "" and rows[m][n]["ecd_case"] == "0"
                                for m in methods)]
            lines.append(head + ", %s samples per mesh, seed %s; ECD over the %d shapes where "
                         "every method's mesh and the GT have edge points." %
                         (a.samples, a.seed, len(ecd_names)))
            lines.append("")
            lines.append("| method | " + " | ".join(c[1] for c in COLS) + " | ms/grid (median) |")
            lines.append("|---|" + "---|" * (len(COLS) + 1))
            for m in methods:
                cells = []
                for key, _, fmt in COLS:
                    use = ecd_names if key == "ecd" else use_names
                    vals = [float(rows[m][n][key]) for n in use if rows[m][n][key] != ""]
                    cells.append(fmt % statistics.fmean(vals) if vals else "-")
                t = [ms_of(a.out, a.key, times, n, m) for n in use_names]
                t = [x for x in t if x is not None]
                cells.append("%.1f" % statistics.median(t) if t else "-")
                lines.append("| %s | %s |" % (label(m), " | ".join(cells)))
    lines.append("")
    cmd = a.command or ("bench/quality/run --res %s --input %s --sets %s --methods %s "
                        "--samples %s --seed %s" % (a.res, a.input, a.sets, ",".join(methods),
                                                    a.samples, a.seed))
    lines.append("Machine: %s. Command: `%s`." % (machine(), cmd))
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
        os.chmod(tmp, os.stat(a.results).st_mode & 0o7777)
        os.replace(tmp, a.results)


if __name__ == "__main__":
    main()
