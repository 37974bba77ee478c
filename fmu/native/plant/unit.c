/* The standalone plant FMU's unit (unit.h): the exact reduced plant in C, no Python.
 *
 * It does what armrobot.fmu.unit.PlantUnit does for the reduced plant, in the same order and
 * with the same messages: parameters checked and held, the plant built for the side and
 * subject they give (from the model data, model.h) when Initialization Mode starts or ends,
 * the initial state from the start angles and rates through the exact map, steps checked at
 * every internal step, outputs from the state (plant/native/reduced.h), FMU states as bytes.
 */
#include "unit.h"

#include "model.h"
#include "reduced.h"
#include "text.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PREFIX "armrobot FMU: "
#define PI 3.141592653589793
static const char *const SIDE_NAMES[2] = {"right", "left"};

/* what the plant is built for: it is rebuilt when one of these changes */
typedef struct {
    int side, friction;
    double height, mass, step;
} PlantKey;

struct Unit {
    Model *model;
    UnitLog log;
    void *environment;
    int logging_on, fmi_version;
    double time;
    double *values;          /* per variable, in the model's order (the side as SIDE_*) */
    unsigned char *refused;  /* per variable: a parameter refused before initialisation */
    int started;             /* out of Initialization Mode */
    int dirty;               /* a parameter changed since the plant was built */
    int retune_due;          /* a tunable friction coefficient changed: applied at the next step */
    Reduced *plant;          /* NULL until built */
    PlantKey key;
    long role[ROLE_COUNT];   /* the variable of each parameter role, -1 if none */
    size_t n_inputs;
    size_t *inputs;          /* the input variables, in value-reference order (the blob's too) */
    size_t friction[2];      /* FORCES records of the motors' frictions, when on */
    double *vector, *blob, *scratch;
};

/* -- messages ------------------------------------------------------------------------------ */

void unit_log(Unit *u, int status, const char *message)
{
    if (!u->log || (status < STATUS_WARNING && !u->logging_on))
        return;
    const char *category = status >= STATUS_FATAL ? "logStatusFatal" : status >= STATUS_ERROR ? "logStatusError"
                         : status >= STATUS_WARNING ? "logStatusWarning" : "logInfo";
    u->log(u->environment, status, category, message);
}

static int say(Unit *u, int status, const char *format, ...)
{
    char text[1536], message[1600];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    snprintf(message, sizeof message, PREFIX "%s", text);
    unit_log(u, status, message);
    return status;
}

#define REPR(x, name) char name[40]; text_repr((x), name, sizeof name)
#define G(x, p, name) char name[40]; text_g((x), (p), name, sizeof name)
#define QUOTED(s, name) char name[600]; text_repr_string((s), name, sizeof name)

void unit_set_logging(Unit *u, int on) { u->logging_on = on; }

/* -- values ---------------------------------------------------------------------------------- */

static double param(const Unit *u, int role) { return u->role[role] < 0 ? 0.0 : u->values[u->role[role]]; }

static const Variable *variable_at(const Unit *u, size_t k) { return &u->model->variables[k]; }

static long index_of(const Unit *u, unsigned vr)
{
    const Variable *v = model_variable(u->model, vr);
    return v ? (long)(v - u->model->variables) : -1;
}

static void start_values(Unit *u)
{
    for (size_t k = 0; k < u->model->n_variables; ++k) {
        u->values[k] = variable_at(u, k)->start;
        u->refused[k] = 0;
    }
}

static PlantKey wanted_key(const Unit *u)
{
    const Model *m = u->model;
    return (PlantKey){(int)param(u, ROLE_SIDE), param(u, ROLE_FRICTION_ON) != 0.0,
                      m->has_subject ? param(u, ROLE_HEIGHT) : m->built_height,
                      m->has_subject ? param(u, ROLE_MASS) : m->built_mass, param(u, ROLE_STEP_SIZE)};
}

static int same_key(PlantKey a, PlantKey b)
{
    return a.side == b.side && a.friction == b.friction && a.height == b.height && a.mass == b.mass && a.step == b.step;
}

