#!/usr/bin/env python3
"""opendss_region.py - a region-sized OpenDSS circuit built from real data.

Usage: python3 bench/opendss_region.py [--substations S] [--feeders-per-sub F]
                                       [--source DIR] OUTDIR

Builds a test input for `resil import opendss` of the size of a whole SMART-DS
region (defaults S=8, F=4: 32 feeders, about 130,000 Line and 58,400 Load
elements) out of the one real feeder in the repository,
tests/data/opendss/smart-ds-gso-udt14717/ (NREL SMART-DS, Greensboro NC, as
packaged by GreenEVT; MIT licence), laid out as SMART-DS lays regions out:

  OUTDIR/Master.dss                   Clear; New Circuit.region (69 kV source);
                                      Redirects; Voltagebases; Buscoords; Solve
  OUTDIR/LineCodes.dss                the feeder's line codes, plus one 69 kV
                                      overhead code for the sub-transmission
  OUTDIR/subtransmission/Lines.dss    69 kV lines from the source bus to every
                                      substation's HV bus: a radial tree (Prim's
                                      minimum spanning tree from the source over
                                      straight-line distances, lengths in km =
                                      those distances), plus, when S >= 3, one
                                      normally-open tie (switch=y line and a
                                      SwtControl normal=open) between the two
                                      closest substations not joined by the tree
  OUTDIR/subtransmission/Buscoords.dss  the source bus
  OUTDIR/sub_KK/Transformers.dss      the substation transformer, 69/12.47 kV,
                                      sKK_hv -> sKK_lv (buses=[...] kvs=[...])
  OUTDIR/sub_KK/Lines.dss             one feeder breaker per feeder: switch=y,
                                      0.01 km, sKK_lv -> the copy's head bus
  OUTDIR/sub_KK/Buscoords.dss         sKK_hv and sKK_lv
  OUTDIR/sub_KK/feeder_J/{Lines,Loads,Transformers,Capacitors,Buscoords}.dss
                                      a copy of the feeder: every bus and element
                                      name prefixed with sKKfJ_ (line codes are
                                      shared, not prefixed), every coordinate
                                      shifted by a whole number of metres; all
                                      other text (disabled elements, node
                                      suffixes, property spelling) unchanged
  OUTDIR/README.txt                   origin, licence, how it was generated

Layout (coordinates stay UTM 17N metres): each copy occupies a cell the size of
the feeder's bounding box plus a 300 m gap, rounded up to 100 m; a
substation's F cells form a near-square block and the substation sits at the
centroid of its feeders' head buses; blocks tile the region in a near-square
grid whose first cell is the original feeder's own position; the source bus
is 2 km west of the region, at its middle height. Copies are translated only
(never mirrored or rotated), so the breakers' straight-line spans are of the
order of a cell (1-3 km) although their length property is 0.01 km.

Deterministic: no randomness; the same arguments write byte-identical files.
Standard library only. Existing files in OUTDIR are overwritten; folders of an
earlier, larger run are left there but not referenced by the new Master.
Prints a one-line summary at the end: substations, feeders, Line and Load
elements written, distinct buses of enabled elements (the source's included)
and coordinate rows.
"""
import argparse
import math
import os
import re
import sys
from decimal import Decimal

HERE = os.path.dirname(os.path.abspath(__file__))
DEFAULT_SOURCE = os.path.join(HERE, '..', 'tests', 'data', 'opendss',
                              'smart-ds-gso-udt14717')
FEEDER_FILES = ('Transformers.dss', 'Loads.dss', 'Lines.dss', 'Capacitors.dss')
HEAD_BUS = 'udt14717-uhs0_1247x'   # the feeder's source bus (12.47 kV)
SUB_KV, FEEDER_KV = 69.0, 12.47
ST_CODE = '3P_OH_AL_ACSR_477kcmil_Hawk_69_0_3_3'
ST_CODE_DEF = ('New Linecode.%s units=km nphases=3 Faultrate=0.1 r1=0.1195 '
               'x1=0.4837 r0=0.3987 x0=1.4451 c1=9.07 c0=4.27 normamps=670.0 '
               'emergamps=800.0' % ST_CODE)
