/* The exact reduced plant in C: the reduced equations of a 2-DOF linkage stepped with RK4,
 * and the outputs of its state (coordinates, angles, hand position, weld wrench).
 *
 * One implementation serves the standalone plant FMU (fmu/native/plant) and armrobot's
 * in-process work (armrobot.plant.c_plant). Python (armrobot.plant.c_plant) derives and
 * checks the plant and hands it over as a REDUCED blob: a float64 array in sections (head,
 * COORDS, FORCES, INPUTS, RANGES, AFFINE, TREE, POSITIONS, WRENCH; the layout is
 * documented in armrobot/plant/c_plant.py). The step mirrors
 * armrobot.plant.reduced_plant.ReducedStepper operation by operation, so that both give
 * the same bits (compile with -ffp-contract=off, no -ffast-math, with the platform's libm).
 * Nothing allocates after reduced_load.
 */
#ifndef ARMROBOT_REDUCED_H
#define ARMROBOT_REDUCED_H

#include <stddef.h>

typedef struct Reduced Reduced;

/* The plant of a REDUCED blob of `size` bytes; NULL, with the reason in `why`, if the blob is
 * malformed (short, trailing data, an index out of range, a non-finite number, ...). */
Reduced *reduced_load(const void *blob, size_t size, char *why, size_t why_size);
void reduced_free(Reduced *plant);

/* Where the state is (s) and the state itself: θ1, θ2 (rad), θ1', θ2' (rad/s). */
double reduced_time(const Reduced *plant);
void reduced_state(const Reduced *plant, double x[4]);
void reduced_set_state(Reduced *plant, double time, const double x[4]);

/* How a step ended. A refused step changes nothing (state, time and applied inputs stay). */
enum { STEP_DONE = 0, STEP_RANGE = 1, STEP_DIVERGED = 2, STEP_TOO_MANY = 3 };
typedef struct {
    int kind;
    size_t index;   /* STEP_RANGE: the RANGES record; STEP_DIVERGED: the state component (0..3) */
    double value;   /* the coordinate's value (rad or m) or the state component at that internal step */
    double time;    /* the end of the internal step at which it happened (s) */
    double steps;   /* STEP_TOO_MANY: the internal steps the step would take */
} StepOutcome;

/* The fewest equal internal steps of at most max_step covering h (plant.stepping.equal_steps). */
double reduced_internal_steps(const Reduced *plant, double h);

/* One communication step from `t` over h (s, finite and positive) with the current inputs held,
 * in equal RK4 steps of at most the blob's max_step; each internal step is checked (finite,
 * every coordinate in its range). At most max_steps internal steps (else STEP_TOO_MANY,
 * nothing done). The state is then at t + h. */
int reduced_step(Reduced *plant, double t, double h, double max_steps, StepOutcome *outcome);

/* In-process forward dynamics: `steps` RK4 steps of h (s) from the state X[0..3] at t0, the
 * reduced loads (N·m) at each step's start, middle and end given (ends: (steps+1) × 2, middles:
 * steps × 2), every state into X ((steps+1) × 4); each step checked as reduced_step does. On a
 * refusal, X holds the states up to the refused one and outcome->steps its index; else the
 * plant's state is the last. */
int reduced_forward(Reduced *plant, size_t steps, double h, double t0, const double *ends, const double *middles,
                    double *X, StepOutcome *outcome);

/* The input values: reduced_set_inputs stores the current ones (0 unless every id is an input);
 * reduced_commit_inputs makes the current ones those applied (held) over the last step, and
 * reduced_restore_inputs the applied ones current again (after a refused step). */
int reduced_set_inputs(Reduced *plant, const unsigned *id, size_t n, const double *values);
void reduced_restore_inputs(Reduced *plant);
/* Both at once, in the blob's input order (reduced_input_count values each). */
void reduced_set_input_values(Reduced *plant, const double *current, const double *applied);
size_t reduced_input_count(const Reduced *plant);
unsigned reduced_input_id(const Reduced *plant, size_t k);
double reduced_input(const Reduced *plant, size_t k, int applied);
/* The reduced loads (N·m on θ1, θ2) of the current (applied = 0) or applied input values. */
void reduced_loads(const Reduced *plant, int applied, double u[2]);

/* Retune the parameters of FORCES record `index`: a friction's viscous (N·m·s/rad) and
 * Coulomb (N·m) coefficients; 0 if `index` is not a friction. */
int reduced_set_friction(Reduced *plant, size_t index, double viscous, double coulomb);
size_t reduced_force_count(const Reduced *plant);

/* The values of inputs and outputs by id; 0 when an id is none of the plant's or a value cannot
 * be given (a singular weld system), with `*failed` the first such id. */
int reduced_get(Reduced *plant, const unsigned *id, size_t n, double *values, unsigned *failed);
/* Whether `id` is one of the plant's inputs or outputs. */
int reduced_has(const Reduced *plant, unsigned id);

/* The RANGES records, for messages and in-process checks: q = c0 + s1 θ1 + s2 θ2 in [low, high]. */
size_t reduced_range_count(const Reduced *plant);
void reduced_range(const Reduced *plant, size_t index, double *c0, double *s1, double *s2, double *low,
                   double *high);

/* Inverse dynamics at n states x (n × 4: θ1, θ2, θ1', θ2') with θ'' = a (n × 2), the inputs
 * applied as `applied` (n × reduced_input_count, or NULL: as they are): into u (n × 2) the
 * reduced load (N·m on θ1, θ2) the other actuators must give; with the weld, into `wrench`
 * (n × 6: force N, moment N·m about frame_a's origin, on body_a, ground axes), `frame` (n × 9:
 * frame_a's rotation in ground, row-major) and `joints` (n × reduced_joint_count: what acts
 * at each joint of the weld's path besides the weld: actuators, force elements, a lock's
 * reaction), each NULL if not wanted. 0 if a weld system was singular (its values NaN). */
int reduced_inverse(Reduced *plant, size_t n, const double *x, const double *a, const double *applied, double *u,
                    double *wrench, double *frame, double *joints);
size_t reduced_joint_count(const Reduced *plant);

/* θ'' (rad/s²) at the state x under reduced loads u (N·m). */
void reduced_acceleration(const Reduced *plant, const double x[4], const double u[2], double a[2]);

#endif
