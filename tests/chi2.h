/* Chi-square helpers shared by the sampler tests (header only; every test
 * program is one file). */
#ifndef PN_TESTS_CHI2_H
#define PN_TESTS_CHI2_H

#include <math.h>
#include <stddef.h>

/* The regularised upper incomplete gamma function Q(a, x), the chi-square
 * survival function at Q(dof / 2, stat / 2): the series of P for x < a + 1,
 * else the continued fraction for Q by the modified Lentz method. */
static inline double gamma_q(double a, double x)
{
    if (x <= 0.0) return 1.0;
    double lg = lgamma(a);
    if (x < a + 1.0) {
        double term = 1.0 / a, sum = term;
        for (int n = 1; n < 10000; ++n) {
            term *= x / (a + n);
            sum += term;
            if (fabs(term) < fabs(sum) * 1e-15) break;
        }
        return 1.0 - sum * exp(-x + a * log(x) - lg);
    }
    const double tiny = 1e-300;
    double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
    for (int i = 1; i < 10000; ++i) {
        double an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if (fabs(d) < tiny) d = tiny;
        c = b + an / c;
        if (fabs(c) < tiny) c = tiny;
        d = 1.0 / d;
        double del = d * c;
        h *= del;
        if (fabs(del - 1.0) < 1e-15) break;
    }
    return exp(-x + a * log(x) - lg) * h;
}

/* Pearson's statistic of observed against expected counts over n bins,
 * bins expecting fewer than 5 pooled into one (the approximation needs
 * that many); samples in a pool that expects none give +inf. *dof gets
 * the degrees of freedom (bins used - 1). */
static inline double chi2_pooled(const double *obs, const double *expect, size_t n, int *dof)
{
    double stat = 0.0, pool_o = 0.0, pool_e = 0.0;
    int used = 0;
    for (size_t i = 0; i < n; ++i) {
        if (expect[i] < 5.0) {
            pool_o += obs[i];
            pool_e += expect[i];
            continue;
        }
        stat += (obs[i] - expect[i]) * (obs[i] - expect[i]) / expect[i];
        ++used;
    }
    if (pool_e > 0.0) {
        stat += (pool_o - pool_e) * (pool_o - pool_e) / pool_e;
        ++used;
    } else if (pool_o > 0.0) {
        stat = INFINITY;
    }
    *dof = used - 1;
    return stat;
}

#endif
