/* A seeded fuzzer of an armrobot plant FMU's FMI functions, for AddressSanitizer and
 * UndefinedBehaviorSanitizer builds. The FMU's own sources/ are compiled and linked into this
 * program (-DFUZZ_FMI=2 or -DFUZZ_FMI=3 picks the FMI version), so that the sanitizers see
 * every access the FMU makes. Used by tests/test_standalone_fuzz.py.
 *
 *   fuzz_fmi MODE SEED ITERATIONS RESOURCES TOKEN VARIABLES [SCRATCH] [BLOB...]
 *
 * RESOURCES is the unpacked FMU's resources folder, TOKEN its GUID / instantiation token,
 * VARIABLES a text file with one line per model variable: "vr kind causality start low high"
 * (kind r, b or s; causality i, o, p or x for time; start, low, high as numbers, nan if none).
 * MODE:
 *   calls           random call sequences over every FMI function of the version, on up to
 *                   three instances: every order (wrong states, reset anywhere, states freed
 *                   twice), NaN, infinite, huge and negative arguments, invalid and duplicate
 *                   value references, wrong types, NULL pointers, nValues != nValueReferences;
 *   states          serialized FMU states: real ones from every mode, each truncated at every
 *                   length and extended, with flipped bytes and altered fields, random bytes,
 *                   and the BLOB files (states of other FMUs and models), each then set and used;
 *   model-truncate  resources/armrobot_plant.bin (copied to SCRATCH) cut at every length, and
 *                   cut at every value count and string length with its header made to agree;
 *   model-flip      the model file with 1 to 4 random bytes changed (ITERATIONS files);
 *   model-values    the model file with one or two of its float64 values replaced by a value
 *                   near or related to it (counts +- 1, 0, -1, huge, another index, ...);
 *   model-use       an instance of the model file in SCRATCH (as it is) used ITERATIONS times;
 *   empty-arrays    every getter and setter with no values and NULL arrays, in every mode;
 *   many-strings    the side read as a string more times in one call than the model has variables;
 *   dump-state      writes one serialized state (after a few steps) to the file SCRATCH;
 *   self-test-*     a read past a heap block (-heap), a signed overflow (-overflow), a leak
 *                   (-leak): the sanitizers of this build must report each.
 * Known findings a run steps around, so that it can look for others while they are open
 * (tests/test_standalone_fuzz.py passes those whose reproducer still fails):
 *   FUZZ_AVOID=null-empty-strings  no get string of zero values into a NULL array;
 *   FUZZ_AVOID=many-strings        no get string of more values than the model has variables;
 *   FUZZ_AVOID=restore-time        a refused setFMUState that changes the instance is noted, not fatal;
 *   FUZZ_PROTECT=a-b,c-d           the model modes leave the file's bytes [a, b), [c, d) alone.
 * Iteration k of a mode draws from a generator seeded with (SEED, k), so that any one of them
 * replays alone: FUZZ_FIRST=k with ITERATIONS 1, FUZZ_TRACE=1 to print every call.
 *
 * Besides what the sanitizers catch, each call is checked: its status is an FMI status; an
 * error on an instance with a logger says why through it, in a declared log category; a call
 * the FMI state machine forbids in the instance's state is refused; outputs read in a good
 * state are finite. A problem prints "FUZZ PROBLEM: ..." with the seed and iteration and exits
 * with status 3; the summary line "fuzz MODE: ..." ends a clean run (status 0).
 */
#define _XOPEN_SOURCE 700 /* truncate */
#if FUZZ_FMI == 2
#include "fmi2Functions.h"
#else
#include "fmi3Functions.h"
#endif

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* -- the generator --------------------------------------------------------------------- */

static uint64_t rng;
static unsigned long long seed, iteration;
static int tracing;

