/* The FMI-version-independent part of an armrobot plant FMU instance; see instance.h. */
#include "instance.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const KIND_NAMES[KIND_COUNT] = {"float64", "float32", "int8", "uint8", "int16", "uint16",
                                            "int32", "uint32", "int64", "uint64", "bool8", "bool32"};
const size_t KIND_SIZES[KIND_COUNT] = {8, 4, 1, 1, 2, 2, 4, 4, 8, 8, 1, 4};

static char *copy_text(const char *text)
{
    text = text ? text : "";
    char *out = malloc(strlen(text) + 1);
    if (out)
        strcpy(out, text);
    return out;
}

Instance *instance_new(UnitStart start, AnyFunction logger)
{
    Instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    c->name = copy_text(start.instance_name);
    c->fmi_version = start.fmi_version;
    c->logger = logger;
    c->environment = start.environment;
    c->log = start.log;
    c->mode = MODE_INSTANTIATED;
    start.instance_name = c->name;
    start.environment = c; /* the unit logs through this instance's adapter */
    c->unit = c->name ? unit_new(&start) : NULL;
    if (!c->unit) {
        free(c->name);
        free(c);
        return NULL;
    }
    return c;
}

void instance_free(Instance *c)
{
    if (!c)
        return;
    unit_free(c->unit);
    free(c->name);
    free(c);
}

void instance_log(Instance *c, int status, const char *format, ...)
{
    char text[1024], message[1100];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    snprintf(message, sizeof message, "armrobot FMU: %s", text);
    if (c->unit)
        unit_log(c->unit, status, message);
    else if (c->log)
        c->log(c, status, status >= STATUS_ERROR ? "logStatusError" : "logInfo", message);
}

const char *mode_name(int mode, int fmi_version)
{
    switch (mode) {
    case MODE_INSTANTIATED: return "Instantiated";
    case MODE_INITIALIZATION: return "Initialization Mode";
    case MODE_STEP: return fmi_version == 2 ? "Step Complete" : "Step Mode";
    default: return "Terminated";
    }
}

/* The modes of `modes` in words, e.g. "Instantiated or Initialization Mode" */
static void modes_text(int modes, int fmi_version, char *text, size_t size)
{
    text[0] = 0;
    const int all[] = {MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEP, MODE_TERMINATED};
    int count = 0, total = 0;
    for (int i = 0; i < 4; ++i)
        total += (modes & all[i]) != 0;
    for (int i = 0; i < 4; ++i) {
        if (!(modes & all[i]))
            continue;
        size_t used = strlen(text);
        snprintf(text + used, size - used, "%s%s", count == 0 ? "" : (count == total - 1 ? " or " : ", "),
                 mode_name(all[i], fmi_version));
        ++count;
    }
}

int instance_allowed(Instance *c, int modes, const char *function)
{
    if (c->mode & modes)
        return 1;
    char allowed[128];
    modes_text(modes, c->fmi_version, allowed, sizeof allowed);
    instance_log(c, STATUS_ERROR, "%s refused: the instance is in %s; it may be called in %s", function,
                 mode_name(c->mode, c->fmi_version), allowed);
    return 0;
}

/* -- FMU states -------------------------------------------------------------------------- */

/* A saved state, and its serialised form: MAGIC, the format, the mode, the unit's byte count,
 * then the unit's bytes. */
typedef struct {
    int mode;
    size_t size;
    unsigned char *bytes;
} Saved;

static const char MAGIC[8] = {'a', 'r', 'm', 'r', 'o', 'b', 'o', 't'};
enum { SAVED_FORMAT = 1, HEADER_SIZE = 8 + 4 + 4 + 8 };

int instance_get_state(Instance *c, void **state)
{
    if (!state) {
        instance_log(c, STATUS_ERROR, "getFMUState refused: a NULL pointer to the state");
        return STATUS_ERROR;
    }
    void *bytes = NULL;
    size_t size = 0;
    int status = unit_save(c->unit, &bytes, &size);
    if (status > STATUS_WARNING)
        return status;
    Saved *s = *state ? *state : calloc(1, sizeof *s);
    if (!s) {
        free(bytes);
        instance_log(c, STATUS_ERROR, "getFMUState: out of memory");
        return STATUS_ERROR;
    }
    free(s->bytes);
    s->mode = c->mode;
    s->size = size;
    s->bytes = bytes;
    *state = s;
    return status;
}

