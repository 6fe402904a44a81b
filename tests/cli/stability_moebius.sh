#!/usr/bin/env bash
# The stability analysis removes the rotations and, where E is Moebius invariant, the special
# conformal maps with the translations (docs/stability.md, "Removed directions"). The Willmore
# torus of the coarse path (-surface torus -surface_refine 2 -relax_refine 2 -kappa 1 -kappa_G 0,
# 14,336 vertices, at its held volume) had two negative eigenvalues (-0.0036) along the conformal
# maps x, y: after the removal
#  - it is stable: no negative mode, rotations x, y and conformal maps x, y removed, z of each not
#    (tangential, and dependent on the translations);
#  - the removal takes out 4 eigenvalues and leaves the rest: eigenvalue i with the removal lies
#    between eigenvalues i and i + 4 without it (-stability_moebius 0; interlacing, within the
#    residuals, which bound |lambda - lambda_exact|, docs/stability.md "Outputs") and equals the
#    latter to 2e-3 relative;
#  - each removed conformal map's Rayleigh quotient is below half the lowest kept eigenvalue;
#  - on 2 ranks the spectrum is the serial one within the residuals;
# and in no other case is a conformal map removed: the same mesh at -mu 0.1 removes the rotations
# only, a round sphere neither (its rotations are tangential, its conformal maps' normal parts are
# the translations'), under bending alone or with -mu 1, nor SE's cube relaxed to a sphere at 194
# vertices, whose conformal maps keep 0.018 of their norm^2 after the translations' removal (its
# discretisation's error; removed, they took its 636.03 pair out of the spectrum): its spectrum is
# the one without the removal.
set -euo pipefail
exe=${1:?usage: stability_moebius.sh ERMORPH}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cd "$tmp"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
die() { cat log; echo "FAIL: $1"; exit 1; }
"$exe" -surface torus -surface_refine 2 -relax_refine 2 -kappa 1 -kappa_G 0 -relax_quiet -mesh_out torus.fe >log 2>&1 || die "relaxing the torus"
stab() { # name ranks options...
  local name=$1 np=$2
  shift 2
  mpiexec -n "$np" "$exe" -stability_only -stability_fixed_volume -stability_view -stability_nev 12 -summary "$name.json" "$@" >"$name.log" 2>&1 || { cp "$name.log" log; die "$name"; }
}
stab on 1 -mesh_file torus.fe -kappa 1 -kappa_G 0
stab off 1 -mesh_file torus.fe -kappa 1 -kappa_G 0 -stability_moebius 0
stab par 2 -mesh_file torus.fe -kappa 1 -kappa_G 0
stab tension 1 -mesh_file torus.fe -kappa 1 -kappa_G 0 -mu 0.1
stab sphere 1 -surface sphere -surface_refine 3 -kappa 1 -kappa_G 0
stab sphere_mu 1 -surface sphere -surface_refine 3 -kappa 1 -kappa_G 0 -mu 1
data=${ERM_TEST_DATA:-$(cd "$(dirname "$0")/../data" && pwd)}
"$exe" -mesh_file "$data/se/cube.fe" -kappa 1 -kappa_G 0 -relax_refine 2 -relax_quiet -mesh_out cube.fe >log 2>&1 || die "relaxing the cube"
stab cube 1 -mesh_file cube.fe -kappa 1 -kappa_G 0
stab cube_off 1 -mesh_file cube.fe -kappa 1 -kappa_G 0 -stability_moebius 0
python3 - <<'PY'
import json, re, sys
bad = 0
def check(ok, what):
    global bad
    print(("ok   " if ok else "FAIL ") + what)
    bad += not ok
S = {k: json.load(open(k + ".json"))["stability"] for k in ("on", "off", "par", "tension", "sphere", "sphere_mu", "cube", "cube_off")}
on, off, par = S["on"], S["off"], S["par"]
check(on["negative_modes"] == 0 and on["verdict"] == "stable", "torus: %s, lowest %.10g" % (on["verdict"], on["eigenvalues"][0]))
check(off["negative_modes"] == 2 and off["eigenvalues"][0] < -1e-3, "torus without the removal: %s, lowest %.10g" % (off["verdict"], off["eigenvalues"][0]))
check((on["deflated_modes"], on["deflated_rotations"], on["deflated_conformal"]) == (7, 2, 2) and off["deflated_modes"] == 3,
      "torus: %d removed (%d rotations, %d conformal), without: %d" % (on["deflated_modes"], on["deflated_rotations"], on["deflated_conformal"], off["deflated_modes"]))
for i in range(8):
    a, b, c = on["eigenvalues"][i], off["eigenvalues"][i + 4], off["eigenvalues"][i]
    tol = on["residuals"][i] + off["residuals"][i + 4] + 1e-10 * abs(a)
    # Cauchy interlacing bounds it between eigenvalues i and i + 4 without the removal; it is the
    # latter up to the removed fields' coupling to the rest (they are not exact eigenvectors: the
    # relaxation's pins leave the torus slightly off its symmetry, up to 7e-4 relative measured)
    check(c - tol <= a <= b + tol and abs(a - b) <= tol + 2e-3 * abs(b),
          "eigenvalue %d with the removal %.12g in [%.12g, %.12g] and = eigenvalue %d without (|diff| %.2g)" % (i, a, c, b, i + 4, abs(a - b)))
rq = [float(x) for x in re.findall(r"conformal map [xyz]: represented fraction \S+, Rayleigh quotient (\S+) \(", open("on.log").read())]
check(len(rq) == 2 and all(abs(q) < 0.5 * on["eigenvalues"][0] for q in rq), "removed conformal maps' Rayleigh quotients %s against the lowest kept %.6g" % (rq, on["eigenvalues"][0]))
for i in range(8):
    a, b = on["eigenvalues"][i], par["eigenvalues"][i]
    tol = on["residuals"][i] + par["residuals"][i] + 1e-10 * abs(a)
    check(abs(a - b) <= tol, "eigenvalue %d serial %.12g, 2 ranks %.12g (|diff| %.2g <= %.2g)" % (i, a, b, abs(a - b), tol))
check(par["negative_modes"] == 0 and (par["deflated_rotations"], par["deflated_conformal"]) == (2, 2), "2 ranks: %s, %d rotations and %d conformal maps removed" % (par["verdict"], par["deflated_rotations"], par["deflated_conformal"]))
for name, rot in (("tension", 2), ("sphere", 0), ("sphere_mu", 0), ("cube", 0)):
    s = S[name]
    check(s["deflated_conformal"] == 0 and s["deflated_rotations"] == rot and s["deflated_modes"] == 3 + rot,
          "%s: %d removed (%d rotations, %d conformal)" % (name, s["deflated_modes"], s["deflated_rotations"], s["deflated_conformal"]))
c, co = S["cube"], S["cube_off"]
for i in range(10):
    a, b = c["eigenvalues"][i], co["eigenvalues"][i]
    tol = c["residuals"][i] + co["residuals"][i] + 1e-10 * abs(a)
    check(abs(a - b) <= tol, "cube: eigenvalue %d %.12g, without the removal %.12g (|diff| %.2g <= %.2g)" % (i, a, b, abs(a - b), tol))
sys.exit(1 if bad else 0)
PY