static uint64_t mix(uint64_t z)
{
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static uint64_t next64(void) { return mix(rng += 0x9e3779b97f4a7c15ull); } /* splitmix64 */

static unsigned below(unsigned n) { return n ? (unsigned)(next64() % n) : 0; }
static int chance(unsigned percent) { return below(100) < percent; }
static double uniform(double low, double high) { return low + (high - low) * (double)(next64() >> 11) / 9007199254740992.0; }

/* iteration k's stream starts at a point of the sequence hashed from (seed, k): streams of
 * neighbouring iterations do not overlap */
static void start_iteration(unsigned long long k)
{
    iteration = k;
    rng = mix(mix(seed ^ 0x5851f42d4c957f2dull) + k);
}

/* -- problems and the trace -------------------------------------------------------------- */

static const char *mode_name = "";

static void problem(const char *format, ...)
{
    va_list args;
    va_start(args, format);
    printf("FUZZ PROBLEM (mode %s, seed %llu, iteration %llu): ", mode_name, seed, iteration);
    vprintf(format, args);
    printf("\n");
    va_end(args);
    fflush(stdout);
    exit(3);
}

static void trace(const char *format, ...)
{
    if (!tracing)
        return;
    va_list args;
    va_start(args, format);
    fprintf(stderr, "  call: ");
    vfprintf(stderr, format, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static int avoided(const char *finding)
{
    const char *list = getenv("FUZZ_AVOID");
    size_t n = strlen(finding);
    for (const char *p = list; p && (p = strstr(p, finding)) != NULL; p += n)
        if ((p == list || p[-1] == ',') && (p[n] == 0 || p[n] == ','))
            return 1;
    return 0;
}

/* -- the model's variables ----------------------------------------------------------------- */

typedef struct {
    unsigned vr;
    char kind, causality;
    double start, low, high;
} Var;

static Var vars[512];
static size_t n_vars;
static unsigned largest_vr;

static void read_variables(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f)
        problem("cannot read the variables file %s", path);
    char kind[8], causality[8], start[64], low[64], high[64];
    unsigned vr;
    while (n_vars < sizeof vars / sizeof *vars &&
           fscanf(f, "%u %7s %7s %63s %63s %63s", &vr, kind, causality, start, low, high) == 6) {
        Var *v = &vars[n_vars++];
        v->vr = vr;
        v->kind = kind[0];
        v->causality = causality[0];
        v->start = strtod(start, NULL);
        v->low = strtod(low, NULL);
        v->high = strtod(high, NULL);
        if (vr > largest_vr)
            largest_vr = vr;
    }
    fclose(f);
    if (!n_vars)
        problem("no variables in %s", path);
}

static const Var *random_var(void) { return &vars[below((unsigned)n_vars)]; }

static const Var *var_of(char kind, char causality)
{
    size_t count = 0;
    for (size_t i = 0; i < n_vars; ++i)
        count += vars[i].kind == kind && (!causality || vars[i].causality == causality);
    if (!count)
        return NULL;
    size_t pick = below((unsigned)count);
    for (size_t i = 0; i < n_vars; ++i)
        if (vars[i].kind == kind && (!causality || vars[i].causality == causality) && pick-- == 0)
            return &vars[i];
    return NULL;
}

/* a value reference: mostly one of the model's, else 0, one past the last, or any */
static unsigned random_vr(void)
{
    switch (below(10)) {
    case 0: return 0;
    case 1: return largest_vr + 1 + below(3);
    case 2: return (unsigned)next64();
    default: return random_var()->vr;
    }
}

static double odd_double(void)
{
    static const double odd[] = {0.0, -0.0, 1.0, -1.0, NAN, INFINITY, -INFINITY, DBL_MAX, -DBL_MAX, DBL_MIN,
                                 5e-324, 1e300, -1e300, 1e-300, 0.5, 1e-3, 1e3, 1e9, -1e9, 4294967296.0,
                                 -2147483649.0, 9.3e18, 1e-6, 0.1, 2.5, 1e-14, 1e-12, 20.0, -20.0, 250.0};
    if (chance(60))
        return odd[below(sizeof odd / sizeof *odd)];
    if (chance(50))
        return uniform(-30.0, 30.0);
    uint64_t bits = next64();
    double d;
    memcpy(&d, &bits, sizeof d);
    return d;
}

/* a value for variable v: mostly a sensible one (in range, or the start), else an odd one */
static double value_for(const Var *v)
{
    if (!v || chance(25))
        return odd_double();
    if (v->kind == 'b')
        return below(2);
    if (!isnan(v->low) && !isnan(v->high) && chance(70))
        return chance(20) ? v->start : uniform(v->low, v->high);
    if (v->causality == 'i')
        return uniform(-0.5, 0.5);
    return v->start;
}

/* value references and values for a get or set of n, n small, with duplicates at times */
enum { MOST = 48 };
static size_t random_count(void) { return chance(5) ? 0 : chance(80) ? 1 + below(6) : below(MOST + 1); }

static void random_vrs(unsigned *vr, size_t n, char kind)
{
    for (size_t i = 0; i < n; ++i) {
        const Var *v = kind && chance(75) ? var_of(kind, 0) : NULL;
        vr[i] = v ? v->vr : random_vr();
        if (i && chance(10))
            vr[i] = vr[below((unsigned)i)];
    }
}

static const Var *var_with_vr(unsigned vr)
{
    for (size_t i = 0; i < n_vars; ++i)
        if (vars[i].vr == vr)
            return &vars[i];
    return NULL;
}

static const char *random_text(char *buffer, size_t size)
{
    static const char *const texts[] = {"right", "left", "", "Right", "right ", "links", "%s%s%n", "\xff\xfe",
                                        "left\n", "'\"\\"};
    if (chance(80))
        return texts[below(sizeof texts / sizeof *texts)];
    size_t n = below((unsigned)size - 1);
    for (size_t i = 0; i < n; ++i)
        buffer[i] = (char)(1 + below(255));
    buffer[n] = 0;
    return buffer;
}

/* -- logging --------------------------------------------------------------------------- */

static unsigned long errors_logged, messages_logged;
static const char *const CATEGORIES[] = {"logStatusError", "logStatusFatal", "logStatusWarning", "logInfo"};

static void check_message(int status, const char *category, const char *message)
{
    ++messages_logged;
    if (status >= 3)
        ++errors_logged;
    if (status < 0 || status > 4)
        problem("a log message with status %d", status);
    int declared = 0;
    for (size_t i = 0; category && i < sizeof CATEGORIES / sizeof *CATEGORIES; ++i)
        declared |= strcmp(category, CATEGORIES[i]) == 0;
    if (!declared)
        problem("a log message in the undeclared category %s: %s", category ? category : "(NULL)",
                message ? message : "(NULL)");
    if (!message || !message[0])
        problem("an empty log message (category %s)", category);
    if (tracing)
        fprintf(stderr, "    log %d %s: %s\n", status, category, message);
}

/* -- the FMI version's calls ---------------------------------------------------------------- */

enum { MODE_UNKNOWN = 0, MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP, MODE_TERMINATED };

#if FUZZ_FMI == 2
typedef fmi2Component Handle;
typedef fmi2FMUstate State;
#define OK_STATUS fmi2OK
#define ERROR_STATUS fmi2Error

static void logger(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...)
{
    (void)environment; (void)name;
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message ? message : "", args);
    va_end(args);
    check_message((int)status, category, text);
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};
static const fmi2CallbackFunctions NO_LOGGER = {NULL, calloc, free, NULL, NULL};
#else
typedef fmi3Instance Handle;
typedef fmi3FMUState State;
#define OK_STATUS fmi3OK
#define ERROR_STATUS fmi3Error

static void logger(fmi3InstanceEnvironment environment, fmi3Status status, fmi3String category, fmi3String message)
{
    (void)environment;
    check_message((int)status, category, message);
}
#endif

static const char *resources, *token;
static char resource_uri[4200];

/* An instance; `odd` instantiates with odd arguments at times (which may refuse). */
typedef struct {
    Handle h;
    int mode, has_logger, pristine; /* pristine: no state of unknown content set */
    int damaged;                    /* of a damaged model file: its outputs may be anything */
    State states[4];
    int state_modes[4];
} Slot;

static Handle instantiate(const char *name, const char *folder, int odd, int *has_logger)
{
    const char *guid = token;
    char bad[64];
    *has_logger = 1;
#if FUZZ_FMI == 2
    char uri[4200];
    snprintf(uri, sizeof uri, "file://%s", folder);
    const char *location = uri;
    const fmi2CallbackFunctions *functions = &CALLBACKS;
    fmi2Type type = fmi2CoSimulation;
    if (odd && chance(40)) {
        switch (below(8)) {
        case 0: guid = NULL; break;
        case 1: guid = random_text(bad, sizeof bad); break;
        case 2: location = NULL; break;
        case 3: location = chance(50) ? "http://example.org/x" : chance(50) ? "file://otherhost/tmp" : "file:///nowhere%zz%2"; break;
        case 4: functions = NULL; *has_logger = 0; break;
        case 5: functions = &NO_LOGGER; *has_logger = 0; break;
        case 6: type = fmi2ModelExchange; break;
        default: name = NULL; break;
        }
    }
    trace("fmi2Instantiate(%s, %d, %s, %s)", name ? name : "NULL", (int)type, guid ? guid : "NULL",
          location ? location : "NULL");
    return fmi2Instantiate(name, type, guid, location, functions, (fmi2Boolean)below(2), (fmi2Boolean)below(2));
#else
    const char *path = folder;
    fmi3LogMessageCallback log = logger;
    fmi3Boolean event_mode = fmi3False;
    fmi3ValueReference required[3] = {1, 2, 99999};
    if (odd && chance(40)) {
        switch (below(7)) {
        case 0: guid = NULL; break;
        case 1: guid = random_text(bad, sizeof bad); break;
        case 2: path = chance(50) ? NULL : ""; break;
        case 3: path = "/nowhere/at/all/"; break;
        case 4: log = NULL; *has_logger = 0; break;
        case 5: event_mode = fmi3True; break;
        default: name = NULL; break;
        }
    }
    trace("fmi3InstantiateCoSimulation(%s, %s, %s, eventMode %d)", name ? name : "NULL", guid ? guid : "NULL",
          path ? path : "NULL", (int)event_mode);
    return fmi3InstantiateCoSimulation(name, guid, path, (fmi3Boolean)below(2), (fmi3Boolean)below(2), event_mode,
                                       (fmi3Boolean)below(2), chance(50) ? required : NULL, chance(50) ? 3 : 0, NULL,
                                       log, NULL);
#endif
}

static void free_instance(Slot *s)
{
    for (int k = 0; k < 4; ++k) {
#if FUZZ_FMI == 2
        fmi2FreeFMUstate(s->h, &s->states[k]);
#else
        fmi3FreeFMUState(s->h, &s->states[k]);
#endif
        s->states[k] = NULL;
    }
    trace("freeInstance");
#if FUZZ_FMI == 2
    fmi2FreeInstance(s->h);
#else
    fmi3FreeInstance(s->h);
#endif
    s->h = NULL;
}

/* The common calls, each returning the FMI status as an int. */
static int set_reals(Handle h, const unsigned *vr, size_t n, const double *v, size_t n_values)
{
#if FUZZ_FMI == 2
    (void)n_values;
    return fmi2SetReal(h, vr, n, v);
#else
    return fmi3SetFloat64(h, vr, n, v, n_values);
#endif
}

static int get_reals(Handle h, const unsigned *vr, size_t n, double *v, size_t n_values)
{
#if FUZZ_FMI == 2
    (void)n_values;
    return fmi2GetReal(h, vr, n, v);
#else
    return fmi3GetFloat64(h, vr, n, v, n_values);
#endif
}

static int set_bool(Handle h, unsigned vr, int value)
{
#if FUZZ_FMI == 2
    fmi2Boolean b = value;
    return fmi2SetBoolean(h, &vr, 1, &b);
#else
    fmi3Boolean b = (fmi3Boolean)value;
    return fmi3SetBoolean(h, &vr, 1, &b, 1);
#endif
}

static int set_string(Handle h, unsigned vr, const char *value)
{
#if FUZZ_FMI == 2
    return fmi2SetString(h, &vr, 1, &value);
#else
    return fmi3SetString(h, &vr, 1, &value, 1);
#endif
}

static int enter_initialization(Handle h, double start)
{
#if FUZZ_FMI == 2
    fmi2Status s = fmi2SetupExperiment(h, fmi2False, 0.0, start, fmi2False, 0.0);
    if (s > fmi2Warning)
        return s;
    return fmi2EnterInitializationMode(h);
#else
    return fmi3EnterInitializationMode(h, fmi3False, 0.0, start, fmi3False, 0.0);
#endif
}

static int exit_initialization(Handle h)
{
#if FUZZ_FMI == 2
    return fmi2ExitInitializationMode(h);
#else
    return fmi3ExitInitializationMode(h);
#endif
}

static int do_step(Handle h, double t, double dt)
{
#if FUZZ_FMI == 2
    return fmi2DoStep(h, t, dt, (fmi2Boolean)below(2));
#else
    fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;
    fmi3Float64 last = NAN;
    int s = chance(10) ? fmi3DoStep(h, t, dt, fmi3False, NULL, NULL, NULL, NULL)
                       : fmi3DoStep(h, t, dt, fmi3False, &event, &terminate, &early, &last);
    if (s <= fmi3Warning && !isnan(last) && (event || terminate || early || last != t + dt))
        problem("fmi3DoStep(%g, %g) returned %d with eventHandlingNeeded %d, terminateSimulation %d, earlyReturn %d, "
                "lastSuccessfulTime %g", t, dt, s, event, terminate, early, last);
    return s;
#endif
}

static int terminate(Handle h)
{
#if FUZZ_FMI == 2
    return fmi2Terminate(h);
#else
    return fmi3Terminate(h);
#endif
}

static int reset(Handle h)
{
#if FUZZ_FMI == 2
    return fmi2Reset(h);
#else
    return fmi3Reset(h);
#endif
}

/* the time the FMU is at (fmi2LastSuccessfulTime, FMI 3: the time variable) */
static double fmu_time(Handle h)
{
    double t = NAN;
#if FUZZ_FMI == 2
    if (fmi2GetRealStatus(h, fmi2LastSuccessfulTime, &t) > fmi2Warning)
        return NAN;
#else
    unsigned zero = 0;
    if (fmi3GetFloat64(h, &zero, 1, &t, 1) > fmi3Warning)
        return NAN;
#endif
    return t;
}

static int get_state(Handle h, State *state)
{
#if FUZZ_FMI == 2
    return fmi2GetFMUstate(h, state);
#else
    return fmi3GetFMUState(h, state);
#endif
}

static int set_state(Handle h, State state)
{
#if FUZZ_FMI == 2
    return fmi2SetFMUstate(h, state);
#else
    return fmi3SetFMUState(h, state);
#endif
}

static void free_state(Handle h, State *state)
{
#if FUZZ_FMI == 2
    fmi2FreeFMUstate(h, state);
#else
    fmi3FreeFMUState(h, state);
#endif
}

static int state_size(Handle h, State state, size_t *size)
{
#if FUZZ_FMI == 2
    return fmi2SerializedFMUstateSize(h, state, size);
#else
    return fmi3SerializedFMUStateSize(h, state, size);
#endif
}

static int serialize(Handle h, State state, unsigned char *bytes, size_t size)
{
#if FUZZ_FMI == 2
    return fmi2SerializeFMUstate(h, state, (fmi2Byte *)bytes, size);
#else
    return fmi3SerializeFMUState(h, state, bytes, size);
#endif
}

static int deserialize(Handle h, const unsigned char *bytes, size_t size, State *state)
{
#if FUZZ_FMI == 2
    return fmi2DeSerializeFMUstate(h, (const fmi2Byte *)bytes, size, state);
#else
    return fmi3DeserializeFMUState(h, bytes, size, state);
#endif
}

/* The whole state of an instance as bytes (malloc'ed; NULL if it cannot be had). */
static unsigned char *snapshot(Handle h, size_t *size)
{
    State s = NULL;
    unsigned char *bytes = NULL;
    *size = 0;
    if (get_state(h, &s) <= 1 && state_size(h, s, size) <= 1 && (bytes = malloc(*size ? *size : 1)) != NULL &&
        serialize(h, s, bytes, *size) > 1) {
        free(bytes);
        bytes = NULL;
    }
    free_state(h, &s);
    return bytes;
}

/* -- checks around each call ------------------------------------------------------------- */

static unsigned long calls, refusals;

/* After a call on slot s (NULL handle allowed) that returned `status` with `before` errors
 * logged: the status is an FMI status, and an error was said through the logger. */
static void checked(const char *function, Slot *s, int status, unsigned long before)
{
    ++calls;
    trace("  -> %s %d", function, status);
    if (status < 0 || status > 4)
        problem("%s returned %d, not an FMI status", function, status);
    if (status >= 3) {
        ++refusals;
        if (s && s->h && s->has_logger && errors_logged == before)
            problem("%s returned %d without logging why", function, status);
    }
}

#define CALL(function, slot, expression)                                                          \
    do {                                                                                           \
        unsigned long before_ = errors_logged;                                                     \
        trace("%s", function);                                                                     \
        status = (expression);                                                                     \
        checked(function, (slot), status, before_);                                                \
    } while (0)

/* A call the state machine forbids in the slot's (known) mode must be refused. */
static void refused_outside(Slot *s, int status, int allowed_modes, const char *function)
{
    if (s->h && s->pristine && s->mode != MODE_UNKNOWN && !(allowed_modes & (1 << s->mode)) && status < 3)
        problem("%s returned %d in mode %d, where FMI forbids it", function, status, s->mode);
}

#define IN(m) (1 << (m))

/* -- a good path: parameters and inputs set, initialised, stepping -------------------------- */

static void set_some_parameters(Slot *s)
{
    int status;
    for (size_t i = 0; i < n_vars; ++i) {
        const Var *v = &vars[i];
        if (v->causality != 'p' || !chance(30))
            continue;
        if (v->kind == 'r') {
            double x = chance(50) ? v->start : uniform(v->low, v->high);
            if (v->start == 0.0 && chance(50) && !isnan(v->high))
                x = uniform(-0.1, 0.1) * (v->high - v->low) * 0.1; /* a small start rate or angle */
            if (x < v->low || x > v->high)
                x = v->start;
            CALL("set parameter", s, set_reals(s->h, &v->vr, 1, &x, 1));
        } else if (v->kind == 'b') {
            CALL("set boolean parameter", s, set_bool(s->h, v->vr, (int)below(2)));
        } else {
            CALL("set side", s, set_string(s->h, v->vr, chance(70) ? "right" : "left"));
        }
    }
}

static void set_inputs(Slot *s, double scale)
{
    int status;
    for (size_t i = 0; i < n_vars; ++i)
        if (vars[i].causality == 'i') {
            double x = uniform(-scale, scale);
            CALL("set input", s, set_reals(s->h, &vars[i].vr, 1, &x, 1));
        }
}

/* every output and parameter read as a real; finite when the instance is pristine and stepping */
static void read_all(Slot *s)
{
    unsigned vr[512];
    double values[512];
    size_t n = 0;
    for (size_t i = 0; i < n_vars; ++i)
        if (vars[i].kind == 'r' && vars[i].causality != 'x')
            vr[n++] = vars[i].vr;
    int status;
    CALL("get every real", s, get_reals(s->h, vr, n, values, n));
    if (status <= 1 && s->pristine && !s->damaged && s->mode == MODE_STEP)
        for (size_t i = 0; i < n; ++i)
            if (!isfinite(values[i]))
                problem("value reference %u read as %g in Step Mode", vr[i], values[i]);
}

static void advance(Slot *s)
{
    int status;
    switch (s->mode) {
    case MODE_INSTANTIATED:
        set_some_parameters(s);
        CALL("enterInitializationMode", s, enter_initialization(s->h, chance(90) ? 0.0 : uniform(-5, 5)));
        if (status <= 1)
            s->mode = MODE_INITIALIZATION;
        break;
    case MODE_INITIALIZATION:
        set_inputs(s, 0.3);
        CALL("exitInitializationMode", s, exit_initialization(s->h));
        if (status <= 1)
            s->mode = MODE_STEP;
        break;
    case MODE_STEP: {
        set_inputs(s, 0.5);
        double t = fmu_time(s->h), dt = chance(80) ? 1e-3 : uniform(1e-5, 2e-2);
        CALL("doStep", s, do_step(s->h, t, dt));
        read_all(s);
        break;
    }
    case MODE_TERMINATED:
        CALL("reset", s, reset(s->h));
        if (status <= 1)
            s->mode = MODE_INSTANTIATED;
        break;
    default:
        CALL("reset", s, reset(s->h));
        if (status <= 1) {
            s->mode = MODE_INSTANTIATED;
            s->pristine = 1;
        }
    }
}

/* -- random calls: every FMI function -------------------------------------------------------- */

static unsigned char saved_blob[1 << 16];
static size_t saved_size;

static void remember_blob(Slot *s, State state)
{
    size_t size = 0;
    if (state_size(s->h, state, &size) <= 1 && size <= sizeof saved_blob && serialize(s->h, state, saved_blob, size) <= 1)
        saved_size = size;
}

/* One call of the version's other functions (those the common ones do not cover). */
static void version_call(Slot *s, unsigned which);

static void random_call(Slot *s)
{
    int status;
    unsigned vr[MOST + 1];
    double reals[MOST + 1];
    size_t n = random_count();
    int k = (int)below(4);
    switch (below(24)) {
    case 0: case 1: case 2: case 3: case 4: case 5:
        advance(s);
        break;
    case 6: {
        random_vrs(vr, n, 'r');
        for (size_t i = 0; i < n; ++i)
            reals[i] = value_for(var_with_vr(vr[i]));
        size_t nv = chance(90) ? n : below(MOST + 1);
        CALL("setReal", s, set_reals(s->h, chance(3) ? NULL : vr, n, chance(3) ? NULL : reals, nv));
        for (size_t i = 0; i < n; ++i) {
            const Var *v = var_with_vr(vr[i]);
            if (v && v->causality == 'o' && n == 1 && nv == 1)
                refused_outside(s, status, 0, "setting an output");
        }
        break;
    }
    case 7: {
        random_vrs(vr, n, 'r');
        size_t nv = chance(90) ? n : below(MOST + 1);
        CALL("getReal", s, get_reals(s->h, chance(3) ? NULL : vr, n, chance(3) ? NULL : reals, nv));
        break;
    }
    case 8:
        CALL("enterInitializationMode", s, enter_initialization(s->h, chance(80) ? 0.0 : odd_double()));
        refused_outside(s, status, IN(MODE_INSTANTIATED), "enterInitializationMode");
        if (status <= 1 && s->mode == MODE_INSTANTIATED)
            s->mode = MODE_INITIALIZATION;
        break;
    case 9:
        CALL("exitInitializationMode", s, exit_initialization(s->h));
        refused_outside(s, status, IN(MODE_INITIALIZATION), "exitInitializationMode");
        if (status <= 1 && s->mode == MODE_INITIALIZATION)
            s->mode = MODE_STEP;
        break;
    case 10: {
        double t = chance(70) ? fmu_time(s->h) : odd_double(), dt = chance(60) ? 1e-3 : odd_double();
        CALL("doStep", s, do_step(s->h, t, dt));
        refused_outside(s, status, IN(MODE_STEP), "doStep");
        break;
    }
    case 11:
        CALL("terminate", s, terminate(s->h));
        if (status <= 1 && s->mode == MODE_STEP)
            s->mode = MODE_TERMINATED;
        else if (status <= 1)
            s->mode = MODE_UNKNOWN;
        break;
    case 12:
        CALL("reset", s, reset(s->h));
        if (status <= 1) {
            s->mode = MODE_INSTANTIATED;
            s->pristine = 1;
        }
        break;
    case 13: /* getFMUState, into a new or an existing state */
        if (chance(5)) {
            CALL("getFMUState(NULL)", s, get_state(s->h, NULL));
        } else {
            CALL("getFMUState", s, get_state(s->h, &s->states[k]));
            if (status <= 1) {
                s->state_modes[k] = s->pristine ? s->mode : MODE_UNKNOWN;
                if (s->states[k] && chance(30))
                    remember_blob(s, s->states[k]);
            }
        }
        break;
    case 14:
        CALL("setFMUState", s, set_state(s->h, s->states[k]));
        if (status <= 1) {
            s->mode = s->state_modes[k];
            s->pristine = s->mode != MODE_UNKNOWN;
        }
        break;
    case 15: /* freed, at times twice, or a NULL pointer */
        if (chance(10)) {
            CALL("freeFMUState(NULL)", s, (free_state(s->h, NULL), OK_STATUS));
        } else {
            free_state(s->h, &s->states[k]);
            if (s->states[k])
                problem("freeFMUState left the state pointer set");
            if (chance(30))
                free_state(s->h, &s->states[k]);
        }
        break;
    case 16: {
        size_t size = 0;
        CALL("serializedFMUStateSize", s, state_size(s->h, s->states[k], chance(5) ? NULL : &size));
        if (status <= 1 && s->states[k]) {
            unsigned char *bytes = malloc(size + 16);
            size_t given = chance(80) ? size : below((unsigned)size + 16);
            CALL("serializeFMUState", s, serialize(s->h, s->states[k], chance(5) ? NULL : bytes, given));
            if (status <= 1 && given < size)
                problem("serializeFMUState accepted a buffer of %zu bytes for %zu", given, size);
            if (status <= 1 && size <= sizeof saved_blob) {
                memcpy(saved_blob, bytes, size);
                saved_size = size;
            }
            free(bytes);
        }
        break;
    }
    case 17: { /* deserialize a saved blob, cut, altered, or random bytes */
        unsigned char bytes[sizeof saved_blob];
        size_t size = saved_size;
        memcpy(bytes, saved_blob, size);
        int intact = chance(50);
        if (!intact) {
            if (chance(40) && size)
                size = below((unsigned)size);
            else if (size)
                for (int f = 1 + (int)below(3); f-- > 0;)
                    bytes[below((unsigned)size)] ^= (unsigned char)(1 + below(255));
            else
                for (size = below(256), n = 0; n < size; ++n)
                    bytes[n] = (unsigned char)next64();
        }
        State state = chance(30) ? s->states[k] : NULL;
        CALL("deserializeFMUState", s, deserialize(s->h, chance(3) ? NULL : bytes, size, &state));
        if (status <= 1) {
            if (state != s->states[k])
                free_state(s->h, &s->states[k]);
            s->states[k] = state;
            s->state_modes[k] = MODE_UNKNOWN;
        }
        break;
    }
    case 18: {
        char buffer[64];
        const Var *side = var_of('s', 0);
        unsigned svr = side && chance(80) ? side->vr : random_vr();
        const char *text = random_text(buffer, sizeof buffer);
#if FUZZ_FMI == 2
        const char *values[2] = {text, chance(20) ? NULL : "right"};
        CALL("setString", s, fmi2SetString(s->h, chance(3) ? NULL : (unsigned[]){svr, svr}, 1 + below(2),
                                           chance(3) ? NULL : values));
#else
        const char *values[2] = {text, chance(20) ? NULL : "right"};
        size_t count = 1 + below(2);
        CALL("setString", s, fmi3SetString(s->h, (unsigned[]){svr, random_vr()}, count, chance(3) ? NULL : values,
                                           chance(90) ? count : 3));
#endif
        break;
    }
    case 19: {
        const char *values[MOST + 1];
        if (avoided("many-strings") && n >= n_vars)
            n = n_vars - 1;
        random_vrs(vr, n, 's');
        const char **into = chance(3) && !(n == 0 && avoided("null-empty-strings")) ? NULL : values;
#if FUZZ_FMI == 2
        CALL("getString", s, fmi2GetString(s->h, chance(3) ? NULL : vr, n, into));
#else
        CALL("getString", s, fmi3GetString(s->h, chance(3) ? NULL : vr, n, into, n));
#endif
        for (size_t i = 0; status <= 1 && i < n; ++i)
            if (!values[i])
                problem("getString gave a NULL string for value reference %u", vr[i]);
        break;
    }
    case 20: {
        random_vrs(vr, n, 'b');
#if FUZZ_FMI == 2
        fmi2Boolean b[MOST + 1];
        for (size_t i = 0; i < n; ++i)
            b[i] = chance(80) ? (fmi2Boolean)below(2) : (fmi2Boolean)next64();
        if (chance(50))
            CALL("setBoolean", s, fmi2SetBoolean(s->h, vr, n, chance(3) ? NULL : b));
        else
            CALL("getBoolean", s, fmi2GetBoolean(s->h, vr, n, chance(3) ? NULL : b));
#else
        fmi3Boolean b[MOST + 1];
        for (size_t i = 0; i < n; ++i)
            b[i] = chance(80) ? (fmi3Boolean)below(2) : (fmi3Boolean)(next64() & 0xff);
        if (chance(50))
            CALL("setBoolean", s, fmi3SetBoolean(s->h, vr, n, chance(3) ? NULL : b, n));
        else
            CALL("getBoolean", s, fmi3GetBoolean(s->h, vr, n, chance(3) ? NULL : b, n));
#endif
        break;
    }
    default:
        version_call(s, below(64));
    }
}

#if FUZZ_FMI == 2
static void version_call(Slot *s, unsigned which)
{
    int status;
    unsigned vr[8] = {random_vr(), random_vr(), random_vr(), random_vr(), 0, 1, 2, 3};
    fmi2Integer ints[8] = {0};
    fmi2Real reals[8] = {0};
    fmi2Integer orders[8] = {1, 1, 2, 0, -1, 1, 1, 1};
    const char *categories[3] = {"logStatusError", "nonsense", NULL};
    size_t n = below(9);
    switch (which % 16) {
    case 0:
        CALL("fmi2SetDebugLogging", s, fmi2SetDebugLogging(s->h, (fmi2Boolean)below(2), chance(50) ? below(3) : 0,
                                                           chance(50) ? categories : NULL));
        break;
    case 1:
        CALL("fmi2SetupExperiment", s, fmi2SetupExperiment(s->h, (fmi2Boolean)below(2), odd_double(),
                                                           chance(70) ? 0.0 : odd_double(), (fmi2Boolean)below(2),
                                                           odd_double()));
        refused_outside(s, status, IN(MODE_INSTANTIATED), "fmi2SetupExperiment");
        break;
    case 2:
        CALL("fmi2SetInteger", s, fmi2SetInteger(s->h, vr, n, ints));
        break;
    case 3:
        CALL("fmi2GetInteger", s, fmi2GetInteger(s->h, vr, n, ints));
        break;
    case 4:
        CALL("fmi2GetDirectionalDerivative", s, fmi2GetDirectionalDerivative(s->h, vr, n, vr, n, reals, reals));
        break;
    case 5:
        CALL("fmi2SetRealInputDerivatives", s, fmi2SetRealInputDerivatives(s->h, vr, n, orders, reals));
        break;
    case 6:
        CALL("fmi2GetRealOutputDerivatives", s, fmi2GetRealOutputDerivatives(s->h, vr, n, orders, reals));
        break;
    case 7:
        CALL("fmi2CancelStep", s, fmi2CancelStep(s->h));
        break;
    case 8: {
        fmi2Status value;
        CALL("fmi2GetStatus", s, fmi2GetStatus(s->h, (fmi2StatusKind)below(6), chance(10) ? NULL : &value));
        break;
    }
    case 9: {
        fmi2Real value;
        CALL("fmi2GetRealStatus", s, fmi2GetRealStatus(s->h, (fmi2StatusKind)below(6), chance(10) ? NULL : &value));
        break;
    }
    case 10: {
        fmi2Integer value;
        CALL("fmi2GetIntegerStatus", s, fmi2GetIntegerStatus(s->h, (fmi2StatusKind)below(6), chance(10) ? NULL : &value));
        break;
    }
    case 11: {
        fmi2Boolean value;
        CALL("fmi2GetBooleanStatus", s, fmi2GetBooleanStatus(s->h, (fmi2StatusKind)below(6), chance(10) ? NULL : &value));
        break;
    }
    case 12: {
        fmi2String value;
        CALL("fmi2GetStringStatus", s, fmi2GetStringStatus(s->h, (fmi2StatusKind)below(6), chance(10) ? NULL : &value));
        break;
    }
    case 13:
        if (strcmp(fmi2GetTypesPlatform(), fmi2TypesPlatform) != 0 || strcmp(fmi2GetVersion(), fmi2Version) != 0)
            problem("fmi2GetTypesPlatform / fmi2GetVersion give %s / %s", fmi2GetTypesPlatform(), fmi2GetVersion());
        break;
    case 14: { /* the calls on a NULL instance */
        fmi2Real r = 0;
        CALL("fmi2DoStep(NULL)", NULL, fmi2DoStep(NULL, 0.0, 1e-3, fmi2True));
        CALL("fmi2GetReal(NULL)", NULL, fmi2GetReal(NULL, vr, 1, &r));
        CALL("fmi2Reset(NULL)", NULL, fmi2Reset(NULL));
        CALL("fmi2GetFMUstate(NULL)", NULL, fmi2GetFMUstate(NULL, &s->states[0]));
        fmi2FreeInstance(NULL);
        if (status != fmi2Error)
            problem("a call on a NULL instance returned %d", status);
        break;
    }
    default:
        read_all(s);
    }
}
#else
static void version_call(Slot *s, unsigned which)
{
    int status;
    unsigned vr[MOST + 1];
    size_t n = random_count(), nv = chance(90) ? n : below(MOST + 1);
    union { double f64[MOST + 1]; float f32[MOST + 1]; int8_t i8[MOST + 1]; uint64_t u64[MOST + 1]; fmi3Boolean b[MOST + 1];
            fmi3Clock c[MOST + 1]; } v;
    memset(&v, 0, sizeof v);
    for (size_t i = 0; i < MOST + 1; ++i)
        v.u64[i] = chance(50) ? next64() : 0;
    random_vrs(vr, n, chance(50) ? 'r' : 0);
    const unsigned *vrs = chance(3) ? NULL : vr;
    void *values = chance(3) ? NULL : &v;
    size_t sizes[MOST + 1], nd = 0;
    const fmi3Binary binaries[MOST + 1] = {0};
    fmi3Binary binaries_out[MOST + 1];
    for (size_t i = 0; i < MOST + 1; ++i)
        sizes[i] = below(8);
    fmi3IntervalQualifier qualifiers[MOST + 1];
    fmi3UInt64 counters[MOST + 1], resolutions[MOST + 1];
    fmi3Boolean flags[6];
    fmi3Float64 number;
    const char *categories[3] = {"logStatusError", "nonsense", NULL};
    switch (which % 48) {
#define TYPED(index, Type, ctype)                                                                    \
    case index:                                                                                     \
        CALL("fmi3Get" #Type, s, fmi3Get##Type(s->h, vrs, n, (ctype *)values, nv));                  \
        break;                                                                                      \
    case index + 1:                                                                                 \
        CALL("fmi3Set" #Type, s, fmi3Set##Type(s->h, vrs, n, (const ctype *)values, nv));            \
        break;
    TYPED(0, Float32, fmi3Float32)
    TYPED(2, Int8, fmi3Int8)
    TYPED(4, UInt8, fmi3UInt8)
    TYPED(6, Int16, fmi3Int16)
    TYPED(8, UInt16, fmi3UInt16)
    TYPED(10, Int32, fmi3Int32)
    TYPED(12, UInt32, fmi3UInt32)
    TYPED(14, Int64, fmi3Int64)
    TYPED(16, UInt64, fmi3UInt64)
    TYPED(18, Float64, fmi3Float64)
#undef TYPED
    case 20:
        CALL("fmi3GetBinary", s, fmi3GetBinary(s->h, vrs, n, sizes, binaries_out, nv));
        break;
    case 21:
        CALL("fmi3SetBinary", s, fmi3SetBinary(s->h, vrs, n, sizes, binaries, nv));
        break;
    case 22:
        CALL("fmi3GetClock", s, fmi3GetClock(s->h, vrs, n, v.c));
        break;
    case 23:
        CALL("fmi3SetClock", s, fmi3SetClock(s->h, vrs, n, v.c));
        break;
    case 24:
        CALL("fmi3GetNumberOfVariableDependencies", s,
             fmi3GetNumberOfVariableDependencies(s->h, random_vr(), chance(10) ? NULL : &nd));
        break;
    case 25: {
        size_t indices[4], indices2[4];
        fmi3ValueReference independents[4];
        fmi3DependencyKind kinds[4];
        CALL("fmi3GetVariableDependencies", s,
             fmi3GetVariableDependencies(s->h, random_vr(), indices, independents, indices2, kinds, below(5)));
        break;
    }
    case 26:
        CALL("fmi3GetDirectionalDerivative", s,
             fmi3GetDirectionalDerivative(s->h, vrs, n, vr, n, v.f64, n, v.f64, n));
        break;
    case 27:
        CALL("fmi3GetAdjointDerivative", s, fmi3GetAdjointDerivative(s->h, vrs, n, vr, n, v.f64, n, v.f64, n));
        break;
    case 28:
        CALL("fmi3EnterConfigurationMode", s, fmi3EnterConfigurationMode(s->h));
        break;
    case 29:
        CALL("fmi3ExitConfigurationMode", s, fmi3ExitConfigurationMode(s->h));
        break;
    case 30:
        CALL("fmi3GetIntervalDecimal", s, fmi3GetIntervalDecimal(s->h, vrs, n, v.f64, qualifiers));
        break;
    case 31:
        CALL("fmi3GetIntervalFraction", s, fmi3GetIntervalFraction(s->h, vrs, n, counters, resolutions, qualifiers));
        break;
    case 32:
        CALL("fmi3GetShiftDecimal", s, fmi3GetShiftDecimal(s->h, vrs, n, v.f64));
        break;
    case 33:
        CALL("fmi3GetShiftFraction", s, fmi3GetShiftFraction(s->h, vrs, n, counters, resolutions));
        break;
    case 34:
        CALL("fmi3SetIntervalDecimal", s, fmi3SetIntervalDecimal(s->h, vrs, n, v.f64));
        break;
    case 35:
        CALL("fmi3SetIntervalFraction", s, fmi3SetIntervalFraction(s->h, vrs, n, counters, resolutions));
        break;
    case 36:
        if (chance(50))
            CALL("fmi3SetShiftDecimal", s, fmi3SetShiftDecimal(s->h, vrs, n, v.f64));
        else
            CALL("fmi3SetShiftFraction", s, fmi3SetShiftFraction(s->h, vrs, n, counters, resolutions));
        break;
    case 37:
        switch (below(6)) {
        case 0: CALL("fmi3EvaluateDiscreteStates", s, fmi3EvaluateDiscreteStates(s->h)); break;
        case 1: CALL("fmi3EnterEventMode", s, fmi3EnterEventMode(s->h)); break;
        case 2: CALL("fmi3EnterContinuousTimeMode", s, fmi3EnterContinuousTimeMode(s->h)); break;
        case 3: CALL("fmi3EnterStepMode", s, fmi3EnterStepMode(s->h)); break;
        case 4: CALL("fmi3SetTime", s, fmi3SetTime(s->h, odd_double())); break;
        default: CALL("fmi3ActivateModelPartition", s, fmi3ActivateModelPartition(s->h, random_vr(), odd_double()));
        }
        break;
    case 38:
        CALL("fmi3UpdateDiscreteStates", s,
             fmi3UpdateDiscreteStates(s->h, &flags[0], &flags[1], &flags[2], &flags[3], &flags[4], &number));
        break;
    case 39:
        CALL("fmi3CompletedIntegratorStep", s, fmi3CompletedIntegratorStep(s->h, fmi3True, &flags[0], &flags[1]));
        break;
    case 40:
        switch (below(5)) {
        case 0: CALL("fmi3SetContinuousStates", s, fmi3SetContinuousStates(s->h, v.f64, n)); break;
        case 1: CALL("fmi3GetContinuousStateDerivatives", s, fmi3GetContinuousStateDerivatives(s->h, v.f64, n)); break;
        case 2: CALL("fmi3GetEventIndicators", s, fmi3GetEventIndicators(s->h, v.f64, n)); break;
        case 3: CALL("fmi3GetContinuousStates", s, fmi3GetContinuousStates(s->h, v.f64, n)); break;
        default: CALL("fmi3GetNominalsOfContinuousStates", s, fmi3GetNominalsOfContinuousStates(s->h, v.f64, n));
        }
        break;
    case 41:
        if (chance(50))
            CALL("fmi3GetNumberOfEventIndicators", s, fmi3GetNumberOfEventIndicators(s->h, chance(10) ? NULL : &nd));
        else
            CALL("fmi3GetNumberOfContinuousStates", s, fmi3GetNumberOfContinuousStates(s->h, chance(10) ? NULL : &nd));
        break;
    case 42: {
        fmi3Int32 orders[MOST + 1] = {1, 2, 0, -1};
        CALL("fmi3GetOutputDerivatives", s, fmi3GetOutputDerivatives(s->h, vrs, n, orders, v.f64, nv));
        break;
    }
    case 43:
        CALL("fmi3SetDebugLogging", s, fmi3SetDebugLogging(s->h, (fmi3Boolean)below(2), chance(50) ? below(3) : 0,
                                                           chance(50) ? categories : NULL));
        break;
    case 44: { /* the other instantiation functions refuse, with the logger or without */
        fmi3Instance other = chance(50)
            ? fmi3InstantiateModelExchange(chance(10) ? NULL : "me", token, resources, fmi3False, fmi3True, NULL,
                                           chance(20) ? NULL : logger)
            : fmi3InstantiateScheduledExecution(chance(10) ? NULL : "se", token, resources, fmi3False, fmi3True, NULL,
                                                chance(20) ? NULL : logger, NULL, NULL, NULL);
        if (other)
            problem("Model Exchange or Scheduled Execution instantiated");
        break;
    }
    case 45: { /* the calls on a NULL instance */
        double r;
        unsigned zero = 0;
        CALL("fmi3DoStep(NULL)", NULL, fmi3DoStep(NULL, 0.0, 1e-3, fmi3True, NULL, NULL, NULL, NULL));
        CALL("fmi3GetFloat64(NULL)", NULL, fmi3GetFloat64(NULL, &zero, 1, &r, 1));
        CALL("fmi3Reset(NULL)", NULL, fmi3Reset(NULL));
        CALL("fmi3EnterEventMode(NULL)", NULL, fmi3EnterEventMode(NULL));
        fmi3FreeInstance(NULL);
        if (status != fmi3Error)
            problem("a call on a NULL instance returned %d", status);
        break;
    }
    case 46:
        if (strcmp(fmi3GetVersion(), fmi3Version) != 0)
            problem("fmi3GetVersion gives %s", fmi3GetVersion());
        break;
    default:
        read_all(s);
    }
}
#endif

/* -- modes ---------------------------------------------------------------------------------- */

static int new_slot(Slot *s, const char *folder, int odd)
{
    memset(s, 0, sizeof *s);
    char name[16];
    snprintf(name, sizeof name, "i%u", below(1000));
    s->h = instantiate(name, folder, odd, &s->has_logger);
    s->mode = MODE_INSTANTIATED;
    s->pristine = 1;
    return s->h != NULL;
}

static void mode_calls(unsigned long long first, unsigned long long count)
{
    for (unsigned long long k = first; k < first + count; ++k) {
        start_iteration(k);
        Slot slots[3];
        int live = 1 + (int)below(3);
        for (int i = 0; i < 3; ++i) {
            if (i >= live || !new_slot(&slots[i], resources, 1))
                slots[i].h = NULL;
        }
        int n_calls = 20 + (int)below(200);
        for (int c = 0; c < n_calls; ++c) {
            Slot *s = &slots[below(3)];
            if (!s->h) {
                if (chance(30))
                    new_slot(s, resources, 1);
                continue;
            }
            if (chance(2)) {
                free_instance(s);
                continue;
            }
            random_call(s);
        }
        for (int i = 0; i < 3; ++i)
            if (slots[i].h)
                free_instance(&slots[i]);
    }
}

/* An instance stepped a little, its state serialized after each good path call: the blobs of
 * every mode (malloc'ed, count in *n). */
static unsigned char *blobs[16];
static size_t blob_sizes[16], n_blobs;

static void collect_blobs(const char *folder)
{
    Slot s;
    if (!new_slot(&s, folder, 0))
        problem("the FMU does not instantiate");
    for (int step = 0; step < 12 && n_blobs < 16; ++step) {
        size_t size;
        unsigned char *bytes = snapshot(s.h, &size);
        if (!bytes)
            problem("no snapshot of a good instance (mode %d)", s.mode);
        blobs[n_blobs] = bytes;
        blob_sizes[n_blobs++] = size;
        advance(&s);
    }
    int status;
    CALL("terminate", &s, terminate(s.h));
    size_t size;
    blobs[n_blobs] = snapshot(s.h, &size);
    blob_sizes[n_blobs++] = size;
    free_instance(&s);
}

/* Deserialize `bytes` into instance s and, if accepted, set it and use the instance a little;
 * a refused set leaves the instance as it was. */
static void try_blob(Slot *s, const unsigned char *bytes, size_t size)
{
    int status;
    State state = NULL;
    CALL("deserializeFMUState", s, deserialize(s->h, bytes, size, &state));
    if (status > 1) {
        if (state)
            problem("deserializeFMUState refused, but set the state pointer");
        return;
    }
    size_t before_size, after_size;
    unsigned char *before = snapshot(s->h, &before_size);
    CALL("setFMUState", s, set_state(s->h, state));
    if (status > 1) {
        unsigned char *after = snapshot(s->h, &after_size);
        if (before && after && (before_size != after_size || memcmp(before, after, before_size) != 0)) {
            if (!avoided("restore-time"))
                problem("a refused setFMUState changed the instance");
            printf("known: a refused setFMUState changed the instance (iteration %llu)\n", iteration);
        }
        free(after);
    } else {
        s->mode = MODE_UNKNOWN;
        s->pristine = 0;
        for (int c = 0; c < 12; ++c)
            random_call(s);
        size_t size2;
        free(snapshot(s->h, &size2));
        CALL("reset", s, reset(s->h));
        s->mode = status <= 1 ? MODE_INSTANTIATED : MODE_UNKNOWN;
        s->pristine = status <= 1;
    }
    free(before);
    free_state(s->h, &state);
}

static void mode_states(unsigned long long first, unsigned long long count, char **foreign, int n_foreign)
{
    start_iteration(first);
    collect_blobs(resources);
    Slot s;
    if (!new_slot(&s, resources, 0))
        problem("the FMU does not instantiate");
    /* every truncation and some extensions of every real blob, each also with its header's
     * length made to agree */
    for (size_t b = 0; b < n_blobs; ++b) {
        unsigned char *copy = malloc(blob_sizes[b] + 64);
        for (size_t cut = 0; cut < blob_sizes[b] + 64; cut += cut < blob_sizes[b] ? 1 : 8) {
            memcpy(copy, blobs[b], blob_sizes[b]);
            memset(copy + blob_sizes[b], 0xa5, 64);
            try_blob(&s, copy, cut);
            if (cut >= 24) {
                uint64_t length = cut - 24;
                for (int i = 0; i < 8; ++i)
                    copy[16 + i] = (unsigned char)(length >> (8 * i));
                try_blob(&s, copy, cut);
            }
        }
        free(copy);
    }
    for (unsigned long long k = first; k < first + count; ++k) {
        start_iteration(k);
        size_t b = below((unsigned)n_blobs), size = blob_sizes[b];
        unsigned char *copy = malloc(size + 256);
        memcpy(copy, blobs[b], size);
        switch (below(5)) {
        case 0: /* flipped bytes */
            for (int f = 1 + (int)below(4); f-- > 0;)
                copy[below((unsigned)size)] ^= (unsigned char)(1 << below(8));
            break;
        case 1: { /* a float64 of the unit's state (after the 24-byte header) replaced */
            size_t at = 24 + 8 * below((unsigned)((size - 24) / 8));
            double d = odd_double();
            memcpy(copy + at, &d, 8);
            break;
        }
        case 2: { /* a 32-bit field replaced */
            size_t at = 4 * below((unsigned)(size / 4));
            uint32_t u = chance(50) ? below(8) : (uint32_t)next64();
            memcpy(copy + at, &u, 4);
            break;
        }
        case 3: /* random bytes after a real header */
            for (size_t i = 24; i < size; ++i)
                copy[i] = (unsigned char)next64();
            break;
        default: /* random bytes of a random length */
            size = below(size + 256);
            for (size_t i = 0; i < size; ++i)
                copy[i] = (unsigned char)next64();
        }
        try_blob(&s, copy, size);
        if (chance(10)) {
            free_instance(&s);
            new_slot(&s, resources, 0);
            if (!s.h)
                problem("the FMU does not instantiate");
            for (int a = (int)below(5); a-- > 0;)
                advance(&s);
        }
        free(copy);
    }
    /* states of other FMUs and models, whole, cut and flipped, into each mode */
    for (int f = 0; f < n_foreign; ++f) {
        FILE *in = fopen(foreign[f], "rb");
        if (!in)
            problem("cannot read %s", foreign[f]);
        static unsigned char bytes[1 << 20];
        size_t size = fread(bytes, 1, sizeof bytes, in);
        fclose(in);
        for (int m = 0; m < 5; ++m) {
            try_blob(&s, bytes, size);
            for (size_t cut = 0; cut < size; cut += 1 + size / 64)
                try_blob(&s, bytes, cut);
            advance(&s);
        }
    }
    free_instance(&s);
    for (size_t b = 0; b < n_blobs; ++b)
        free(blobs[b]);
}

/* -- damaged model files ------------------------------------------------------------------- */

static unsigned char *model_bytes;
static size_t model_size;
static const char *scratch;

static void read_model(void)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/armrobot_plant.bin", resources);
    FILE *f = fopen(path, "rb");
    if (!f)
        problem("cannot read %s", path);
    fseek(f, 0, SEEK_END);
    model_size = (size_t)ftell(f);
    fseek(f, 0, SEEK_SET);
    model_bytes = malloc(model_size);
    if (fread(model_bytes, 1, model_size, f) != model_size)
        problem("cannot read %s", path);
    fclose(f);
}

static unsigned long instantiated;

static char model_path[4200];

static void write_model(const unsigned char *bytes, size_t size)
{
    FILE *f = fopen(model_path, "wb");
    if (!f || fwrite(bytes, 1, size, f) != size || fclose(f) != 0)
        problem("cannot write %s", model_path);
}

/* Use an instance of the model file SCRATCH/armrobot_plant.bin, if it instantiates. */
static void use_model(void)
{
    Slot s;
    unsigned long before = errors_logged;
    if (!new_slot(&s, scratch, 0)) {
        if (errors_logged == before)
            problem("a model file was refused without a message");
        return;
    }
    ++instantiated;
    s.damaged = 1;
    for (int c = 0; c < 30; ++c)
        if (chance(60))
            advance(&s);
        else
            random_call(&s);
    free_instance(&s);
}

static void try_model(const unsigned char *bytes, size_t size)
{
    write_model(bytes, size);
    use_model();
}

/* FUZZ_PROTECT's byte ranges */
static size_t protected_ranges[64][2], n_protected;

static void read_protected(void)
{
    const char *p = getenv("FUZZ_PROTECT");
    while (p && *p && n_protected < 64) {
        char *end;
        protected_ranges[n_protected][0] = strtoul(p, &end, 10);
        protected_ranges[n_protected][1] = *end == '-' ? strtoul(end + 1, &end, 10) : protected_ranges[n_protected][0] + 1;
        ++n_protected;
        p = *end == ',' ? end + 1 : end;
        if (*p && !(*p >= '0' && *p <= '9'))
            break;
    }
}

static int is_protected(size_t at, size_t length)
{
    for (size_t i = 0; i < n_protected; ++i)
        if (at < protected_ranges[i][1] && at + length > protected_ranges[i][0])
            return 1;
    return 0;
}

/* a byte (length 1) or float64 (8) position of the model file that is not protected */
static size_t unprotected(size_t first, size_t count, size_t length)
{
    size_t at;
    do
        at = first + length * below((unsigned)count);
    while (is_protected(at, length));
    return at;
}

static uint32_t u32_at(const unsigned char *p) { return p[0] | p[1] << 8 | p[2] << 16 | (uint32_t)p[3] << 24; }
static void put_u32_at(unsigned char *p, uint32_t v) { for (int i = 0; i < 4; ++i) p[i] = (unsigned char)(v >> (8 * i)); }

static void mode_model_truncate(void)
{
    start_iteration(0);
    write_model(model_bytes, model_size);
    for (size_t cut = model_size; cut-- > 0;) { /* cut in place: each length without rewriting the file */
        if (truncate(model_path, (off_t)cut) != 0)
            problem("cannot truncate %s", model_path);
        use_model();
    }
    /* cut at every value count, or at every string length, with the header saying so */
    size_t n_values = u32_at(model_bytes + 12), n_chars = u32_at(model_bytes + 16);
    unsigned char *copy = malloc(model_size + 1);
    for (size_t k = 0; k < n_values; ++k) {
        start_iteration(k);
        memcpy(copy, model_bytes, 24 + 8 * k);
        memcpy(copy + 24 + 8 * k, model_bytes + 24 + 8 * n_values, n_chars);
        put_u32_at(copy + 12, (uint32_t)k);
        try_model(copy, 24 + 8 * k + n_chars);
    }
    for (size_t c = 0; c < n_chars; ++c) {
        start_iteration(c);
        memcpy(copy, model_bytes, 24 + 8 * n_values + c);
        copy[24 + 8 * n_values + c] = 0;
        put_u32_at(copy + 16, (uint32_t)(c + 1));
        try_model(copy, 24 + 8 * n_values + c + 1);
    }
    free(copy);
}

static void mode_model_flip(unsigned long long first, unsigned long long count)
{
    unsigned char *copy = malloc(model_size);
    for (unsigned long long k = first; k < first + count; ++k) {
        start_iteration(k);
        memcpy(copy, model_bytes, model_size);
        for (int f = 1 + (int)below(4); f-- > 0;)
            copy[unprotected(0, model_size, 1)] ^= chance(70) ? (unsigned char)(1 << below(8)) : (unsigned char)(1 + below(255));
        try_model(copy, model_size);
    }
    free(copy);
}

static void mode_model_values(unsigned long long first, unsigned long long count)
{
    size_t n_values = u32_at(model_bytes + 12);
    unsigned char *copy = malloc(model_size);
    for (unsigned long long k = first; k < first + count; ++k) {
        start_iteration(k);
        memcpy(copy, model_bytes, model_size);
        for (int f = 1 + (int)chance(30); f-- > 0;) {
            size_t at = (unprotected(24, n_values, 8) - 24) / 8;
            double v, other;
            memcpy(&v, copy + 24 + 8 * at, 8);
            for (int tries = 0; chance(60) && tries < 64 && !(v == floor(v) && fabs(v) < 1e6); ++tries) {
                at = (unprotected(24, n_values, 8) - 24) / 8; /* most often a count, index, code or flag */
                memcpy(&v, copy + 24 + 8 * at, 8);
            }
            memcpy(&other, copy + 24 + 8 * below((unsigned)n_values), 8);
            switch (below(12)) {
            case 0: v += 1; break;
            case 1: v -= 1; break;
            case 2: v = 0; break;
            case 3: v = -1; break;
            case 4: v *= 2; break;
            case 5: v = v / 2; break;
            case 6: v = chance(50) ? 1e300 : -1e300; break;
            case 7: v = (double)n_values + below(3); break;
            case 8: v = other; break;
            case 9: v = (double)below((unsigned)n_values); break;
            case 10: v = v + 1e-9 * fabs(v); break;
            default: v = odd_double(); break;
            }
            memcpy(copy + 24 + 8 * at, &v, 8);
        }
        try_model(copy, model_size);
    }
    free(copy);
}

static void mode_model_use(unsigned long long first, unsigned long long count)
{
    for (unsigned long long k = first; k < first + count; ++k) {
        start_iteration(k);
        use_model();
    }
}

/* every getter and setter of no values with NULL arrays, in every mode of a good path */
static void mode_empty_arrays(void)
{
    start_iteration(0);
    Slot s;
    if (!new_slot(&s, resources, 0))
        problem("the FMU does not instantiate");
    int status;
    for (int m = 0; m < 4; ++m) {
#if FUZZ_FMI == 2
        CALL("fmi2GetReal", &s, fmi2GetReal(s.h, NULL, 0, NULL));
        CALL("fmi2SetReal", &s, fmi2SetReal(s.h, NULL, 0, NULL));
        CALL("fmi2GetInteger", &s, fmi2GetInteger(s.h, NULL, 0, NULL));
        CALL("fmi2SetInteger", &s, fmi2SetInteger(s.h, NULL, 0, NULL));
        CALL("fmi2GetBoolean", &s, fmi2GetBoolean(s.h, NULL, 0, NULL));
        CALL("fmi2SetBoolean", &s, fmi2SetBoolean(s.h, NULL, 0, NULL));
        CALL("fmi2GetString", &s, fmi2GetString(s.h, NULL, 0, NULL));
        CALL("fmi2SetString", &s, fmi2SetString(s.h, NULL, 0, NULL));
#else
#define EMPTY(Type)                                                                                 \
        CALL("fmi3Get" #Type, &s, fmi3Get##Type(s.h, NULL, 0, NULL, 0));                            \
        CALL("fmi3Set" #Type, &s, fmi3Set##Type(s.h, NULL, 0, NULL, 0));
        EMPTY(Float32) EMPTY(Float64) EMPTY(Int8) EMPTY(UInt8) EMPTY(Int16) EMPTY(UInt16) EMPTY(Int32)
        EMPTY(UInt32) EMPTY(Int64) EMPTY(UInt64) EMPTY(Boolean) EMPTY(String)
#undef EMPTY
#endif
        advance(&s);
    }
    free_instance(&s);
}

/* one get of the side, as a string, (variables + 4) times over: each answer is the side */
static void mode_many_strings(void)
{
    start_iteration(0);
    Slot s;
    const Var *side = var_of('s', 'p');
    if (!side || !new_slot(&s, resources, 0))
        problem("the FMU does not instantiate, or has no side");
    advance(&s); /* Initialization Mode: FMI 2 gets strings from there on */
    unsigned vr[sizeof vars / sizeof *vars + 4];
    const char *values[sizeof vars / sizeof *vars + 4];
    size_t n = n_vars + 4;
    for (size_t i = 0; i < n; ++i)
        vr[i] = side->vr;
    int status;
#if FUZZ_FMI == 2
    CALL("fmi2GetString", &s, fmi2GetString(s.h, vr, n, values));
#else
    CALL("fmi3GetString", &s, fmi3GetString(s.h, vr, n, values, n));
#endif
    for (size_t i = 0; status <= 1 && i < n; ++i)
        if (!values[i] || (strcmp(values[i], "right") != 0 && strcmp(values[i], "left") != 0))
            problem("the side read as %s", values[i] ? values[i] : "NULL");
    free_instance(&s);
}

static void mode_dump_state(const char *out)
{
    start_iteration(0);
    Slot s;
    if (!new_slot(&s, resources, 0))
        problem("the FMU does not instantiate");
    int status;
    double w = 0.3;
    for (size_t i = 0; i < n_vars; ++i)
        if (vars[i].causality == 'p' && vars[i].kind == 'r' && vars[i].start == 0.0 && vars[i].high == 20.0) {
            CALL("set a start rate", &s, set_reals(s.h, &vars[i].vr, 1, &w, 1));
            break;
        }
    for (int a = 0; a < 12; ++a)
        advance(&s);
    size_t size;
    unsigned char *bytes = snapshot(s.h, &size);
    FILE *f = fopen(out, "wb");
    if (!bytes || !f || fwrite(bytes, 1, size, f) != size || fclose(f) != 0)
        problem("cannot write a state to %s", out);
    free(bytes);
    free_instance(&s);
}

/* what the sanitizers must catch, so that a clean run means something */
static int self_test(const char *what, int argc)
{
    volatile int big = 2147483647 - 1 + (argc > 100);
    char *block = calloc(8 + (argc > 100), 1);
    if (strcmp(what, "heap") == 0)
        printf("%d\n", block[8 + argc % 1]);
    else if (strcmp(what, "overflow") == 0)
        printf("%d\n", big + argc);
    else if (strcmp(what, "leak") == 0)
        block = NULL;
    free(block);
    return 0;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && strncmp(argv[1], "self-test-", 10) == 0)
        return self_test(argv[1] + 10, argc);
    if (argc < 7) {
        fprintf(stderr, "usage: %s MODE SEED ITERATIONS RESOURCES TOKEN VARIABLES [SCRATCH] [BLOB...]\n", argv[0]);
        return 2;
    }
    mode_name = argv[1];
    seed = strtoull(argv[2], NULL, 10);
    unsigned long long count = strtoull(argv[3], NULL, 10);
    unsigned long long first = getenv("FUZZ_FIRST") ? strtoull(getenv("FUZZ_FIRST"), NULL, 10) : 0;
    tracing = getenv("FUZZ_TRACE") != NULL;
    resources = argv[4];
    token = argv[5];
    snprintf(resource_uri, sizeof resource_uri, "file://%s", resources);
    read_variables(argv[6]);
    scratch = argc > 7 ? argv[7] : NULL;
    if (strcmp(mode_name, "calls") == 0) {
        mode_calls(first, count);
    } else if (strcmp(mode_name, "states") == 0) {
        mode_states(first, count, argv + 8, argc > 8 ? argc - 8 : 0);
    } else if (strcmp(mode_name, "empty-arrays") == 0) {
        mode_empty_arrays();
    } else if (strcmp(mode_name, "many-strings") == 0) {
        mode_many_strings();
    } else if (strcmp(mode_name, "model-use") == 0 && scratch) {
        mode_model_use(first, count);
        printf("instantiated %lu times\n", instantiated);
    } else if (strncmp(mode_name, "model-", 6) == 0 && scratch) {
        read_model();
        read_protected();
        snprintf(model_path, sizeof model_path, "%s/armrobot_plant.bin", scratch);
        if (strcmp(mode_name, "model-truncate") == 0)
            mode_model_truncate();
        else if (strcmp(mode_name, "model-flip") == 0)
            mode_model_flip(first, count);
        else if (strcmp(mode_name, "model-values") == 0)
            mode_model_values(first, count);
        else
            problem("unknown mode");
        free(model_bytes);
        printf("instantiated %lu damaged models\n", instantiated);
    } else if (strcmp(mode_name, "dump-state") == 0 && scratch) {
        mode_dump_state(scratch);
    } else {
        fprintf(stderr, "unknown mode %s (or SCRATCH missing)\n", mode_name);
        return 2;
    }
    printf("fuzz %s: seed %llu, iterations %llu from %llu, %lu calls, %lu refused, %lu messages\n", mode_name, seed,
           count, first, calls, refusals, messages_logged);
    return 0;
}