Unit *unit_new(const UnitStart *start)
{
    char why[1024];
    Unit *u = calloc(1, sizeof *u);
    if (!u)
        return NULL;
    u->log = start->log;
    u->environment = start->environment;
    u->logging_on = start->logging_on;
    u->fmi_version = start->fmi_version;
    u->model = model_read(start->resources, why, sizeof why);
    if (!u->model) {
        say(u, STATUS_FATAL, "cannot instantiate: %s", why);
        free(u);
        return NULL;
    }
    const Model *m = u->model;
    if (!start->token || strcmp(start->token, m->token) != 0) {
        QUOTED(start->token ? start->token : "", given);
        QUOTED(m->token, own);
        say(u, STATUS_FATAL, "cannot instantiate: instantiation token %s is not this FMU's %s", given, own);
        unit_free(u);
        return NULL;
    }
    size_t n = m->n_variables, largest = 1;
    for (int s = 0; s < 2; ++s)
        if (m->sides[s].available && m->sides[s].vector_size > largest)
            largest = m->sides[s].vector_size;
    u->values = calloc(n ? n : 1, sizeof *u->values);
    u->refused = calloc(n ? n : 1, 1);
    u->inputs = calloc(n ? n : 1, sizeof *u->inputs);
    u->vector = calloc(largest, sizeof *u->vector);
    u->blob = calloc(largest + 22, sizeof *u->blob); /* the blob and two friction records */
    u->scratch = calloc(2 * (n ? n : 1), sizeof *u->scratch);
    if (!u->values || !u->refused || !u->inputs || !u->vector || !u->blob || !u->scratch) {
        say(u, STATUS_FATAL, "cannot instantiate: out of memory");
        unit_free(u);
        return NULL;
    }
    for (int r = 0; r < ROLE_COUNT; ++r)
        u->role[r] = -1;
    for (size_t k = 0; k < n; ++k) {
        const Variable *v = variable_at(u, k);
        if (v->role != ROLE_PLANT)
            u->role[v->role] = (long)k;
        if (v->causality == CAUSALITY_INPUT)
            u->inputs[u->n_inputs++] = k;
    }
    start_values(u);
    QUOTED(start->instance_name ? start->instance_name : "", name);
    say(u, STATUS_OK, "instance %s of %s (arm %s), standalone C: no Python", name, m->robot, m->arm);
    return u;
}

void unit_free(Unit *u)
{
    if (!u)
        return;
    reduced_free(u->plant);
    model_free(u->model);
    free(u->values);
    free(u->refused);
    free(u->inputs);
    free(u->vector);
    free(u->blob);
    free(u->scratch);
    free(u);
}

/* -- the plant ------------------------------------------------------------------------------- */

/* Build the plant of the current parameters at the start angles and rates; 0 with the reason in
 * `why` (as PlantUnit.initialize raises it) if it cannot be. */
