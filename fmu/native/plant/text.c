/* Python-like number and string texts; see text.h. */
#include "text.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int special(double x, char *out, size_t size)
{
    if (isnan(x))
        snprintf(out, size, "nan");
    else if (isinf(x))
        snprintf(out, size, x > 0 ? "inf" : "-inf");
    else
        return 0;
    return 1;
}

void text_repr(double x, char *out, size_t size)
{
    if (special(x, out, size))
        return;
    if (x == 0.0) {
        snprintf(out, size, signbit(x) ? "-0.0" : "0.0");
        return;
    }
    char e[40];
    for (int p = 1; p <= 17; ++p) { /* the fewest significant digits that read back as x */
        snprintf(e, sizeof e, "%.*e", p - 1, x);
        if (strtod(e, NULL) == x)
            break;
    }
    /* e is [-]d[.ddd]e[+-]XX: its digits and exponent */
    const char *p = e;
    int negative = *p == '-';
    p += negative;
    char digits[20];
    size_t n = 0;
    for (; *p && *p != 'e'; ++p)
        if (*p != '.')
            digits[n++] = *p;
    while (n > 1 && digits[n - 1] == '0')
        --n;
    digits[n] = 0;
    int exponent = atoi(p + 1);
    char body[64];
    if (exponent >= -4 && exponent < 16) { /* fixed notation, with at least one digit after the point */
        size_t k = 0;
        if (exponent < 0) {
            k += (size_t)snprintf(body, sizeof body, "0.");
            for (int z = 0; z < -exponent - 1; ++z)
                body[k++] = '0';
            k += (size_t)snprintf(body + k, sizeof body - k, "%s", digits);
        } else {
            for (int i = 0; i <= exponent; ++i)
                body[k++] = (size_t)i < n ? digits[i] : '0';
            body[k++] = '.';
            if ((size_t)exponent + 1 < n)
                k += (size_t)snprintf(body + k, sizeof body - k, "%s", digits + exponent + 1);
            else
                body[k++] = '0';
            body[k] = 0;
        }
    } else if (n > 1) {
        snprintf(body, sizeof body, "%c.%se%c%02d", digits[0], digits + 1, exponent < 0 ? '-' : '+', abs(exponent));
    } else {
        snprintf(body, sizeof body, "%ce%c%02d", digits[0], exponent < 0 ? '-' : '+', abs(exponent));
    }
    snprintf(out, size, "%s%s", negative ? "-" : "", body);
}

void text_g(double x, int precision, char *out, size_t size)
{
    if (!special(x, out, size))
        snprintf(out, size, "%.*g", precision > 0 ? precision : 6, x);
}

void text_repr_string(const char *s, char *out, size_t size)
{
    int single = strchr(s, '\'') != NULL, dbl = strchr(s, '"') != NULL;
    char quote = single && !dbl ? '"' : '\'';
    size_t k = 0;
    if (size < 3) {
        if (size)
            out[0] = 0;
        return;
    }
    out[k++] = quote;
    for (const unsigned char *p = (const unsigned char *)s; *p && k + 6 < size; ++p) {
        if (*p == '\\' || *p == (unsigned char)quote) {
            out[k++] = '\\';
            out[k++] = (char)*p;
        } else if (*p == '\n') {
            out[k++] = '\\', out[k++] = 'n';
        } else if (*p == '\r') {
            out[k++] = '\\', out[k++] = 'r';
        } else if (*p == '\t') {
            out[k++] = '\\', out[k++] = 't';
        } else if (*p < 0x20 || *p == 0x7f) {
            k += (size_t)snprintf(out + k, size - k, "\\x%02x", *p);
        } else {
            out[k++] = (char)*p;
        }
    }
    out[k++] = quote;
    out[k] = 0;
}
