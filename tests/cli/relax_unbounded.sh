#!/bin/bash
# Energies unbounded below are reported, not looped: relax.reason "unbounded below" with a cause
# naming the term, within a bounded time (timeout 60 s; each case takes < 1 s).
#  - helicoid with free edges and line tension gamma = -1 (edges grow): cause names the line tension
#  - a bumpy flat periodic sheet with mu = -1 (wrinkling): cause names the surface tension
# Also: the same bumpy sheet with mu = +1 relaxes back to flat (area 1, bending 0).
set -u
exe=${1:?usage: relax_unbounded.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
field() { python3 -c "import json,sys;d=json.load(open('$1'));print(eval(sys.argv[1]))" "$2"; }
expect_unbounded() { # name, fragment, options...
  local name=$1 frag=$2; shift 2
  rm -f s.json
  timeout 60 "$exe" "$@" -relax_quiet -summary s.json >log 2>&1; rc=$?
  if [ $rc -ne 4 ] || [ ! -f s.json ]; then echo "FAIL $name: exit $rc (want 4, unbounded_below)"; tail -5 log; fail=1; return; fi
  reason=$(field s.json "d['relax']['reason']"); cause=$(field s.json "d['relax'].get('unbounded_cause','')")
  verdict=$(field s.json "d['relax']['verdict']")
  if [ "$reason" = "unbounded below" ] && [ "$verdict" = unbounded_below ] && [[ $cause == *"$frag"* ]]; then echo "ok   $name: $verdict: $cause"
  else echo "FAIL $name: reason '$reason', cause '$cause' (want 'unbounded below', '$frag')"; fail=1; fi
}
expect_unbounded helicoid_gamma_negative "negative line tension" -surface helicoid -surface_refine 2 -gamma -1 -kappa 0.1 -kappa_G 0
# a bumpy flat sheet: write the flat sheet as .fe, displace z by a smooth bump
timeout 20 "$exe" -surface flat -surface_refine 3 -eval_only -mesh_out flat.fe >/dev/null 2>&1
awk '/^vertices/{s=1;print;next} /^edges/{s=0} {if(s&&NF>=4){$4=0.02*sin(6.283185307*$2)*cos(6.283185307*$3)+0.01*sin(12.56637*$3)} print}' flat.fe >bumpy.fe
expect_unbounded flat_mu_negative "negative surface tension" -mesh_file bumpy.fe -mu -1 -kappa 0.01
rm -f s.json
timeout 60 "$exe" -mesh_file bumpy.fe -mu 1 -kappa 1 -relax_quiet -summary s.json >log 2>&1
if python3 -c "
import json; d=json.load(open('s.json')); e=d['energy']
ok = abs(d['area']-1) < 1e-9 and abs(e['bending']) < 1e-9
print(('ok  ' if ok else 'FAIL'), 'flat_mu_positive: bumpy sheet relaxes to area', d['area'], 'bending', e['bending'])
raise SystemExit(0 if ok else 1)"; then :; else fail=1; fi
exit $fail