static int build_plant(Unit *u, char *why, size_t size)
{
    const Model *m = u->model;
    PlantKey key = wanted_key(u);
    const Side *s = &m->sides[key.side];
    if (!s->available || (m->fixed_structure && (key.height != m->built_height || key.mass != m->built_mass))) {
        QUOTED(m->source_file, file);
        snprintf(why, size, "initialisation: this FMU was built from the description file %s; its side and "
                 "subject are fixed (build another FMU for another side or subject)", file);
        return 0;
    }
    if (m->has_subject && !(key.height >= m->height_low && key.height <= m->height_high)) {
        REPR(key.height, h);
        G(m->height_low, 4, low);
        G(m->height_high, 4, high);
        snprintf(why, size, "initialisation: arm.subject.height = %s m is outside [%s, %s] m, the statures %s "
                 "can be fitted to", h, low, high, m->robot);
        return 0;
    }
    model_vector(m, key.side, key.height, key.mass, u->vector);
    const double *v = u->vector;
    size_t n = 0;
    memcpy(u->blob, v, s->forces_end * sizeof *v);
    n = s->forces_end;
    u->blob[1] = u->time;
    u->blob[2] = u->blob[3] = u->blob[4] = u->blob[5] = 0.0;
    u->blob[6] = key.step;
    double count = v[s->forces_at];
    if (!(count >= 0 && count == floor(count) && count <= (double)(s->forces_end - s->forces_at - 1) / 11.0)) {
        snprintf(why, size, "initialisation: the FMU's model data do not load: FORCES count %g", count);
        return 0;
    }
    size_t forces = (size_t)count;
    if (key.friction) { /* the motors' frictions after the description's own force elements */
        u->blob[s->forces_at] = (double)(forces + 2);
        for (int k = 0; k < 2; ++k) {
            const double *f = v + VECTOR_FRICTION(s, k);
            double record[11] = {0.0, f[0], f[1], f[2], f[3], param(u, k ? ROLE_VISCOUS_2 : ROLE_VISCOUS_1),
                                 param(u, k ? ROLE_COULOMB_2 : ROLE_COULOMB_1), f[4], 0.0, 0.0, 0.0};
            memcpy(u->blob + n, record, sizeof record);
            n += 11;
            u->friction[k] = forces + (size_t)k;
        }
    }
    memcpy(u->blob + n, v + s->forces_end, (s->blob_size - s->forces_end) * sizeof *v);
    n += s->blob_size - s->forces_end;
    char reason[512];
    Reduced *plant = reduced_load(u->blob, n * sizeof *u->blob, reason, sizeof reason);
    if (!plant) {
        snprintf(why, size, "initialisation: the FMU's model data do not load: %s", reason);
        return 0;
    }
    /* the blob and the model's own lists must agree: the unit indexes the inputs and ranges by both */
    int agrees = reduced_input_count(plant) == u->n_inputs && reduced_range_count(plant) == s->n_ranges;
    for (size_t k = 0; agrees && k < u->n_inputs; ++k)
        agrees = reduced_input_id(plant, k) == variable_at(u, u->inputs[k])->vr;
    if (!agrees) {
        reduced_free(plant);
        snprintf(why, size, "initialisation: the FMU's model data do not load: its plant's inputs or ranges are not "
                 "its variables'");
        return 0;
    }
    /* the start angles (Kinarm's L1Ang, L2Ang and their rates) as PlantUnit.initialize gives them */
    double sign = key.side == SIDE_RIGHT ? 1.0 : -1.0, offset = key.side == SIDE_RIGHT ? 0.0 : PI;
    double sh = param(u, ROLE_SHOULDER_PHI_START), el = param(u, ROLE_ELBOW_PHI_START);
    double ws = param(u, ROLE_SHOULDER_W_START), we = param(u, ROLE_ELBOW_W_START);
    double angles[2] = {offset + sign * sh, offset + sign * (sh + el)}, rates[2] = {sign * ws, sign * (ws + we)};
    const double *map = v + VECTOR_START_MAP(s);
    double x[4];
    for (int k = 0; k < 2; ++k) {
        int which = map[3 * k] != 0.0;
        x[k] = (angles[which] - map[3 * k + 1]) / map[3 * k + 2];
        x[2 + k] = rates[which] / map[3 * k + 2];
    }
    for (size_t i = 0; i < reduced_range_count(plant); ++i) {
        double c0, s1, s2, low, high;
        reduced_range(plant, i, &c0, &s1, &s2, &low, &high);
        double q = c0 + s1 * x[0] + s2 * x[1];
        if (!(low <= q && q <= high)) {
            const Named *c = &s->ranges[i];
            double scale = c->rotation ? 180 / PI : 1.0;
            const double *shown = v + VECTOR_RANGE(s, i);
            QUOTED(c->name, name);
            G(q * scale, 4, value);
            G(shown[0] * scale, 4, lo);
            G(shown[1] * scale, 4, hi);
            snprintf(why, size, "initialisation: %s: the start angles put coordinate %s at %s%s, outside its range "
                     "[%s, %s]", s->label, name, value, c->rotation ? " deg" : " m", lo, hi);
            reduced_free(plant);
            return 0;
        }
    }
    reduced_set_state(plant, u->time, x);
    for (size_t k = 0; k < u->n_inputs; ++k) { /* the inputs as set, none applied yet */
        u->scratch[k] = u->values[u->inputs[k]];
        u->scratch[u->n_inputs + k] = 0.0;
    }
    reduced_set_input_values(plant, u->scratch, u->scratch + u->n_inputs);
    reduced_free(u->plant);
    u->plant = plant;
    u->key = key;
    u->dirty = u->retune_due = 0;
    return 1;
}

