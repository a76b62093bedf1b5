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

/* Spectrum of a time-uniform resampling (least-squares line removed, Hann
 * window, FFTW): up to k components, largest first, each frequency refined
 * by interpolation between bins and each amplitude (peak, not rms) fitted by
 * least squares at the refined frequencies.  Returns how many were found
 * (0 when the trace is too short or has no oscillation), or -1 when out of
 * memory. */
int    meas_fft(const double *t, const double *y, size_t n, int k, double *freq, double *amp);
/* Frequency of the largest non-DC component, NAN if none. */
double meas_freq(const double *t, const double *y, size_t n);
/* Amplitude (peak) of the component at frequency f: least-squares fit of
 * c + a cos + b sin over the whole periods of f that end at the trace's end.
 * NAN when the trace is shorter than one period. */
double meas_amp(const double *t, const double *y, size_t n, double f);

/* flange measure CSV TRACE OPTION...; argv[0] is the first argument after
 * the command name.  Exit codes: 0 done, 1 data error, 2 usage error. */
int    cmd_measure(int argc, char **argv);

#endif
