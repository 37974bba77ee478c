/* An FMI 2.0 / 3.0 co-simulation importer in plain C, with no Python in its process, for the
 * tests and benchmarks (tests/c_importer.py drives it). It builds for Linux (dlopen) and, with
 * Zig's cross compiler, for Windows (LoadLibrary) and Linux arm64.
 *
 *   fmu_importer FMI BINARY RESOURCES TOKEN STEPS H [OPTION ...]
 *
 * FMI is 2 or 3; RESOURCES the resource location as the version wants it (FMI 2: a file URI,
 * FMI 3: a native path ending in a separator); TOKEN the GUID / instantiation token. It loads
 * BINARY, instantiates it, sets the parameters, initialises at t = 0 and takes STEPS steps of H
 * seconds, the inputs held over each step, reading every output given after initialisation and
 * after every step. Options:
 *
 *   --real VR=VALUE, --bool VR=0|1, --string VR=TEXT   parameters, set before initialisation
 *                                                      (strings are read back and printed)
 *   --input VR=KIND:AMPLITUDE:PERIOD   an input; at the start t of each step it is
 *       sin: A sin(2 pi t / P), cos: A cos(2 pi t / P), or tri: a triangle wave of amplitude A and
 *       period P from basic arithmetic only (the same bits on every platform)
 *   --outputs VR,VR,...                the outputs read
 *   --state-at K     after step K: get the FMU state and serialise it; run on to STEPS; set the
 *                    state back and run again, then deserialise the bytes into a new state, set
 *                    it and run again: both reruns must repeat the first run bit for bit
 *   --reset          then terminate, reset, set the parameters again and run again from t = 0:
 *                    the run must repeat bit for bit
 *   --time RUNS      instead: RUNS timed runs (a fresh instance each, its set-up not timed), no rows
 *   --lifecycle RUNS instead: RUNS timings of instantiate, parameters, initialise, terminate, free
 *   --log            the FMU's debug logging on
 *
 * It prints (stdout, numbers with %.17g):
 *   row K T U... Y...   after initialisation (K = 0) and after each step K: the time, the inputs
 *                       held over the step (as set before it) and the outputs
 *   string VR TEXT      each string parameter as read back
 *   check state|reset OK N   each check passed over N rows
 *   python-module PATH  each Python library mapped into this process (Linux: /proc/self/maps;
 *                       Windows: its module list), then python-modules N (0: none)
 *   time-steps R WALL CPU, time-lifecycle R WALL CPU   with --time / --lifecycle: seconds of
 *                       wall-clock and of the process's CPU time
 * and exits 1 on any FMI status other than OK (the call named on stderr) or a failed check.
 *
 * The older, FMI 2.0 only forms (tests written for the Python-hosted FMU):
 *   fmu_importer BINARY URI GUID STEPS H VR_TAU1 VR_TAU2 VR_PHI1 VR_PHI2
 *       tau1 = 0.3 sin(2 pi t), tau2 = 0.1 cos(2 pi t); prints "phi1 phi2" after each step;
 *   fmu_importer --parallel BINARY1 URI1 BINARY2 URI2 GUID   (Linux only)
 *       instantiates two copies at the same moment in two threads; exit 1 if either fails.
 */
#if defined(_WIN32)
#define __USE_MINGW_ANSI_STDIO 1 /* C99 printf (%zu, %.17g exact) whatever the C runtime */
#include <windows.h>
#include <tlhelp32.h>
#else
#include <dlfcn.h>
#include <pthread.h>
#include <time.h>
#endif

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

#include <ctype.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

/* -- the platform: libraries, clock, mapped modules --------------------------------------- */

#if defined(_WIN32)
typedef HMODULE Library;
static Library library_open(const char *path) { return LoadLibraryA(path); }
static void *library_symbol(Library lib, const char *name) { return (void *)GetProcAddress(lib, name); }
static void library_close(Library lib) { FreeLibrary(lib); }
static const char *library_error(void) { return "LoadLibrary failed"; }

static double now(void)
{
    static LARGE_INTEGER frequency;
    LARGE_INTEGER t;
    if (!frequency.QuadPart)
        QueryPerformanceFrequency(&frequency);
    QueryPerformanceCounter(&t);
    return (double)t.QuadPart / (double)frequency.QuadPart;
}