/* the tunable friction coefficients into the plant (PlantUnit.retune) */
static void retune(Unit *u)
{
    if (u->plant && u->key.friction)
        for (int k = 0; k < 2; ++k)
            reduced_set_friction(u->plant, u->friction[k], param(u, k ? ROLE_VISCOUS_2 : ROLE_VISCOUS_1),
                                 param(u, k ? ROLE_COULOMB_2 : ROLE_COULOMB_1));
    u->retune_due = 0;
}

int unit_initialize(Unit *u, double start_time)
{
    char why[1024];
    u->time = start_time;
    if (!build_plant(u, why, sizeof why)) { /* said when Initialization Mode ends */
        reduced_free(u->plant);
        u->plant = NULL;
    }
    return STATUS_OK;
}

int unit_start(Unit *u)
{
    char names[1024] = "";
    for (size_t k = 0; k < u->model->n_variables; ++k)
        if (u->refused[k]) {
            size_t used = strlen(names);
            snprintf(names + used, sizeof names - used, "%s%s", used ? ", " : "", variable_at(u, k)->name);
        }
    if (names[0])
        return say(u, STATUS_ERROR, "not initialised: parameter(s) %s refused (see above)", names);
    if (!u->plant || u->dirty) {
        char why[1024];
        if (!build_plant(u, why, sizeof why)) {
            reduced_free(u->plant);
            u->plant = NULL;
            return say(u, STATUS_ERROR, "%s", why);
        }
    }
    u->started = 1;
    G(u->time, 0, t);
    say(u, STATUS_OK, "initialised at t = %s s", t);
    return STATUS_OK;
}

int unit_terminate(Unit *u)
{
    u->started = 0; /* the last values stay readable */
    return STATUS_OK;
}

int unit_reset(Unit *u)
{
    reduced_free(u->plant);
    u->plant = NULL;
    start_values(u);
    u->started = u->dirty = u->retune_due = 0;
    u->time = 0.0;
    return STATUS_OK;
}

int unit_time(Unit *u, double *time)
{
    *time = u->time;
    return STATUS_OK;
}

/* -- stepping ---------------------------------------------------------------------------- */

/* ", robot.motor1.tau = 1.0, robot.motor2.tau = 0.0 N.m": the inputs held over a refused step */
static void held_inputs(const Unit *u, char *text, size_t size)
{
    text[0] = 0;
    for (size_t k = 0; k < u->n_inputs; ++k) {
        const Variable *v = variable_at(u, u->inputs[k]);
        REPR(reduced_input(u->plant, k, 0), value);
        size_t used = strlen(text);
        snprintf(text + used, size - used, "%s%s = %s%s%s", k ? ", " : "", v->name, value,
                 k + 1 == u->n_inputs ? " " : "", k + 1 == u->n_inputs ? v->unit : "");
    }
}

