/*
 * The controller's QP solved by daqp, hot-started from a given working set, as a CasADi
 * external function:
 *
 *   DAQP_HOT(h[nx x nx], g[nx], a[na x nx], lba[na], uba[na], lbx[nx], ubx[nx], ws_in)
 *       -> (x[nx], lam_a[na], lam_x[nx], ws_out, info[3])
 *
 * for  min 0.5 x'Hx + g'x  s.t.  lba <= A x <= uba,  lbx <= x <= ubx  (dense inputs).
 *
 * The working set is an exact integer carried in a double: constraint i (bounds first,
 * then rows, daqp's order) owns bits 2i (active) and 2i+1 (active at its lower bound).
 * Equalities (lower == upper) are always in the working set and never coded. ws_out is the
 * working set of the returned solution, 0 when the solve did not end optimal.
 *
 * Each call is a pure function of its inputs: the daqp workspace of a memory slot is
 * allocated once, and every call overwrites all the data the solve reads (update_ldp with
 * every mask, reset_daqp_workspace, activate_constraints). The hot start activates the
 * incoming working set; if daqp cannot activate it (dependent rows) or does not end
 * optimal from it, the QP is solved again cold, from the equalities only, which is exactly
 * what CasADi's conic daqp plugin does with a freshly allocated workspace.
 *
 * info = (daqp exit flag, iterations of the returned solve, mode) with mode 0: cold
 * (empty working set in), 1: hot start accepted, 2: hot start rejected and solved cold.
 *
 * Memory: CasADi-generated callers (and casadi.external) call DAQP_HOT_checkout() for a
 * slot before the evaluation and DAQP_HOT_release() after it; slots are created on demand
 * under a mutex and reused, so evaluations in parallel threads never share a workspace.
 *
 * The including build defines DAQP_HOT (function name), DAQP_HOT_NX, DAQP_HOT_NA and
 * DAQP_HOT_PRIMAL_TOL before this text.
 */
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <daqp/api.h>
#include <daqp/daqp.h>
#include <daqp/utils.h>

#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif

#define DH_CAT2(a, b) a##b
#define DH_CAT(a, b) DH_CAT2(a, b)
#define DH_FN(suffix) DH_CAT(DAQP_HOT, suffix)

#define DH_NX DAQP_HOT_NX
#define DH_NA DAQP_HOT_NA
#define DH_NC (DH_NX + DH_NA)
#define MAX_SLOTS 256

#if 2 * DH_NC > 52
#error "the working set code needs 2 bits per constraint in the 53 bits of a double"
#endif

#define UPDATE_ALL (UPDATE_Rinv | UPDATE_M | UPDATE_v | UPDATE_d | UPDATE_sense)
#define SENSE_EQUALITY (ACTIVE | IMMUTABLE)

typedef struct {
    DAQPProblem qp;
    DAQPWorkspace work;
    DAQPSettings settings;
    DAQPResult result;
    c_float H[DH_NX * DH_NX];
    c_float f[DH_NX];
    c_float A[DH_NA * DH_NX]; /* row major, as daqp wants it */
    c_float blower[DH_NC];
    c_float bupper[DH_NC];
    c_float lam[DH_NC];
    c_float x[DH_NX];
    int sense[DH_NC];
    int index[DH_NC]; /* constraint given to daqp -> constraint of the QP */
    int ready;
    int solved; /* daqp_solve ran in the last solve_from */
} Slot;

static Slot *slots[MAX_SLOTS];
static int n_slots = 0;
static int free_stack[MAX_SLOTS];
static int n_free = 0;
static pthread_mutex_t slots_lock = PTHREAD_MUTEX_INITIALIZER;