/* the process's CPU time (user and kernel), s */
static double cpu_now(void)
{
    FILETIME created, ended, kernel, user;
    GetProcessTimes(GetCurrentProcess(), &created, &ended, &kernel, &user);
    double k = (double)(((unsigned long long)kernel.dwHighDateTime << 32) | kernel.dwLowDateTime);
    double u = (double)(((unsigned long long)user.dwHighDateTime << 32) | user.dwLowDateTime);
    return 1e-7 * (k + u);
}

/* the process's modules whose file name starts with "python" (python3.dll, python311.dll) */
static void print_python_modules(void)
{
    int n = 0;
    HANDLE snap = CreateToolhelp32Snapshot(TH32CS_SNAPMODULE, 0);
    MODULEENTRY32 m;
    m.dwSize = sizeof m;
    if (snap != INVALID_HANDLE_VALUE && Module32First(snap, &m)) {
        do {
            char name[MAX_MODULE_NAME32 + 1];
            size_t i;
            for (i = 0; m.szModule[i] && i < MAX_MODULE_NAME32; ++i)
                name[i] = (char)tolower((unsigned char)m.szModule[i]);
            name[i] = 0;
            if (strncmp(name, "python", 6) == 0) {
                printf("python-module %s\n", m.szExePath);
                ++n;
            }
        } while (Module32Next(snap, &m));
    }
    if (snap != INVALID_HANDLE_VALUE)
        CloseHandle(snap);
    printf("python-modules %d\n", n);
}
#else
typedef void *Library;
static Library library_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(Library lib, const char *name) { return dlsym(lib, name); }
static void library_close(Library lib) { dlclose(lib); }
static const char *library_error(void) { return dlerror(); }

