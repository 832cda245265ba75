/* The QP of one Gauss-Newton SQP iteration of the NMPC (mpc_pkg/ocp.py), solved with HPIPM's
 * OCP interface directly: a persistent workspace (no allocation per solve) and HPIPM's native
 * soft constraints, so the slacks cost no Riccati dimensions (CasADi's hpipm interface needs them
 * as extra controls and general rows).
 *
 * Frames and units as in ocp.py: NED / FRD, SI. The QP is in the step (dx, ddu) around the
 * iterate (x, du) with x_0 = the measured state, so stage 0 has no state (nx_0 = 0):
 *   min  sum_k>=1 (x_k + dx_k - xref_k)' Q (x_k + dx_k - xref_k) + sum_k (du_k + ddu_k)' R (...)
 *        + sum (w_lin s + w_quad s^2) over every soft row's slack s >= 0
 *   s.t. dx_k+1 = A_k dx_k + B_k ddu_k + F(x_k, du_k) - x_k+1
 *        |du_k + ddu_k| <= du_max, |phi|, |theta| <= euler_max                    (hard)
 *        |p - p_ref| <= e_max + s, |v| <= v_max + s, |omega| <= omega_max + s      (soft, per row)
 *        dist_j + n_j' dp >= d_safe - s_j for the obstacle points o_j              (soft)
 * with dist_j = sqrt(||p - o_j||^2 + eps) and n_j its gradient at the iterate.
 * Compiled at run time against CasADi's bundled hpipm/blasfeo (mpc_pkg/hpipm_qp.py). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "hpipm_d_ocp_qp.h"
#include "hpipm_d_ocp_qp_dim.h"
#include "hpipm_d_ocp_qp_ipm.h"
#include "hpipm_d_ocp_qp_sol.h"

/* NX, NU, NBX, NSBX, MAX_OBS, DIST_EPS, BIG, COST_SCALE, IDXBX, IDXBX_SOFT, IDX_*: generated
 * from mpc_pkg/ocp.py at build time (ocp.layout_header), so the layout cannot drift. BIG is
 * also the obstacle rows' upper bound (masking it gives NaN with soft rows in this HPIPM). */
#include "nmpc_qp_layout.h"

struct nmpc_qp {
    int n, nobs, ns;
    int warm_start;     /* use the previous QP's multipliers */
    double warm_mu;     /* > 0: each pair starts at lam t >= warm_mu (HPIPM hot start); 0: HPIPM's
                           own warm start (warm_start = 2: lam, t >= 0.1 each) */
    double warm_t_min;  /* with warm_mu > 0: t >= this at the start [same units as the row] */
    int have_solution;  /* the last solve succeeded: its multipliers are a warm start */
    double q[NX], r[NU];
    double du_max, e_max, v_max, omega_max, euler_max, d_safe;
    struct d_ocp_qp_dim dim;
    struct d_ocp_qp qp;
    struct d_ocp_qp_sol sol;
    struct d_ocp_qp_ipm_arg arg;
    struct d_ocp_qp_ipm_ws ws;
    void *mem[5];
};

static void *aligned(hpipm_size_t size)
{
    void *ptr = NULL;
    if (posix_memalign(&ptr, 64, size ? size : 64) != 0)
        return NULL;
    memset(ptr, 0, size);
    return ptr;
}

void nmpc_qp_free(struct nmpc_qp *h)
{
    if (!h)
        return;
    for (int i = 0; i < 5; i++)
        free(h->mem[i]);
    free(h);
}

/* Stage sizes: stage 0 has only du (x_0 is fixed); 1..N-1 x, du and the soft rows; N no du. */
static void set_dims(struct nmpc_qp *h)
{
    for (int k = 0; k <= h->n; k++) {
        int first = k == 0, last = k == h->n;
        d_ocp_qp_dim_set_nx(k, first ? 0 : NX, &h->dim);
        d_ocp_qp_dim_set_nu(k, last ? 0 : NU, &h->dim);
        d_ocp_qp_dim_set_nbu(k, last ? 0 : NU, &h->dim);
        d_ocp_qp_dim_set_nbx(k, first ? 0 : NBX, &h->dim);
        d_ocp_qp_dim_set_ng(k, first ? 0 : h->nobs, &h->dim);
        d_ocp_qp_dim_set_ns(k, first ? 0 : h->ns, &h->dim);
    }
}

