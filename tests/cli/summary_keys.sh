#!/bin/bash
# The summary is a contract (docs/summary.md): every key that these runs write is documented there
# with a type that matches what was written (null only where the page says when), and every
# documented key is written by one of them. The runs: an evaluation; a relaxation at fixed volume
# with -stability -fluctuations hessian; an unbounded relaxation (unbounded_cause); a flat phase
# with renormalised couplings and -analytic_phases.
set -u
exe=${1:?usage: summary_keys.sh ERMORPH}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
here=$(cd "$(dirname "$0")" && pwd)
doc=$here/../../docs/summary.md
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
timeout 120 "$exe" -surface sphere -surface_refine 1 -eval_only -summary eval.json >log 2>&1
timeout 120 "$exe" -surface sphere -surface_refine 1 -volume_keep -stability -fluctuations hessian -relax_quiet -summary stab.json >>log 2>&1
timeout 120 "$exe" -surface helicoid -surface_refine 2 -gamma -1 -kappa 0.1 -kappa_G 0 -relax_quiet -summary unbounded.json >>log 2>&1
timeout 120 "$exe" -phase flat -cell_parallel 1.5 -cell_perp 0.5 -phase_refine 1 -kappa 5 -mu -2 -B 1 -Delta 0.4 -relax_quiet -renormalize consistent -scale cell -cutoff 0.05 -analytic_phases -summary flat.json >>log 2>&1
python3 - "$doc" eval.json stab.json unbounded.json flat.json <<'PY'
import json, re, sys
doc, runs = sys.argv[1], sys.argv[2:]
documented = {}
for line in open(doc):
    m = re.match(r'^\| (`[^|]*`) \| ([^|]*) \|[^|]*\| ([^|]*) \|$', line)
    if not m: continue
    typ, text = m.group(2).strip(), m.group(3)
    for key in re.findall(r'`([^`]+)`', m.group(1)):
        documented[key] = (typ, 'null' in text)
def kind(v):
    if v is None: return 'null'
    if isinstance(v, bool): return 'bool'
    if isinstance(v, (int, float)): return 'int' if float(v).is_integer() else 'number'
    return {str: 'string', dict: 'object', list: 'array'}[type(v)]
def fits(doctype, k):
    if doctype.startswith('array'): return k == 'array'
    if doctype == 'number': return k in ('int', 'number')
    return k == doctype
seen, fail = set(), 0
def walk(o, path, run):
    global fail
    for k, v in (o.items() if isinstance(o, dict) else []):
        p = (path + '.' if path else '') + k
        if path == 'options': p = 'options.*'
        seen.add(p)
        if p not in documented:
            print(f'FAIL {run}: key {p} is not documented in docs/summary.md'); fail = 1; continue
        typ, nullable = documented[p]
        kv = kind(v)
        if kv == 'null' and not nullable:
            print(f'FAIL {run}: {p} is null, and docs/summary.md does not say when'); fail = 1
        elif kv != 'null' and not fits(typ, kv):
            print(f'FAIL {run}: {p} is {kv}, documented as {typ}'); fail = 1
        if isinstance(v, dict) and p != 'options.*': walk(v, p, run)
        if isinstance(v, list):
            seen.add(p + '[]')
            for x in v:
                if kind(x) != 'null' and not fits(documented.get(p + '[]', ('number', 0))[0], kind(x)):
                    print(f'FAIL {run}: an element of {p} is {kind(x)}'); fail = 1
                if isinstance(x, dict): walk(x, p + '[]', run)
for r in runs:
    try: d = json.load(open(r))
    except Exception as e:
        print(f'FAIL {r}: no summary ({e})'); fail = 1; continue
    walk(d, '', r)
for k in sorted(set(documented) - seen):
    print(f'FAIL docs/summary.md documents {k}, which no run wrote'); fail = 1
print(('ok  ' if not fail else 'FAIL'), f'{len(seen)} keys written by {len(runs)} runs, {len(documented)} documented')
raise SystemExit(fail)
PY
