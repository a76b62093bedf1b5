/* sweep.h: `flange sweep` -- one model run for many parameter values.
 * The cases come from --vary (a grid: vectors, their Cartesian product or
 * --zip pairing) and/or random draws (--samples, --seed); each case is read,
 * compiled and run in-process with its values set as --set sets them, and
 * measured on its traces (the `flange measure` options).  The results are
 * one table, DIR/sweep.csv, in case order whatever ran where.
 *   sweep.c       the command: options, checks against the model, the
 *                 coordinator (cases to workers, results to the table),
 *                 progress and summary
 *   sweep_case.c  varied parameters, case values, random draws, running one
 *                 case, the messages between coordinator and workers
 *   sweep_meas.c  "SCOPE:TRACE:OPTION" measures on a case's traces
 *   sweep_out.c   the table: sweep.csv and sweep.json, reading them back
 *                 (--resume, --merge), and sweep.png
 *   sweep_mpi.c   the MPI transport (build/flange-mpi; empty otherwise)
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_SWEEP_H
#define FLANGE_SWEEP_H

#include <stddef.h>
#include <stdint.h>

#include "diag.h"
#include "expr.h"
#include "model.h"

/* flange sweep MODEL [options] / flange sweep --merge DIR.  Exit codes: 0 all
 * cases ran, 1 a case failed or a model error, 2 a usage error. */
int cmd_sweep(int argc, char **argv);

