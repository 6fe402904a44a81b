#!/usr/bin/env bash
# Sponge (docs/phase-diagram.md): a relaxed -phase sponge run (lambda = 2, level 2, kappa =
# kappa_G = 5, mu = 0.1, bare couplings) against f_SP = [2.345102884 mu lambda^2 - 8 pi kappa_G
# + c] / lambda^3 with c = 0: the Gaussian term is -8 pi kappa_G to round-off, the difference is
# the discretisation (residual discrete bending and area excess), measured 0.4%; and the UV
# runaway (kappa_G > 0) is reported by -analytic_phases as a message and a summary key.
set -euo pipefail
exe=${1:?usage: physics_sponge.sh ERMORPH}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail=0
out=$("$exe" -phase sponge -cell_size 2 -phase_refine 2 -kappa 5 -kappa_G 5 -mu 0.1 -volume_fraction 0.5 -relax_cycles 10 -relax_quiet -analytic_phases -summary "$tmp/s.json")
jq -r '[.free_energy_density, .energy.gauss, .energy.bending, .area, .cell[0]] | @tsv' "$tmp/s.json" |
  awk '{ f=$1; g=$2; b=$3; A=$4; l=$5; pi=atan2(0,-1); fsp=(2.345102884*0.1*l*l - 8*pi*5)/(l^3);
    eg=(g+8*pi*5)/(8*pi*5); if (eg<0) eg=-eg; e=(f-fsp)/fsp; if (e<0) e=-e;
    printf "lambda %g: f (relaxed) %.10g, f_SP %.10g, rel. diff %.2e; area/lambda^2 %.6f; bending %.4g; gauss rel. err %.1e\n", l, f, fsp, e, A/(l*l), b, eg;
    exit !(e < 0.01 && eg < 1e-12) }' || fail=1
grep -q "UV runaway" <<<"$out" || { echo "FAIL: no runaway message"; fail=1; }
jq -e '.analytic_phases.sponge_uv_runaway and .analytic_phases.sponge.at_lower_bound and (.analytic_phases.flat.f | type == "number")' "$tmp/s.json" >/dev/null ||
  { echo "FAIL: analytic_phases keys"; jq .analytic_phases "$tmp/s.json"; fail=1; }
exit $fail