/* One-time set-up of a slot's daqp workspace on a placeholder QP of the right size. */
static int slot_setup(Slot *s) {
    int i;
    memset(s, 0, sizeof(*s));
    for (i = 0; i < DH_NX; ++i) s->H[i * DH_NX + i] = 1.0;
    for (i = 0; i < DH_NC; ++i) {
        s->blower[i] = -1.0;
        s->bupper[i] = 1.0;
    }
    s->qp.n = DH_NX;
    s->qp.m = DH_NC;
    s->qp.ms = DH_NX;
    s->qp.H = s->H;
    s->qp.f = s->f;
    s->qp.A = s->A;
    s->qp.blower = s->blower;
    s->qp.bupper = s->bupper;
    s->qp.sense = s->sense;
    daqp_default_settings(&s->settings);
    s->settings.primal_tol = DAQP_HOT_PRIMAL_TOL;
    s->work.settings = &s->settings;
    if (setup_daqp(&s->qp, &s->work, NULL) < 0) return -1;
    s->result.x = s->x;
    s->result.lam = s->lam;
    s->ready = 1;
    return 0;
}

int DH_FN(_checkout)(void) {
    int mem = -1;
    pthread_mutex_lock(&slots_lock);
    if (n_free > 0) {
        mem = free_stack[--n_free];
    } else if (n_slots < MAX_SLOTS) {
        Slot *s = (Slot *)malloc(sizeof(Slot));
        if (s != NULL && slot_setup(s) == 0) {
            slots[n_slots] = s;
            mem = n_slots++;
        } else {
            free(s);
        }
    }
    pthread_mutex_unlock(&slots_lock);
    return mem;
}

void DH_FN(_release)(int mem) {
    pthread_mutex_lock(&slots_lock);
    if (mem >= 0 && mem < n_slots && n_free < MAX_SLOTS) free_stack[n_free++] = mem;
    pthread_mutex_unlock(&slots_lock);
}

/* sense of every constraint: equalities fixed, the coded working set (if any) active. */
static void set_sense(Slot *s, uint64_t code) {
    int i;
    for (i = 0; i < s->qp.m; ++i) {
        int bits = (int)((code >> (2 * s->index[i])) & 3u);
        if (s->blower[i] == s->bupper[i]) {
            s->sense[i] = SENSE_EQUALITY;
        } else if ((bits & 1) && (bits & 2) && isfinite(s->blower[i])) {
            s->sense[i] = ACTIVE | LOWER;
        } else if ((bits & 1) && !(bits & 2) && isfinite(s->bupper[i])) {
            s->sense[i] = ACTIVE;
        } else {
            s->sense[i] = 0;
        }
    }
}

/* daqp exit flag of one solve from the working set in s->sense. */
static int solve_from(Slot *s) {
    int flag;
    s->solved = 0;
    flag = update_ldp(UPDATE_ALL, &s->work);
    if (flag < 0) return flag;
    reset_daqp_workspace(&s->work);
    flag = activate_constraints(&s->work);
    if (flag < 0) return flag;
    /* What daqp_solve does for a QP without binaries or proximal iterations, less its timer. */
    s->result.exitflag = daqp_ldp(&s->work);
    if (s->result.exitflag > 0) ldp2qp_solution(&s->work);
    daqp_extract_result(&s->result, &s->work);
    s->solved = 1;
    return s->result.exitflag;
}

static double encode(const Slot *s) {
    uint64_t code = 0;
    int i;
    const int *sense = s->work.sense;
    for (i = 0; i < s->qp.m; ++i) {
        if ((sense[i] & IMMUTABLE) || !(sense[i] & ACTIVE)) continue;
        code |= (uint64_t)1u << (2 * s->index[i]);
        if (sense[i] & LOWER) code |= (uint64_t)1u << (2 * s->index[i] + 1);
    }
    return (double)code;
}

static uint64_t decode(double value) {
    if (!(value >= 1.0 && value < ldexp(1.0, 2 * DH_NC)) || value != floor(value)) return 0;
    return (uint64_t)value;
}

