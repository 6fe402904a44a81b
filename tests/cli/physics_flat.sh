#!/usr/bin/env bash
# The renormalisation layer and the flat phase through the command line (docs/phase-diagram.md):
# a relaxed -phase flat run's free_energy_density equals f_FL(d) = [mu + U(d)] / d at d = cell_perp
# with the couplings the summary reports (bare with -renormalize none, renormalised with -scale
# cell), and kappa~ <= 0 or half-given options are refused with a message that says why.
set -euo pipefail
exe=${1:?usage: physics_flat.sh ERMORPH}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
base=(-phase flat -cell_parallel 1.5 -cell_perp 0.5 -phase_refine 1 -kappa 5 -mu -2 -B 1 -Delta 0.4 -relax_quiet)
fail=0

check_f() { # summary.json label: f from the summary against [mu + U(d)]/d from its renormalised couplings
  jq -r '[.free_energy_density, .renormalization.renormalized.mu, .renormalization.renormalized.B, .renormalization.renormalized.Delta, .cell[2]] | @tsv' "$1" |
    awk -v label="$2" '{ f=$1; mu=$2; B=$3; D=$4; d=$5; x=(D/d)^6; fa=(mu + 4*B*(x*x-x))/d; e=(f-fa)/fa; if (e<0) e=-e;
      printf "%s: free_energy_density %.15g, f_FL(d=%g) %.15g, rel. diff %.2e\n", label, f, d, fa, e; exit !(e < 1e-12) }'
}

"$exe" "${base[@]}" -renormalize none -summary "$tmp/none.json" >/dev/null
check_f "$tmp/none.json" "none" || fail=1
[ "$(jq -r .renormalization.mode "$tmp/none.json")" = none ] || { echo "FAIL: mode not none"; fail=1; }

"$exe" "${base[@]}" -renormalize consistent -scale cell -cutoff 0.05 -summary "$tmp/cons.json" >/dev/null
check_f "$tmp/cons.json" "consistent, L = cell" || fail=1
jq -e '.renormalization.active and .renormalization.scale == 1.5 and .renormalization.scale_option == "cell" and .renormalization.renormalized.kappa < .renormalization.bare.kappa and (.renormalization.B_dimensionally_inconsistent | not)' "$tmp/cons.json" >/dev/null ||
  { echo "FAIL: consistent renormalization object"; jq .renormalization "$tmp/cons.json"; fail=1; }

"$exe" "${base[@]}" -renormalize paper -scale 0.5 -cutoff 0.05 -eval_only -summary "$tmp/paper.json" >/dev/null
check_f "$tmp/paper.json" "paper, L = 0.5" || fail=1
jq -e '.renormalization.B_dimensionally_inconsistent' "$tmp/paper.json" >/dev/null || { echo "FAIL: paper not flagged"; fail=1; }

refused() { # message fragment, options...
  local want=$1; shift
  if out=$("$exe" "${base[@]}" -eval_only "$@" 2>&1); then echo "FAIL: accepted: $*"; fail=1; return; fi
  grep -qF -- "$want" <<<"$out" || { echo "FAIL: '$*' refused without '$want':"; echo "$out" | head -5; fail=1; return; }
  echo "refused as expected: $* ($want)"
}
refused "beyond the persistence length xi_kappa" -scale 1e12 -cutoff 0.05
refused "needs both -scale L and -cutoff a" -scale 3
refused "is below -cutoff" -scale 0.01 -cutoff 0.05
refused "must be a number or 'cell'" -scale big -cutoff 0.05
exit $fail
