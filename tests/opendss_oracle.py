#!/usr/bin/env python3
"""Independent test oracle for the OpenDSS importer (standard library only).

Usage: python3 tests/opendss_oracle.py [--coords FILE] MASTER.dss
(--coords is accepted and ignored.)  Prints one JSON object: loads/customers
(enabled Loads, sum of numcust), buses (distinct buses of enabled PD elements
and loads, plus the source bus), reachable_* (the same, connected to the source
bus through enabled, closed PD elements), lines/switches/transformers (enabled
Lines, enabled Lines with switch=yes, enabled Transformer+AutoTrans) and
disabled (disabled PD elements, Loads and generators).

The rules are transcribed from OpenDSS itself (dss-extensions/dss_capi:
ParserDel.pas, ExecCommands.pas, ExecHelper.pas, DSSClass.pas, Line.pas,
Load.pas, Transformer.pas, SwtControl.pas, ...), never from the importer.
"""
import json
import os
import re
import sys

# Tokenizer: a transcription of TDSSParser (ParserDel.pas), 0-based.
# The command buffer gets one trailing blank; delimiters are ',' and '=',
# white space is blank and tab, '!' and '//' start a comment, and a token
# beginning with one of ( " ' [ { runs to the matching close char (no nesting).
WS, DELIM, BQ, EQ = ' \t', ',=', '("\'[{', ')"\']}'


class Parser:
    def __init__(self, text):
        self.buf, self.pos, self.last = text + ' ', 0, ' '
        self._skip_ws()

    def _skip_ws(self):
        while self.pos < len(self.buf) - 1 and self.buf[self.pos] in WS:
            self.pos += 1

    def _token(self):
        b, n = self.buf, len(self.buf)
        if self.pos >= n:
            return ''
        q = BQ.find(b[self.pos])
        if q >= 0:                       # quoted: read up to the end char
            self.pos += 1
            start = self.pos
            while self.pos < n - 1 and b[self.pos] != EQ[q]:
                self.pos += 1
            tok = b[start:self.pos]
            if self.pos < n - 1:
                self.pos += 1
        else:                            # plain: read up to a delimiter
            start = self.pos
            while self.pos < n - 1:
                c = b[self.pos]
                if c == '!' or b.startswith('//', self.pos):
                    self.last = '!'
                    break
                if c in DELIM or c in WS:
                    self.last = c if c in DELIM else ' '
                    break
                self.pos += 1
            tok = b[start:self.pos]
        if self.last == '!':             # comment: ignore rest of line
            self.pos = n
        else:
            if self.last == ' ':
                self._skip_ws()
            if b[self.pos] in DELIM:     # e.g. "bus1 = x" or "a, b"
                self.last = b[self.pos]
                self.pos += 1
            self._skip_ws()
        return tok

    def next(self):
        """(property name or '', value), like TDSSParser.NextParam."""
        if self.pos >= len(self.buf):
            return '', ''
        self.last = ' '                  # reset per parameter
        tok = self._token()
        return (tok, self._token()) if self.last == '=' else ('', tok)

    def remainder(self):
        return self.buf[self.pos:]


def tokens(value):
    """Array values such as [a b c] or (a, b, c) (already unquoted)."""
    p = Parser(value)
    return list(iter(lambda: p.next()[1], ''))


def busname(s):
    """ParseAsBusName: text before the first '.', trimmed, lower case."""
    return s.split('.', 1)[0].strip().lower()


def yesno(s):
    """InterpretYesNo: true only when the first char is y or t."""
    return s[:1].lower() in ('y', 't')


def to_int(s):
    """MakeInteger: integer, else a real rounded (Pascal Round = banker's).
    Raises ValueError on garbage; the caller then ignores the value."""
    try:
        return int(s)
    except ValueError:
        return int(round(float(s)))


# Property lists in OpenDSS order (positional values and abbreviations
# depend on it): class-own properties, then PDClass or PCClass, then
# CktElementClass (basefreq enabled), then DSSClass (like).  'pct' in
# class-own names is spelled '%' (PopulatePropertyNames, ReplacePct).
PD = ' normamps emergamps faultrate pctperm repair basefreq enabled like'
PC = ' spectrum basefreq enabled like'
XF = (' buses conns kVs kVAs taps XHL XHT XLT Xscarray thermal n m flrise'
      ' hsrise %loadloss %noloadloss normhkVA emerghkVA sub MaxTap MinTap'
      ' NumTaps subname %imag ppm_antifloat %Rs')