BREAKER_CODE = 'recloser_3_3'       # a 3-phase switch code of the feeder's own
GAP_M, ROUND_M, SOURCE_WEST_M = 300, 100, 2000

# Properties (lower case, as written in the feeder's files) whose value is a
# bus, a list of buses, Class.Name of an element, or the bare name of an
# element: these get the copy's prefix. Everything else is kept verbatim.
BUS_KEYS = {'bus1', 'bus2', 'bus'}
BUSES_KEYS = {'buses'}
OBJ_KEYS = {'monitoredobj', 'element', 'switchedobj'}
NAME_KEYS = {'capacitor', 'transformer', 'like'}
KEEP_KEYS = {
    'units', 'length', 'switch', 'enabled', 'phases', 'linecode', 'ratedcurrent',
    'conn', 'kv', 'vminpu', 'vmaxpu', 'model', 'kw', 'kvar', 'windings',
    '%loadloss', '%noloadloss', 'normhkva', 'wdg', 'kva', 'emerghkva', '%r',
    'xhl', 'xlt', 'xht', 'terminal', 'delay', 'type', 'vmin', 'vmax', 'ptratio',
    'ctratio'}
TOKEN = re.compile(r'\s*(?:([^\s=]+)=)?(\[[^\]]*\]|\([^)]*\)|"[^"]*"|\S+)')


def die(msg):
    sys.exit('opendss_region: ' + msg)


def prefixed_obj(p, val):
    cls, dot, name = val.partition('.')
    return cls + '.' + p + name if dot else p + val


def transform_line(line, p, where):
    """One line of a feeder file with every bus and element name prefixed."""
    s = line.strip()
    if not s or s.startswith('!') or s.startswith('//'):
        return line
    pos, out = 0, []
    toks = []
    while pos < len(s):
        m = TOKEN.match(s, pos)
        if not m or m.end() == pos:
            die('%s: cannot tokenize: %s' % (where, s))
        toks.append((m.group(1), m.group(2)))
        pos = m.end()
    cmd = toks[0][1].lower() if toks[0][0] is None else ''
    start = 0
    if cmd in ('new', 'edit', 'open', 'close', 'enable', 'disable'):
        if len(toks) < 2 or (toks[1][0] is not None and toks[1][0].lower() != 'object'):
            die('%s: no Class.Name after %s' % (where, toks[0][1]))
        out.append(toks[0][1])
        key, val = toks[1]
        obj = prefixed_obj(p, val)
        out.append(key + '=' + obj if key else obj)
        start = 2
    elif cmd not in ('~', 'more', 'm'):
        die('%s: command %r is not handled' % (where, toks[0][1]))
    else:
        out.append(toks[0][1])
        start = 1
    for key, val in toks[start:]:
        if key is None:
            if cmd in ('open', 'close'):       # terminal / conductor numbers
                out.append(val)
                continue
            die('%s: positional value %r is not handled' % (where, val))
        k = key.lower()
        if k in BUS_KEYS:
            val = p + val
        elif k in BUSES_KEYS:
            inner = val[1:-1].replace(',', ' ').split()
            val = val[0] + ' '.join(p + b for b in inner) + val[-1]
        elif k in OBJ_KEYS:
            val = prefixed_obj(p, val)
        elif k in NAME_KEYS:
            val = p + val
        elif k not in KEEP_KEYS:
            die('%s: property %r is not known to keep or prefix' % (where, key))
        out.append(key + '=' + val)
    return ' '.join(out)


def read(path):
    try:
        with open(path, encoding='latin-1', newline='') as f:
            return f.read().splitlines()
    except OSError as e:
        die('cannot read %s: %s' % (path, e))


