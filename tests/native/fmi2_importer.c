/* A minimal FMI 2.0 co-simulation importer with no Python in its process: it loads the
 * FMU binary, which must then start an interpreter of its own. Used by tests/test_fmu.py.
 *
 *   fmi2_importer BINARY RESOURCE_URI GUID STEPS STEP_SIZE VR_TAU1 VR_TAU2 VR_PHI1 VR_PHI2
 *
 * Applies tau1 = 0.3 sin(2 pi t), tau2 = 0.1 cos(2 pi t) held over each step and prints
 * "phi1 phi2" after every step; exit status 1 on any non-OK FMI status.
 *
 *   fmi2_importer --parallel BINARY1 RESOURCE_URI1 BINARY2 RESOURCE_URI2 GUID
 *
 * instantiates two copies of an FMU (unpacked twice) at the same moment in two threads,
 * the race in which both copies would start an interpreter; exit status 1 if either fails. */
#include <dlfcn.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Component;
typedef int Status; /* fmi2Status: 0 OK */
typedef struct Callbacks Callbacks;
typedef Component (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef Status (*Setup)(Component, int, double, double, int, double);
typedef Status (*Call)(Component);
typedef Status (*SetReals)(Component, const unsigned *, size_t, const double *);
typedef Status (*GetReals)(Component, const unsigned *, size_t, double *);
typedef Status (*Step)(Component, double, double, int);
typedef void (*Free)(Component);
struct Callbacks {
    void (*logger)(void *, const char *, Status, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void (*step_finished)(void *, Status);
    void *environment;
};

static void logger(void *env, const char *name, Status status, const char *category, const char *message, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name, status, category);
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

#define LOAD(type, name) type name = (type)dlsym(lib, #name); if (!name) { fprintf(stderr, "no %s\n", #name); return 1; }
#define OK(call) do { Status s_ = (call); if (s_ != 0) { fprintf(stderr, "%s -> %d\n", #call, s_); return 1; } } while (0)

static const char *copies[2][2], *parallel_guid;
static pthread_barrier_t together;

static void *instantiate_copy(void *which)
{
    const char **copy = copies[(long)which];
    void *lib = dlopen(copy[0], RTLD_NOW | RTLD_LOCAL);
    Instantiate instantiate = lib ? (Instantiate)dlsym(lib, "fmi2Instantiate") : NULL;
    Free release = lib ? (Free)dlsym(lib, "fmi2FreeInstance") : NULL;
    static Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    pthread_barrier_wait(&together);
    Component c = instantiate && release ? instantiate(which ? "b" : "a", 1, parallel_guid, copy[1], &callbacks, 0, 0)
                                         : NULL;
    if (c)
        release(c);
    return c ? which : (void *)-1;
}

static int parallel(char **argv)
{
    copies[0][0] = argv[2], copies[0][1] = argv[3], copies[1][0] = argv[4], copies[1][1] = argv[5];
    parallel_guid = argv[6];
    pthread_barrier_init(&together, NULL, 2);
    pthread_t threads[2];
    void *result[2];
    for (long i = 0; i < 2; ++i)
        pthread_create(&threads[i], NULL, instantiate_copy, (void *)i);
    for (int i = 0; i < 2; ++i)
        pthread_join(threads[i], &result[i]);
    return result[0] == (void *)-1 || result[1] == (void *)-1;
}

int main(int argc, char **argv)
{
    if (argc == 7 && strcmp(argv[1], "--parallel") == 0)
        return parallel(argv);
    if (argc != 10) {
        fprintf(stderr, "usage: %s BINARY URI GUID STEPS H VR_TAU1 VR_TAU2 VR_PHI1 VR_PHI2\n", argv[0]);
        return 2;
    }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "%s\n", dlerror()); return 1; }
    LOAD(Instantiate, fmi2Instantiate)
    LOAD(Setup, fmi2SetupExperiment)
    LOAD(Call, fmi2EnterInitializationMode)
    LOAD(Call, fmi2ExitInitializationMode)
    LOAD(SetReals, fmi2SetReal)
    LOAD(GetReals, fmi2GetReal)
    LOAD(Step, fmi2DoStep)
    LOAD(Call, fmi2Terminate)
    LOAD(Free, fmi2FreeInstance)
    Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    Component c = fmi2Instantiate("native", 1, argv[3], argv[2], &callbacks, 0, 0);
    if (!c) return 1;
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    unsigned tau[2] = {(unsigned)atoi(argv[6]), (unsigned)atoi(argv[7])};
    unsigned phi[2] = {(unsigned)atoi(argv[8]), (unsigned)atoi(argv[9])};
    OK(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0));
    OK(fmi2EnterInitializationMode(c));
    OK(fmi2ExitInitializationMode(c));
    for (int k = 0; k < steps; ++k) {
        double t = k * h, u[2] = {0.3 * sin(2 * M_PI * t), 0.1 * cos(2 * M_PI * t)}, y[2];
        OK(fmi2SetReal(c, tau, 2, u));
        OK(fmi2DoStep(c, t, h, 1));
        OK(fmi2GetReal(c, phi, 2, y));
        printf("%.17g %.17g\n", y[0], y[1]);
    }
    OK(fmi2Terminate(c));
    fmi2FreeInstance(c);
    return 0;
}
