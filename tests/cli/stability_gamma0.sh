#!/usr/bin/env bash
# The Hessian certificate of the level-0 Y-junction at Gamma = 0 (issue 14): its tubule vertices
# have no stiffness, and the bordered inertia used to fail with "0 negative pivots < 3 border
# columns" (MUMPS's scaling made the border's Schur pivots look null). With every mode computed
# (-stability_nev = all 21), the inertia's negative and marginal counts must equal the numbers of
# eigenvalues below -tol and within tol; at mu = 1 the dense count of the bordered matrix (numpy:
# 7 negative eigenvalues - 3 border columns) is 4. At mu = 0 the energy is zero and so is the
# exact Hessian: the assembled one is the rounding residue of the Gauss term's cancelling angle
# sums (eigenvalues up to 7e-11 in magnitude, of both signs, where eps rho is 2e-26), and with
# kappa_G = 0 it is exactly 0 (tolerance 0): both must be "marginal (21 modes within tol)", every
# computed eigenvalue within the tolerance (they used to be "unstable (12 / 21 negative modes)").
set -euo pipefail
exe=${1:?usage: stability_gamma0.sh ERMORPH}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for mu in 1 -1 0; do
  "$exe" -phase yjunction -phase_refine 0 -kappa 5 -kappa_G 5 -gamma 0 -mu "$mu" -stability_only -stability_nev 21 -summary "$tmp/s$mu.json" >"$tmp/log" 2>&1 || { cat "$tmp/log"; echo "FAIL: mu $mu: the certificate failed"; exit 1; }
done
"$exe" -phase yjunction -phase_refine 0 -kappa 5 -kappa_G 0 -gamma 0 -mu 0 -stability_only -stability_index -summary "$tmp/szero.json" >"$tmp/log" 2>&1 || { cat "$tmp/log"; echo "FAIL: K = 0: the certificate failed"; exit 1; }
python3 - "$tmp" <<'PY'
import json, sys
bad = 0
for mu, want in (("1", 4), ("-1", None)):
    s = json.load(open("%s/s%s.json" % (sys.argv[1], mu)))["stability"]
    ev, tol = s["eigenvalues"], s["tolerance"]
    neg, marg = sum(l < -tol for l in ev), sum(abs(l) <= tol for l in ev)
    ok = len(ev) == 21 and s["negative_modes"] == neg and s["marginal_modes"] == marg and (want is None or neg == want)
    print("mu %2s: inertia %d negative, %d marginal; eigenvalues (%d): %d below -%.2g, %d within; lowest %.10g %s" % (mu, s["negative_modes"], s["marginal_modes"], len(ev), neg, tol, marg, ev[0], "ok" if ok else "FAIL"))
    bad += not ok
for name, key in (("zero energy", "0"), ("K = 0", "zero")):
    s = json.load(open("%s/s%s.json" % (sys.argv[1], key)))["stability"]
    ev, tol = s["eigenvalues"], s["tolerance"]
    ok = s["verdict"] == "marginal (21 modes within tol)" and s["negative_modes"] == 0 and all(abs(l) <= tol for l in ev) and (key == "zero" or len(ev) == 21)
    print("%s: %s, tolerance %.3g, |eigenvalues| <= %.3g (%d) %s" % (name, s["verdict"], tol, max([abs(l) for l in ev] or [0]), len(ev), "ok" if ok else "FAIL"))
    bad += not ok
sys.exit(1 if bad else 0)
PY
