/* The experiment file of tests/standalone_fmus.py (write_experiment), for the C drivers:
 *
 *   step HEX | steps N | real NAME VR HEX | bool NAME VR 0|1 | input NAME VR | output NAME VR |
 *   row HEX ...  (the inputs of one step)
 *
 * and printing a step's outputs as "row HEX ..." (exact), which the test reads back. */
#ifndef EXPERIMENT_H
#define EXPERIMENT_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { MAX_ITEMS = 128, MAX_NAME = 128 };

typedef struct {
    char name[MAX_NAME];
    unsigned vr;
    double value;
    int is_bool;
} Item;

typedef struct {
    double step;
    int steps;
    int n_parameters, n_inputs, n_outputs;
    Item parameters[MAX_ITEMS], inputs[MAX_ITEMS], outputs[MAX_ITEMS];
    double *table; /* steps x n_inputs */
} Experiment;

static int experiment_read(const char *path, Experiment *e)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    memset(e, 0, sizeof *e);
    char word[32], name[MAX_NAME], value[64];
    unsigned vr;
    int row = 0;
    while (fscanf(f, "%31s", word) == 1) {
        if (strcmp(word, "step") == 0 && fscanf(f, "%63s", value) == 1) {
            e->step = strtod(value, NULL);
        } else if (strcmp(word, "steps") == 0 && fscanf(f, "%d", &e->steps) == 1) {
            e->table = calloc((size_t)e->steps * MAX_ITEMS, sizeof *e->table);
        } else if ((strcmp(word, "real") == 0 || strcmp(word, "bool") == 0) &&
                   fscanf(f, "%127s %u %63s", name, &vr, value) == 3 && e->n_parameters < MAX_ITEMS) {
            Item *p = &e->parameters[e->n_parameters++];
            snprintf(p->name, sizeof p->name, "%s", name);
            p->vr = vr;
            p->value = strtod(value, NULL);
            p->is_bool = word[0] == 'b';
        } else if ((strcmp(word, "input") == 0 || strcmp(word, "output") == 0) && fscanf(f, "%127s %u", name, &vr) == 2) {
            Item *list = word[0] == 'i' ? e->inputs : e->outputs;
            int *n = word[0] == 'i' ? &e->n_inputs : &e->n_outputs;
            if (*n < MAX_ITEMS) {
                snprintf(list[*n].name, sizeof list[*n].name, "%s", name);
                list[(*n)++].vr = vr;
            }
        } else if (strcmp(word, "row") == 0 && e->table && row < e->steps) {
            for (int i = 0; i < e->n_inputs; ++i)
                if (fscanf(f, "%63s", value) == 1)
                    e->table[(size_t)row * MAX_ITEMS + i] = strtod(value, NULL);
            ++row;
        } else {
            fclose(f);
            return 0;
        }
    }
    fclose(f);
    return e->table != NULL && row == e->steps;
}

static const double *experiment_row(const Experiment *e, int k) { return e->table + (size_t)k * MAX_ITEMS; }

static void print_row(FILE *out, const double *values, int n)
{
    fputs("row", out);
    for (int i = 0; i < n; ++i)
        fprintf(out, " %a", values[i]);
    fputc('\n', out);
}

/* 1 if a libpython is mapped into this process */
static inline int python_mapped(void)
{
    FILE *maps = fopen("/proc/self/maps", "r");
    char line[4096];
    int found = 0;
    while (maps && fgets(line, sizeof line, maps))
        found |= strstr(line, "libpython") != NULL;
    if (maps)
        fclose(maps);
    return found;
}

#endif
