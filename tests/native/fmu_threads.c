/* Two instances of an FMU stepping at once in two threads, and many instantiate / initialise /
 * free cycles; -DFMI=2 or -DFMI=3. Used by tests/test_standalone_threads.py.
 *
 *   fmu_threads threads BINARY RESOURCES TOKEN EXPERIMENT
 *       instance a runs the experiment (experiment.h), instance b the same with every input
 *       negated, first each alone (one after the other), then both at once in two threads that
 *       start together; prints "same 1" if each concurrent run equals its sequential run bit for
 *       bit, then instance a's rows ("row HEX ...");
 *   fmu_threads cycles BINARY RESOURCES TOKEN EXPERIMENT N
 *       N cycles of instantiate, set the parameters, initialise, one step, terminate, free;
 *       prints "rss CYCLES KIB" after the first 10 % and after the last cycle.
 *   fmu_threads race
 *       two threads write one variable unsynchronised: ThreadSanitizer must report it.
 * BINARY "-" takes the FMI functions linked into this program (a sanitizer build of the sources,
 * linked with -rdynamic). Exit status 1 on any status other than OK. */
#define _GNU_SOURCE
#if FMI == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif
#include "experiment.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <unistd.h>

static void *library;
static const char *resources, *token;
static Experiment e;

static void *function(const char *name)
{
    void *f = dlsym(library, name);
    if (!f) {
        fprintf(stderr, "no %s\n", name);
        exit(1);
    }
    return f;
}

#define OK(call)                                                                                    \
    do {                                                                                            \
        int s_ = (call);                                                                            \
        if (s_ != 0) {                                                                              \
            fprintf(stderr, "%s -> %d\n", #call, s_);                                               \
            return 0;                                                                               \
        }                                                                                           \
    } while (0)

#if FMI == 2
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)env; (void)name; (void)category;
    if (status > fmi2Warning) {
        va_list args;
        va_start(args, message);
        vfprintf(stderr, message, args);
        fputc('\n', stderr);
        va_end(args);
    }
}
static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};
typedef fmi2Component Handle;
#else
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env; (void)category;
    if (status > fmi3Warning)
        fprintf(stderr, "%s\n", message);
}
typedef fmi3Instance Handle;
#endif