static double clock_seconds(clockid_t clock)
{
    struct timespec t;
    clock_gettime(clock, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double now(void) { return clock_seconds(CLOCK_MONOTONIC); }
/* the process's CPU time, s: what a machine shared with other work distorts least */
static double cpu_now(void) { return clock_seconds(CLOCK_PROCESS_CPUTIME_ID); }

/* the mapped files that are a Python: libpython*, or modules of a Python's library folders
 * (each file once: /proc/self/maps lists a file's mappings one after another) */
static void print_python_modules(void)
{
    char line[4096], last[4096] = "";
    int n = 0;
    FILE *maps = fopen("/proc/self/maps", "r");
    if (!maps) {
        printf("python-modules unknown (no /proc/self/maps)\n");
        return;
    }
    while (fgets(line, sizeof line, maps)) {
        char *path = strchr(line, '/');
        if (!path)
            continue;
        path[strcspn(path, "\n")] = 0;
        const char *base = strrchr(path, '/') + 1;
        int python = strncmp(base, "libpython", 9) == 0 || strstr(path, "/site-packages/") ||
                     strstr(path, "/lib-dynload/");
        if (python && strcmp(path, last) != 0) {
            printf("python-module %s\n", path);
            ++n;
        }
        strcpy(last, path);
    }
    fclose(maps);
    printf("python-modules %d\n", n);
}
#endif

/* -- the run's description ----------------------------------------------------------------- */

enum { WAVE_SIN, WAVE_COS, WAVE_TRI };
typedef struct { unsigned vr; int wave; double amplitude, period; } Input;
typedef struct { unsigned vr; char kind; const char *text; double value; } Parameter; /* kind r, b, s */

typedef struct {
    int fmi, steps, state_at, reset, time_runs, lifecycle_runs, logging, legacy;
    const char *binary, *resources, *token;
    double h;
    Parameter parameters[64];
    int n_parameters;
    Input inputs[16];
    int n_inputs;
    unsigned outputs[256];
    int n_outputs;
} Run;

static double wave(const Input *in, double t)
{
    if (in->wave == WAVE_SIN)
        return in->amplitude * sin(2 * PI * t / in->period);
    if (in->wave == WAVE_COS)
        return in->amplitude * cos(2 * PI * t / in->period);
    double phase = fmod(t / in->period + 0.25, 1.0); /* 0 at t = -P/4: the wave rises through 0 at t = 0 */
    return in->amplitude * (1.0 - 4.0 * fabs(phase - 0.5));
}

/* -- one FMU, either version ----------------------------------------------------------------- */

typedef struct {
    int fmi;
    Library lib;
    void *instance;
    struct {
        fmi2InstantiateTYPE *Instantiate;
        fmi2FreeInstanceTYPE *FreeInstance;
        fmi2SetupExperimentTYPE *SetupExperiment;
        fmi2EnterInitializationModeTYPE *EnterInitializationMode;
        fmi2ExitInitializationModeTYPE *ExitInitializationMode;
        fmi2TerminateTYPE *Terminate;
        fmi2ResetTYPE *Reset;
        fmi2SetRealTYPE *SetReal;
        fmi2GetRealTYPE *GetReal;
        fmi2SetBooleanTYPE *SetBoolean;
        fmi2SetStringTYPE *SetString;
        fmi2GetStringTYPE *GetString;
        fmi2DoStepTYPE *DoStep;
        fmi2GetFMUstateTYPE *GetFMUstate;
        fmi2SetFMUstateTYPE *SetFMUstate;
        fmi2FreeFMUstateTYPE *FreeFMUstate;
        fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
        fmi2SerializeFMUstateTYPE *SerializeFMUstate;
        fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    } v2;
    struct {
        fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
        fmi3FreeInstanceTYPE *FreeInstance;
        fmi3EnterInitializationModeTYPE *EnterInitializationMode;
        fmi3ExitInitializationModeTYPE *ExitInitializationMode;
        fmi3TerminateTYPE *Terminate;
        fmi3ResetTYPE *Reset;
        fmi3SetFloat64TYPE *SetFloat64;
        fmi3GetFloat64TYPE *GetFloat64;
        fmi3SetBooleanTYPE *SetBoolean;
        fmi3SetStringTYPE *SetString;
        fmi3GetStringTYPE *GetString;
        fmi3DoStepTYPE *DoStep;
        fmi3GetFMUStateTYPE *GetFMUState;
        fmi3SetFMUStateTYPE *SetFMUState;
        fmi3FreeFMUStateTYPE *FreeFMUState;
        fmi3SerializedFMUStateSizeTYPE *SerializedFMUStateSize;
        fmi3SerializeFMUStateTYPE *SerializeFMUState;
        fmi3DeserializeFMUStateTYPE *DeserializeFMUState;
    } v3;
} Fmu;

/* a failed call: its name and status on stderr, exit 1 */
#define CHECK(call)                                                                                 \
    do {                                                                                            \
        int status_ = (int)(call);                                                                  \
        if (status_ != 0) {                                                                         \
            fprintf(stderr, "fmu_importer: %s returned status %d\n", #call, status_);              \
            exit(1);                                                                                \
        }                                                                                           \
    } while (0)

static void fmi2_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                        fmi2String message, ...)
{
    (void)env;
    va_list ap;
    va_start(ap, message);
    fprintf(stderr, "[%s %d %s] ", name ? name : "", (int)status, category ? category : "");
    vfprintf(stderr, message, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void fmi3_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category ? category : "", message ? message : "");
}

static const fmi2CallbackFunctions FMI2_CALLBACKS = {fmi2_logger, calloc, free, NULL, NULL};

static void *symbol(Library lib, const char *name)
{
    void *f = library_symbol(lib, name);
    if (!f) {
        fprintf(stderr, "fmu_importer: the binary exports no %s\n", name);
        exit(1);
    }
    return f;
}

static void fmu_load(Fmu *fmu, int fmi, const char *binary)
{
    memset(fmu, 0, sizeof *fmu);
    fmu->fmi = fmi;
    fmu->lib = library_open(binary);
    if (!fmu->lib) {
        fprintf(stderr, "fmu_importer: cannot load %s: %s\n", binary, library_error());
        exit(1);
    }
#define F2(name) fmu->v2.name = (void *)symbol(fmu->lib, "fmi2" #name)
#define F3(name) fmu->v3.name = (void *)symbol(fmu->lib, "fmi3" #name)
    if (fmi == 2) {
        F2(Instantiate); F2(FreeInstance); F2(SetupExperiment); F2(EnterInitializationMode);
        F2(ExitInitializationMode); F2(Terminate); F2(Reset); F2(SetReal); F2(GetReal); F2(SetBoolean);
        F2(SetString); F2(GetString); F2(DoStep); F2(GetFMUstate); F2(SetFMUstate); F2(FreeFMUstate);
        F2(SerializedFMUstateSize); F2(SerializeFMUstate); F2(DeSerializeFMUstate);
    } else {
        F3(InstantiateCoSimulation); F3(FreeInstance); F3(EnterInitializationMode); F3(ExitInitializationMode);
        F3(Terminate); F3(Reset); F3(SetFloat64); F3(GetFloat64); F3(SetBoolean); F3(SetString); F3(GetString);
        F3(DoStep); F3(GetFMUState); F3(SetFMUState); F3(FreeFMUState); F3(SerializedFMUStateSize);
        F3(SerializeFMUState); F3(DeserializeFMUState);
    }
#undef F2
#undef F3
}

static void fmu_instantiate(Fmu *fmu, const Run *run, const char *name)
{
    if (fmu->fmi == 2)
        fmu->instance = fmu->v2.Instantiate(name, fmi2CoSimulation, run->token, run->resources, &FMI2_CALLBACKS,
                                            fmi2False, run->logging ? fmi2True : fmi2False);
    else
        fmu->instance = fmu->v3.InstantiateCoSimulation(name, run->token, run->resources, fmi3False,
                                                        run->logging ? fmi3True : fmi3False, fmi3False, fmi3False,
                                                        NULL, 0, NULL, fmi3_logger, NULL);
    if (!fmu->instance) {
        fprintf(stderr, "fmu_importer: instantiation failed\n");
        exit(1);
    }
}

static void set_reals(Fmu *fmu, const unsigned *vr, size_t n, const double *values)
{
    if (fmu->fmi == 2)
        CHECK(fmu->v2.SetReal(fmu->instance, vr, n, values));
    else
        CHECK(fmu->v3.SetFloat64(fmu->instance, vr, n, values, n));
}

static void get_reals(Fmu *fmu, const unsigned *vr, size_t n, double *values)
{
    if (fmu->fmi == 2)
        CHECK(fmu->v2.GetReal(fmu->instance, vr, n, values));
    else
        CHECK(fmu->v3.GetFloat64(fmu->instance, vr, n, values, n));
}

static void set_parameters(Fmu *fmu, const Run *run)
{
    for (int i = 0; i < run->n_parameters; ++i) {
        const Parameter *p = &run->parameters[i];
        if (p->kind == 'r') {
            set_reals(fmu, &p->vr, 1, &p->value);
        } else if (p->kind == 'b') {
            if (fmu->fmi == 2) {
                fmi2Boolean b = p->value != 0.0;
                CHECK(fmu->v2.SetBoolean(fmu->instance, &p->vr, 1, &b));
            } else {
                fmi3Boolean b = p->value != 0.0;
                CHECK(fmu->v3.SetBoolean(fmu->instance, &p->vr, 1, &b, 1));
            }
        } else if (fmu->fmi == 2) {
            CHECK(fmu->v2.SetString(fmu->instance, &p->vr, 1, &p->text));
        } else {
            CHECK(fmu->v3.SetString(fmu->instance, &p->vr, 1, &p->text, 1));
        }
    }
}

static void initialise(Fmu *fmu)
{
    if (fmu->fmi == 2) {
        CHECK(fmu->v2.SetupExperiment(fmu->instance, fmi2False, 0.0, 0.0, fmi2False, 0.0));
        CHECK(fmu->v2.EnterInitializationMode(fmu->instance));
        CHECK(fmu->v2.ExitInitializationMode(fmu->instance));
    } else {
        CHECK(fmu->v3.EnterInitializationMode(fmu->instance, fmi3False, 0.0, 0.0, fmi3False, 0.0));
        CHECK(fmu->v3.ExitInitializationMode(fmu->instance));
    }
}

static void do_step(Fmu *fmu, double t, double h)
{
    if (fmu->fmi == 2) {
        CHECK(fmu->v2.DoStep(fmu->instance, t, h, fmi2True));
    } else {
        fmi3Boolean event, terminate, early;
        fmi3Float64 last;
        CHECK(fmu->v3.DoStep(fmu->instance, t, h, fmi3True, &event, &terminate, &early, &last));
        if (terminate || early || last != t + h) {
            fprintf(stderr, "fmu_importer: fmi3DoStep from t = %.17g ended at %.17g (terminate %d, early %d)\n", t,
                    last, (int)terminate, (int)early);
            exit(1);
        }
    }
}

static void terminate(Fmu *fmu)
{
    CHECK(fmu->fmi == 2 ? (int)fmu->v2.Terminate(fmu->instance) : (int)fmu->v3.Terminate(fmu->instance));
}

static void reset(Fmu *fmu) { CHECK(fmu->fmi == 2 ? (int)fmu->v2.Reset(fmu->instance) : (int)fmu->v3.Reset(fmu->instance)); }

static void free_instance(Fmu *fmu)
{
    if (fmu->fmi == 2)
        fmu->v2.FreeInstance(fmu->instance);
    else
        fmu->v3.FreeInstance(fmu->instance);
    fmu->instance = NULL;
}

static const char *get_string(Fmu *fmu, unsigned vr)
{
    const char *text = NULL;
    if (fmu->fmi == 2)
        CHECK(fmu->v2.GetString(fmu->instance, &vr, 1, &text));
    else
        CHECK(fmu->v3.GetString(fmu->instance, &vr, 1, &text, 1));
    return text ? text : "(null)";
}

static void *get_state(Fmu *fmu)
{
    void *state = NULL;
    CHECK(fmu->fmi == 2 ? (int)fmu->v2.GetFMUstate(fmu->instance, &state)
                        : (int)fmu->v3.GetFMUState(fmu->instance, &state));
    return state;
}

static void set_state(Fmu *fmu, void *state)
{
    CHECK(fmu->fmi == 2 ? (int)fmu->v2.SetFMUstate(fmu->instance, state) : (int)fmu->v3.SetFMUState(fmu->instance, state));
}

static void free_state(Fmu *fmu, void **state)
{
    CHECK(fmu->fmi == 2 ? (int)fmu->v2.FreeFMUstate(fmu->instance, state)
                        : (int)fmu->v3.FreeFMUState(fmu->instance, state));
}

static unsigned char *serialize(Fmu *fmu, void *state, size_t *size)
{
    if (fmu->fmi == 2)
        CHECK(fmu->v2.SerializedFMUstateSize(fmu->instance, state, size));
    else
        CHECK(fmu->v3.SerializedFMUStateSize(fmu->instance, state, size));
    unsigned char *bytes = malloc(*size ? *size : 1);
    if (!bytes) {
        fprintf(stderr, "fmu_importer: out of memory\n");
        exit(1);
    }
    if (fmu->fmi == 2)
        CHECK(fmu->v2.SerializeFMUstate(fmu->instance, state, (fmi2Byte *)bytes, *size));
    else
        CHECK(fmu->v3.SerializeFMUState(fmu->instance, state, bytes, *size));
    return bytes;
}

static void *deserialize(Fmu *fmu, const unsigned char *bytes, size_t size)
{
    void *state = NULL;
    if (fmu->fmi == 2)
        CHECK(fmu->v2.DeSerializeFMUstate(fmu->instance, (const fmi2Byte *)bytes, size, &state));
    else
        CHECK(fmu->v3.DeserializeFMUState(fmu->instance, bytes, size, &state));
    return state;
}

/* -- the run ----------------------------------------------------------------------------------- */

/* A row: the time, the inputs held over the step, the outputs after it. */
static size_t row_width(const Run *run) { return 1 + (size_t)run->n_inputs + (size_t)run->n_outputs; }

static void input_values(const Run *run, int k, double *u)
{
    for (int i = 0; i < run->n_inputs; ++i)
        u[i] = wave(&run->inputs[i], k * run->h);
}

/* Steps `from` .. `to` - 1 of the run, each row into rows[k + 1] (rows[0]: after initialisation). */
static void run_steps(Fmu *fmu, const Run *run, int from, int to, double *rows)
{
    size_t w = row_width(run);
    unsigned in_vr[16];
    for (int i = 0; i < run->n_inputs; ++i)
        in_vr[i] = run->inputs[i].vr;
    for (int k = from; k < to; ++k) {
        double *row = rows + (size_t)(k + 1) * w;
        double t = k * run->h;
        input_values(run, k, row + 1);
        set_reals(fmu, in_vr, (size_t)run->n_inputs, row + 1);
        do_step(fmu, t, run->h);
        row[0] = (k + 1) * run->h;
        get_reals(fmu, run->outputs, (size_t)run->n_outputs, row + 1 + run->n_inputs);
    }
}

/* Instantiate, set the parameters, initialise and read row 0 (the inputs' start values: none set yet). */
static void start(Fmu *fmu, const Run *run, const char *name, double *rows)
{
    fmu_instantiate(fmu, run, name);
    set_parameters(fmu, run);
    initialise(fmu);
    size_t w = row_width(run);
    memset(rows, 0, w * sizeof *rows);
    unsigned in_vr[16];
    for (int i = 0; i < run->n_inputs; ++i)
        in_vr[i] = run->inputs[i].vr;
    get_reals(fmu, in_vr, (size_t)run->n_inputs, rows + 1);
    get_reals(fmu, run->outputs, (size_t)run->n_outputs, rows + 1 + run->n_inputs);
}

static void compare(const char *what, const double *a, const double *b, int from, int to, size_t w)
{
    for (int k = from; k <= to; ++k)
        for (size_t j = 0; j < w; ++j)
            if (memcmp(&a[(size_t)k * w + j], &b[(size_t)k * w + j], sizeof(double)) != 0) {
                fprintf(stderr, "fmu_importer: check %s failed: row %d column %zu is %.17g, first run %.17g\n", what, k,
                        j, b[(size_t)k * w + j], a[(size_t)k * w + j]);
                exit(1);
            }
    printf("check %s OK %d\n", what, to - from + 1);
}

static double *new_rows(const Run *run)
{
    double *rows = calloc((size_t)(run->steps + 1) * row_width(run), sizeof *rows);
    if (!rows) {
        fprintf(stderr, "fmu_importer: out of memory for %d rows\n", run->steps + 1);
        exit(1);
    }
    return rows;
}

static void print_rows(const Run *run, const double *rows)
{
    size_t w = row_width(run);
    for (int k = 0; k <= run->steps; ++k) {
        const double *row = rows + (size_t)k * w;
        if (run->legacy) {
            if (k > 0)
                printf("%.17g %.17g\n", row[1 + run->n_inputs], row[2 + run->n_inputs]);
            continue;
        }
        printf("row %d", k);
        for (size_t j = 0; j < w; ++j)
            printf(" %.17g", row[j]);
        putchar('\n');
    }
}

static int simulate(const Run *run)
{
    Fmu fmu;
    fmu_load(&fmu, run->fmi, run->binary);
    double *rows = new_rows(run), *again = new_rows(run);
    size_t w = row_width(run);
    start(&fmu, run, "fmu_importer", rows);
    for (int i = 0; i < run->n_parameters; ++i)
        if (run->parameters[i].kind == 's')
            printf("string %u %s\n", run->parameters[i].vr, get_string(&fmu, run->parameters[i].vr));
    int split = run->state_at > 0 && run->state_at < run->steps ? run->state_at : run->steps;
    run_steps(&fmu, run, 0, split, rows);
    if (split < run->steps) {
        void *state = get_state(&fmu);
        size_t size;
        unsigned char *bytes = serialize(&fmu, state, &size);
        run_steps(&fmu, run, split, run->steps, rows);
        set_state(&fmu, state);
        run_steps(&fmu, run, split, run->steps, again);
        compare("state", rows, again, split + 1, run->steps, w);
        void *restored = deserialize(&fmu, bytes, size);
        set_state(&fmu, restored);
        memset(again, 0, (size_t)(run->steps + 1) * w * sizeof *again);
        run_steps(&fmu, run, split, run->steps, again);
        compare("serialized-state", rows, again, split + 1, run->steps, w);
        free_state(&fmu, &state);
        free_state(&fmu, &restored);
        free(bytes);
    }
    terminate(&fmu);
    if (run->reset) {
        reset(&fmu);
        set_parameters(&fmu, run);
        initialise(&fmu);
        memset(again, 0, (size_t)(run->steps + 1) * w * sizeof *again);
        run_steps(&fmu, run, 0, run->steps, again);
        compare("reset", rows, again, 1, run->steps, w);
        terminate(&fmu);
    }
    free_instance(&fmu);
    print_rows(run, rows);
    if (!run->legacy)
        print_python_modules();
    free(rows);
    free(again);
    library_close(fmu.lib);
    return 0;
}

/* --time: each run a fresh instance, initialised untimed; the steps timed (inputs precomputed) */
static int time_steps(const Run *run)
{
    Fmu fmu;
    fmu_load(&fmu, run->fmi, run->binary);
    double *rows = new_rows(run);
    size_t w = row_width(run);
    unsigned in_vr[16];
    for (int i = 0; i < run->n_inputs; ++i)
        in_vr[i] = run->inputs[i].vr;
    double *u = calloc((size_t)run->steps * (run->n_inputs ? (size_t)run->n_inputs : 1), sizeof *u);
    for (int k = 0; k < run->steps; ++k)
        input_values(run, k, u + (size_t)k * (size_t)run->n_inputs);
    for (int r = 0; r < run->time_runs; ++r) {
        start(&fmu, run, "timed", rows);
        double t0 = now(), c0 = cpu_now();
        for (int k = 0; k < run->steps; ++k) {
            set_reals(&fmu, in_vr, (size_t)run->n_inputs, u + (size_t)k * (size_t)run->n_inputs);
            do_step(&fmu, k * run->h, run->h);
            get_reals(&fmu, run->outputs, (size_t)run->n_outputs, rows + (size_t)(k + 1) * w + 1 + run->n_inputs);
        }
        double t1 = now(), c1 = cpu_now();
        printf("time-steps %d %.9g %.9g\n", r, t1 - t0, c1 - c0);
        terminate(&fmu);
        free_instance(&fmu);
    }
    print_python_modules();
    free(u);
    free(rows);
    return 0;
}

/* --lifecycle: instantiate, set the parameters, initialise, read the outputs, terminate, free */
static int time_lifecycle(const Run *run)
{
    Fmu fmu;
    fmu_load(&fmu, run->fmi, run->binary);
    double *rows = new_rows(run);
    for (int r = 0; r < run->lifecycle_runs; ++r) {
        double t0 = now(), c0 = cpu_now();
        start(&fmu, run, "lifecycle", rows);
        terminate(&fmu);
        free_instance(&fmu);
        double t1 = now(), c1 = cpu_now();
        printf("time-lifecycle %d %.9g %.9g\n", r, t1 - t0, c1 - c0);
    }
    print_python_modules();
    free(rows);
    return 0;
}

/* -- the command line -------------------------------------------------------------------------- */

static void usage(const char *why)
{
    fprintf(stderr, "fmu_importer: %s\nusage: fmu_importer 2|3 BINARY RESOURCES TOKEN STEPS H [--real VR=V] "
            "[--bool VR=0|1] [--string VR=TEXT] [--input VR=sin|cos|tri:A:P] [--outputs VR,...] [--state-at K] "
            "[--reset] [--time RUNS] [--lifecycle RUNS] [--log]\n", why);
    exit(2);
}

static unsigned parse_vr(const char *text, char **end)
{
    unsigned long vr = strtoul(text, end, 10);
    if (*end == text)
        usage("a value reference is not a number");
    return (unsigned)vr;
}

static void parse_parameter(Run *run, char kind, const char *text)
{
    if (run->n_parameters == (int)(sizeof run->parameters / sizeof *run->parameters))
        usage("too many parameters");
    Parameter *p = &run->parameters[run->n_parameters++];
    char *end;
    p->kind = kind;
    p->vr = parse_vr(text, &end);
    if (*end != '=')
        usage("a parameter is VR=VALUE");
    p->text = end + 1;
    p->value = kind == 's' ? 0.0 : strtod(p->text, NULL);
}

static void parse_input(Run *run, const char *text)
{
    if (run->n_inputs == (int)(sizeof run->inputs / sizeof *run->inputs))
        usage("too many inputs");
    Input *in = &run->inputs[run->n_inputs++];
    char *end;
    in->vr = parse_vr(text, &end);
    if (strncmp(end, "=sin:", 5) == 0)
        in->wave = WAVE_SIN;
    else if (strncmp(end, "=cos:", 5) == 0)
        in->wave = WAVE_COS;
    else if (strncmp(end, "=tri:", 5) == 0)
        in->wave = WAVE_TRI;
    else
        usage("an input is VR=sin|cos|tri:AMPLITUDE:PERIOD");
    in->amplitude = strtod(end + 5, &end);
    if (*end != ':')
        usage("an input is VR=sin|cos|tri:AMPLITUDE:PERIOD");
    in->period = strtod(end + 1, NULL);
    if (!(in->period > 0))
        usage("an input's period must be positive");
}

static void parse_outputs(Run *run, const char *text)
{
    char *end;
    while (*text) {
        if (run->n_outputs == (int)(sizeof run->outputs / sizeof *run->outputs))
            usage("too many outputs");
        run->outputs[run->n_outputs++] = parse_vr(text, &end);
        text = *end == ',' ? end + 1 : end;
        if (*end && *end != ',')
            usage("outputs are VR,VR,...");
    }
}

static int legacy(char **argv)
{
    Run run = {.fmi = 2, .legacy = 1, .binary = argv[1], .resources = argv[2], .token = argv[3],
               .steps = atoi(argv[4]), .h = atof(argv[5]), .n_inputs = 2, .n_outputs = 2};
    run.inputs[0] = (Input){(unsigned)atoi(argv[6]), WAVE_SIN, 0.3, 1.0};
    run.inputs[1] = (Input){(unsigned)atoi(argv[7]), WAVE_COS, 0.1, 1.0};
    run.outputs[0] = (unsigned)atoi(argv[8]);
    run.outputs[1] = (unsigned)atoi(argv[9]);
    return simulate(&run);
}

#if !defined(_WIN32)
static const char *copies[2][2], *parallel_guid;
static pthread_barrier_t together;

static void *instantiate_copy(void *which)
{
    const char **copy = copies[(long)which];
    Library lib = library_open(copy[0]);
    fmi2InstantiateTYPE *instantiate = lib ? (fmi2InstantiateTYPE *)library_symbol(lib, "fmi2Instantiate") : NULL;
    fmi2FreeInstanceTYPE *release = lib ? (fmi2FreeInstanceTYPE *)library_symbol(lib, "fmi2FreeInstance") : NULL;
    pthread_barrier_wait(&together);
    fmi2Component c = instantiate && release ? instantiate(which ? "b" : "a", fmi2CoSimulation, parallel_guid, copy[1],
                                                           &FMI2_CALLBACKS, fmi2False, fmi2False)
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
#endif

int main(int argc, char **argv)
{
#if !defined(_WIN32)
    if (argc == 7 && strcmp(argv[1], "--parallel") == 0)
        return parallel(argv);
#endif
    if (argc == 10 && strcmp(argv[1], "2") != 0 && strcmp(argv[1], "3") != 0)
        return legacy(argv);
    if (argc < 7 || (strcmp(argv[1], "2") != 0 && strcmp(argv[1], "3") != 0))
        usage("the FMI version (2 or 3), binary, resources, token, steps and step size come first");
    Run run = {.fmi = atoi(argv[1]), .binary = argv[2], .resources = argv[3], .token = argv[4],
               .steps = atoi(argv[5]), .h = strtod(argv[6], NULL)};
    if (run.steps < 0 || !(run.h > 0))
        usage("STEPS must be >= 0 and H positive");
    for (int i = 7; i < argc; ++i) {
        const char *a = argv[i], *next = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--reset") == 0) {
            run.reset = 1;
        } else if (strcmp(a, "--log") == 0) {
            run.logging = 1;
        } else if (!next) {
            usage("an option lacks its value");
        } else if (strcmp(a, "--real") == 0) {
            parse_parameter(&run, 'r', argv[++i]);
        } else if (strcmp(a, "--bool") == 0) {
            parse_parameter(&run, 'b', argv[++i]);
        } else if (strcmp(a, "--string") == 0) {
            parse_parameter(&run, 's', argv[++i]);
        } else if (strcmp(a, "--input") == 0) {
            parse_input(&run, argv[++i]);
        } else if (strcmp(a, "--outputs") == 0) {
            parse_outputs(&run, argv[++i]);
        } else if (strcmp(a, "--state-at") == 0) {
            run.state_at = atoi(argv[++i]);
        } else if (strcmp(a, "--time") == 0) {
            run.time_runs = atoi(argv[++i]);
        } else if (strcmp(a, "--lifecycle") == 0) {
            run.lifecycle_runs = atoi(argv[++i]);
        } else {
            usage("unknown option");
        }
    }
    if (run.time_runs > 0)
        return time_steps(&run);
    if (run.lifecycle_runs > 0)
        return time_lifecycle(&run);
    return simulate(&run);
}
