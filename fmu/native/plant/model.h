/* The model data of a standalone plant FMU: resources/armrobot_plant.bin, written at build
 * time by armrobot.fmu.standalone (which documents the layout), read once per instance.
 *
 * It holds the FMU's variables and, for each side, the reduced plant as a REDUCED blob
 * (plant/native/reduced.h) with what the unit needs besides it (how the start angles map to
 * θ, the motors' friction records, names for messages) as one vector of doubles, plus the
 * vector's dependence on the subject's stature h and mass m: with dh = h - h0, dm = m - m0
 * (h0, m0 the built subject),
 *
 *     v = t0 + dh (t1 + dh t2) + dm (t3 + dh (t4 + dh t5)),
 *
 * exact for the bundled arm, whose lengths scale with h and masses with m. */
#ifndef ARMROBOT_MODEL_H
#define ARMROBOT_MODEL_H

#include <stddef.h>

enum { CAUSALITY_INPUT = 0, CAUSALITY_OUTPUT = 1, CAUSALITY_PARAMETER = 2 };
enum { TYPE_REAL = 0, TYPE_BOOLEAN = 1, TYPE_STRING = 2 };
/* what a variable is to the unit (inputs and outputs: ROLE_PLANT, answered by the plant) */
enum {
    ROLE_PLANT = 0, ROLE_SIDE, ROLE_SHOULDER_PHI_START, ROLE_ELBOW_PHI_START, ROLE_SHOULDER_W_START,
    ROLE_ELBOW_W_START, ROLE_FRICTION_ON, ROLE_VISCOUS_1, ROLE_COULOMB_1, ROLE_VISCOUS_2, ROLE_COULOMB_2,
    ROLE_STEP_SIZE, ROLE_ASSEMBLY_TOLERANCE, ROLE_HEIGHT, ROLE_MASS, ROLE_COUNT
};
enum { SIDE_RIGHT = 0, SIDE_LEFT = 1 };
#define SUBJECT_TERMS 5

typedef struct {
    unsigned vr;
    const char *name, *unit;
    int causality, type, tunable, role, has_range;
    double start, low, high; /* start: the value (a boolean as 0 or 1, the side as SIDE_*) */
} Variable;

typedef struct {
    const char *name;
    int rotation; /* shown in degrees, else metres */
} Named;

typedef struct {
    int available;
    const char *label;      /* the model's name in messages */
    Named theta[2];         /* the independent coordinates */
    size_t n_ranges;
    const Named *ranges;    /* one per RANGES record */
    size_t blob_size, forces_at, forces_end, vector_size;
    int n_terms;            /* 0 or SUBJECT_TERMS */
    const double *vector;   /* vector_size values, then n_terms x vector_size */
} Side;

/* Where the parts after the blob lie in a side's vector */
/* per θk (k = 0, 1): which start angle it is (0: Kinarm's L1Ang, 1: L2Ang), offset and weight:
 * θk = (angle - offset) / weight, θk' = rate / weight */
#define VECTOR_START_MAP(side) ((side)->blob_size)
#define VECTOR_FRICTION(side, k) ((side)->blob_size + 6 + 5 * (k)) /* motor k: row c0 s1 s2 smoothing */
#define VECTOR_RANGE(side, i) ((side)->blob_size + 16 + 2 * (i)) /* shown range: low high (rad or m) */
#define VECTOR_EXTRA(n_ranges) (16 + 2 * (n_ranges))

typedef struct {
    void *file;             /* the file's bytes, which every pointer below points into */
    const char *token, *robot, *arm, *source_file;
    int fixed_structure;    /* built from a description file: side and subject are fixed */
    int has_subject;
    int built_side;
    double built_height, built_mass, height_low, height_high;
    double max_internal_steps;
    size_t n_variables;
    Variable *variables;    /* by ascending value reference */
    Named *named;           /* storage of the sides' names */
    Side sides[2];
} Model;

/* The model of `folder`/armrobot_plant.bin; NULL with the reason in `why` if the file is
 * missing, truncated or inconsistent. */
Model *model_read(const char *folder, char *why, size_t why_size);
void model_free(Model *model);

/* The variable with value reference `vr`, or NULL. */
const Variable *model_variable(const Model *model, unsigned vr);

/* A side's vector at stature h (m) and mass m (kg), into out (vector_size values). */
void model_vector(const Model *model, int side, double h, double m, double *out);

#endif
