/* Reading a standalone plant FMU's model data; see model.h. Every count, index and string
 * reference is checked before use: a damaged file is refused with the reason, never read
 * out of bounds. */
#include "model.h"

#include "resources.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MODEL_FILE "armrobot_plant.bin"
enum { FORMAT = 1, HEADER = 24, MAX_FILE = 64 << 20 };
static const char MAGIC[8] = {'A', 'R', 'M', 'P', 'L', 'A', 'N', 'T'};

typedef struct {
    const double *v;
    size_t n, at;
    const char **strings;
    size_t n_strings;
    char *why;
    size_t why_size;
    int failed;
} Reader;

static void fail(Reader *r, const char *what, const char *problem)
{
    if (!r->failed)
        snprintf(r->why, r->why_size, "%s: %s (at value %zu of %zu)", what, problem, r->at, r->n);
    r->failed = 1;
}

static double take(Reader *r, const char *what)
{
    if (r->failed)
        return 0.0;
    if (r->at >= r->n) {
        fail(r, what, "the file ends early");
        return 0.0;
    }
    return r->v[r->at++];
}

static long take_integer(Reader *r, double low, double high, const char *what)
{
    double v = take(r, what);
    if (!r->failed && !(v >= low && v <= high && v == floor(v)))
        fail(r, what, "not an allowed integer");
    return r->failed ? (long)low : (long)v;
}

static const char *take_string(Reader *r, const char *what)
{
    long k = take_integer(r, 0, (double)r->n_strings - 1, what);
    return r->failed ? "" : r->strings[k];
}

static size_t take_count(Reader *r, size_t record, const char *what)
{
    long n = take_integer(r, 0, (double)(r->n - r->at), what);
    if (!r->failed && record && (size_t)n > (r->n - r->at) / record)
        fail(r, what, "more records than the file holds");
    return r->failed ? 0 : (size_t)n;
}

static uint32_t u32(const unsigned char *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }

/* The file's strings: NUL-terminated, one after another; their count in *n. */
static const char **split_strings(char *bytes, size_t size, size_t *n)
{
    size_t count = 0;
    for (size_t i = 0; i < size; ++i)
        count += bytes[i] == 0;
    const char **out = calloc(count ? count : 1, sizeof *out);
    if (!out)
        return NULL;
    for (size_t i = 0, k = 0; i < size; ++k) {
        out[k] = bytes + i;
        i += strlen(bytes + i) + 1;
    }
    *n = count;
    return out;
}

static int compare_vr(const void *a, const void *b)
{
    unsigned x = ((const Variable *)a)->vr, y = ((const Variable *)b)->vr;
    return (x > y) - (x < y);
}

static void read_variables(Reader *r, Model *m)
{
    m->n_variables = take_count(r, 11, "variables count");
    m->variables = calloc(m->n_variables ? m->n_variables : 1, sizeof *m->variables);
    if (!m->variables) {
        fail(r, "variables", "out of memory");
        return;
    }
    for (size_t i = 0; !r->failed && i < m->n_variables; ++i) {
        Variable *v = &m->variables[i];
        v->vr = (unsigned)take_integer(r, 1, UINT32_MAX, "variable value reference");
        v->name = take_string(r, "variable name");
        v->unit = take_string(r, "variable unit");
        v->causality = (int)take_integer(r, CAUSALITY_INPUT, CAUSALITY_PARAMETER, "variable causality");
        v->type = (int)take_integer(r, TYPE_REAL, TYPE_STRING, "variable type");
        v->tunable = (int)take_integer(r, 0, 1, "variable tunable");
        v->role = (int)take_integer(r, ROLE_PLANT, ROLE_COUNT - 1, "variable role");
        v->start = take(r, "variable start");
        v->has_range = (int)take_integer(r, 0, 1, "variable has a range");
        v->low = take(r, "variable low");
        v->high = take(r, "variable high");
        if (!r->failed && (v->role == ROLE_PLANT) != (v->causality != CAUSALITY_PARAMETER))
            fail(r, v->name, "a parameter without a role, or an input or output with one");
        if (!r->failed && v->role == ROLE_SIDE && (v->type != TYPE_STRING || (v->start != SIDE_RIGHT && v->start != SIDE_LEFT)))
            fail(r, v->name, "the side is not a string parameter starting at right or left");
        if (!r->failed && v->role != ROLE_SIDE && v->type == TYPE_STRING)
            fail(r, v->name, "a string variable other than the side");
    }
    if (r->failed)
        return;
    qsort(m->variables, m->n_variables, sizeof *m->variables, compare_vr);
    for (size_t i = 1; i < m->n_variables; ++i)
        if (m->variables[i].vr == m->variables[i - 1].vr)
            fail(r, m->variables[i].name, "a value reference given twice");
    for (int role = ROLE_SIDE; !r->failed && role < ROLE_COUNT; ++role) {
        size_t found = 0;
        for (size_t i = 0; i < m->n_variables; ++i)
            found += m->variables[i].role == role;
        int optional = role == ROLE_HEIGHT || role == ROLE_MASS;
        if (found > 1 || (!optional && found == 0) || (optional && (int)found != m->has_subject))
            fail(r, "variables", "a parameter role missing or given twice");
    }
}