def near_square(n, cw, ch):
    """Columns and rows of a grid of n cells of cw x ch: least aspect ratio,
    then fewest empty cells, then fewest columns."""
    best = None
    for cols in range(1, n + 1):
        rows = -(-n // cols)
        w, h = cols * cw, rows * ch
        key = (max(w, h) / min(w, h), cols * rows - n, cols)
        if best is None or key < best[0]:
            best = (key, cols, rows)
    return best[1], best[2]


def fmt(x):
    return '%.3f' % x


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--substations', type=int, default=8)
    ap.add_argument('--feeders-per-sub', type=int, default=4)
    ap.add_argument('--source', default=DEFAULT_SOURCE,
                    help='the SMART-DS feeder folder (default: the repository copy)')
    ap.add_argument('outdir')
    a = ap.parse_args(argv)
    S, F = a.substations, a.feeders_per_sub
    if S < 1 or F < 1:
        die('--substations and --feeders-per-sub must be at least 1')
    src, out = os.path.abspath(a.source), a.outdir

    # ---- the feeder ---------------------------------------------------------
    files = {f: read(os.path.join(src, f)) for f in FEEDER_FILES}
    coords = []
    for i, row in enumerate(read(os.path.join(src, 'Buscoords.dss'))):
        parts = row.replace(',', ' ').split()
        if not parts:
            continue
        if len(parts) != 3:
            die('Buscoords.dss:%d: expected "bus x y"' % (i + 1))
        coords.append((parts[0], Decimal(parts[1]), Decimal(parts[2])))
    xy = {b.lower(): (float(x), float(y)) for b, x, y in coords}
    if HEAD_BUS not in xy:
        die('%s has no coordinates in Buscoords.dss' % HEAD_BUS)
    x0 = min(float(x) for _, x, _ in coords)
    x1 = max(float(x) for _, x, _ in coords)
    y0 = min(float(y) for _, _, y in coords)
    y1 = max(float(y) for _, _, y in coords)
    cw = int(math.ceil((x1 - x0 + GAP_M) / ROUND_M)) * ROUND_M
    ch = int(math.ceil((y1 - y0 + GAP_M) / ROUND_M)) * ROUND_M
    feeder_kw = 0.0
    for line in files['Loads.dss']:
        if re.search(r'(?i)\benabled=(n|f)', line):
            continue
        m = re.search(r'(?i)\bkw=([0-9.eE+-]+)', line)
        feeder_kw += float(m.group(1)) if m else 0.0
    linecodes = read(os.path.join(src, 'LineCodes.dss'))
    if not any(re.match(r'(?i)new linecode\.%s\s' % re.escape(BREAKER_CODE), l)
               for l in linecodes):
        die('LineCodes.dss has no %s' % BREAKER_CODE)

    # ---- layout ---------------------------------------------------------------
    fc, fr = near_square(F, cw, ch)
    sc, sr = near_square(S, fc * cw, fr * ch)
    ds, df = max(2, len(str(S))), len(str(F))
    hx, hy = xy[HEAD_BUS]
    subs = []           # (tag, folder, x, y, [(prefix, folder, dx, dy)])
    for k in range(S):
        bc, br = k % sc, k // sc
        feeders = []
        for j in range(F):
            cx, cy = bc * fc + j % fc, br * fr + j // fc
            tag = 's%0*df%0*d' % (ds, k + 1, df, j + 1)
            feeders.append((tag + '_', 'feeder_%0*d' % (df, j + 1), cx * cw, cy * ch))
        sx = round(sum(hx + f[2] for f in feeders) / F)
        sy = round(sum(hy + f[3] for f in feeders) / F)
        subs.append(('s%0*d' % (ds, k + 1), 'sub_%0*d' % (ds, k + 1), sx, sy, feeders))
    src_bus = 'region_src'
    src_x = round(x0 - SOURCE_WEST_M)
    src_y = round(y0 + sr * fr * ch / 2.0)

    # Sub-transmission: Prim's tree from the source (ties: lower index).
    pts = [(src_x, src_y)] + [(s[2], s[3]) for s in subs]

    def dist(i, j):
        return math.hypot(pts[i][0] - pts[j][0], pts[i][1] - pts[j][1])

    in_tree, edges = {0}, []
    best = {i: (dist(0, i), 0) for i in range(1, len(pts))}
    while best:
        i = min(best, key=lambda v: (best[v][0], v))
        d, par = best.pop(i)
        in_tree.add(i)
        edges.append((par, i, d))
        for v in best:
            if dist(i, v) < best[v][0]:
                best[v] = (dist(i, v), i)
    adjacent = {(min(p, c), max(p, c)) for p, c, _ in edges}
    tie = None
    for i in range(1, len(pts)):
        for j in range(i + 1, len(pts)):
            if (i, j) not in adjacent and (tie is None or dist(i, j) < tie[2]):
                tie = (i, j, dist(i, j))

    def hv(i):
        return src_bus if i == 0 else subs[i - 1][0] + '_hv'

    # ---- writing --------------------------------------------------------------
    written = {'lines': 0, 'loads': 0, 'coords': 0}
    buses = set()

    def write(rel, lines):
        path = os.path.join(out, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, 'w', encoding='latin-1', newline='\n') as f:
            for l in lines:
                f.write(l + '\n')
                s = l.lstrip().lower()
                written['lines'] += s.startswith('new line.')
                written['loads'] += s.startswith('new load.')
                if re.search(r'(?i)\benabled=(n|f)', l):
                    continue            # buses of enabled elements only
                for b in re.findall(r'(?i)\bbus[12]?=([^\s.]+)', l):
                    buses.add(b.lower())
                m = re.search(r'(?i)\bbuses=\[([^\]]*)\]', l)
                if m:
                    buses.update(b.split('.')[0].lower() for b in m.group(1).split())

    write('LineCodes.dss', linecodes + ['', '! 69 kV sub-transmission (added by '
                                        'bench/opendss_region.py)', ST_CODE_DEF])
    st = ['! Sub-transmission, %g kV: a radial tree from %s to the %d substations'
          % (SUB_KV, src_bus, S), '']
    for par, i, d in edges:
        st.append('New Line.st_%s_%s bus1=%s.1.2.3 bus2=%s.1.2.3 phases=3 '
                  'Linecode=%s Units=km Length=%.3f' % (hv(par), hv(i), hv(par), hv(i),
                                                      ST_CODE, d / 1000.0))
    if tie:
        name = 'st_tie_%s_%s' % (hv(tie[0]), hv(tie[1]))
        st += ['', '! normally-open tie between two substations',
               'New Line.%s bus1=%s.1.2.3 bus2=%s.1.2.3 phases=3 switch=y Linecode=%s '
               'Units=km Length=%.3f' % (name, hv(tie[0]), hv(tie[1]), ST_CODE,
                                         tie[2] / 1000.0),
               'New SwtControl.%s SwitchedObj=Line.%s SwitchedTerm=1 Normal=open '
               'State=open Delay=0' % (name, name)]
    write('subtransmission/Lines.dss', st)
    write('subtransmission/Buscoords.dss', ['%s %d %d' % (src_bus, src_x, src_y)])
    written['coords'] += 1

    kva = int(math.ceil(F * feeder_kw * 1.25 / 5000.0)) * 5000
    master_redirects, master_coords = [], ['Buscoords subtransmission/Buscoords.dss']
    for tag, folder, sx, sy, feeders in subs:
        write(folder + '/Transformers.dss', [
            '! substation %s: %g/%g kV' % (tag, SUB_KV, FEEDER_KV),
            'New Transformer.%s_sub phases=3 windings=2 buses=[%s_hv.1.2.3 %s_lv.1.2.3] '
            'conns=[delta wye] kvs=[%g %g] kvas=[%d %d] XHL=8.0 %%Rs=[0.4 0.4] '
            '%%noloadloss=0.1' % (tag, tag, tag, SUB_KV, FEEDER_KV, kva, kva)])
        write(folder + '/Lines.dss', ['! feeder breakers of substation %s' % tag] + [
            'New Line.%sbreaker bus1=%s_lv.1.2.3 bus2=%s%s.1.2.3 phases=3 switch=y '
            'Linecode=%s Units=km Length=0.01' % (p, tag, p, HEAD_BUS, BREAKER_CODE)
            for p, _, _, _ in feeders])
        write(folder + '/Buscoords.dss', ['%s_hv %d %d' % (tag, sx, sy),
                                          '%s_lv %d %d' % (tag, sx, sy)])
        written['coords'] += 2
        master_redirects += ['', 'Redirect %s/Transformers.dss' % folder,
                             'Redirect %s/Lines.dss' % folder]
        master_coords.append('Buscoords %s/Buscoords.dss' % folder)
        for p, ff, dx, dy in feeders:
            rel = folder + '/' + ff
            for fname in FEEDER_FILES:
                write(rel + '/' + fname, [
                    transform_line(l, p, '%s:%d' % (fname, n + 1))
                    for n, l in enumerate(files[fname])])
                master_redirects.append('Redirect %s/%s' % (rel, fname))
            dxd, dyd = Decimal(dx), Decimal(dy)
            write(rel + '/Buscoords.dss', ['%s%s %s %s' % (p, b, x + dxd, y + dyd)
                                           for b, x, y in coords])
            written['coords'] += len(coords)
            master_coords.append('Buscoords %s/Buscoords.dss' % rel)

    vb = [0.2080002494301389, 0.48, 7.199560000000001, FEEDER_KV, SUB_KV]
    write('Master.dss', [
        '! Region of %d substations x %d feeders, each feeder a copy of SMART-DS '
        'GSO feeder udt14717 (README.txt)' % (S, F),
        'Clear', '',
        'New Circuit.region bus1=%s.1.2.3 basekv=%g pu=1.03 angle=0 phases=3 '
        'MVAsc3=3000 MVAsc1=2500' % (src_bus, SUB_KV), '',
        'Redirect LineCodes.dss', 'Redirect subtransmission/Lines.dss'] +
        master_redirects + ['',
        'Set Voltagebases=[%s]' % ', '.join(repr(v) for v in vb), '',
        'Calcvoltagebases', ''] + master_coords + ['', 'Solve'])

    with open(os.path.join(src, 'SOURCE.txt'), encoding='utf-8') as f:
        source_txt = f.read().rstrip()
    with open(os.path.join(src, 'LICENSE.txt'), encoding='utf-8') as f:
        licence = f.read().rstrip()
    readme = """Synthetic OpenDSS region for benchmarking `resil import opendss`.

Generated by bench/opendss_region.py --substations %d --feeders-per-sub %d
(deterministic, no randomness): %d substations (69/12.47 kV), each with %d
copies of one real feeder, fed by a radial 69 kV sub-transmission tree from
bus %s%s. Every copy's bus and element names are prefixed (sKKfJ_), its
coordinates translated (UTM 17N metres, EPSG:32617), all else unchanged.

Origin of the feeder (tests/data/opendss/smart-ds-gso-udt14717/SOURCE.txt):
%s

The feeder data is NREL SMART-DS synthetic distribution data, distributed
under the MIT licence below; the copies, sub-transmission and substations
here are derived from it and are under the same licence.

%s
""" % (S, F, S, F, src_bus, ' (plus one normally-open tie)' if tie else '',
       source_txt, licence)
    with open(os.path.join(out, 'README.txt'), 'w', encoding='utf-8') as f:
        f.write(readme)

    buses.add(src_bus)
    print('opendss_region: %s: substations: %d feeders: %d lines: %d loads: %d '
          'buses: %d coord_rows: %d' % (out, S, S * F, written['lines'],
                                        written['loads'], len(buses), written['coords']))


if __name__ == '__main__':
    main(sys.argv[1:])