int instance_set_state(Instance *c, const void *state)
{
    if (!state) {
        instance_log(c, STATUS_ERROR, "setFMUState refused: a NULL state");
        return STATUS_ERROR;
    }
    const Saved *s = state;
    int status = unit_restore(c->unit, s->bytes, s->size);
    if (status <= STATUS_WARNING)
        c->mode = s->mode;
    return status;
}

void instance_free_state(void **state)
{
    if (state && *state) {
        free(((Saved *)*state)->bytes);
        free(*state);
        *state = NULL;
    }
}

int instance_state_size(Instance *c, const void *state, size_t *size)
{
    if (!state || !size) {
        instance_log(c, STATUS_ERROR, "serializedFMUStateSize refused: a NULL state or size");
        return STATUS_ERROR;
    }
    *size = HEADER_SIZE + ((const Saved *)state)->size;
    return STATUS_OK;
}

static void put_u32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; ++i)
        p[i] = (unsigned char)(v >> (8 * i));
}

static uint32_t get_u32(const unsigned char *p)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
        v |= (uint32_t)p[i] << (8 * i);
    return v;
}

int instance_serialize_state(Instance *c, const void *state, void *bytes, size_t size)
{
    size_t needed;
    if (instance_state_size(c, state, &needed) != STATUS_OK)
        return STATUS_ERROR;
    if (!bytes || size < needed) {
        instance_log(c, STATUS_ERROR, "serializeFMUState refused: a buffer of %zu bytes for a state of %zu", size,
                     needed);
        return STATUS_ERROR;
    }
    const Saved *s = state;
    unsigned char *p = bytes;
    memcpy(p, MAGIC, 8);
    put_u32(p + 8, SAVED_FORMAT);
    put_u32(p + 12, (uint32_t)s->mode);
    put_u32(p + 16, (uint32_t)(s->size & 0xffffffffu));
    put_u32(p + 20, (uint32_t)((uint64_t)s->size >> 32));
    if (s->size)
        memcpy(p + HEADER_SIZE, s->bytes, s->size);
    return STATUS_OK;
}

int instance_deserialize_state(Instance *c, const void *bytes, size_t size, void **state)
{
    const unsigned char *p = bytes;
    if (!bytes || !state || size < HEADER_SIZE || memcmp(p, MAGIC, 8) != 0 || get_u32(p + 8) != SAVED_FORMAT) {
        instance_log(c, STATUS_ERROR, "deserializeFMUState refused: %zu bytes that are not a state this FMU "
                     "serialised", bytes ? size : 0);
        return STATUS_ERROR;
    }
    uint32_t mode = get_u32(p + 12);
    uint64_t length = get_u32(p + 16) | ((uint64_t)get_u32(p + 20) << 32);
    if ((mode != MODE_INSTANTIATED && mode != MODE_INITIALIZATION && mode != MODE_STEP && mode != MODE_TERMINATED)
        || length != size - HEADER_SIZE) {
        instance_log(c, STATUS_ERROR, "deserializeFMUState refused: a state of %zu bytes whose header says mode %u "
                     "and %llu bytes (truncated or not this FMU's)", size, (unsigned)mode,
                     (unsigned long long)length);
        return STATUS_ERROR;
    }
    Saved *s = *state ? *state : calloc(1, sizeof *s);
    unsigned char *copy = malloc(length ? (size_t)length : 1);
    if (!s || !copy) {
        if (!*state)
            free(s);
        free(copy);
        instance_log(c, STATUS_ERROR, "deserializeFMUState: out of memory");
        return STATUS_ERROR;
    }
    if (length)
        memcpy(copy, p + HEADER_SIZE, (size_t)length);
    free(s->bytes);
    s->mode = (int)mode;
    s->size = (size_t)length;
    s->bytes = copy;
    *state = s;
    return STATUS_OK; /* the unit checks the bytes when the state is set */
}
