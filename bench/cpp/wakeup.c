/* The host's own wake-up lateness at 1 kHz, measured apart from the runtime so its share of the
 * runtime's period error and SYNC->TPDO latency is visible.
 *
 * Sleeps to absolute CLOCK_MONOTONIC deadlines k * period (clock_nanosleep TIMER_ABSTIME, as
 * uwml_rt's rtos::sleep_until_ns does) and records how late each wake-up is. No real-time
 * priority unless the caller runs it under chrt. Prints one JSON object (percentiles in µs).
 *
 * With SPIN_US > 0 it wakes as uwml_rt's hybrid wake-up ([run] wake_spin_us) does: sleep to
 * deadline - SPIN_US, then read the clock in a loop until the deadline.
 *
 * usage: wakeup [CYCLES [PERIOD_US [SPIN_US]]]   (default 100000 cycles of 1000 µs, no spin)
 */
#define _GNU_SOURCE
#include <stdint.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <time.h>

static uint64_t now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

int main(int argc, char **argv) {
  long n = argc > 1 ? atol(argv[1]) : 100000;
  long period_us = argc > 2 ? atol(argv[2]) : 1000;
  long spin_us = argc > 3 ? atol(argv[3]) : 0;
  if (n < 10 || period_us < 10 || spin_us < 0 || spin_us > period_us / 2) {
    fprintf(stderr, "usage: wakeup [CYCLES>=10 [PERIOD_US>=10 [SPIN_US 0..PERIOD_US/2]]]\n");
    return 2;
  }
  const uint64_t spin = (uint64_t)spin_us * 1000ull;
  double *late = malloc(sizeof(double) * (size_t)n);
  double *perr = malloc(sizeof(double) * (size_t)n);
  if (!late || !perr) return 1;
  uint64_t prev = 0;
  const uint64_t period = (uint64_t)period_us * 1000ull;
  const uint64_t t0 = now_ns() + 2 * period;
  long missed = 0;
  for (long k = 0; k < n; ++k) {
    uint64_t target = t0 + (uint64_t)k * period;
    uint64_t coarse = target - spin;
    struct timespec ts = {(time_t)(coarse / 1000000000ull), (long)(coarse % 1000000000ull)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) != 0) {
    }
    while (spin && now_ns() < target) {
    }
    const uint64_t woke = now_ns();
    double l = (double)(woke - target) / 1000.0;
    late[k] = l;
    /* |interval between consecutive wake-ups - period|: the runtime's "period error" metric. */
    perr[k] = k == 0 ? 0.0 : fabs((double)(woke - prev) - (double)period) / 1000.0;
    prev = woke;
    if (l > (double)period_us) ++missed;
  }
  qsort(late, (size_t)n, sizeof(double), cmp);
  qsort(perr + 1, (size_t)(n - 1), sizeof(double), cmp);
  const double *pe = perr + 1;
  const long m = n - 1;
  printf("{\"cycles\": %ld, \"period_us\": %ld, \"spin_us\": %ld, \"lateness_us\": {\"p50\": %.2f, \"p99\": %.2f, "
         "\"p999\": %.2f, \"max\": %.2f}, \"period_error_us\": {\"p50\": %.2f, \"p99\": %.2f, "
         "\"p999\": %.2f, \"max\": %.2f}, \"wakeups_later_than_one_period\": %ld}\n",
         n, period_us, spin_us, late[n / 2], late[(long)(n * 0.99)], late[(long)(n * 0.999)], late[n - 1],
         pe[m / 2], pe[(long)(m * 0.99)], pe[(long)(m * 0.999)], pe[m - 1], missed);
  free(late);
  free(perr);
  return 0;
}
