/* measure.h: what PLECS's data cursors answer, on one recorded trace.
 * A trace is n samples (t[i], y[i]) with t non-decreasing; two samples with
 * equal t are a discontinuity, and the value "at" that time is the one after
 * it.  Between samples the trace is linear.  `flange measure` (cmd_measure)
 * is the command-line face of these functions.
 * SPDX-License-Identifier: MIT */
#ifndef FLANGE_MEASURE_H
#define FLANGE_MEASURE_H

#include <stddef.h>

/* The part of a trace inside [t0, t1] (NAN = open end), as a fresh copy
 * (free *wt and *wy) whose ends are interpolated at t0 and t1.  The window is
 * clipped to the trace's extent.  0, or -1 when no data lies inside it. */
int    meas_window(const double *t, const double *y, size_t n, double t0, double t1,
                   double **wt, double **wy, size_t *wn);

/* Value at time T (linear interpolation; after a jump at T).  NAN outside. */
double meas_at(const double *t, const double *y, size_t n, double T);
/* Largest / smallest value (NaNs skipped); *targ (may be NULL) gets the time of
 * its first occurrence.  NAN for an empty trace. */
double meas_max(const double *t, const double *y, size_t n, double *targ);
double meas_min(const double *t, const double *y, size_t n, double *targ);
/* Time averages of the piecewise-linear trace: integral / duration.  A trace
 * of zero duration gives its last value. */
double meas_mean(const double *t, const double *y, size_t n);
double meas_rms(const double *t, const double *y, size_t n);
/* Mean spacing of successive local maxima.  The least-squares line is taken
 * out first (so an oscillation on a ramp still has maxima), a maximum must
 * stand out by 2 % of the trace's range on both sides (so numerical ripple
 * is not counted), and each is placed by a parabola through its neighbours.
 * NAN when fewer than two maxima are found. */
double meas_period(const double *t, const double *y, size_t n);
/* First time the trace reaches `level` after being on one side of it
 * (interpolated; a jump across it counts at the jump).  NAN if never. */
double meas_cross(const double *t, const double *y, size_t n, double level);

/* The main frequencies of a trace: a least-squares fit of a line plus
 * sinusoids to the samples, the sinusoids found one at a time from the
 * largest peaks of a Hann-windowed spectrum and refined by Gauss-Newton
 * (meas_fit.c).  Exact, to rounding, for a line plus sinusoids over 1.5 or
 * more periods of each; components less than about 1.5 bins (1.5 / T Hz)
 * apart are not told apart.  Up to k (at most MEAS_FFT_MAX) components,
 * largest amplitude (peak, not rms) first; a component needs a whole period
 * in the window and more than two samples per period on average.  Returns
 * how many were found (0 when the trace is too short, has non-finite values
 * or no oscillation), or -1 when out of memory. */
#define MEAS_FFT_MAX 32
int    meas_fft(const double *t, const double *y, size_t n, int k, double *freq, double *amp);
/* Frequency of the largest component, NAN if none. */
double meas_freq(const double *t, const double *y, size_t n);
/* Amplitude (peak) of the component at frequency f: least-squares fit of
 * c + a cos + b sin over the whole periods of f that end at the trace's end.
 * NAN, with the reason in info->why (info may be NULL), when the trace is shorter than
 * one period, has fewer than two samples per period of f on average there,
 * has non-finite values there, or its samples cannot tell the three
 * functions apart (a singular fit). */
typedef enum { MEAS_OK, MEAS_SHORT, MEAS_ALIASED, MEAS_NONFINITE, MEAS_SINGULAR } MeasWhy;
typedef struct MeasAmpInfo {
    MeasWhy why;
    size_t  n;           /* samples in the whole periods fitted */
    double  span;        /* their time span [s] */
} MeasAmpInfo;
double meas_amp(const double *t, const double *y, size_t n, double f, MeasAmpInfo *info);

/* flange measure CSV TRACE OPTION...; argv[0] is the first argument after
 * the command name.  Exit codes: 0 done, 1 data error, 2 usage error. */
int    cmd_measure(int argc, char **argv);

#endif