/* The data that stays the same from solve to solve: Hessian, box indices, slack set-up. */
static void set_constant_data(struct nmpc_qp *h, double w_lin, double w_quad)
{
    double hq[NX * NX] = {0}, hr[NU * NU] = {0};     /* S = 0: the memory starts zeroed */
    double ones[NU + NBX + MAX_OBS + NSBX + MAX_OBS], zeros[NSBX + MAX_OBS] = {0};
    double zl[NSBX + MAX_OBS], zq[NSBX + MAX_OBS], ug[MAX_OBS];
    int idxbu[NU], idxs_rev[NU + NBX + MAX_OBS];
    for (int i = 0; i < NX; i++)
        hq[i * NX + i] = COST_SCALE * h->q[i];   /* HPIPM's cost is 1/2 x'Hx: H = 2 Q */
    for (int i = 0; i < NU; i++) {
        hr[i * NU + i] = COST_SCALE * h->r[i];
        idxbu[i] = i;
    }
    for (int i = 0; i < (int)(sizeof(ones) / sizeof(ones[0])); i++)
        ones[i] = 1.0;
    for (int i = 0; i < h->ns; i++) {
        zl[i] = w_lin;
        zq[i] = COST_SCALE * w_quad;
    }
    for (int j = 0; j < h->nobs; j++)
        ug[j] = BIG;
    /* constraint order within a stage: [box du (NU), box x (NBX), obstacle rows (nobs)] */
    for (int i = 0; i < NU + NBX + h->nobs; i++)
        idxs_rev[i] = -1;
    for (int i = 0, s_i = 0; i < NBX; i++)
        if (IDXBX_SOFT[i])
            idxs_rev[NU + i] = s_i++;          /* soft p, v, omega: slacks 0..NSBX-1 */
    for (int j = 0; j < h->nobs; j++)
        idxs_rev[NU + NBX + j] = NSBX + j;     /* soft obstacle rows: slacks 9.. */
    for (int k = 0; k <= h->n; k++) {
        int first = k == 0, last = k == h->n;
        if (!last) {
            d_ocp_qp_set_R(k, hr, &h->qp);
            d_ocp_qp_set_idxbu(k, idxbu, &h->qp);
            d_ocp_qp_set_lbu_mask(k, ones, &h->qp);
            d_ocp_qp_set_ubu_mask(k, ones, &h->qp);
        }
        if (first)
            continue;
        d_ocp_qp_set_Q(k, hq, &h->qp);
        d_ocp_qp_set_idxbx(k, (int *)IDXBX, &h->qp);
        d_ocp_qp_set_lbx_mask(k, ones, &h->qp);
        d_ocp_qp_set_ubx_mask(k, ones, &h->qp);
        d_ocp_qp_set_lg_mask(k, ones, &h->qp);
        d_ocp_qp_set_ug_mask(k, ones, &h->qp);
        if (h->nobs)
            d_ocp_qp_set_ug(k, ug, &h->qp);
        /* idxs_rev covers [du, x, g] of this stage; for the last stage (no du) shift it */
        d_ocp_qp_set_idxs_rev(k, last ? idxs_rev + NU : idxs_rev, &h->qp);
        d_ocp_qp_set_Zl(k, zq, &h->qp);
        d_ocp_qp_set_Zu(k, zq, &h->qp);
        d_ocp_qp_set_zl(k, zl, &h->qp);
        d_ocp_qp_set_zu(k, zl, &h->qp);
        d_ocp_qp_set_lls(k, zeros, &h->qp);
        d_ocp_qp_set_lus(k, zeros, &h->qp);
        d_ocp_qp_set_lls_mask(k, ones, &h->qp);
        d_ocp_qp_set_lus_mask(k, ones, &h->qp);
    }
}

/* bounds: du_max, e_max, v_max, omega_max, euler_max, d_safe. ipm: mu0, tolerance.
 * mode: enum hpipm_mode. warm_start: start each IPM from the previous QP's multipliers (the
 * previous SQP iteration's or control step's: the active set changes little) and a zero step.
 * warm: {warm_mu, warm_t_min} of the warm start (see warm_start_duals).
 * Returns NULL on bad sizes or out of memory. */