SPECS = {
    'line': 'bus1 bus2 linecode length phases r1 x1 r0 x0 C1 C0 rmatrix xmatrix'
            ' cmatrix Switch Rg Xg rho geometry units spacing wires EarthModel'
            ' cncables tscables B1 B0 Seasons Ratings LineType' + PD,
    'transformer': 'phases windings wdg bus conn kV kVA tap %R Rneut Xneut' + XF +
                   ' bank XfmrCode XRConst X12 X13 X23 LeadLag WdgCurrents Core'
                   ' RdcOhms Seasons Ratings' + PD,
    'autotrans': 'phases windings wdg bus conn kV kVA tap %R Rdcohms Core' +
                 XF.replace('XHL', 'XHX').replace('XLT', 'XXT') +
                 ' XRConst LeadLag WdgCurrents' + PD,
    'capacitor': 'bus1 bus2 phases kvar kv conn cmatrix cuf R XL Harm Numsteps'
                 ' states' + PD,
    'reactor': 'bus1 bus2 phases kvar kv conn Rmatrix Xmatrix Parallel R X Rp'
               ' Z1 Z2 Z0 Z RCurve LCurve LmH' + PD,
    'fault': 'bus1 bus2 phases r %stddev Gmatrix ONtime temporary MinAmps' + PD,
    'load': 'phases bus1 kV kW pf model yearly daily duty growth conn kvar Rneut'
            ' Xneut status class Vminpu Vmaxpu Vminnorm Vminemerg xfkVA'
            ' allocationfactor kVA %mean %stddev CVRwatts CVRvars kwh kwhdays'
            ' Cfactor CVRcurve NumCust ZIPV %SeriesRL RelWeight Vlowpu puXharm'
            ' XRharm' + PC,
    'vsource': 'bus1 basekv pu angle frequency phases MVAsc3 MVAsc1 x1r1 x0r0'
               ' Isc3 Isc1 R1 X1 R0 X0 ScanType Sequence bus2 Z1 Z0 Z2 puZ1'
               ' puZ0 puZ2 baseMVA Yearly Daily Duty Model puZideal' + PC,
    'swtcontrol': 'SwitchedObj SwitchedTerm Action Lock Delay Normal State Reset'
                  ' basefreq enabled like',
    'xfmrcode': 'phases windings wdg conn kV kVA tap %R Rneut Xneut' +
                XF.replace(' buses', '').replace(' sub ', ' ').replace(' subname', '')
                + ' X12 X13 X23 RdcOhms Seasons Ratings like',
}
SPECS = {c: s.lower().split() for c, s in SPECS.items()}
NTERMS = {'line': 2, 'capacitor': 2, 'reactor': 2, 'fault': 2, 'vsource': 2,
          'transformer': 2, 'autotrans': 2, 'load': 1}
XFMR = ('transformer', 'autotrans')
SHUNTABLE = ('capacitor', 'reactor', 'fault')      # a branch only with own bus2
PD_CLASSES = ('line',) + XFMR + SHUNTABLE
COUNT_DISABLED = PD_CLASSES + ('load', 'generator', 'pvsystem', 'storage',
                               'windgen')
# General DSS objects (no circuit needed); the rest of ALL_CLASSES are circuit
# elements.  Other class names are errors in OpenDSS (the command is dropped).
GENERAL = set('linecode loadshape tshape priceshape xycurve growthshape tcc_curve'
              ' spectrum wiredata cndata tsdata linegeometry linespacing'
              ' xfmrcode'.split())
ALL_CLASSES = GENERAL | set(
    'line vsource isource vccs load transformer regcontrol capacitor reactor'
    ' capcontrol fault generator gendispatcher storage storagecontroller relay'
    ' recloser fuse swtcontrol pvsystem upfc upfccontrol espvlcontrol indmach012'
    ' gicsource autotrans invcontrol expcontrol gicline gictransformer'
    ' vsconverter monitor energymeter sensor windgen dynamicexp generic5'
    ' storage2 pvsystem2 invcontrol2'.split())

# Executive commands in ExecCommands.pas order; an abbreviation means the
# first command starting with it.  Only the first 27 commands and those whose
# prefixes compete with handled ones (b..., clear...) are needed for that.
COMMANDS = ('new edit more m ~ select save show solve enable disable plot reset'
            ' compile set dump open close // redirect help quit ? next panel'
            ' sample clear buildy buscoords batchedit clearbusmarkers'
            ' clearall').split()