int DAQP_HOT(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem) {
    Slot *s;
    int i, j, r, flag, mode;
    uint64_t code;
    (void)iw;
    (void)w;
    /* mem comes from DAQP_HOT_checkout, which published the slot under the lock. */
    if (mem < 0 || mem >= MAX_SLOTS || slots[mem] == NULL) return 1;
    s = slots[mem];
    for (i = 0; i < DH_NX * DH_NX; ++i) s->H[i] = arg[0] ? arg[0][i] : 0.0;
    for (i = 0; i < DH_NX; ++i) s->f[i] = arg[1] ? arg[1][i] : 0.0;
    for (i = 0; i < DH_NX; ++i) {
        s->blower[i] = arg[5] ? arg[5][i] : 0.0;
        s->bupper[i] = arg[6] ? arg[6][i] : 0.0;
        s->index[i] = i;
    }
    /* Rows free on both sides can never be active: daqp gets the others only (in their
     * order, so it takes the same steps), which saves their share of the set-up. */
    for (i = 0, r = 0; i < DH_NA; ++i) {
        double lower = arg[3] ? arg[3][i] : 0.0, upper = arg[4] ? arg[4][i] : 0.0;
        if (lower <= -DAQP_INF && upper >= DAQP_INF) continue;
        for (j = 0; j < DH_NX; ++j) s->A[r * DH_NX + j] = arg[2] ? arg[2][j * DH_NA + i] : 0.0;
        s->blower[DH_NX + r] = lower;
        s->bupper[DH_NX + r] = upper;
        s->index[DH_NX + r] = DH_NX + i;
        ++r;
    }
    s->qp.m = s->work.m = DH_NX + r;
    code = decode(arg[7] ? arg[7][0] : 0.0);
    mode = 0;
    flag = 0;
    if (code != 0) {
        set_sense(s, code);
        flag = solve_from(s);
        mode = flag == EXIT_OPTIMAL ? 1 : 2;
    }
    if (mode != 1) {
        set_sense(s, 0);
        flag = solve_from(s);
    }
    /* When daqp ran, its point and multipliers go out as they are (the caller checks them);
     * when the set-up refused the data (non-convex, contradictory bounds) there is no point. */
    if (!s->solved) {
        for (i = 0; i < DH_NX; ++i) s->x[i] = NAN;
        for (i = 0; i < DH_NC; ++i) s->lam[i] = NAN;
    }
    if (res[0]) memcpy(res[0], s->x, DH_NX * sizeof(double));
    if (res[1]) {
        for (i = 0; i < DH_NA; ++i) res[1][i] = s->solved ? 0.0 : NAN;
        for (i = DH_NX; i < s->qp.m; ++i) res[1][s->index[i] - DH_NX] = s->lam[i];
    }
    if (res[2]) memcpy(res[2], s->lam, DH_NX * sizeof(double));
    if (res[3]) res[3][0] = flag == EXIT_OPTIMAL ? encode(s) : 0.0;
    if (res[4]) {
        res[4][0] = flag;
        res[4][1] = s->solved ? s->work.iterations : 0;
        res[4][2] = mode;
    }
    return 0;
}

/* ---- CasADi external-function interface */

static const casadi_int sp_h[3] = {DH_NX, DH_NX, 1};
static const casadi_int sp_a[3] = {DH_NA, DH_NX, 1};
static const casadi_int sp_nx[3] = {DH_NX, 1, 1};
static const casadi_int sp_na[3] = {DH_NA, 1, 1};
static const casadi_int sp_1[3] = {1, 1, 1};
static const casadi_int sp_info[3] = {3, 1, 1};

casadi_int DH_FN(_n_in)(void) { return 8; }
casadi_int DH_FN(_n_out)(void) { return 5; }

const casadi_int *DH_FN(_sparsity_in)(casadi_int i) {
    switch (i) {
        case 0: return sp_h;
        case 1: return sp_nx;
        case 2: return sp_a;
        case 3: case 4: return sp_na;
        case 5: case 6: return sp_nx;
        case 7: return sp_1;
        default: return 0;
    }
}

const casadi_int *DH_FN(_sparsity_out)(casadi_int i) {
    switch (i) {
        case 0: return sp_nx;
        case 1: return sp_na;
        case 2: return sp_nx;
        case 3: return sp_1;
        case 4: return sp_info;
        default: return 0;
    }
}

const char *DH_FN(_name_in)(casadi_int i) {
    static const char *const names[8] = {"h", "g", "a", "lba", "uba", "lbx", "ubx", "ws"};
    return i >= 0 && i < 8 ? names[i] : 0;
}

const char *DH_FN(_name_out)(casadi_int i) {
    static const char *const names[5] = {"x", "lam_a", "lam_x", "ws", "info"};
    return i >= 0 && i < 5 ? names[i] : 0;
}
