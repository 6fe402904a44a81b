/* The paper's protocol (docs/phase-diagram.md, "The paper's protocol"; MODEL.md "The paper's
   protocol: pinned lengths"): each phase's free energy per volume with its lengths pinned as the
   paper pins them, in units of xi_kappa (kT = 1), and the options of each phase's pinned mesh (for
   the Hessian certificate of every row, and the f of the yjunction and saddle phases). */
#include <ermorph.h>
#include <math.h>
#include "physicsimpl.h"

/* Schwarz P in a cubic cell of edge lambda: area / lambda^2 (MODEL.md reference value). */
#define ERM_SCHWARZ_P_AREA 2.345102884

PetscErrorCode ErmPaperModelSetFromOptions(MPI_Comm comm, ErmPaperModel *m)
{
  PetscBool set;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(m, sizeof(*m)));
  m->bare.kappa = 5, m->bare.B = 0, m->bare.Delta = 0.1;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa", &m->bare.kappa, NULL));
  m->bare.kappa_G = m->bare.kappa;
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-kappa_G", &m->bare.kappa_G, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-B", &m->bare.B, NULL));
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-tubule_gamma", &m->Gamma, &m->Gamma_set));
  m->a                = PetscExpReal(-4.0 * PETSC_PI * m->bare.kappa / 3.0); /* xi_kappa = a exp(4 pi kappa0 / 3) = 1 */
  m->alpha            = 1;
  m->droplet_spacing  = 1;
  m->nematic_spacing  = 1;
  m->cell             = 1;
  m->droplet_entropy  = 1;
  m->junction_entropy = 1;
  m->y_patch          = 0.2;
  m->saddle_patch     = 0.15;
  m->relax_cycles     = 4;
  m->certify          = PETSC_TRUE;
  PetscOptionsBegin(comm, NULL, "Phase diagram, paper protocol: lengths pinned as the paper pins them, in units of xi_kappa (docs/phase-diagram.md)", "ErmPaperModel");
  PetscCall(PetscOptionsReal("-diagram_cutoff", "Paper protocol: the cut-off a in units of xi_kappa (default exp(-4 pi kappa/3), from xi_kappa = a exp(4 pi kappa0/3)); the sponge sits at lambda = a", "ErmPaperModel", m->a, &m->a, NULL));
  m->scale = m->a;
  PetscCall(PetscOptionsReal("-diagram_scale", "Paper protocol: the scale L of the logarithmic renormalisation of kappa, kappa_G, mu (default a: none; Delta~ and B~ always apply)", "ErmPaperModel", m->scale, &m->scale, NULL));
  PetscCall(PetscOptionsReal("-diagram_helicoid_spacing", "Paper protocol: LH lattice spacing alpha (the paper saturates alpha >= xi_kappa)", "ErmPaperModel", m->alpha, &m->alpha, NULL));
  PetscCall(PetscOptionsReal("-diagram_droplet_spacing", "Paper protocol: droplet lattice spacing (the paper: of the order of xi_kappa)", "ErmPaperModel", m->droplet_spacing, &m->droplet_spacing, NULL));
  PetscCall(PetscOptionsReal("-diagram_nematic_spacing", "Paper protocol: hexagonal spacing of the tubule nematic (the paper gives none)", "ErmPaperModel", m->nematic_spacing, &m->nematic_spacing, NULL));
  PetscCall(PetscOptionsReal("-diagram_junction_cell", "Paper protocol: cell edge of the yjunction and saddle meshes (MODEL.md: xi_kappa)", "ErmPaperModel", m->cell, &m->cell, NULL));
  PetscCall(PetscOptionsReal("-diagram_droplet_entropy", "Paper protocol: factor of the droplet's entropy term -ln(xi_kappa/xi_mu) per droplet (the paper's: 1)", "ErmPaperModel", m->droplet_entropy, &m->droplet_entropy, NULL));
  PetscCall(PetscOptionsReal("-diagram_junction_entropy", "Paper protocol: c_j in the junctions' translational entropy -c_j ln(cell/patch) per patch (0: none)", "ErmPaperModel", m->junction_entropy, &m->junction_entropy, NULL));
  PetscCall(PetscOptionsReal("-diagram_yjunction_patch", "Paper protocol: yjunction patch side, in units of the cell", "ErmPaperModel", m->y_patch, &m->y_patch, NULL));
  PetscCall(PetscOptionsReal("-diagram_saddle_patch", "Paper protocol: saddle patch half-diagonal, in units of the cell", "ErmPaperModel", m->saddle_patch, &m->saddle_patch, NULL));
  PetscCall(PetscOptionsInt("-diagram_relax_cycles", "Paper protocol: relaxation cycles of each pinned mesh (unless -relax_cycles is given)", "ErmPaperModel", m->relax_cycles, &m->relax_cycles, NULL));
  PetscCall(PetscOptionsBool("-diagram_certify", "Paper protocol: relax and certify each phase's pinned mesh at every point (the stability columns)", "ErmPaperModel", m->certify, &m->certify, NULL));
  PetscOptionsEnd();
  PetscCall(PetscOptionsGetReal(NULL, NULL, "-sponge_c", &m->sponge_c, &set));
  PetscCheck(m->a > 0 && m->a < 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_cutoff %g: the cut-off must be in (0, 1) in units of xi_kappa", (double)m->a);
  PetscCheck(m->scale >= m->a && m->scale < 1, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_scale %g must be in [a, xi_kappa) = [%g, 1): at L = xi_kappa, kappa~ = 0", (double)m->scale, (double)m->a);
  PetscCheck(m->alpha > 0 && m->droplet_spacing > 0 && m->nematic_spacing > 0 && m->cell > 0, comm, PETSC_ERR_ARG_OUTOFRANGE, "the pinned spacings must be > 0");
  PetscCheck(m->y_patch > 0 && m->y_patch < 0.5 && m->saddle_patch > 0 && m->saddle_patch < 0.25, comm, PETSC_ERR_ARG_OUTOFRANGE, "-diagram_yjunction_patch must be in (0, 0.5), -diagram_saddle_patch in (0, 0.25)");
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* kappa~, kappa_G~, mu~ at L = -diagram_scale; Delta~ = a + 1/sqrt(kappa~ |mu~|), B~ consistent.
   mu = 0: xi_l is infinite, returns PETSC_FALSE (no steric length). */
PetscErrorCode ErmPaperCouplings(MPI_Comm comm, const ErmPaperModel *m, PetscReal mu, ErmCouplings *c, PetscBool *has_xi_l)
{
  ErmCouplings b = m->bare;

  PetscFunctionBeginUser;
  b.mu      = mu;
  *has_xi_l = (PetscBool)(mu != 0);
  PetscCall(ErmRenormalize(comm, ERM_RENORMALIZE_CONSISTENT, m->a, m->scale, &b, c));
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscReal ErmHelicoidAreaPrimitive(PetscReal v, PetscReal c) { return PETSC_PI * (v * PetscSqrtReal(v * v + c * c) + c * c * PetscAsinhReal(v / c)); }

/* F per cell of 2 + 2 helicoids (MODEL.md reference values), one pitch 2 pi c, core r, each owning
   the equal-area disc R = alpha / sqrt(pi) of its alpha x alpha square; Int K from Gauss-Bonnet
   (chi = -4, each helical edge turns by -2 pi r / sqrt(r^2 + c^2)). U: self-avoidance per area. */
static PetscReal ErmHelicoidCellEnergy(const ErmCouplings *c, PetscReal gamma, PetscReal alpha, PetscReal cc, PetscReal U, PetscReal r)
{
  PetscReal R = alpha / PetscSqrtReal(PETSC_PI), s = PetscSqrtReal(r * r + cc * cc);
  PetscReal A = 4 * (ErmHelicoidAreaPrimitive(R, cc) - ErmHelicoidAreaPrimitive(r, cc));
  return (c->mu + U) * A + gamma * 4 * 2 * PETSC_PI * s + c->kappa_G * (-8 * PETSC_PI + 8 * PETSC_PI * r / s);
}

/* The edge balance mu = gamma r/(r^2+c^2) + kappa_G c^2/(r^2+c^2)^2 (MODEL.md), as a residual */
static PetscReal ErmEdgeBalance(const ErmCouplings *c, PetscReal gamma, PetscReal cc, PetscReal r)
{
  PetscReal s = r * r + cc * cc;
  return gamma * r / s + c->kappa_G * cc * cc / (s * s) - c->mu;
}

static PetscReal ErmLJ(const ErmCouplings *c, PetscReal d)
{
  PetscReal x = PetscPowReal(c->Delta / d, 6);
  return 4 * c->B * (x * x - x);
}

#define ERM_NBALANCE 2000

/* LH: alpha pinned, pitch = xi_l, r the root of the edge balance in (0, alpha/2) with the lowest F */
static PetscErrorCode ErmPaperHelicoid(const ErmPaperModel *m, const ErmCouplings *c, PetscReal gamma, ErmPaperValue *v)
{
  PetscReal P = 1 / PetscSqrtReal(c->kappa * PetscAbsReal(c->mu)), cc = P / (2 * PETSC_PI), U = ErmLJ(c, P), rmax = m->alpha / 2, rmin = 1e-6 * cc;
  PetscReal best = PETSC_MAX_REAL, rbest = 0, prev = 0, rprev = 0;

  PetscFunctionBeginUser;
  for (PetscInt i = 0; i < ERM_NBALANCE; i++) {
    PetscReal r = rmin * PetscPowReal(rmax / rmin, (PetscReal)i / (ERM_NBALANCE - 1)), g = ErmEdgeBalance(c, gamma, cc, r);
    if (i > 0 && (g == 0 || (g > 0) != (prev > 0))) {
      PetscReal lo = rprev, hi = r, glo = prev, F;
      for (int it = 0; it < 200 && hi - lo > 4 * PETSC_MACHINE_EPSILON * hi; it++) {
        PetscReal mid = 0.5 * (lo + hi), gm = ErmEdgeBalance(c, gamma, cc, mid);
        if ((gm > 0) == (glo > 0)) lo = mid, glo = gm;
        else hi = mid;
      }
      F = ErmHelicoidCellEnergy(c, gamma, m->alpha, cc, U, 0.5 * (lo + hi));
      if (F < best) best = F, rbest = 0.5 * (lo + hi);
    }
    prev = g, rprev = r;
  }
  v->mesh[0] = P;
  if (best == PETSC_MAX_REAL) {
    PetscCall(PetscStrncpy(v->status, "no_edge_balance", sizeof(v->status)));
    PetscFunctionReturn(PETSC_SUCCESS);
  }
  v->defined = PETSC_TRUE;
  v->f       = best / (4 * m->alpha * m->alpha * P);
  v->lattice = rbest; /* the core radius: the length the balance sets */
  v->mesh[1] = rbest;
  PetscCall(PetscStrncpy(v->status, "edge_balance", sizeof(v->status)));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ErmPaperAnalytic(MPI_Comm comm, const ErmPaperModel *m, const char phase[], PetscReal mu, PetscReal gamma, ErmPaperValue *v)
{
  ErmCouplings c;
  PetscBool    xil;

  PetscFunctionBeginUser;
  PetscCall(PetscMemzero(v, sizeof(*v)));
  PetscCall(ErmPaperCouplings(comm, m, mu, &c, &xil));
  v->c = c;
  if (!strcmp(phase, "flat")) {
    ErmPhaseMinimum pm;
    v->defined = PETSC_TRUE;
    if (!xil) { /* mu = 0: Delta~ and the steric spacing are infinite; f -> 0 as the layers unbind */
      v->f = 0, v->lattice = NAN;
      PetscCall(PetscStrncpy(v->status, "unbound_upper_bound", sizeof(v->status)));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    PetscCall(ErmFlatMinimize(comm, &c, m->a, 1000, &pm));
    v->f = pm.f, v->lattice = pm.x, v->mesh[0] = pm.x;
    PetscCall(PetscStrncpy(v->status, pm.at_lower ? "collapse_lower_bound" : pm.at_upper ? "unbound_upper_bound" : "interior", sizeof(v->status)));
  } else if (!strcmp(phase, "helicoid")) {
    if (!xil) PetscCall(PetscStrncpy(v->status, "no_terraces", sizeof(v->status)));
    else PetscCall(ErmPaperHelicoid(m, &c, gamma, v));
  } else if (!strcmp(phase, "sponge")) {
    v->defined = PETSC_TRUE;
    v->lattice = m->a;
    v->f       = (ERM_SCHWARZ_P_AREA * c.mu * m->a * m->a - 8 * PETSC_PI * c.kappa_G + m->sponge_c) / (m->a * m->a * m->a);
    PetscCall(PetscStrncpy(v->status, "at_cutoff", sizeof(v->status)));
  } else if (!strcmp(phase, "droplet")) {
    PetscReal xi, l = m->droplet_spacing;
    if (c.mu <= 0) {
      PetscCall(PetscStrncpy(v->status, "no_droplet_mu_nonpositive", sizeof(v->status)));
      PetscFunctionReturn(PETSC_SUCCESS);
    }
    xi         = 1 / PetscSqrtReal(4 * PETSC_PI * c.mu);
    v->defined = PETSC_TRUE;
    v->lattice = xi;
    v->mesh[0] = xi;
    /* one sphere per cell: 4 pi xi^2 mu + 8 pi kappa + 4 pi kappa_G - ln(xi_kappa/xi_mu) */
    v->f = (4 * PETSC_PI * xi * xi * c.mu + 8 * PETSC_PI * c.kappa + 4 * PETSC_PI * c.kappa_G - m->droplet_entropy * PetscLogReal(1 / xi)) / (l * l * l);
    PetscCall(PetscStrncpy(v->status, 2 * xi < l ? "pinned" : "pinned_overlapping", sizeof(v->status)));
  } else if (!strcmp(phase, "nematic")) {
    PetscReal G = m->Gamma_set ? m->Gamma : 2 * gamma, s = m->nematic_spacing;
    v->defined = PETSC_TRUE;
    v->lattice = s;
    v->f       = G * 2 / (PetscSqrtReal(3.0) * s * s);
    PetscCall(PetscStrncpy(v->status, "pinned", sizeof(v->status)));
  } else if (!strcmp(phase, "yjunction") || !strcmp(phase, "saddle")) {
    v->lattice = m->cell;
    PetscCall(PetscStrncpy(v->status, "mesh", sizeof(v->status)));
  } else SETERRQ(comm, PETSC_ERR_ARG_UNKNOWN_TYPE, "paper protocol: unknown phase %s", phase);
  PetscFunctionReturn(PETSC_SUCCESS);
}

static PetscErrorCode ErmOptSetReal(PetscOptions opt, const char name[], PetscReal x)
{
  char v[64];

  PetscFunctionBeginUser;
  PetscCall(PetscSNPrintf(v, sizeof(v), "%.17g", (double)x));
  PetscCall(PetscOptionsSetValue(opt, name, v));
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The pinned mesh of phase at this point into opt (the point's couplings, renormalisation off:
   they are renormalised already); PETSC_FALSE when the phase has no pinned mesh here. */
PetscErrorCode ErmPaperMeshOptions(const ErmPaperModel *m, const char phase[], PetscReal gamma, const ErmPaperValue *v, PetscOptions opt, PetscBool *has)
{
  const ErmCouplings *c = &v->c;

  PetscFunctionBeginUser;
  *has = PETSC_TRUE;
  PetscCall(PetscOptionsSetValue(opt, "-phase", phase));
  PetscCall(PetscOptionsSetValue(opt, "-renormalize", "none"));
  PetscCall(ErmOptSetReal(opt, "-kappa", c->kappa));
  PetscCall(ErmOptSetReal(opt, "-kappa_G", c->kappa_G));
  PetscCall(ErmOptSetReal(opt, "-mu", c->mu));
  PetscCall(ErmOptSetReal(opt, "-gamma", gamma));
  PetscCall(ErmOptSetReal(opt, "-B", c->B));
  if (c->mu != 0) PetscCall(ErmOptSetReal(opt, "-Delta", c->Delta));
  else PetscCall(PetscOptionsSetValue(opt, "-B", "0")); /* no steric length at mu = 0 */
  if (!strcmp(phase, "flat")) {
    *has = (PetscBool)(v->defined && !strcmp(v->status, "interior"));
    PetscCall(PetscOptionsSetValue(opt, "-cell_parallel", "1"));
    if (*has) PetscCall(ErmOptSetReal(opt, "-cell_perp", v->mesh[0]));
  } else if (!strcmp(phase, "helicoid")) {
    *has = v->defined;
    PetscCall(ErmOptSetReal(opt, "-helicoid_spacing", m->alpha));
    PetscCall(ErmOptSetReal(opt, "-helicoid_pitch", v->mesh[0]));
    PetscCall(ErmOptSetReal(opt, "-helicoid_core", v->mesh[1]));
  } else if (!strcmp(phase, "sponge")) {
    PetscCall(ErmOptSetReal(opt, "-cell_size", m->a));
    PetscCall(PetscOptionsSetValue(opt, "-volume_fraction", "0.5"));
    /* the same energy as every other phase's mesh, self-avoidance included: at lambda = a << Delta~
       the walls are in contact (delta < 1e-3 Delta~), which the row's verdict then says */
  } else if (!strcmp(phase, "droplet")) {
    *has = (PetscBool)(v->defined && !strcmp(v->status, "pinned"));
    PetscCall(ErmOptSetReal(opt, "-cell_size", m->droplet_spacing));
    PetscCall(ErmOptSetReal(opt, "-droplet_radius", v->mesh[0]));
    PetscCall(PetscOptionsSetValue(opt, "-volume_keep", NULL));
  } else if (!strcmp(phase, "nematic")) {
    PetscCall(ErmOptSetReal(opt, "-nematic_spacing", m->nematic_spacing));
    PetscCall(ErmOptSetReal(opt, "-nematic_length", m->nematic_spacing));
  } else if (!strcmp(phase, "yjunction")) {
    PetscCall(ErmOptSetReal(opt, "-cell_size", m->cell));
    PetscCall(ErmOptSetReal(opt, "-patch_size", m->y_patch * m->cell));
  } else if (!strcmp(phase, "saddle")) {
    char v3[128];
    PetscCall(PetscSNPrintf(v3, sizeof(v3), "%.17g,%.17g,%.17g", (double)m->cell, (double)m->cell, (double)m->cell));
    PetscCall(PetscOptionsSetValue(opt, "-cell_size", v3));
    PetscCall(ErmOptSetReal(opt, "-patch_size", m->saddle_patch * m->cell));
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

/* The junctions' translational entropy per cell (Tlusty-Safran; the constant is ours): -c_j ln(cell
   / patch) per patch, the droplet's form with the patch as the particle. */
PetscReal ErmPaperJunctionEntropy(const ErmPaperModel *m, const char phase[])
{
  PetscBool y = (PetscBool)!strcmp(phase, "yjunction");
  PetscReal np = y ? 2 : 4, size = y ? m->y_patch : m->saddle_patch;
  return -m->junction_entropy * np * PetscLogReal(1 / size);
}