static int refuse_step(Unit *u, double t, const StepOutcome *o)
{
    const Side *s = &u->model->sides[u->key.side];
    char held[512], what[900];
    held_inputs(u, held, sizeof held);
    REPR(t, from);
    G(o->time, 6, at);
    if (o->kind == STEP_RANGE) {
        const Named *c = &s->ranges[o->index];
        double scale = c->rotation ? 180 / PI : 1.0;
        model_vector(u->model, u->key.side, u->key.height, u->key.mass, u->vector);
        const double *shown = u->vector + VECTOR_RANGE(s, o->index);
        QUOTED(c->name, name);
        G(o->value * scale, 4, value);
        G(shown[0] * scale, 4, lo);
        G(shown[1] * scale, 4, hi);
        snprintf(what, sizeof what, "coordinate %s = %s%s at t = %s s is outside its range [%s, %s] (towards a dead "
                 "centre?)", name, value, c->rotation ? " deg" : " m", at, lo, hi);
    } else {
        const Named *c = &s->theta[o->index % 2];
        QUOTED(c->name, name);
        REPR(o->value, value);
        snprintf(what, sizeof what, "%scoordinate %s = %s at t = %s s is not finite (the reduced plant diverged)",
                 o->index >= 2 ? "the rate of " : "", name, value, at);
    }
    reduced_restore_inputs(u->plant); /* back to the last good step's inputs */
    for (size_t k = 0; k < u->n_inputs; ++k)
        u->values[u->inputs[k]] = reduced_input(u->plant, k, 0);
    return say(u, STATUS_ERROR, "%s: forward dynamics: %s; the step from t = %s s with %s is refused, the state and "
               "inputs stay those at t = %s s", s->label, what, from, held, from);
}

int unit_do_step(Unit *u, double t, double h)
{
    if (!(fabs(t - u->time) <= 1e-9 * fmax(1.0, fabs(t)))) {
        REPR(t, given);
        REPR(u->time, own);
        return say(u, STATUS_ERROR, "doStep from t = %s s, but the FMU is at t = %s s", given, own);
    }
    if (!u->started || !u->plant)
        return say(u, STATUS_ERROR, "doStep refused: the FMU is not initialised");
    if (u->retune_due)
        retune(u);
    if (!(isfinite(h) && h > 0)) {
        REPR(h, step);
        return say(u, STATUS_ERROR, "communication step size %s must be positive", step);
    }
    StepOutcome o;
    int kind = reduced_step(u->plant, t, h, u->model->max_internal_steps, &o);
    if (kind == STEP_TOO_MANY) {
        REPR(h, step);
        REPR(u->key.step, internal);
        G(o.steps, 0, needed);
        G(u->model->max_internal_steps, 0, limit);
        return say(u, STATUS_ERROR, "doStep over %s s needs %s internal steps of at most solver.step_size = %s s, more "
                   "than this FMU takes in one step (%s): take shorter communication steps", step, needed, internal,
                   limit);
    }
    if (kind != STEP_DONE)
        return refuse_step(u, t, &o);
    u->time = t + h;
    return STATUS_OK;
}

/* -- getting and setting ------------------------------------------------------------------- */

static const char *type_kind(int type) { return type == TYPE_REAL ? "float64" : type == TYPE_BOOLEAN ? "bool8" : "string"; }

static int kind_fits(int type, ValueKind kind)
{
    return type == TYPE_REAL ? kind == KIND_FLOAT64 : type == TYPE_BOOLEAN && (kind == KIND_BOOL8 || kind == KIND_BOOL32);
}

static void put(ValueKind kind, void *values, size_t i, double value)
{
    if (kind == KIND_FLOAT64)
        ((double *)values)[i] = value;
    else if (kind == KIND_BOOL8)
        ((unsigned char *)values)[i] = value != 0.0;
    else
        ((int32_t *)values)[i] = value != 0.0;
}

static double taken(ValueKind kind, const void *values, size_t i)
{
    if (kind == KIND_FLOAT64)
        return ((const double *)values)[i];
    if (kind == KIND_BOOL8)
        return ((const unsigned char *)values)[i] != 0;
    return ((const int32_t *)values)[i] != 0;
}

/* The variable `vr` for a get (`action` "get") or set (`action` "") of `kind`, or -2 for FMI 3's
 * time; -1 after saying why not (a get's messages begin "get <kind>: ", as the slave's do). */
static long lookup(Unit *u, const char *action, ValueKind kind, unsigned vr)
{
    if (vr == 0 && u->fmi_version == 3 && kind == KIND_FLOAT64)
        return -2;
    char prefix[32] = "";
    if (action[0])
        snprintf(prefix, sizeof prefix, "%s %s: ", action, KIND_NAMES[kind]);
    long k = index_of(u, vr);
    if (k < 0) {
        say(u, STATUS_ERROR, "%sno variable has value reference %u", prefix, vr);
        return -1;
    }
    const Variable *v = variable_at(u, (size_t)k);
    if (!kind_fits(v->type, kind)) {
        say(u, STATUS_ERROR, "%s%s (value reference %u) is %s, not %s", prefix, v->name, vr, type_kind(v->type),
            KIND_NAMES[kind]);
        return -1;
    }
    return k;
}