struct nmpc_qp *nmpc_qp_create(int n, int nobs, const double *q, const double *r,
                               const double *bounds, double w_lin, double w_quad, int mode,
                               int iter_max, double mu0, double tol, int warm_start,
                               const double *warm)
{
    if (n < 1 || nobs < 0 || nobs > MAX_OBS || !(warm[0] >= 0.0) || !(warm[1] > 0.0))
        return NULL;
    struct nmpc_qp *h = calloc(1, sizeof(*h));
    if (!h)
        return NULL;
    h->n = n;
    h->nobs = nobs;
    h->ns = NSBX + nobs;
    h->warm_start = warm_start != 0;
    h->warm_mu = warm[0];
    h->warm_t_min = warm[1];
    memcpy(h->q, q, sizeof(h->q));
    memcpy(h->r, r, sizeof(h->r));
    h->du_max = bounds[0];
    h->e_max = bounds[1];
    h->v_max = bounds[2];
    h->omega_max = bounds[3];
    h->euler_max = bounds[4];
    h->d_safe = bounds[5];

    if (!(h->mem[0] = aligned(d_ocp_qp_dim_memsize(n))))
        goto fail;
    d_ocp_qp_dim_create(n, &h->dim, h->mem[0]);
    set_dims(h);
    if (!(h->mem[1] = aligned(d_ocp_qp_memsize(&h->dim))))
        goto fail;
    d_ocp_qp_create(&h->dim, &h->qp, h->mem[1]);
    if (!(h->mem[2] = aligned(d_ocp_qp_sol_memsize(&h->dim))))
        goto fail;
    d_ocp_qp_sol_create(&h->dim, &h->sol, h->mem[2]);
    if (!(h->mem[3] = aligned(d_ocp_qp_ipm_arg_memsize(&h->dim))))
        goto fail;
    d_ocp_qp_ipm_arg_create(&h->dim, &h->arg, h->mem[3]);
    d_ocp_qp_ipm_arg_set_default((enum hpipm_mode)mode, &h->arg);
    d_ocp_qp_ipm_arg_set_iter_max(&iter_max, &h->arg);
    d_ocp_qp_ipm_arg_set_mu0(&mu0, &h->arg);
    d_ocp_qp_ipm_arg_set_tol_stat(&tol, &h->arg);
    d_ocp_qp_ipm_arg_set_tol_eq(&tol, &h->arg);
    d_ocp_qp_ipm_arg_set_tol_ineq(&tol, &h->arg);
    d_ocp_qp_ipm_arg_set_tol_comp(&tol, &h->arg);
    double hot_min = 0.0;       /* HPIPM's hot start (warm_start = 3) clips lam, t at these:
                                   none, warm_start_duals has set them */
    d_ocp_qp_ipm_arg_set_lam0_min(&hot_min, &h->arg);
    d_ocp_qp_ipm_arg_set_t0_min(&hot_min, &h->arg);
    if (!(h->mem[4] = aligned(d_ocp_qp_ipm_ws_memsize(&h->dim, &h->arg))))
        goto fail;
    d_ocp_qp_ipm_ws_create(&h->dim, &h->arg, &h->ws, h->mem[4]);
    set_constant_data(h, w_lin, w_quad);
    return h;
fail:
    nmpc_qp_free(h);
    return NULL;
}

/* Live bounds: v_max and d_safe (the rest of `bounds` as in nmpc_qp_create is ignored). */
void nmpc_qp_set_bounds(struct nmpc_qp *h, double v_max, double d_safe)
{
    h->v_max = v_max;
    h->d_safe = d_safe;
}

/* Forget the warm start (after a reset of the controller). */
void nmpc_qp_forget(struct nmpc_qp *h)
{
    h->have_solution = 0;
}

/* The step is taken from zero (the iterate itself), the multipliers from the last solution. */
static void zero_primal(struct nmpc_qp *h)
{
    double zero[NX] = {0};
    for (int k = 0; k <= h->n; k++) {
        if (k < h->n)
            d_ocp_qp_sol_set_u(k, zero, &h->sol);
        if (k > 0)
            d_ocp_qp_sol_set_x(k, zero, &h->sol);
    }
}

