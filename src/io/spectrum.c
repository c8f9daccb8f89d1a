/* Spectra at wavelengths to linear sRGB, as Mitsuba 3's RGB variants load
 * them (the constants are Mitsuba's, so that both renderers give a scene's
 * spectrum the same colour). */
#include "io/cie.h"

/* Mitsuba's normalisations: 1 / (the integral of y over 360-830 nm) and
 * 1 / (that of y times D65), so that a unit reflectance under D65 has Y = 1. */
#define CIE_Y_NORMALIZATION (1.0 / 106.7502593994140625)
#define CIE_D65_NORMALIZATION (1.0 / 98.99741751876255)
#define STEPS 1000

/* The tables linearly interpolated at nm (inside [360, 830]). */
static double table_at(const float *t, double nm)
{
    double x = (nm - CIE_MIN_NM) * (CIE_SAMPLES - 1) / (CIE_MAX_NM - CIE_MIN_NM);
    int i = (int)x;
    if (i < 0) i = 0;
    if (i > CIE_SAMPLES - 2) i = CIE_SAMPLES - 2;
    double w = x - i;
    return (1.0 - w) * (double)t[i] + w * (double)t[i + 1];
}

static vec3 xyz_to_srgb(double x, double y, double z)
{
    return v3((float)(3.240479 * x - 1.537150 * y - 0.498535 * z), (float)(-0.969256 * x + 1.875991 * y + 0.041556 * z),
              (float)(0.055648 * x - 0.204043 * y + 1.057311 * z));
}

vec3 spectrum_to_srgb(const double *nm, const double *value, size_t n, bool emissive)
{
    double x = 0.0, y = 0.0, z = 0.0;
    size_t seg = 0;
    for (int i = 0; i < STEPS; ++i) {
        double w = CIE_MIN_NM + (double)i / (STEPS - 1) * (CIE_MAX_NM - CIE_MIN_NM);
        if (w < nm[0] || w > nm[n - 1]) continue;
        while (seg + 2 < n && nm[seg + 1] <= w) ++seg;
        double w0 = nm[seg], w1 = nm[seg + 1];
        double v = w1 > w0 ? value[seg] + (value[seg + 1] - value[seg]) * (w - w0) / (w1 - w0) : value[seg];
        double k = emissive ? 1.0 : table_at(cie_d65, w) * CIE_D65_NORMALIZATION;
        x += table_at(cie1931_x, w) * v * k;
        y += table_at(cie1931_y, w) * v * k;
        z += table_at(cie1931_z, w) * v * k;
    }
    double s = (CIE_MAX_NM - CIE_MIN_NM) * CIE_Y_NORMALIZATION / STEPS;
    vec3 c = xyz_to_srgb(x * s, y * s, z * s);
    float hi = emissive ? INFINITY : 1.0f;
    c.x = fminf(fmaxf(c.x, 0.0f), hi);
    c.y = fminf(fmaxf(c.y, 0.0f), hi);
    c.z = fminf(fmaxf(c.z, 0.0f), hi);
    return c;
}

vec3 spectrum_uniform_emission_srgb(double value)
{
    return v3_scale(xyz_to_srgb(1.0, 1.0, 1.0), (float)value);
}
