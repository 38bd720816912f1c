#!/usr/bin/env python3
"""Helpers of bench/din/run (issue 13, the paper's Table 2 on our data).

  tables.py split MANIFEST OUT.tsv --train N --test M
      per category, the first N train and M test shapes of the manifest in the order of
      sha256(id) (a fixed pseudo-random subset, no choice by content); columns id, category,
      split, mesh (absolute path).
  tables.py table DIR SPLIT.tsv VARIANTS [--results FILE]
      reads DIR/eval/VARIANT.csv (sdc eval --manifest rows) and writes the table of CD, NC,
      IoU, LSD-A per category and their mean, and paired differences, to DIR/table.md; with
      --results, replaces the block between <!-- din:KEY:begin --> and <!-- din:KEY:end --> of
      FILE (atomically; KEY = table2 for csdf,eikonal,ndc,sdc, else the variants joined by -).
"""
import csv, hashlib, os, sys, tempfile

def split(args):
    man, out = args[0], args[1]
    ntrain = int(args[args.index('--train') + 1]); ntest = int(args[args.index('--test') + 1])
    base = os.path.dirname(os.path.abspath(man))
    rows = list(csv.DictReader(open(man), delimiter='\t'))
    rows.sort(key=lambda r: hashlib.sha256(r['id'].encode()).hexdigest())
    keep, count = [], {}
    for r in rows:
        k = (r['category'], r['split'])
        lim = ntrain if r['split'] == 'train' else ntest if r['split'] == 'test' else 0
        if count.get(k, 0) >= lim: continue
        count[k] = count.get(k, 0) + 1
        keep.append((r['id'], r['category'], r['split'], os.path.join(base, r['mesh'])))
    keep.sort(key=lambda t: (t[1], t[2], t[0]))
    with open(out + '.tmp', 'w') as f:
        f.write('id\tcategory\tsplit\tmesh\n')
        for t in keep: f.write('\t'.join(t) + '\n')
    os.replace(out + '.tmp', out)
    for k in sorted(count): print('%s %s: %d' % (k[0], k[1], count[k]))

LABEL = {'csdf': 'CSDF', 'eikonal': '+ Eikonal', 'ndc': '+ NDC', 'sdc': '+ SDC',
         'sdc-surface': '+ SDC, surface points', 'sdc-near': '+ SDC, near-surface points'}
COLS = [('cd', 'CD', 1), ('nc', 'NC', 1), ('iou', 'IoU', 1), ('lsd_a', 'LSD-A', 1)]

def table(args):
    d, splitf, variants = args[0], args[1], args[2].split(',')
    results = args[args.index('--results') + 1] if '--results' in args else None
    cat = {r['id']: r['category'] for r in csv.DictReader(open(splitf), delimiter='\t')
           if r['split'] == 'test'}
    # the shapes run: those of the evaluation manifests
    listed = set()
    for v in variants:
        for line in open(os.path.join(d, 'eval', v + '.manifest')):
            listed.add(os.path.splitext(os.path.basename(line.split('\t')[0]))[0])
    cat = {s: c for s, c in cat.items() if s in listed}
    vals = {}
    for v in variants:
        p = os.path.join(d, 'eval', v + '.csv')
        vals[v] = {}
        for r in csv.DictReader(open(p)):
            if r.get('status', 'ok') != 'ok': continue
            vals[v][os.path.splitext(os.path.basename(r['pred']))[0]] = r
    # only shapes every variant evaluated; the others are counted per method
    common = sorted(set.intersection(*[set(vals[v]) for v in variants]) & set(cat))
    failed = {v: sorted(set(cat) - set(vals[v])) for v in variants}
    cats = sorted(set(cat.values()))
    lines = ['| category | method | shapes | CD | NC | IoU | LSD-A |', '|---|---|---|---|---|---|---|']
    best = {}
    def mean(v, ids, key):
        xs = [float(vals[v][s][key]) for s in ids]
        return sum(xs) / len(xs) if xs else float('nan')
    for c in cats + ['mean']:
        ids = [s for s in common if c == 'mean' or cat[s] == c]
        for v in variants:
            row = [c, LABEL.get(v, v), str(len(ids))]
            for key, _, _ in COLS: row.append('%.3f' % mean(v, ids, key) if key not in ('nc', 'iou') else '%.2f' % mean(v, ids, key))
            lines.append('| ' + ' | '.join(row) + ' |')
    fails = ', '.join('%s %d' % (LABEL.get(v, v), len(failed[v])) for v in variants)
    # paired differences over the same shapes (bootstrap over shapes, seeded): is a gap more
    # than the spread of 80 shapes?
    import random
    rng = random.Random(0)
    pairs = [(a, b) for a, b in (('eikonal', 'csdf'), ('ndc', 'csdf'), ('sdc', 'csdf'),
                                 ('sdc', 'ndc'), ('sdc', 'eikonal'), ('sdc', 'sdc-surface'),
                                 ('sdc', 'sdc-near')) if a in variants and b in variants]
    plines = ['| pair | ' + ' | '.join('%s: mean diff [95 %% CI], wins' % lab for _, lab, _ in COLS) + ' |',
              '|---|' + '---|' * len(COLS)]
    for a, b in pairs:
        row = ['%s - %s' % (LABEL.get(a, a).replace('+ ', ''), LABEL.get(b, b).replace('+ ', ''))]
        for key, _, _ in COLS:
            better = 1 if key in ('nc', 'iou') else -1
            df = [float(vals[a][x][key]) - float(vals[b][x][key]) for x in common]
            m = sum(df) / len(df)
            bs = sorted(sum(rng.choice(df) for _ in df) / len(df) for _ in range(2000))
            wins = sum(1 for x in df if x * better > 0)
            row.append('%+.3f [%+.3f, %+.3f], %d/%d' % (m, bs[50], bs[1949], wins, len(df)))
        plines.append('| ' + ' | '.join(row) + ' |')
    text = ('Held-out shapes of each category (%d of %d in all: those every method reconstructed; '
            'shapes without a surface or evaluation per method: %s); CD and LSD-A x 1e-3, NC and '
            'IoU in %%.\n\n' % (len(common), len(cat), fails)) + '\n'.join(lines) + '\n'
    text += ('\nPaired over the same %d shapes (first method minus second; a 95 %% interval from '
             '2,000 bootstrap resamples of the shapes, seed 0; wins = shapes where the first is '
             'better):\n\n' % len(common)) + '\n'.join(plines) + '\n'
    open(os.path.join(d, 'table.md' if variants == ['csdf', 'eikonal', 'ndc', 'sdc']
                      else 'table-%s.md' % '-'.join(variants)), 'w').write(text)
    print(text)
    if results:
        s = open(results).read()
        key = 'table2' if variants == ['csdf', 'eikonal', 'ndc', 'sdc'] else '-'.join(variants)
        b, e = '<!-- din:%s:begin -->' % key, '<!-- din:%s:end -->' % key
        if b in s and e in s:
            s = s[:s.index(b) + len(b)] + '\n' + text + s[s.index(e):]
        else:
            s += '\n' + b + '\n' + text + e + '\n'
        fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(results)))
        with os.fdopen(fd, 'w') as f: f.write(s)
        os.replace(tmp, results)

if __name__ == '__main__':
    {'split': split, 'table': table}[sys.argv[1]](sys.argv[2:])