def lookup(names, key):
    """TCommandList.GetCommand: exact (case-insensitive), else first prefix."""
    key = key.lower()
    if key in names:
        return names.index(key)
    return next((i for i, n in enumerate(names) if n.startswith(key)), -1)


class Elem:
    def __init__(self, cls, name):
        self.cls, self.name, self.enabled = cls, name, True
        self.buses = [''] * NTERMS.get(cls, 0)
        self.bus2_set = False          # capacitor/reactor/fault: bus2 given
        self.switch, self.numcust, self.phases = False, 1, 3
        self.wdg, self.windings = 1, None   # active winding; xfmrcode windings
        self.opened = set()            # (terminal, conductor); 0 = all
        self.target, self.term, self.want = '', 1, None   # swtcontrol

    def copy_from(self, other):
        """like=: copy everything except the bus names; enabled again."""
        keep = self.buses
        self.__dict__.update({k: v for k, v in other.__dict__.items()
                              if k not in ('name', 'buses', 'opened')})
        self.buses = (keep + [''] * len(other.buses))[:len(other.buses)]
        self.enabled = True


class Engine:
    def __init__(self):
        self.clear()

    def clear(self):
        self.circuit = False
        self.elems = {}                # class -> {name: Elem}
        self.active_cls = None         # DSS.ActiveDSSClass
        self.active = {}               # class -> name of its active element

    def find(self, cls, name):
        return self.elems.get(cls, {}).get(name.lower()) if name else None

    # ---- files -------------------------------------------------------------
    def run_file(self, path, depth=0):
        if depth > 64:
            sys.exit('opendss_oracle: redirect nesting too deep at ' + path)
        try:
            with open(path, 'rb') as f:
                text = f.read().decode('latin-1')
        except OSError as e:
            sys.exit('opendss_oracle: cannot read %s: %s' % (path, e))
        base, in_block = os.path.dirname(os.path.abspath(path)), False
        for line in re.split(r'\r\n|\r|\n', text):
            # DoRedirect: '/*' only counts in column 1, and the line holding
            # the closing '*/' is skipped as well.
            if not in_block and line.startswith('/*'):
                in_block = True
            if not in_block:
                self.command(line, base, depth)
            elif '*/' in line:
                in_block = False

    @staticmethod
    def resolve(base, name):
        """Relative to the including file; '\\' allowed; case-insensitive
        fallback; '.dss' appended when the name has no extension."""
        path = os.path.normpath(os.path.join(base, name.replace('\\', '/')))
        cands = [path] + ([path + '.dss'] if '.' not in os.path.basename(path)
                          else [])
        for cand in cands:
            cur = os.sep
            for part in [x for x in cand.split(os.sep) if x]:
                nxt = os.path.join(cur, part)
                if not os.path.exists(nxt):      # the models come from Windows
                    try:
                        nxt = os.path.join(cur, next(
                            x for x in os.listdir(cur) if x.lower() == part.lower()))
                    except (OSError, StopIteration):
                        break
                cur = nxt
            else:
                if os.path.isfile(cur):
                    return cur
        return None

    # ---- commands (ProcessCommand) -------------------------------------------
    def command(self, line, base, depth=0):
        p = Parser(line)
        pname, val = p.next()
        if not val:
            return                               # blank line or comment
        i = -1 if pname else lookup(COMMANDS, val)
        cmd = COMMANDS[i] if i >= 0 else None
        if cmd in ('redirect', 'compile'):
            fname = p.next()[1]
            if fname:
                path = self.resolve(base, fname)
                if path is None:
                    sys.exit('opendss_oracle: redirect file not found: %s (from %s)'
                             % (fname, base))
                self.run_file(path, depth + 1)
        elif cmd in ('clear', 'clearall'):
            self.clear()
        elif cmd == 'new':
            self.do_new(p, base, depth)
        elif not self.circuit:
            return                               # everything else needs one
        elif pname:                              # Class.Name.prop=value form
            self.prop_form(pname, val, p)
        elif cmd in ('more', 'm', '~'):
            e = self.find(self.active_cls, self.active.get(self.active_cls))
            if e:
                self.edit(e, p)
        elif cmd in ('edit', 'select', 'enable', 'disable', 'open', 'close',
                     'batchedit'):
            self.element_command(cmd, p)
        # anything else (Set, Solve, Show, Buscoords, ...) is ignored

    def class_and_name(self, p):
        """GetObjClassAndName: [object=]Class.Name, split at the first dot."""
        pname, val = p.next()
        pname = pname.lower()
        if pname and not ('object'.startswith(pname) or pname.startswith('object')):
            return '', ''
        cls, _, name = val.partition('.')
        return cls.lower(), name

    def do_new(self, p, base, depth):
        cls, name = self.class_and_name(p)
        if cls == 'circuit':
            if not self.circuit:   # MaxCircuits=1: a 2nd one is an error
                self.circuit = True   # MakeNewCircuit: the rest goes to Vsource
                self.command('New object=vsource.source Bus1=SourceBus ' +
                             p.remainder(), base, depth)
            return
        if cls not in ALL_CLASSES or not name or \
                (cls not in GENERAL and not self.circuit):
            return
        objs = self.elems.setdefault(cls, {})
        e = objs.get(name.lower())
        if e is None:                  # a duplicate New edits the old element
            e = objs[name.lower()] = Elem(cls, name.lower())
        self.active_cls, self.active[cls] = cls, e.name
        self.edit(e, p)

    def element_command(self, cmd, p):
        """Edit/Select/Enable/Disable/Open/Close/BatchEdit Class.Name ..."""
        cls, name = self.class_and_name(p)
        if cls not in ALL_CLASSES:
            return
        self.active_cls = cls
        if cmd == 'batchedit':                   # name is a regular expression
            rest = p.remainder()
            try:
                rx = re.compile(name, re.I)
            except re.error:
                return
            for e in [e for e in self.elems.get(cls, {}).values()
                      if rx.search(e.name)]:
                self.active[cls] = e.name
                self.edit(e, Parser(rest))
            return
        if cmd in ('enable', 'disable') and name == '*':
            for e in self.elems.get(cls, {}).values():
                e.enabled = cmd == 'enable'
            return
        e = self.find(cls, name)
        if e is None:
            return
        self.active[cls] = e.name
        if cmd == 'edit':
            self.edit(e, p)
        elif cmd in ('enable', 'disable'):
            e.enabled = cmd == 'enable'
        elif cmd in ('open', 'close'):           # Open Class.Name [term [cond]]
            nums = [p.next()[1] for _ in range(2)]
            nums = [to_int(x) if re.fullmatch(r'[+-]?\d+', x) else 0 for x in nums]
            term, cond = max(nums[0], 1), nums[1]
            if cmd == 'open':
                e.opened.add((term, cond))
            elif cond == 0:
                e.opened = {x for x in e.opened if x[0] != term}
            else:
                e.opened -= {(term, cond), (term, 0)}

    def prop_form(self, pname, val, p):
        """ParseObjName: Class.Name.Prop, Name.Prop (active class) or Prop
        (active element); then SetObject and an edit of 'Prop="val" rest'."""
        parts = pname.split('.', 2)
        if len(parts) == 3:
            cls, name, prop = parts[0].lower(), parts[1], parts[2]
        elif len(parts) == 2:
            cls, name, prop = self.active_cls, parts[0], parts[1]
        else:
            cls, name, prop = self.active_cls, self.active.get(self.active_cls), pname
        e = self.find(cls, name) if cls in ALL_CLASSES else None
        if e is not None:
            self.active_cls, self.active[cls] = cls, e.name
            self.edit(e, Parser('%s="%s" %s' % (prop, val, p.remainder())))

    # ---- the property edit loop (TDSSClass.Edit) -----------------------------
    def edit(self, e, p):
        spec, ptr = SPECS.get(e.cls), -1
        while True:
            pname, val = p.next()
            if not val:
                return                    # an empty value ends the edit
            if spec is None:              # unmodelled class: two properties
                if pname.lower() in ('enabled', 'like'):
                    self.set_prop(e, pname.lower(), val)
                continue
            # a bare value goes to the property after the previous one; an
            # unknown name resets that counter (next bare value -> property 1)
            ptr = ptr + 1 if not pname else lookup(spec, pname)
            if 0 <= ptr < len(spec):
                try:
                    self.set_prop(e, spec[ptr], val)
                except ValueError:
                    pass                  # conversion error: value ignored

    def set_windings(self, e, n):
        if n > 1:                          # GreaterThanOne; names are kept
            e.buses = (e.buses + [''] * n)[:n]

    def set_prop(self, e, prop, val):
        c = e.cls
        if prop == 'enabled':
            e.enabled = yesno(val)
        elif prop == 'like':
            other = self.find(c, val)
            if other is not None and other is not e:
                e.copy_from(other)
        elif prop == 'phases':
            e.phases = to_int(val) if to_int(val) > 0 else e.phases
        elif prop in ('bus1', 'bus2') and c in NTERMS:
            i = int(prop[3]) - 1
            e.buses[i] = val
            e.bus2_set |= i == 1
            if i == 0 and c in SHUNTABLE + ('vsource',) and not e.bus2_set:
                e.buses[1] = busname(val)          # bus2 defaults to bus1.0.0.0
        elif c in XFMR:
            if prop == 'windings':
                self.set_windings(e, to_int(val))
            elif prop == 'wdg':
                n = to_int(val)
                e.wdg = n if 1 <= n <= len(e.buses) else e.wdg
            elif prop == 'bus':
                e.buses[e.wdg - 1] = val
            elif prop == 'buses':
                for i, b in enumerate(tokens(val)[:len(e.buses)]):
                    e.buses[i] = b
            elif prop == 'xfmrcode':
                code = self.find('xfmrcode', val)
                if code is not None and code.windings:
                    self.set_windings(e, code.windings)
        elif c == 'xfmrcode' and prop == 'windings':
            e.windings = to_int(val)
        elif c == 'line' and prop == 'switch':
            e.switch = yesno(val)
        elif c == 'load' and prop == 'numcust':
            e.numcust = to_int(val)
        elif c == 'swtcontrol':
            if prop == 'switchedobj':
                e.target = val.lower()
            elif prop == 'switchedterm':
                e.term = to_int(val)
            elif prop in ('action', 'normal', 'state') and \
                    val[:1].lower() in ('o', 'c'):
                e.want = val[:1].lower()  # the last one set wins after a solve

    # ---- results -------------------------------------------------------------
    def result(self):
        out = dict.fromkeys(('loads customers buses reachable_loads'
                             ' reachable_customers reachable_buses lines'
                             ' switches transformers disabled').split(), 0)
        src = self.find('vsource', 'source')
        if not self.circuit or src is None:
            return out
        # SwtControls open/close their switched element's terminal
        for s in self.elems.get('swtcontrol', {}).values():
            cls, _, name = s.target.partition('.')
            tgt = self.find(cls, name) if name else self.find('line', cls)
            if s.enabled and s.want and tgt is not None:
                t = max(s.term, 1)
                tgt.opened = {x for x in tgt.opened if x[0] != t}
                if s.want == 'o':
                    tgt.opened.add((t, 0))
        parent, buses = {}, set()

        def root(b):                      # union-find over bus names
            while parent.setdefault(b, b) != b:
                parent[b] = parent[parent[b]]
                b = parent[b]
            return b

        for cls in PD_CLASSES:
            for e in self.elems.get(cls, {}).values():
                bs = [busname(b) for b in e.buses if busname(b)]
                if not e.enabled or (cls in SHUNTABLE and not (
                        e.bus2_set and len(set(bs)) > 1)):
                    continue              # disabled, or a shunt (no branch)
                buses.update(bs)
                out['lines'] += cls == 'line'
                out['switches'] += cls == 'line' and e.switch
                out['transformers'] += cls in XFMR
                if not self.is_open(e):
                    for b in bs[1:]:
                        parent[root(b)] = root(bs[0])
        for cls in COUNT_DISABLED:
            out['disabled'] += sum(not e.enabled
                                   for e in self.elems.get(cls, {}).values())
        source = busname(src.buses[0])
        buses.add(source)
        for e in [e for e in self.elems.get('load', {}).values() if e.enabled]:
            b = busname(e.buses[0])
            buses.update([b] if b else [])
            out['loads'] += 1
            out['customers'] += e.numcust
            if b and root(b) == root(source):
                out['reachable_loads'] += 1
                out['reachable_customers'] += e.numcust
        out['buses'] = len(buses)
        out['reachable_buses'] = sum(root(b) == root(source) for b in buses)
        return out

    @staticmethod
    def is_open(e):
        """Blocked if some terminal is open on all conductors (cond 0) or on
        every phase conductor one by one."""
        by_term = {}
        for t, c in e.opened:
            by_term.setdefault(t, set()).add(c)
        return any(0 in cs or set(range(1, e.phases + 1)) <= cs
                   for cs in by_term.values())


def main(argv):
    args, files = list(argv), []
    while args:
        a = args.pop(0)
        if a == '--coords' and args:       # coordinates do not affect counts
            args.pop(0)
        elif not a.startswith('--coords'):
            files.append(a)
    if len(files) != 1:
        sys.exit('usage: opendss_oracle.py [--coords FILE] MASTER.dss')
    engine = Engine()
    engine.run_file(files[0])
    print(json.dumps(engine.result()))


if __name__ == '__main__':
    main(sys.argv[1:])
