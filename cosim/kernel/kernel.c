/*
 * The master's stepping loop.
 *
 * This is the loop of cosim/master.py (Master.run) with the per-component Python calls
 * replaced by direct calls of the FMUs' fmi2SetReal / fmi2DoStep / fmi2GetReal. Components
 * that are not FMUs (native Python components) are stepped through one callback each, which
 * does in Python what the loop would (inputs in, step, outputs out). It works on
 * the very buffers the Python loop uses (global inputs, published, scratch and pending
 * arrays, owned by NumPy), in the same order, with the same arithmetic, so both paths give
 * bit-identical results. Everything the loop keeps between steps lives in those buffers or in
 * the system struct, so the loop can be run in chunks (between progress reports) and resumed
 * after returning to Python.
 *
 * What is not done here, on purpose:
 *  - Error messages: on a failing FMI call the kernel returns the status, the component and
 *    the step, and Python formats the message exactly as the Python loop would.
 *  - The exact finiteness check: Python checks "the NumPy sum of the outputs is finite",
 *    which can also fail for finite values whose sum overflows. Reproducing NumPy's
 *    summation order here is not worth it; instead the kernel stops whenever a value is
 *    non-finite or so large that a sum could overflow (KERNEL_SUSPECT), and Python runs its
 *    own check and either raises or resumes the kernel where it stopped.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#define EXPORT __attribute__((visibility("default")))

typedef int (*set_real_fn)(void *, const uint32_t *, size_t, const double *);
typedef int (*get_real_fn)(void *, const uint32_t *, size_t, double *);
typedef int (*do_step_fn)(void *, double, double, int);
/* A native component's communication step (index, t, period): 0 on success. */
typedef int (*native_step_fn)(int64_t, double, double);

/* Return codes. */
enum {
    KERNEL_DONE = 0,      /* reached the end of the requested range */
    KERNEL_FAILED = 1,    /* an FMI call returned a status above Warning */
    KERNEL_SUSPECT = 2    /* a value needs Python's exact finiteness check */
};

/* Which FMI call failed (fail_call). */
enum { CALL_SET_REAL = 0, CALL_DO_STEP = 1, CALL_GET_REAL = 2 };

/* Magnitudes up to this bound cannot make a sum of fewer than 1e8 terms overflow. */
#define SAFE_MAGNITUDE 1e300

/*
 * A system as laid out by Master.run. Components are indexed in stepping order (the
 * system's order, not declaration order); offsets index the global arrays. Field order and
 * types must match cosim/kernel/__init__.py (_System).
 */
typedef struct {
    int64_t n_comp;
    void *const *handle;          /* fmi2Component of each component */
    void *const *set_real;        /* function pointers, per component */
    void *const *get_real;
    void *const *do_step;
    const uint32_t *in_vr;        /* value reference of each global input */
    const uint32_t *out_vr;       /* value reference of each global output */
    const int64_t *in_start, *in_count;    /* each component's input slice */
    const int64_t *out_start, *out_count;  /* each component's output slice */
    const int64_t *period_steps;  /* period in base steps */
    const double *period_s;       /* nominal period in seconds (k * h, computed in Python) */
    int64_t *pending_step;        /* Jacobi multi-rate: step at which pending becomes published */

    /* ideal links: inputs[dst[j]] = published[src[j]]; component c owns j in
       [gather_begin[c], gather_begin[c + 1]) */
    int64_t n_gather;
    const int64_t *gather_src, *gather_dst, *gather_begin;

    /* latency-only links (delay d >= 1, no other impairment): a ring of d + 1 samples.
       Link l carries size[l] scalars listed at [index_begin[l], index_begin[l] + size[l])
       in link_src / link_dst; its ring is at ring[ring_begin[l]], (d + 1) rows of size[l];
       before step d the receiver holds initial[index...]. Component c owns links
       [link_begin[c], link_begin[c + 1]). */
    int64_t n_link;
    const int64_t *link_size, *link_delay, *link_index_begin, *link_ring_begin, *link_begin;
    const int64_t *link_src, *link_dst;
    const double *link_initial;
    double *link_ring;

    /* the master's buffers */
    int64_t n_out;
    double *inputs, *published, *scratch, *pending;

    /* time grid: t_n = (t0_ns + n * h_ns) / 1e9 when h_ns > 0, else t0 + n * h
       (cosim/timegrid.py) */
    double t0, h;
    int64_t t0_ns, h_ns;
    int64_t total_steps;
    int64_t jacobi, single_rate;

    /* recording: a row every record_every steps into table (rows of 1 + n_cols doubles) */
    int64_t record_every, n_cols;
    int64_t n_out_cols, n_in_cols;
    const int64_t *out_cols, *out_idx, *in_cols, *in_idx;
    double *table;
    int64_t rows_done;

    /* where the kernel stopped (FAILED / SUSPECT) */
    int64_t stop_step, stop_comp, fail_call, fail_status;

    /* native[c] = 1: do_step[c] is a native_step_fn; handle, set_real and get_real unused */
    const int64_t *native;
    /* profile = 1: seconds spent in each component's communication steps, accumulated */
    int64_t profile;
    double *component_s;
    /* where (may be NULL): where[1] = the component being stepped, where[2] = its step, written
       before each communication step, in memory a supervising process reads if this one dies */
    volatile int64_t *where;
} kernel_system;

