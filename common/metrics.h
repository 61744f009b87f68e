/* metrics: attitude errors of one estimator against a reference, incrementally (evaluate offline,
 * error_logger live for hours).
 *
 * Feed references (REFERENCE: full attitude; ENCODER: one Euler angle) and estimates in any order;
 * each estimate is paired with the reference at its own utime, interpolated between the two
 * references around it (slerp, or linear for an angle), once a reference max_gap_s newer than it has
 * arrived (so slightly out-of-order references still count) or at metrics_flush().
 * Per-axis references may come from several sources (one encoder per axis, interleaved): each axis is
 * interpolated between the nearest references around the estimate that measure it.
 * An estimate is not paired when the references around it are further apart than max_gap_s, when it
 * is older than the references kept, or when no later reference ever comes; it is not scored when a
 * reference around it is outside the scored phase or has dropped out (NaN).
 *
 * Errors (docs/messages.md#error-definitions), all rad, absolute:
 *   roll, pitch, yaw   |wrap(est - ref)| of the ZYX Euler angles, in [0, pi]
 *   heading, inclination, total   of q_err = q_est * conj(q_ref) (BROAD): total = 2 acos|w|,
 *                      heading = 2 atan|z / w|, inclination = 2 acos sqrt(w^2 + z^2); full references only
 * A constant heading offset (est minus ref, about the vertical) can be removed: none, fixed, or
 * estimated over the run as the circular mean of the heading (or yaw) differences — the offset of a 6D
 * estimator whose heading is not tied to north.
 * Statistics per error: count, RMSE, mean, max and the 95th percentile from a log-spaced histogram
 * (0.2 % resolution), in constant memory. The estimated-offset mode keeps 12 bytes per scored sample
 * (the offset is only known at the end); the other modes keep nothing per sample. */
#ifndef AHRSLAB_METRICS_H
#define AHRSLAB_METRICS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "rotations.h"

enum { METRICS_ROLL, METRICS_PITCH, METRICS_YAW, METRICS_HEADING, METRICS_INCLINATION, METRICS_TOTAL, METRICS_N };
enum { METRICS_OFFSET_NONE, METRICS_OFFSET_FIXED, METRICS_OFFSET_ESTIMATE };

extern const char *const metrics_names[METRICS_N];  /* "roll", ..., "total" */

typedef struct {
    double max_gap_s;          /* references further apart are not interpolated across. default 0.1 s */
    int heading_offset;        /* METRICS_OFFSET_*; default none */
    double heading_offset_rad; /* FIXED: the offset removed (estimate heading minus reference heading) */
    int ref_capacity;          /* references kept for pairing. default 4096 */
    int pending_capacity;      /* estimates kept waiting for a later reference. default 4096 */
} metrics_settings_t;

extern const metrics_settings_t metrics_default_settings;

typedef struct {
    int64_t utime;
    bool full;             /* q is a full attitude (REFERENCE); else only angle[axis_valid] (ENCODER) */
    quat_t q;              /* body -> NED; NaN components = the reference dropped out */
    double angle[3];       /* roll, pitch, yaw, rad, where axis_valid */
    bool axis_valid[3];
    bool scored;           /* false: outside the scored phase (REFERENCE flag NOT_SCORED) */
} metrics_ref_t;

typedef struct {
    int64_t utime;
    double err[METRICS_N]; /* rad; the estimated offset as known so far */
    bool valid[METRICS_N];
    double est_rpy[3];     /* the estimate's ZYX angles, rad */
    double ref_rpy[3];     /* the interpolated reference's, rad; NaN where !valid[axis] */
} metrics_sample_t;

typedef struct {
    int64_t n;
    double rmse, mean_abs, max_abs, p95_abs; /* rad; 0 when n == 0 */
} metrics_stat_t;

typedef struct {
    int64_t estimates;     /* estimates added */
    int64_t scored;        /* paired and scored */
    int64_t not_scored;    /* paired, but outside the scored phase or against a dropped-out reference */
    int64_t unpaired;      /* no reference close enough in time */
    int64_t late_refs;     /* references older than every kept one (dropped) */
} metrics_counts_t;

typedef struct metrics metrics_t;
typedef void (*metrics_sample_fn)(const metrics_sample_t *s, void *user);

/* NULL with errno ENOMEM / EINVAL (capacity < 2). */
metrics_t *metrics_new(const metrics_settings_t *s);
void metrics_free(metrics_t *m);

/* Called for each scored sample, as it is paired (for per-sample output). */
void metrics_on_sample(metrics_t *m, metrics_sample_fn fn, void *user);

/* 0, or -ERANGE when the reference is older than every kept one (dropped, counted in late_refs). */
int metrics_add_reference(metrics_t *m, const metrics_ref_t *ref);
/* An estimate q (body -> NED) at utime; paired now or queued. 0, or -ENOMEM (estimated-offset store). */
int metrics_add_estimate(metrics_t *m, int64_t utime, quat_t q);
/* No more references will come: pairs what can be paired, counts the rest as unpaired. */
void metrics_flush(metrics_t *m);

/* Running statistics; out[i].n == 0 for an error without any scored sample (absent from summaries). */
void metrics_stats(const metrics_t *m, metrics_stat_t out[METRICS_N]);
metrics_counts_t metrics_counts(const metrics_t *m);
/* The heading offset removed (fixed or estimated so far), rad; 0 in mode none. */
double metrics_heading_offset(const metrics_t *m);

/* One estimator's row in a summary JSON. */
typedef struct {
    const char *name;
    const metrics_t *m;
    int64_t samples;              /* estimates produced */
    int64_t skipped;              /* input samples the estimator skipped */
    double compute_ns_per_sample; /* NaN = not measured */
} metrics_row_t;

/* Writes the summary JSON (docs/messages.md#summary-json) atomically (atomic_file):
 * {"source", "reference", "algorithms": {name: {samples, skipped, scored, unpaired, <error>: {rmse_deg,
 * mean_abs_deg, max_abs_deg, p95_abs_deg}..., heading_offset_deg, compute_ns_per_sample}}}.
 * 0, or -errno (with a message logged naming the file). */
int metrics_write_summary(const char *path, const char *source, const char *reference, const metrics_row_t *rows,
                          int n);

/* Prints a table of the rows (deg) to f. */
void metrics_print_table(FILE *f, const metrics_row_t *rows, int n);
/* Prints one line per row: scored samples, then RMSE and max (deg) of roll, pitch, yaw and total as
 * columns ("-" where an error has no reference). */
void metrics_print_axes(FILE *f, const metrics_row_t *rows, int n);

#endif