/* The dual warm start: every inequality's slack t >= warm_t_min and its multiplier
 * lam >= warm_mu / t, so each pair starts with lam t >= warm_mu and the IPM at mu >= warm_mu
 * (above the tolerance: it takes at least one step). HPIPM's own warm start clips lam and t at
 * 0.1 each instead; the obstacle rows' upper bounds sit at BIG (t ~ 1e4), so it starts those
 * N k pairs (150 by default) at lam t ~ 1e3 and the IPM at mu ~ 1e2, which re-centres every
 * row and loses the warm start (8-11 iterations on the hard QPs of the obstacle course). */
static void warm_start_duals(struct nmpc_qp *h)
{
    for (int k = 0; k <= h->n; k++) {
        double *lam = h->sol.lam[k].pa, *t = h->sol.t[k].pa;
        for (int i = 0; i < h->sol.lam[k].m; i++) {
            if (!(t[i] >= h->warm_t_min))
                t[i] = h->warm_t_min;
            if (!(lam[i] * t[i] >= h->warm_mu))
                lam[i] = h->warm_mu / t[i];
        }
    }
}

/* Move the multipliers one stage earlier, like the warm start of the primal plan (a new
 * control step: stage k+1 of the last QP is stage k of this one). Stages 1..N-1 share their
 * sizes; stage 0 takes stage 1's input-box part; stage N-1 keeps its own. */
void nmpc_qp_shift(struct nmpc_qp *h)
{
    struct d_ocp_qp_sol *sol = &h->sol;
    const int n = h->n, nb1 = NU + NBX, ng1 = h->nobs;
    for (int v = 0; v < 2; v++) {
        struct blasfeo_dvec *dual = v ? sol->t : sol->lam;
        if (n >= 2) {
            memcpy(dual[0].pa, dual[1].pa, sizeof(double) * NU);                /* lower */
            memcpy(dual[0].pa + NU, dual[1].pa + nb1 + ng1, sizeof(double) * NU);  /* upper */
        }
        for (int k = 1; k + 1 < n; k++)
            memcpy(dual[k].pa, dual[k + 1].pa, sizeof(double) * dual[k].m);
    }
    for (int k = 0; k + 1 < n; k++)
        memcpy(sol->pi[k].pa, sol->pi[k + 1].pa, sizeof(double) * NX);
}

/* One QP around the iterate. Inputs (row-major stacks, stage by stage):
 *   x (N+1, 12) with x_0 the measured state; du (N, 4); xref (N, 12) for stages 1..N;
 *   obs (nobs, 3) obstacle points; f (N, 12) = F(x_k, du_k); a (N, 12x12) and b (N, 12x4) its
 *   Jacobians, each block column-major (CasADi's dense layout).
 * Outputs: dx (N+1, 12) with dx_0 = 0; ddu (N, 4); slack (N, ns): each soft row's slack at the
 *   QP solution, stages 1..N; info[0] = IPM iterations (both attempts when a warm start
 *   failed and was retried cold), info[1..4] = max residuals (stat, eq,
 *   ineq, comp). Returns HPIPM's status (0 = solved to tolerance). */