/* A message into err (of n bytes), printf-style. */
void sw_seterr(char *err, size_t n, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* The progress line: cases done of total, failed, the time left estimated
 * from the `run` of `todo` cases this run did in `elapsed` seconds. */
void sw_progress_text(char *buf, size_t n, long done, long total, long failed, long run,
                      long todo, double elapsed);

/*---- varied parameters (sweep_case.c) ----*/

typedef enum { SW_GRID, SW_UNIFORM, SW_NORMAL, SW_LOGNORMAL } SwKind;

typedef struct SwVary {
    char   *name;            /* "Backlash.b", "Sub/Block.param" or a variable  */
    char   *values;          /* the VALUES text as written                      */
    SwKind  kind;
    double *v;  long n;      /* SW_GRID: the values                             */
    double  a, b;            /* uniform(a,b), normal(mu,sigma), lognormal(mu,sigma) */
} SwVary;

/* Parse "NAME=VALUES": an expression giving a vector (evaluated in vars, the
 * model's workspace; may be NULL), or uniform(a,b) / normal(mu,sigma) /
 * lognormal(mu,sigma) with expressions as arguments.  0, or -1 with a message
 * in err. */
int  sw_vary_parse(SwVary *v, const char *arg, const ExScope *vars, char *err, size_t errlen);
void sw_vary_free(SwVary *v);

/* A uniform number in (0, 1) that depends only on (seed, case, dimension,
 * draw): the same case gets the same values on any worker, rank or shard. */
double sw_uniform(uint64_t seed, long k, int dim, int draw);

/*---- measures (sweep_meas.c) ----*/

typedef enum {
    SM_AT, SM_FINAL, SM_MAX, SM_MIN, SM_ARGMAX, SM_ARGMIN, SM_MEAN, SM_RMS, SM_PTP,
    SM_PERIOD, SM_FREQ, SM_FFT, SM_AMP, SM_CROSS
} SwOp;

typedef struct SwMeas {
    char  *spec;             /* "Scope:Force [N]:cross 1e-6" as written        */
    char  *scope, *trace;
    SwOp   op;
    double arg;              /* --at T, --amp F, --cross LEVEL                  */
    double t0, t1;           /* the window, NAN = open                          */
    int    nfft;             /* SM_FFT: components                              */
    int    ncol;             /* columns in the table: 1, or 2 nfft for SM_FFT   */
} SwMeas;

/* Parse "SCOPE:TRACE:OPTION [from T0] [to T1]" (OPTION as `flange measure`
 * takes it, the leading "--" optional).  0, or -1 with a message in err. */
int  sw_meas_parse(SwMeas *m, const char *spec, char *err, size_t errlen);
void sw_meas_free(SwMeas *m);
/* The scope and trace exist in model m: 0, or -1 after reporting to d. */
int  sw_meas_check(const SwMeas *m, const Model *model, DiagList *d);
/* Evaluate on model's recorded traces into out[0 .. ncol).  0, or -1 with
 * the reason in why (a trace that is missing, not finite, or has no such
 * value). */
int  sw_meas_eval(const SwMeas *m, const Model *model, double *out, char *why, size_t n);
/* Heading of column c of m in the table. */
void sw_meas_heading(const SwMeas *m, int c, char *buf, size_t n);

/*---- the sweep ----*/

typedef struct Sweep {
    const char *model;       /* path of the model file                          */
    char       *name;        /* the model's name                                */
    const char *dir;         /* output folder                                   */
    SetArg     *set; int n_set;      /* --set for every case                    */
    double      stop;        /* --stop, NAN = the file's                        */
    SwVary     *vary; int n_vary;
    int         zip;
    long        samples;     /* --samples, 0 = none                             */
    uint64_t    seed;
    SwMeas     *meas; int n_meas;
    int         n_mcol;      /* measure columns                                 */
    long        n_grid;      /* grid points (1 when no grid parameter)          */
    long        n_cases;
    int         keep_traces;
    int         shard_i, shard_n;   /* --shard I/N (1-based), 0/0 = all         */
} Sweep;

/* The values of case k (0-based) of sw, one per vary, into val. */
void sw_case_values(const Sweep *sw, long k, double *val);
/* Case k belongs to this process's shard. */
int  sw_in_shard(const Sweep *sw, long k);

/* What running one case gave. */
typedef struct SwResult {
    long    k;               /* case, 0-based                                   */
    int     ok;
    double  wall_ms, sim_ms; /* the whole case; its sim_run                     */
    double *m;               /* n_mcol measures, NAN where none                 */
    char   *msg;             /* the error (one line), NULL when ok              */
    char   *warn;            /* warnings (one line), NULL when none             */
} SwResult;

/* Read, compile, run and measure case k with values val; write its traces
 * to DIR/case-NNNN/ with --keep-traces.  Never fails as a whole: a failure
 * of the case is r->ok = 0 with r->msg. */
void sw_run_case(const Sweep *sw, long k, const double *val, SwResult *r);
void sw_result_free(SwResult *r);

/* Messages between the coordinator and its workers, the same bytes over a
 * pipe or MPI.  A case: its number (-1 = stop) and values. */
size_t sw_case_pack(long k, const double *val, int n_vary, char **buf);
int    sw_case_unpack(const char *buf, size_t len, int n_vary, long *k, double *val);
size_t sw_result_pack(const SwResult *r, int n_mcol, char **buf);
int    sw_result_unpack(const char *buf, size_t len, int n_mcol, SwResult *r);

/*---- the table (sweep_out.c) ----*/

/* The rows of a sweep: row[k] is case k's CSV line (without the newline),
 * NULL while it has not run. */
typedef struct SwTable {
    int    n_col;            /* case, varied values, measures, status, wall     */
    char **head;
    long   n_rows;
    char **row;
    long   n_done, n_failed;
} SwTable;

/* The header of sw's table. 0 or -1 (out of memory). */
int  sw_table_init(SwTable *t, const Sweep *sw);
void sw_table_free(SwTable *t);
/* The row of a result (values val of its case). 0 or -1. */
int  sw_table_put(SwTable *t, const Sweep *sw, const double *val, const SwResult *r);
/* Write DIR/<file> atomically: the header and every row done, in case
 * order.  0 or -1 with err. */
int  sw_table_write(const SwTable *t, const char *path, char *err, size_t errlen);
/* Take the rows of an existing table file into t (--resume): the header
 * must be t's and every row's case number and varied values must be those
 * of sw's case.  A last line without its newline (a sweep killed while
 * writing) is left out.  0 (also when the file does not exist; *found = 0),
 * or -1 with err. */
int  sw_table_load(SwTable *t, const Sweep *sw, const char *path, int *found, char *err,
                   size_t errlen);

/* The sweep's definition as JSON text (malloc'ed): what --resume and --merge
 * compare and what sweep.png is drawn from. */
char *sw_meta_json(const Sweep *sw);
/* --merge DIR: join DIR/sweep.I.csv of shards 1..N into DIR/sweep.csv (and
 * sweep.json, sweep.png unless no_png).  Exit code. */
int  sw_merge(const char *dir, int no_png, int quiet);
/* DIR/sweep.png of the table: measures against one varied parameter, or a
 * heat map for two.  0 (also when the sweep has no picture: *why says why),
 * or -1 after reporting to d. */
int  sw_picture(const char *meta, const SwTable *t, const char *path, const char **why,
                DiagList *d);

/* One CSV field: quoted when it holds a comma, quote or leading/trailing
 * space.  Appends to buf (of cap bytes) at *len. 0 or -1 (too long). */
int  sw_csv_field(char **buf, size_t *len, size_t *cap, const char *s);
/* Split a CSV line into at most max fields (unquoted, malloc'ed).  The
 * number of fields, or -1 for a malformed line. */
int  sw_csv_split(const char *line, char **field, int max);

/*---- workers over MPI (sweep_mpi.c) ----*/

/* Under mpirun with more than one rank: rank 0 hands out the cases and
 * writes the table, the others run cases.  1 when this process is such a
 * run (*rank, *size set), 0 otherwise (no MPI, or one rank). */
int  sw_mpi_start(int *rank, int *size);
void sw_mpi_stop(void);
/* A message to rank `to`; the next message from any rank (*from set; waits,
 * sleeping, until one comes).  0 or -1. */
int  sw_mpi_send(int to, const char *buf, size_t len);
int  sw_mpi_recv(int *from, char **buf, size_t *len);
/* A message is waiting: 1, else 0. */
int  sw_mpi_probe(void);
/* The largest of v over all ranks (every rank calls it). */
int  sw_mpi_max(int v);

#endif