/* An initialised instance with the experiment's parameters; NULL on failure. */
static Handle start(const char *name)
{
    Handle h;
#if FMI == 2
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s", resources);
    h = ((fmi2InstantiateTYPE *)function("fmi2Instantiate"))(name, fmi2CoSimulation, token, uri, &CALLBACKS,
                                                               fmi2False, fmi2False);
    if (!h)
        return NULL;
    OK(((fmi2SetupExperimentTYPE *)function("fmi2SetupExperiment"))(h, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    OK(((fmi2EnterInitializationModeTYPE *)function("fmi2EnterInitializationMode"))(h));
    for (int i = 0; i < e.n_parameters; ++i) {
        const Item *p = &e.parameters[i];
        fmi2Boolean b = p->value != 0.0;
        OK(p->is_bool ? ((fmi2SetBooleanTYPE *)function("fmi2SetBoolean"))(h, &p->vr, 1, &b)
                      : ((fmi2SetRealTYPE *)function("fmi2SetReal"))(h, &p->vr, 1, &p->value));
    }
    OK(((fmi2ExitInitializationModeTYPE *)function("fmi2ExitInitializationMode"))(h));
#else
    h = ((fmi3InstantiateCoSimulationTYPE *)function("fmi3InstantiateCoSimulation"))(
        name, token, resources, fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0, NULL, logger, NULL);
    if (!h)
        return NULL;
    OK(((fmi3EnterInitializationModeTYPE *)function("fmi3EnterInitializationMode"))(h, fmi3False, 0.0, 0.0, fmi3False,
                                                                                     0.0));
    for (int i = 0; i < e.n_parameters; ++i) {
        const Item *p = &e.parameters[i];
        fmi3Boolean b = p->value != 0.0;
        OK(p->is_bool ? ((fmi3SetBooleanTYPE *)function("fmi3SetBoolean"))(h, &p->vr, 1, &b, 1)
                      : ((fmi3SetFloat64TYPE *)function("fmi3SetFloat64"))(h, &p->vr, 1, &p->value, 1));
    }
    OK(((fmi3ExitInitializationModeTYPE *)function("fmi3ExitInitializationMode"))(h));
#endif
    return h;
}

static int step(Handle h, int k, double sign, double *outputs)
{
    unsigned in[MAX_ITEMS], out[MAX_ITEMS];
    double u[MAX_ITEMS];
    for (int i = 0; i < e.n_inputs; ++i) {
        in[i] = e.inputs[i].vr;
        u[i] = sign * experiment_row(&e, k)[i];
    }
    for (int i = 0; i < e.n_outputs; ++i)
        out[i] = e.outputs[i].vr;
#if FMI == 2
    OK(((fmi2SetRealTYPE *)function("fmi2SetReal"))(h, in, (size_t)e.n_inputs, u));
    OK(((fmi2DoStepTYPE *)function("fmi2DoStep"))(h, k * e.step, e.step, fmi2True));
    OK(((fmi2GetRealTYPE *)function("fmi2GetReal"))(h, out, (size_t)e.n_outputs, outputs));
#else
    fmi3Boolean event, terminate, early;
    fmi3Float64 last;
    OK(((fmi3SetFloat64TYPE *)function("fmi3SetFloat64"))(h, in, (size_t)e.n_inputs, u, (size_t)e.n_inputs));
    OK(((fmi3DoStepTYPE *)function("fmi3DoStep"))(h, k * e.step, e.step, fmi3True, &event, &terminate, &early, &last));
    OK(((fmi3GetFloat64TYPE *)function("fmi3GetFloat64"))(h, out, (size_t)e.n_outputs, outputs, (size_t)e.n_outputs));
#endif
    return 1;
}

static void finish(Handle h)
{
#if FMI == 2
    ((fmi2TerminateTYPE *)function("fmi2Terminate"))(h);
    ((fmi2FreeInstanceTYPE *)function("fmi2FreeInstance"))(h);
#else
    ((fmi3TerminateTYPE *)function("fmi3Terminate"))(h);
    ((fmi3FreeInstanceTYPE *)function("fmi3FreeInstance"))(h);
#endif
}

typedef struct {
    const char *name;
    double sign;
    double *rows; /* steps x n_outputs */
    pthread_barrier_t *together;
    int ok;
} Run;

static void *run(void *argument)
{
    Run *r = argument;
    if (r->together)
        pthread_barrier_wait(r->together);
    Handle h = start(r->name);
    r->ok = h != NULL;
    for (int k = 0; r->ok && k < e.steps; ++k)
        r->ok = step(h, k, r->sign, r->rows + (size_t)k * e.n_outputs);
    if (h)
        finish(h);
    return NULL;
}

static int threads(void)
{
    size_t size = (size_t)e.steps * e.n_outputs * sizeof(double);
    Run alone[2] = {{"a", 1.0, malloc(size), NULL, 0}, {"b", -1.0, malloc(size), NULL, 0}};
    pthread_barrier_t together;
    pthread_barrier_init(&together, NULL, 2);
    Run at_once[2] = {{"a", 1.0, malloc(size), &together, 0}, {"b", -1.0, malloc(size), &together, 0}};
    run(&alone[0]);
    run(&alone[1]);
    pthread_t t[2];
    for (int i = 0; i < 2; ++i)
        pthread_create(&t[i], NULL, run, &at_once[i]);
    for (int i = 0; i < 2; ++i)
        pthread_join(t[i], NULL);
    if (!alone[0].ok || !alone[1].ok || !at_once[0].ok || !at_once[1].ok)
        return 1;
    printf("same %d\n", memcmp(alone[0].rows, at_once[0].rows, size) == 0 && memcmp(alone[1].rows, at_once[1].rows, size) == 0);
    printf("differ %d\n", memcmp(alone[0].rows, alone[1].rows, size) != 0);
    for (int k = 0; k < e.steps; ++k)
        print_row(stdout, alone[0].rows + (size_t)k * e.n_outputs, e.n_outputs);
    for (int i = 0; i < 2; ++i) {
        free(alone[i].rows);
        free(at_once[i].rows);
    }
    return 0;
}

static long rss_kib(void)
{
    FILE *f = fopen("/proc/self/statm", "r");
    long pages = 0, resident = 0;
    if (f && fscanf(f, "%ld %ld", &pages, &resident) != 2)
        resident = 0;
    if (f)
        fclose(f);
    return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

static int cycles(int n)
{
    double outputs[MAX_ITEMS];
    for (int c = 1; c <= n; ++c) {
        Handle h = start("cycle");
        if (!h || !step(h, 0, 1.0, outputs))
            return 1;
        finish(h);
        if (c == n / 10 || c == n)
            printf("rss %d %ld\n", c, rss_kib());
    }
    return 0;
}

static long shared_counter;

static void *race(void *argument)
{
    for (int i = 0; i < 1000; ++i)
        shared_counter += (long)argument;
    return NULL;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "race") == 0) {
        pthread_t t[2];
        for (long i = 0; i < 2; ++i)
            pthread_create(&t[i], NULL, race, (void *)(i + 1));
        for (int i = 0; i < 2; ++i)
            pthread_join(t[i], NULL);
        printf("%ld\n", shared_counter);
        return 0;
    }
    if (argc < 6) {
        fprintf(stderr, "usage: %s threads|cycles BINARY RESOURCES TOKEN EXPERIMENT [N]\n", argv[0]);
        return 2;
    }
    library = dlopen(strcmp(argv[2], "-") == 0 ? NULL : argv[2], RTLD_NOW | RTLD_LOCAL); /* NULL: this program */
    if (!library) {
        fprintf(stderr, "%s\n", dlerror());
        return 1;
    }
    resources = argv[3];
    token = argv[4];
    if (!experiment_read(argv[5], &e)) {
        fprintf(stderr, "cannot read the experiment %s\n", argv[5]);
        return 2;
    }
    int status = strcmp(argv[1], "threads") == 0 ? threads() : cycles(argc > 6 ? atoi(argv[6]) : 2000);
    free(e.table);
    return status;
}