int unit_get(Unit *u, ValueKind kind, const unsigned *vr, size_t n, void *values)
{
    if (n == 0)
        return STATUS_OK;
    if (!vr || !values)
        return say(u, STATUS_ERROR, "get %s: NULL arrays for %zu values", KIND_NAMES[kind], n);
    if (kind == KIND_FLOAT64 && u->plant) { /* every step's case: all of them the plant's */
        unsigned failed;
        if (reduced_get(u->plant, vr, n, values, &failed))
            return STATUS_OK;
    }
    for (size_t i = 0; i < n; ++i) {
        long k = lookup(u, "get", kind, vr[i]);
        if (k == -1)
            return STATUS_ERROR;
        if (k == -2) {
            put(kind, values, i, u->time);
            continue;
        }
        const Variable *v = variable_at(u, (size_t)k);
        double value = u->values[k];
        if (v->role == ROLE_PLANT && u->plant && !reduced_get(u->plant, &vr[i], 1, &value, &(unsigned){0}))
            return say(u, STATUS_ERROR, "get %s: %s cannot be given at this state (the weld's equations are singular)",
                       KIND_NAMES[kind], v->name);
        put(kind, values, i, value);
    }
    return STATUS_OK;
}

/* Set variable k to `value` (a real, or a boolean as 0 / 1, or the side as SIDE_*) after the
 * checks of PlantUnit.set; 0 after saying why not. */
static int set_one(Unit *u, size_t k, double value)
{
    const Variable *v = variable_at(u, k);
    if (v->causality == CAUSALITY_OUTPUT) {
        QUOTED(v->name, name);
        say(u, STATUS_ERROR, "%s is not an input or parameter of this FMU", name);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && u->started && !v->tunable) {
        QUOTED(v->name, name);
        say(u, STATUS_ERROR, "parameter %s is fixed after initialisation", name);
        return 0;
    }
    if (v->type == TYPE_REAL && !isfinite(value)) { /* the texts only for a refusal: set is on every step's path */
        REPR(value, text);
        say(u, STATUS_ERROR, "%s = %s is not a finite number", v->name, text);
        return 0;
    }
    if (v->type == TYPE_REAL && v->has_range && !(v->low <= value && value <= v->high)) {
        REPR(value, text);
        G(v->low, 0, low);
        G(v->high, 0, high);
        say(u, STATUS_ERROR, "parameter %s = %s is outside [%s, %s] %s", v->name, text, low, high, v->unit);
        return 0;
    }
    if (v->causality == CAUSALITY_INPUT && u->plant)
        reduced_set_inputs(u->plant, &v->vr, 1, &value);
    u->values[k] = value;
    if (v->causality == CAUSALITY_PARAMETER) {
        u->refused[k] = 0;
        if (v->tunable && u->started)
            u->retune_due = 1;
        else
            u->dirty = 1;
    }
    return 1;
}

/* a value refused for a parameter before initialisation fails the initialisation (PlantUnit's `refused`) */
static void remember_refusal(Unit *u, unsigned vr)
{
    long k = index_of(u, vr);
    if (k >= 0 && !u->started && variable_at(u, (size_t)k)->causality == CAUSALITY_PARAMETER)
        u->refused[k] = 1;
}

int unit_set(Unit *u, ValueKind kind, const unsigned *vr, size_t n, const void *values)
{
    if (n && (!vr || !values))
        return say(u, STATUS_ERROR, "set %s: NULL arrays for %zu values", KIND_NAMES[kind], n);
    int status = STATUS_OK;
    for (size_t i = 0; i < n; ++i) { /* each value on its own: the others are set */
        if (vr[i] == 0 && u->fmi_version == 3) {
            status = say(u, STATUS_ERROR, "time (value reference 0) is the independent variable, not settable");
            continue;
        }
        long k = lookup(u, "", kind, vr[i]);
        if (k < 0 || !set_one(u, (size_t)k, taken(kind, values, i))) {
            status = STATUS_ERROR;
            remember_refusal(u, vr[i]);
        }
    }
    return status;
}

