/* Numbers and names in messages as armrobot's Python writes them (the Python-hosted FMU and
 * the rest of armrobot give the same messages). */
#ifndef ARMROBOT_TEXT_H
#define ARMROBOT_TEXT_H

#include <stddef.h>

/* repr(x) of a Python float: the shortest text that reads back as x ("0.1", "1e-05", "2.0"). */
void text_repr(double x, char *out, size_t size);

/* format(x, ".{precision}g") (precision 0: "g", i.e. 6), "nan" and "inf" as Python writes them. */
void text_g(double x, int precision, char *out, size_t size);

/* repr(s) of a Python str: quoted, with backslash escapes for quotes and control characters. */
void text_repr_string(const char *s, char *out, size_t size);

#endif