int nmpc_qp_solve(struct nmpc_qp *h, const double *x, const double *du, const double *xref,
                  const double *obs, const double *f, const double *a, const double *b,
                  double *dx, double *ddu, double *slack, double *info)
{
    const int n = h->n, nobs = h->nobs, ns = h->ns;
    double gap[NX], grad[NX], lo[NBX], hi[NBX], vec[NU], vec2[NU];
    double c[MAX_OBS * NX], lg[MAX_OBS];
    double sl[NSBX + MAX_OBS], su[NSBX + MAX_OBS];
    double bound[NBX];
    for (int i = 0; i < NBX; i++) {
        int ix = IDXBX[i];
        bound[i] = ix == IDX_PHI || ix == IDX_THETA ? h->euler_max
                   : ix >= IDX_W0 ? h->omega_max : ix >= IDX_V0 ? h->v_max : h->e_max;
    }
    for (int k = 0; k < n; k++) {
        const double *xk1 = x + (k + 1) * NX, *duk = du + k * NU;
        for (int i = 0; i < NX; i++)
            gap[i] = f[k * NX + i] - xk1[i];
        d_ocp_qp_set_b(k, gap, &h->qp);
        d_ocp_qp_set_B(k, (double *)b + k * NX * NU, &h->qp);
        if (k > 0)
            d_ocp_qp_set_A(k, (double *)a + k * NX * NX, &h->qp);
        for (int i = 0; i < NU; i++) {
            grad[i] = COST_SCALE * h->r[i] * duk[i];
            vec[i] = -h->du_max - duk[i];
            vec2[i] = h->du_max - duk[i];
        }
        d_ocp_qp_set_r(k, grad, &h->qp);
        d_ocp_qp_set_lbu(k, vec, &h->qp);
        d_ocp_qp_set_ubu(k, vec2, &h->qp);
    }
    memset(c, 0, sizeof(double) * nobs * NX);
    for (int k = 1; k <= n; k++) {
        const double *xk = x + k * NX, *ref = xref + (k - 1) * NX;
        for (int i = 0; i < NX; i++)
            grad[i] = COST_SCALE * h->q[i] * (xk[i] - ref[i]);
        d_ocp_qp_set_q(k, grad, &h->qp);
        for (int i = 0; i < NBX; i++) {
            int ix = IDXBX[i];
            double centre = ix < IDX_V0 ? ref[ix] : 0.0;   /* p is bounded around p_ref */
            lo[i] = centre - bound[i] - xk[ix];
            hi[i] = centre + bound[i] - xk[ix];
        }
        d_ocp_qp_set_lbx(k, lo, &h->qp);
        d_ocp_qp_set_ubx(k, hi, &h->qp);
        for (int j = 0; j < nobs; j++) {
            double d[3], dist;
            for (int i = 0; i < 3; i++)
                d[i] = xk[IDX_P0 + i] - obs[j * 3 + i];
            dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2] + DIST_EPS);
            for (int i = 0; i < 3; i++)
                c[j + nobs * (IDX_P0 + i)] = d[i] / dist;   /* C is nobs x NX, column-major */
            lg[j] = h->d_safe - dist;
        }
        if (nobs) {
            d_ocp_qp_set_C(k, c, &h->qp);
            d_ocp_qp_set_lg(k, lg, &h->qp);
        }
    }
    int status = 0, iter = 0, total = 0;
    for (int attempt = h->warm_start && h->have_solution ? 0 : 1; attempt < 2; attempt++) {
        /* HPIPM warm_start: 3 hot start (lam, t as given), 2 its own clipping, 0 cold; a
         * failed warm start is retried cold */
        int warm = attempt == 1 ? 0 : h->warm_mu > 0.0 ? 3 : 2;
        d_ocp_qp_ipm_arg_set_warm_start(&warm, &h->arg);
        if (warm) {
            zero_primal(h);
            if (warm == 3)
                warm_start_duals(h);
        }
        d_ocp_qp_ipm_solve(&h->qp, &h->sol, &h->arg, &h->ws);
        d_ocp_qp_ipm_get_status(&h->ws, &status);
        d_ocp_qp_ipm_get_iter(&h->ws, &iter);
        total += iter;
        if (status == 0)
            break;
    }
    h->have_solution = status == 0;
    info[0] = total;
    d_ocp_qp_ipm_get_max_res_stat(&h->ws, info + 1);
    d_ocp_qp_ipm_get_max_res_eq(&h->ws, info + 2);
    d_ocp_qp_ipm_get_max_res_ineq(&h->ws, info + 3);
    d_ocp_qp_ipm_get_max_res_comp(&h->ws, info + 4);
    memset(dx, 0, sizeof(double) * NX);
    for (int k = 0; k <= n; k++) {
        if (k < n)
            d_ocp_qp_sol_get_u(k, &h->sol, ddu + k * NU);
        if (k == 0)
            continue;
        d_ocp_qp_sol_get_x(k, &h->sol, dx + k * NX);
        d_ocp_qp_sol_get_sl(k, &h->sol, sl);
        d_ocp_qp_sol_get_su(k, &h->sol, su);
        for (int i = 0; i < ns; i++)      /* one side at most is active: a row's slack */
            slack[(k - 1) * ns + i] = i < NSBX ? fmax(sl[i], su[i]) : sl[i];
    }
    return status;
}