int unit_get_strings(Unit *u, const unsigned *vr, size_t n, const char **values)
{
    if (n == 0)
        return STATUS_OK;
    if (!vr || !values)
        return say(u, STATUS_ERROR, "get string: NULL arrays for %zu values", n);
    /* Every reference checked before any answer is written: a refused call leaves values as they
     * were. The answers are static names, valid as long as the FMU. */
    for (size_t i = 0; i < n; ++i) {
        long k = index_of(u, vr[i]);
        if (k < 0)
            return say(u, STATUS_ERROR, "get string: no variable has value reference %u", vr[i]);
        const Variable *v = variable_at(u, (size_t)k);
        if (v->type != TYPE_STRING)
            return say(u, STATUS_ERROR, "get string: %s (value reference %u) is %s, not string", v->name, vr[i],
                       type_kind(v->type));
    }
    for (size_t i = 0; i < n; ++i)
        values[i] = SIDE_NAMES[(int)u->values[index_of(u, vr[i])]];
    return STATUS_OK;
}

int unit_set_strings(Unit *u, const unsigned *vr, size_t n, const char *const *values)
{
    if (n && (!vr || !values))
        return say(u, STATUS_ERROR, "set string: NULL arrays for %zu values", n);
    int status = STATUS_OK;
    for (size_t i = 0; i < n; ++i) {
        long k = index_of(u, vr[i]);
        const Variable *v = k >= 0 ? variable_at(u, (size_t)k) : NULL;
        if (!v) {
            status = say(u, STATUS_ERROR, "no variable has value reference %u", vr[i]);
        } else if (v->type != TYPE_STRING) {
            status = say(u, STATUS_ERROR, "%s (value reference %u) is %s, not string", v->name, vr[i],
                         type_kind(v->type));
        } else if (!values[i]) {
            status = say(u, STATUS_ERROR, "a NULL string value for %s is refused", v->name);
        } else if (strcmp(values[i], "right") != 0 && strcmp(values[i], "left") != 0) {
            QUOTED(values[i], text);
            status = say(u, STATUS_ERROR, "parameter side = %s: expected 'right' or 'left'", text);
        } else if (!set_one(u, (size_t)k, strcmp(values[i], "right") == 0 ? SIDE_RIGHT : SIDE_LEFT)) {
            status = STATUS_ERROR;
        } else {
            continue;
        }
        remember_refusal(u, vr[i]);
    }
    return status;
}

/* -- FMU states ------------------------------------------------------------------------------ */

/* The bytes of a state: a hash of the token, the format, the variable and input counts, the
 * flags, the time, the plant's state, every value, the refusals, the inputs (current, applied). */
enum { STATE_FORMAT = 1 };

static uint64_t token_hash(const char *text)
{
    uint64_t h = 1469598103934665603ull; /* FNV-1a */
    for (const unsigned char *p = (const unsigned char *)text; *p; ++p)
        h = (h ^ *p) * 1099511628211ull;
    return h;
}

typedef struct {
    uint64_t token;
    uint32_t format, n_variables, n_inputs, started, dirty, retune_due, has_plant, pad;
    double time, x[4];
} StateHead;

static size_t state_size(const Unit *u)
{
    size_t n = u->model->n_variables;
    return sizeof(StateHead) + n * sizeof(double) + ((n + 7) / 8) * 8 + 2 * u->n_inputs * sizeof(double);
}