static void read_named(Reader *r, Named *named, const char *what)
{
    named->name = take_string(r, what);
    named->rotation = (int)take_integer(r, 0, 1, what);
}

static void read_side(Reader *r, Model *m, Side *s, Named **names)
{
    s->available = (int)take_integer(r, 0, 1, "side available");
    if (r->failed || !s->available)
        return;
    s->label = take_string(r, "side label");
    read_named(r, &s->theta[0], "side theta 1");
    read_named(r, &s->theta[1], "side theta 2");
    s->n_ranges = take_count(r, 2, "side ranges count");
    *names = calloc(s->n_ranges ? s->n_ranges : 1, sizeof **names);
    if (!*names) {
        fail(r, "side ranges", "out of memory");
        return;
    }
    for (size_t i = 0; !r->failed && i < s->n_ranges; ++i)
        read_named(r, &(*names)[i], "side range name");
    s->ranges = *names;
    s->blob_size = (size_t)take_integer(r, 35, (double)r->n, "side blob size");
    s->forces_at = (size_t)take_integer(r, 35, (double)r->n, "side FORCES start");
    s->forces_end = (size_t)take_integer(r, 0, (double)r->n, "side FORCES end");
    s->vector_size = (size_t)take_integer(r, 0, (double)r->n, "side vector size");
    s->n_terms = (int)take_integer(r, 0, SUBJECT_TERMS, "side subject terms");
    if (r->failed)
        return;
    if (!(s->forces_at < s->forces_end && s->forces_end <= s->blob_size))
        fail(r, "side FORCES section", "outside the blob");
    if (s->vector_size != s->blob_size + VECTOR_EXTRA(s->n_ranges))
        fail(r, "side vector size", "not the blob, the start map, two friction records and the ranges");
    if (s->n_terms != 0 && s->n_terms != SUBJECT_TERMS)
        fail(r, "side subject terms", "neither none nor five");
    if (s->n_terms && !m->has_subject)
        fail(r, "side subject terms", "given for a model without an arm");
    size_t total = s->vector_size * (size_t)(1 + s->n_terms);
    if (!r->failed && total > r->n - r->at)
        fail(r, "side vector", "more values than the file holds");
    if (r->failed)
        return;
    s->vector = r->v + r->at;
    r->at += total;
}

static void read_model(Reader *r, Model *m)
{
    m->token = take_string(r, "token");
    m->robot = take_string(r, "robot");
    m->arm = take_string(r, "arm");
    m->source_file = take_string(r, "source file");
    m->fixed_structure = (int)take_integer(r, 0, 1, "fixed structure");
    m->has_subject = (int)take_integer(r, 0, 1, "has a subject");
    m->built_side = (int)take_integer(r, SIDE_RIGHT, SIDE_LEFT, "built side");
    m->built_height = take(r, "built height");
    m->built_mass = take(r, "built mass");
    m->height_low = take(r, "lowest height");
    m->height_high = take(r, "highest height");
    m->max_internal_steps = take(r, "internal step limit");
    if (!r->failed && !(m->max_internal_steps >= 1))
        fail(r, "internal step limit", "below one");
    read_variables(r, m);
    m->named = NULL;
    Named *names[2] = {NULL, NULL};
    read_side(r, m, &m->sides[0], &names[0]);
    read_side(r, m, &m->sides[1], &names[1]);
    /* both sides' range names live in one block, freed with the model */
    size_t n0 = m->sides[0].available ? m->sides[0].n_ranges : 0, n1 = m->sides[1].available ? m->sides[1].n_ranges : 0;
    m->named = calloc(n0 + n1 + 1, sizeof *m->named);
    if (m->named) {
        if (names[0]) memcpy(m->named, names[0], n0 * sizeof *m->named);
        if (names[1]) memcpy(m->named + n0, names[1], n1 * sizeof *m->named);
        m->sides[0].ranges = m->named;
        m->sides[1].ranges = m->named + n0;
    } else {
        fail(r, "names", "out of memory");
    }
    free(names[0]);
    free(names[1]);
    if (!r->failed && !m->sides[m->built_side].available)
        fail(r, "sides", "the built side is missing");
    if (!r->failed && r->at != r->n)
        fail(r, "file", "values after the last side");
}