/* 1 when every value is finite and small enough for Python's sum check to pass for sure. */
static int surely_finite(const double *values, int64_t count)
{
    for (int64_t i = 0; i < count; ++i) {
        /* written so that NaN fails too */
        if (!(fabs(values[i]) <= SAFE_MAGNITUDE))
            return 0;
    }
    return 1;
}

/* Ideal links of components [first, last). */
static void gather(kernel_system *s, int64_t first, int64_t last)
{
    for (int64_t j = s->gather_begin[first]; j < s->gather_begin[last]; ++j)
        s->inputs[s->gather_dst[j]] = s->published[s->gather_src[j]];
}

/* Latency-only links of components [first, last) at step n: push the sender's published
   value, deliver the one sent d steps ago (the initial value before that). This is what
   Link.transfer computes for such a link. */
static void delay_links(kernel_system *s, int64_t first, int64_t last, int64_t n)
{
    for (int64_t l = s->link_begin[first]; l < s->link_begin[last]; ++l) {
        const int64_t size = s->link_size[l], d = s->link_delay[l], depth = d + 1;
        const int64_t *src = s->link_src + s->link_index_begin[l];
        const int64_t *dst = s->link_dst + s->link_index_begin[l];
        double *ring = s->link_ring + s->link_ring_begin[l];
        double *slot = ring + (n % depth) * size;
        for (int64_t i = 0; i < size; ++i)
            slot[i] = s->published[src[i]];
        const double *held = n >= d ? ring + ((n - d) % depth) * size
                                    : s->link_initial + s->link_index_begin[l];
        for (int64_t i = 0; i < size; ++i)
            s->inputs[dst[i]] = held[i];
    }
}

/* t_n of the time grid (cosim/timegrid.py). */
static double time_at(const kernel_system *s, int64_t n)
{
    return s->h_ns > 0 ? (double)(s->t0_ns + n * s->h_ns) / 1e9 : s->t0 + (double)n * s->h;
}

static double seconds_now(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}

/* One communication step of component c: inputs in, step, outputs out. */
static int communicate(kernel_system *s, int64_t c, double t, int64_t n)
{
    int status;
    void *handle = s->handle[c];
    const int64_t ni = s->in_count[c], no = s->out_count[c];
    /* t_{n+k} - t_n: t + step is the next grid point exactly */
    const double step = time_at(s, n + s->period_steps[c]) - t;
    if (s->where) {
        s->where[1] = c;
        s->where[2] = n;
    }
    if (s->native[c]) {
        status = ((native_step_fn)s->do_step[c])(c, t, step);
        if (status) goto failed_step;
        return 0;
    }
    if (ni) {
        status = ((set_real_fn)s->set_real[c])(handle, s->in_vr + s->in_start[c], (size_t)ni,
                                               s->inputs + s->in_start[c]);
        if (status > 1) goto failed_set;
    }
    status = ((do_step_fn)s->do_step[c])(handle, t, step, 1);
    if (status > 1) goto failed_step;
    if (no) {
        status = ((get_real_fn)s->get_real[c])(handle, s->out_vr + s->out_start[c], (size_t)no,
                                               s->scratch + s->out_start[c]);
        if (status > 1) goto failed_get;
    }
    return 0;

failed_set:
    s->fail_call = CALL_SET_REAL;
    goto failed;
failed_step:
    s->fail_call = CALL_DO_STEP;
    goto failed;
failed_get:
    s->fail_call = CALL_GET_REAL;
failed:
    s->fail_status = status;
    s->stop_step = n;
    s->stop_comp = c;
    return 1;
}

