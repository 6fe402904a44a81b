#!/usr/bin/env python3
"""Independent computation of the paper protocol's analytic free energy densities
(docs/phase-diagram.md, "The paper's protocol"), kT = 1, lengths in units of xi_kappa.

Written from MODEL.md and the paper, not from the C code: the flat minimum by a dense scan plus
golden section (not the closed form or the bisection of src/physics), the edge balance by a
scan of dF/dr = 0 of the per-cell helicoid free energy (not of the balance formula).

usage: paper_protocol.py X MU [kappa kappa_G a B0 sponge_c]  -> one line per analytic phase:
       phase f status
"""
import math
import sys


def couplings(mu, kappa, kappa_G, a, B0):
    """Delta~, B~ (consistent mode) at L = a: no logarithmic running, only the steric terms."""
    if mu == 0:
        return None
    D = a + 1 / math.sqrt(kappa * abs(mu))
    df = 2 ** (1 / 6) * D - a
    B = B0 + 2 ** (1 / 3) * math.pi ** 2 * D * D / (512 * kappa * df ** 4)
    return D, B


def golden(f, lo, hi, it=200):
    g = (math.sqrt(5) - 1) / 2
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(it):
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = f(x2)
    return 0.5 * (lo + hi)


def flat(mu, kappa, a, B0):
    c = couplings(mu, kappa, 0, a, B0)
    if c is None:
        return 0.0, "unbound_upper_bound"
    D, B = c

    def f(d):
        x = (D / d) ** 6
        return (mu + 4 * B * (x * x - x)) / d

    lo, hi, n = a, 1000.0, 20000
    ds = [lo * (hi / lo) ** (i / (n - 1)) for i in range(n)]
    fs = [f(d) for d in ds]
    i = min(range(n), key=lambda k: fs[k])
    if i == n - 1:
        return f(hi), "unbound_upper_bound"
    if i == 0:
        return f(lo), "collapse_lower_bound"
    d = golden(f, ds[i - 1], ds[i + 1])
    return f(d), "interior"


def helicoid(mu, gamma, kappa, kappa_G, a, B0, alpha=1.0):
    c0 = couplings(mu, kappa, kappa_G, a, B0)
    if c0 is None:
        return None, "no_terraces"
    D, B = c0
    P = 1 / math.sqrt(kappa * abs(mu))  # pitch = terrace spacing xi_l
    c = P / (2 * math.pi)
    R = alpha / math.sqrt(math.pi)  # each axis owns an alpha x alpha square: equal-area disc
    U = 4 * B * ((D / P) ** 12 - (D / P) ** 6)

    def area(r):  # one helicoid, one turn, from r to R
        def prim(v):
            return math.pi * (v * math.sqrt(v * v + c * c) + c * c * math.asinh(v / c))
        return prim(R) - prim(r)

    def F(r):  # 4 helicoids per cell 2 alpha x 2 alpha x P
        s = math.sqrt(r * r + c * c)
        gauss = kappa_G * (-8 * math.pi + 8 * math.pi * r / s)
        return (mu + U) * 4 * area(r) + gamma * 4 * 2 * math.pi * s + gauss, mu * 4 * area(r) + gamma * 4 * 2 * math.pi * s + gauss

    def dF(r, h=1e-7):
        return (F(r * (1 + h))[1] - F(r * (1 - h))[1]) / (2 * h * r)

    # stationary points of F(r) without U (the paper's balance ignores self-avoidance)
    rmax = alpha / 2
    n = 4000
    rs = [1e-6 * c * (rmax / (1e-6 * c)) ** (i / (n - 1)) for i in range(n)]
    ds = [dF(r) for r in rs]
    roots = []
    for i in range(n - 1):
        if ds[i] == 0 or ds[i] * ds[i + 1] < 0:
            lo, hi = rs[i], rs[i + 1]
            for _ in range(200):
                m = 0.5 * (lo + hi)
                if dF(lo) * dF(m) <= 0:
                    hi = m
                else:
                    lo = m
            roots.append(0.5 * (lo + hi))
    if not roots:
        return None, "no_edge_balance"
    best = min(roots, key=lambda r: F(r)[0])
    V = 4 * alpha * alpha * P
    return F(best)[0] / V, "edge_balance_r=%.6g" % best


def sponge(mu, kappa_G, a, csp):
    A = 2.345102884
    return (A * mu * a * a - 8 * math.pi * kappa_G + csp) / a ** 3, "cutoff"


def droplet(mu, kappa, kappa_G):
    if mu <= 0:
        return None, "no_droplet"
    xi = 1 / math.sqrt(4 * math.pi * mu)
    F = 4 * math.pi * xi * xi * mu + 8 * math.pi * kappa + 4 * math.pi * kappa_G - math.log(1 / xi)
    return F, "pinned"


def nematic(gamma):
    return 2 * (2 * gamma) / math.sqrt(3), "pinned"


def main():
    x, mu = float(sys.argv[1]), float(sys.argv[2])
    rest = [float(v) for v in sys.argv[3:]]
    kappa, kappa_G, a, B0, csp = (rest + [5, 5, math.exp(-4 * math.pi * 5 / 3), 0, 0][len(rest):])[:5]
    if len(rest) < 3:
        a = math.exp(-4 * math.pi * kappa / 3)
    gamma = -math.log(x)
    for name, (f, st) in [("flat", flat(mu, kappa, a, B0)), ("helicoid", helicoid(mu, gamma, kappa, kappa_G, a, B0)),
                          ("sponge", sponge(mu, kappa_G, a, csp)), ("droplet", droplet(mu, kappa, kappa_G)), ("nematic", nematic(gamma))]:
        print(name, "" if f is None else "%.17g" % f, st)


if __name__ == "__main__":
    main()