Model *model_read(const char *folder, char *why, size_t why_size)
{
    FILE *f = resources_open(folder, MODEL_FILE);
    if (!f) {
        snprintf(why, why_size, "%s/%s cannot be opened: is the resource location right?", folder, MODEL_FILE);
        return NULL;
    }
    long length = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    int too_large = length > MAX_FILE;
    unsigned char *bytes = length >= 0 && !too_large && fseek(f, 0, SEEK_SET) == 0 ? malloc(length ? (size_t)length : 1)
                                                                                  : NULL;
    size_t size = bytes ? fread(bytes, 1, (size_t)length, f) : 0;
    fclose(f);
    Model *m = bytes && size == (size_t)length ? calloc(1, sizeof *m) : NULL;
    if (!m || size < HEADER || memcmp(bytes, MAGIC, 8) != 0 || u32(bytes + 8) != FORMAT) {
        snprintf(why, why_size, "%s/%s %s", folder, MODEL_FILE,
                 too_large ? "is larger than 64 MiB" : !m ? "cannot be read" :
                 "is not an armrobot plant model of this format (wrong header)");
        free(bytes);
        free(m);
        return NULL;
    }
    size_t n_values = u32(bytes + 12), n_chars = u32(bytes + 16);
    if (size != HEADER + 8 * n_values + n_chars || (n_chars && bytes[size - 1] != 0)) {
        snprintf(why, why_size, "%s/%s: %zu bytes, but its header says %zu values and %zu string bytes "
                 "(truncated or damaged)", folder, MODEL_FILE, size, n_values, n_chars);
        free(bytes);
        free(m);
        return NULL;
    }
    uint32_t sum = 2166136261u; /* FNV-1a of everything after the header (armrobot.fmu.standalone.checksum) */
    for (size_t i = HEADER; i < size; ++i)
        sum = (sum ^ bytes[i]) * 16777619u;
    if (sum != u32(bytes + 20)) {
        snprintf(why, why_size, "%s/%s is damaged (its checksum does not match)", folder, MODEL_FILE);
        free(bytes);
        free(m);
        return NULL;
    }
    m->file = bytes;
    /* HEADER is a multiple of 8 and malloc aligns: the values can be read in place (little-endian) */
    Reader r = {(const double *)(bytes + HEADER), n_values, 0, NULL, 0, why, why_size, 0};
    r.strings = split_strings((char *)bytes + HEADER + 8 * n_values, n_chars, &r.n_strings);
    for (size_t i = 0; i < n_values; ++i)
        if (!isfinite(r.v[i])) {
            r.at = i;
            fail(&r, "values", "not finite");
            break;
        }
    if (!r.strings)
        fail(&r, "strings", "out of memory");
    if (!r.failed)
        read_model(&r, m);
    free(r.strings); /* the pointers taken from it point into the file's bytes */
    if (r.failed) {
        char reason[512];
        snprintf(reason, sizeof reason, "%s", why);
        snprintf(why, why_size, "%s/%s: %s", folder, MODEL_FILE, reason);
        model_free(m);
        return NULL;
    }
    return m;
}

void model_free(Model *m)
{
    if (!m)
        return;
    free(m->variables);
    free(m->named);
    free(m->file);
    free(m);
}

const Variable *model_variable(const Model *m, unsigned vr)
{
    size_t lo = 0, hi = m->n_variables;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (m->variables[mid].vr == vr)
            return &m->variables[mid];
        if (m->variables[mid].vr < vr)
            lo = mid + 1;
        else
            hi = mid;
    }
    return NULL;
}

void model_vector(const Model *m, int side, double h, double mass, double *out)
{
    const Side *s = &m->sides[side];
    const double *t0 = s->vector;
    size_t n = s->vector_size;
    double dh = h - m->built_height, dm = mass - m->built_mass;
    if (!s->n_terms || (dh == 0.0 && dm == 0.0)) {
        memcpy(out, t0, n * sizeof *out);
        return;
    }
    const double *t1 = t0 + n, *t2 = t1 + n, *t3 = t2 + n, *t4 = t3 + n, *t5 = t4 + n;
    for (size_t i = 0; i < n; ++i)
        out[i] = t0[i] + dh * (t1[i] + dh * t2[i]) + dm * (t3[i] + dh * (t4[i] + dh * t5[i]));
}