/* communicate(), timed into component_s[c] when profiling. */
static int advance(kernel_system *s, int64_t c, double t, int64_t n)
{
    if (!s->profile)
        return communicate(s, c, t, n);
    const double started = seconds_now();
    const int failed = communicate(s, c, t, n);
    s->component_s[c] += seconds_now() - started;
    return failed;
}

static void record_outputs(kernel_system *s, double t)
{
    double *row = s->table + s->rows_done * (1 + s->n_cols);
    row[0] = t;
    for (int64_t j = 0; j < s->n_out_cols; ++j)
        row[1 + s->out_cols[j]] = s->published[s->out_idx[j]];
}

static void record_inputs(kernel_system *s)
{
    double *row = s->table + s->rows_done * (1 + s->n_cols);
    for (int64_t j = 0; j < s->n_in_cols; ++j)
        row[1 + s->in_cols[j]] = s->inputs[s->in_idx[j]];
    s->rows_done += 1;
}

/*
 * Run base steps n_begin .. n_end (inclusive; n_end <= total_steps).
 *
 * resume_comp is -1 for a fresh start of step n_begin. After a KERNEL_SUSPECT in
 * Gauss-Seidel at component c, Python calls again with n_begin = the stopped step and
 * resume_comp = c: the step continues with the publication of c's outputs.
 */
EXPORT int cosim_kernel_run(kernel_system *s, int64_t n_begin, int64_t n_end, int64_t resume_comp)
{
    const int64_t nc = s->n_comp;
    for (int64_t n = n_begin; n <= n_end; ++n) {
        const double t = time_at(s, n);
        const int last = n == s->total_steps;
        const int recording = n % s->record_every == 0;
        const int resuming = n == n_begin && resume_comp >= 0;

        if (s->jacobi) {
            /* outputs of steps that ended at t become visible */
            if (n) {
                if (s->single_rate) {
                    memcpy(s->published, s->scratch, (size_t)s->n_out * sizeof(double));
                } else {
                    for (int64_t c = 0; c < nc; ++c) {
                        if (s->pending_step[c] >= 0 && s->pending_step[c] <= n) {
                            memcpy(s->published + s->out_start[c], s->pending + s->out_start[c],
                                   (size_t)s->out_count[c] * sizeof(double));
                            s->pending_step[c] = -1;
                        }
                    }
                }
            }
            if (recording)
                record_outputs(s, t);
            gather(s, 0, nc);
            delay_links(s, 0, nc, n);
            if (!last) {
                for (int64_t c = 0; c < nc; ++c) {
                    if (n % s->period_steps[c])
                        continue;
                    if (advance(s, c, t, n))
                        return KERNEL_FAILED;
                    if (!s->single_rate) {
                        memcpy(s->pending + s->out_start[c], s->scratch + s->out_start[c],
                               (size_t)s->out_count[c] * sizeof(double));
                        s->pending_step[c] = n + s->period_steps[c];
                    }
                }
                if (!surely_finite(s->scratch, s->n_out)) {
                    /* the step is finished first: Python's check does not depend on the
                       recorded row, and on success the kernel resumes at n + 1 */
                    if (recording)
                        record_inputs(s);
                    s->stop_step = n;
                    s->stop_comp = -1;
                    return KERNEL_SUSPECT;
                }
            }
        } else {
            int64_t first = 0;
            if (resuming) {
                first = resume_comp;
            } else if (recording) {
                record_outputs(s, t);
            }
            for (int64_t c = first; c < nc; ++c) {
                if (!(resuming && c == first)) {
                    gather(s, c, c + 1);
                    delay_links(s, c, c + 1, n);
                    if (last || n % s->period_steps[c])
                        continue;
                    if (advance(s, c, t, n))
                        return KERNEL_FAILED;
                    if (!surely_finite(s->scratch + s->out_start[c], s->out_count[c])) {
                        s->stop_step = n;
                        s->stop_comp = c;
                        return KERNEL_SUSPECT;
                    }
                }
                memcpy(s->published + s->out_start[c], s->scratch + s->out_start[c],
                       (size_t)s->out_count[c] * sizeof(double));
            }
        }
        if (recording)
            record_inputs(s);
    }
    return KERNEL_DONE;
}