int unit_save(Unit *u, void **bytes, size_t *size)
{
    size_t n = u->model->n_variables, total = state_size(u);
    unsigned char *p = calloc(1, total);
    if (!p)
        return say(u, STATUS_ERROR, "getFMUState: out of memory");
    StateHead head = {token_hash(u->model->token), STATE_FORMAT, (uint32_t)n, (uint32_t)u->n_inputs,
                      (uint32_t)u->started, (uint32_t)u->dirty, (uint32_t)u->retune_due, u->plant != NULL, 0,
                      u->time, {0.0, 0.0, 0.0, 0.0}};
    double *inputs = (double *)(p + sizeof head + n * sizeof(double) + ((n + 7) / 8) * 8);
    if (u->plant) {
        reduced_state(u->plant, head.x);
        for (size_t k = 0; k < u->n_inputs; ++k) {
            inputs[k] = reduced_input(u->plant, k, 0);
            inputs[u->n_inputs + k] = reduced_input(u->plant, k, 1);
        }
    }
    memcpy(p, &head, sizeof head);
    memcpy(p + sizeof head, u->values, n * sizeof(double));
    memcpy(p + sizeof head + n * sizeof(double), u->refused, n);
    *bytes = p;
    *size = total;
    return STATUS_OK;
}

int unit_restore(Unit *u, const void *bytes, size_t size)
{
    size_t n = u->model->n_variables;
    StateHead head;
    if (!bytes || size != state_size(u))
        return say(u, STATUS_ERROR, "setFMUState: the state is not one of this FMU's");
    memcpy(&head, bytes, sizeof head);
    if (head.token != token_hash(u->model->token) || head.format != STATE_FORMAT || head.n_variables != n ||
        head.n_inputs != u->n_inputs || head.started > 1 || head.has_plant > 1 || (head.started && !head.has_plant))
        return say(u, STATUS_ERROR, "setFMUState: the state is not one of this FMU's");
    const unsigned char *p = bytes;
    /* checked before anything changes: a bad state changes nothing */
    double *saved = malloc((n ? n : 1) * sizeof *saved);
    if (!saved)
        return say(u, STATUS_ERROR, "setFMUState: out of memory");
    memcpy(saved, p + sizeof head, n * sizeof(double));
    for (size_t k = 0; k < n; ++k) {
        const Variable *v = variable_at(u, k);
        int ok = isfinite(saved[k]) && (v->type != TYPE_STRING || saved[k] == SIDE_RIGHT || saved[k] == SIDE_LEFT)
                 && (v->type != TYPE_BOOLEAN || saved[k] == 0.0 || saved[k] == 1.0)
                 && (v->causality != CAUSALITY_PARAMETER || !v->has_range || (v->low <= saved[k] && saved[k] <= v->high));
        if (!ok) {
            free(saved);
            return say(u, STATUS_ERROR, "setFMUState: the state is not one of this FMU's (%s out of its range)",
                       v->name);
        }
    }
    const unsigned char *refused = p + sizeof head + n * sizeof(double);
    for (size_t k = 0; k < n; ++k)
        if (refused[k] > 1) {
            free(saved);
            return say(u, STATUS_ERROR, "setFMUState: the state is not one of this FMU's");
        }
    double time = head.time, x[4];
    memcpy(x, head.x, sizeof x);
    double *keep = u->values, kept_time = u->time;
    u->values = saved;
    u->time = time;
    if (head.has_plant) {
        char why[1024];
        if (!u->plant || !same_key(u->key, wanted_key(u))) { /* the state's side, subject or solver: rebuilt */
            if (!build_plant(u, why, sizeof why)) {
                u->values = keep; /* refused: nothing changed */
                u->time = kept_time;
                free(saved);
                return say(u, STATUS_ERROR, "setFMUState: %s", why);
            }
        }
        retune(u);
        reduced_set_state(u->plant, time, x);
        const double *inputs = (const double *)(p + sizeof head + n * sizeof(double) + ((n + 7) / 8) * 8);
        reduced_set_input_values(u->plant, inputs, inputs + u->n_inputs);
    } else {
        reduced_free(u->plant);
        u->plant = NULL;
    }
    free(keep);
    memcpy(u->refused, refused, n);
    u->started = (int)head.started;
    u->dirty = (int)head.dirty;
    u->retune_due = 0;
    return STATUS_OK;
}
