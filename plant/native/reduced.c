/* The exact reduced plant in C; see reduced.h.
 *
 * Every arithmetic expression of the step is written in the order Python evaluates its
 * counterpart (left to right, no reassociation, no fused multiply-add), and the
 * transcendental functions are glibc's, which Python's math module calls too: the state
 * after a step is bit-identical to ReducedStepper's.
 */
#include "reduced.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { FORCE_FRICTION = 0, FORCE_PASSIVE = 1 };
enum { MOTION_FIXED = 0, MOTION_ROTATION = 1, MOTION_TRANSLATION = 2 };
enum { AFFINE_POSITION = 0, AFFINE_RATE = 1 };
enum { SLOT_INPUT, SLOT_AFFINE, SLOT_POSITION, SLOT_WRENCH };
enum { WRENCH_UNKNOWN, WRENCH_READY, WRENCH_SINGULAR };

typedef struct { double c0, s1, s2; int independent; } Coord;  /* q = θ_k, or c0 + s1 θ1 + s2 θ2 */
typedef struct { int kind, row; double c0, s1, s2, p[6]; } Force;
typedef struct { unsigned vr; double value, applied, gain; int row; double s1, s2; } Input;
typedef struct { double c0, s1, s2, low, high; } Range;
typedef struct { int row; double weight; } Term;
typedef struct { unsigned vr; int kind; double offset; size_t first, n_terms; } Affine;
typedef struct {
    int parent, motion, row;
    double R_f[9], p_f[3], u[3], mass, com[3], inertia[9]; /* inertia as a full symmetric matrix */
    /* found at load, to skip work whose result is exact anyway: no fixed transform (R_f = I, p_f = 0),
     * no mass in the element, none in its subtree */
    int identity, massless, light_subtree;
    int axis_index;    /* a rotation about ±(its axis index) of the moved frame, or -1 for another axis */
    double axis_sign;
} Element;
/* an element's frame in ground at the current state, and the inverse dynamics' work */
typedef struct { double R[9], p[3], axis[3], w[3], alpha[3], acc[3], F[3], N[3]; } Pose;
typedef struct { unsigned vr; int element, relative; double point[3], direction[3]; } Position;
typedef struct { unsigned vr; int kind; size_t index; } Slot; /* sorted by vr */

struct Reduced {
    double time, x[4], max_step, sigma[2];
    double mass[9];     /* a11 b11 c11 a12 b12 c12 a22 b22 c22 */
    double gravity[14]; /* g10..g16, g20..g26 */
    double g[3];        /* the model's gravity vector (m/s²), ground */
    size_t n_coords, n_forces, n_inputs, n_ranges, n_affine, n_terms, n_elements, n_positions, n_slots;
    Coord *coords;
    Force *forces;
    Input *inputs;
    Range *ranges;
    Affine *affine;
    Term *terms;
    Element *elements;
    Position *positions;
    Slot *slots;
    int has_wrench, wrench_element, wrench_path[6];
    double wrench_origin[3], wrench_frame[9]; /* frame_a in body_a */
    size_t n_joints;
    int *joints; /* path elements whose joint load (joint_load) inverse dynamics gives */
    /* state-dependent work, allocated at load */
    double *q, *qd, *qdd; /* per COORDS row */
    size_t n_used, *used;  /* the rows a tree element, an input, a force element or an output reads */
    Pose *poses;
    int coords_ready, poses_ready, wrench_state;
    double wrench[6];
};

/* -- the reduced dynamics (plant/reduced.py, models/forces.py, plant/reduced_plant.py) --- */

/* PassiveMoment.moment / JointFriction.moment */
static double force_moment(const Force *f, double q, double qd)
{
    const double *p = f->p;
    if (f->kind == FORCE_FRICTION)
        return -p[0] * qd - p[1] * tanh(qd / p[2]);
    return p[0] * exp(-p[2] * (q - p[3])) - p[1] * exp(-p[2] * (p[4] - q)) - p[5] * qd;
}

/* ForceMap.__call__: the reduced force of every element, evaluated on its own coordinate */
static void reduced_forces(const Reduced *k, double t1, double t2, double w1, double w2, double *f1, double *f2)
{
    double r1 = 0.0, r2 = 0.0;
    for (size_t i = 0; i < k->n_forces; ++i) {
        const Force *f = &k->forces[i];
        double m = force_moment(f, f->c0 + f->s1 * t1 + f->s2 * t2, f->s1 * w1 + f->s2 * w2);
        r1 = r1 + f->s1 * m;
        r2 = r2 + f->s2 * m;
    }
    *f1 = r1;
    *f2 = r2;
}

/* _terms_function: M̄11, M̄12, M̄22, c1, c2, g1, g2 at θ = (t1, t2), θ' = (w1, w2) */
typedef struct { double m11, m12, m22, c1, c2, g1, g2; } Terms;

static Terms terms(const Reduced *k, double t1, double t2, double w1, double w2)
{
    const double s1 = k->sigma[0], s2 = k->sigma[1], *M = k->mass, *G = k->gravity;
    const double a11 = M[0], b11 = M[1], c11 = M[2], a12 = M[3], b12 = M[4], c12 = M[5];
    const double a22 = M[6], b22 = M[7], c22 = M[8];
    double d = s1 * t1 + s2 * t2;
    double cd = cos(d), sd = sin(d);
    double d11 = c11 * cd - b11 * sd, d12 = c12 * cd - b12 * sd, d22 = c22 * cd - b22 * sd;
    double sw = s1 * w1 + s2 * w2;
    double half = 0.5 * (d11 * w1 * w1 + 2.0 * d12 * w1 * w2 + d22 * w2 * w2);
    double ct1 = cos(t1), st1 = sin(t1), ct2 = cos(t2), st2 = sin(t2);
    Terms T;
    T.m11 = a11 + b11 * cd + c11 * sd, T.m12 = a12 + b12 * cd + c12 * sd, T.m22 = a22 + b22 * cd + c22 * sd;
    T.c1 = (d11 * w1 + d12 * w2) * sw - s1 * half, T.c2 = (d12 * w1 + d22 * w2) * sw - s2 * half;
    T.g1 = G[0] + G[1] * ct1 + G[2] * st1 + G[3] * ct2 + G[4] * st2 + G[5] * cd + G[6] * sd;
    T.g2 = G[7] + G[8] * ct1 + G[9] * st1 + G[10] * ct2 + G[11] * st2 + G[12] * cd + G[13] * sd;
    return T;
}

/* _acceleration_function: θ'' from M̄ θ'' = u + g - c (+ forces) */
static void acceleration(const Reduced *k, double t1, double t2, double w1, double w2, double u1, double u2,
                         double *a1, double *a2)
{
    if (k->n_forces) { /* Python adds no force term at all without elements (-0.0 + 0.0 is +0.0) */
        double f1, f2;
        reduced_forces(k, t1, t2, w1, w2, &f1, &f2);
        u1 = u1 + f1;
        u2 = u2 + f2;
    }
    Terms T = terms(k, t1, t2, w1, w2);
    double r1 = u1 + T.g1 - T.c1, r2 = u2 + T.g2 - T.c2;
    double det = T.m11 * T.m22 - T.m12 * T.m12;
    *a1 = (T.m22 * r1 - T.m12 * r2) / det;
    *a2 = (T.m11 * r2 - T.m12 * r1) / det;
}

/* ReducedPlant.rk4_step: the reduced loads at the step's start (u0), middle (um) and end (u1) */
static void rk4_step(const Reduced *k, double x[4], double h, const double u0[2], const double um[2],
                     const double u1[2])
{
    double t1 = x[0], t2 = x[1], w1 = x[2], w2 = x[3];
    double a1, a2, b1, b2, c1, c2, d1, d2;
    acceleration(k, t1, t2, w1, w2, u0[0], u0[1], &a1, &a2);
    double hh = 0.5 * h;
    double p1 = w1 + hh * a1, p2 = w2 + hh * a2, v1 = w1, v2 = w2;
    acceleration(k, t1 + hh * w1, t2 + hh * w2, p1, p2, um[0], um[1], &b1, &b2);
    acceleration(k, t1 + hh * p1, t2 + hh * p2, w1 + hh * b1, w2 + hh * b2, um[0], um[1], &c1, &c2);
    double q1 = w1 + hh * b1, q2 = w2 + hh * b2;
    double e1 = w1 + h * c1, e2 = w2 + h * c2;
    acceleration(k, t1 + h * q1, t2 + h * q2, e1, e2, u1[0], u1[1], &d1, &d2);
    double s = h / 6.0;
    x[0] = t1 + s * (v1 + 2.0 * p1 + 2.0 * q1 + e1);
    x[1] = t2 + s * (v2 + 2.0 * p2 + 2.0 * q2 + e2);
    x[2] = w1 + s * (a1 + 2.0 * b1 + 2.0 * c1 + d1);
    x[3] = w2 + s * (a2 + 2.0 * b2 + 2.0 * c2 + d2);
}

void reduced_acceleration(const Reduced *k, const double x[4], const double u[2], double a[2])
{
    acceleration(k, x[0], x[1], x[2], x[3], u[0], u[1], &a[0], &a[1]);
}

/* ReducedPlant.reduced_loads of the inputs' values (current or applied), as PlantUnit maps them */
void reduced_loads(const Reduced *k, int applied, double u[2])
{
    double r1 = 0.0, r2 = 0.0;
    for (size_t i = 0; i < k->n_inputs; ++i) {
        const Input *in = &k->inputs[i];
        double load = (applied ? in->applied : in->value) * in->gain;
        r1 = r1 + in->s1 * load;
        r2 = r2 + in->s2 * load;
    }
    u[0] = r1;
    u[1] = r2;
}

/* ReducedStepper's check of an internal step's state: every component finite, then every
 * ranged coordinate inside its range; 1 if it passes, else 0 with `outcome` filled. */
static int state_passes(const Reduced *k, const double x[4], double time, StepOutcome *outcome)
{
    for (size_t i = 0; i < 4; ++i)
        if (!isfinite(x[i])) {
            *outcome = (StepOutcome){STEP_DIVERGED, i, x[i], time, 0.0};
            return 0;
        }
    for (size_t i = 0; i < k->n_ranges; ++i) {
        const Range *r = &k->ranges[i];
        double q = r->c0 + r->s1 * x[0] + r->s2 * x[1];
        if (!(r->low <= q && q <= r->high)) {
            *outcome = (StepOutcome){STEP_RANGE, i, q, time, 0.0};
            return 0;
        }
    }
    return 1;
}

/* the state or the applied inputs changed: every cached output is stale */
static void invalidate_outputs(Reduced *k)
{
    k->coords_ready = k->poses_ready = 0;
    k->wrench_state = WRENCH_UNKNOWN;
}

double reduced_internal_steps(const Reduced *k, double h)
{
    double n = ceil(h / k->max_step - 1e-9); /* 0.01 / 0.001 is 10.000000000000002 */
    return n < 1.0 ? 1.0 : n;
}

int reduced_step(Reduced *k, double t, double h, double max_steps, StepOutcome *outcome)
{
    double n = reduced_internal_steps(k, h);
    if (!(n <= max_steps)) {
        *outcome = (StepOutcome){STEP_TOO_MANY, 0, 0.0, t, n};
        return STEP_TOO_MANY;
    }
    double hs = h / n, u[2], x[4];
    reduced_loads(k, 0, u);
    memcpy(x, k->x, sizeof x);
    for (double s = 0.0; s < n; s += 1.0) {
        rk4_step(k, x, hs, u, u, u);
        if (!state_passes(k, x, t + (s + 1.0) * hs, outcome))
            return outcome->kind;
    }
    memcpy(k->x, x, sizeof x);
    k->time = t + h; /* PlantUnit.do_step: current_time + step_size */
    for (size_t i = 0; i < k->n_inputs; ++i)
        k->inputs[i].applied = k->inputs[i].value;
    invalidate_outputs(k);
    *outcome = (StepOutcome){STEP_DONE, 0, 0.0, k->time, n};
    return STEP_DONE;
}

int reduced_forward(Reduced *k, size_t steps, double h, double t0, const double *ends, const double *middles,
                    double *X, StepOutcome *outcome)
{
    double x[4];
    memcpy(x, X, sizeof x);
    for (size_t s = 0; s < steps; ++s) {
        /* reduced_forward's u + held with nothing held: (u1 + 0.0, u2 + 0.0), as Python adds it */
        double u0[2] = {ends[2 * s] + 0.0, ends[2 * s + 1] + 0.0};
        double um[2] = {middles[2 * s] + 0.0, middles[2 * s + 1] + 0.0};
        double u1[2] = {ends[2 * s + 2] + 0.0, ends[2 * s + 3] + 0.0};
        rk4_step(k, x, h, u0, um, u1);
        memcpy(X + 4 * (s + 1), x, sizeof x);
        if (!state_passes(k, x, t0 + (double)(s + 1) * h, outcome)) {
            outcome->steps = (double)s;
            return outcome->kind;
        }
    }
    memcpy(k->x, x, sizeof x);
    k->time = t0 + (double)steps * h;
    invalidate_outputs(k);
    *outcome = (StepOutcome){STEP_DONE, 0, 0.0, k->time, (double)steps};
    return STEP_DONE;
}

/* -- coordinates and the kinematic tree ------------------------------------------------ */

/* q, q', q'' of every COORDS row at the state, with the reduced accelerations (a1, a2) */
static void coordinates(Reduced *k, double a1, double a2)
{
    const double *x = k->x;
    for (size_t u = 0; u < k->n_used; ++u) { /* the rows anything reads */
        size_t i = k->used[u];
        const Coord *c = &k->coords[i];
        if (c->independent >= 0) {
            k->q[i] = x[c->independent];
            k->qd[i] = x[2 + c->independent];
            k->qdd[i] = c->independent ? a2 : a1;
        } else {
            k->q[i] = c->c0 + c->s1 * x[0] + c->s2 * x[1];
            k->qd[i] = c->s1 * x[2] + c->s2 * x[3];
            k->qdd[i] = c->s1 * a1 + c->s2 * a2;
        }
    }
}

static void ensure_coordinates(Reduced *k)
{
    if (!k->coords_ready) /* q'' is only read by the wrench, which passes the accelerations */
        coordinates(k, 0.0, 0.0);
    k->coords_ready = 1;
}

static double dot(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

static void cross(const double a[3], const double b[3], double out[3])
{
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    memcpy(out, c, sizeof c);
}

static void axpy(double out[3], double s, const double v[3]) /* out += s v */
{
    for (int i = 0; i < 3; ++i)
        out[i] += s * v[i];
}

static void mat_vec(const double A[9], const double v[3], double out[3])
{
    double r[3];
    for (int i = 0; i < 3; ++i)
        r[i] = A[3 * i] * v[0] + A[3 * i + 1] * v[1] + A[3 * i + 2] * v[2];
    memcpy(out, r, sizeof r);
}

static void mat_t_vec(const double A[9], const double v[3], double out[3]) /* Aᵀ v */
{
    double r[3];
    for (int i = 0; i < 3; ++i)
        r[i] = A[i] * v[0] + A[3 + i] * v[1] + A[6 + i] * v[2];
    memcpy(out, r, sizeof r);
}

static void mat_mul(const double A[9], const double B[9], double out[9])
{
    double r[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            r[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    memcpy(out, r, sizeof r);
}

/* rotation_about: I cos q + sin q [u]× + (1 - cos q) u uᵀ */
static void rotation_about(const double u[3], double q, double R[9])
{
    double c = cos(q), s = sin(q), v = 1.0 - c;
    double ux[9] = {0.0, -u[2], u[1], u[2], 0.0, -u[0], -u[1], u[0], 0.0};
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            R[3 * i + j] = (i == j ? c : 0.0) + s * ux[3 * i + j] + v * u[i] * u[j];
}

static const Pose GROUND_POSE = {{1, 0, 0, 0, 1, 0, 0, 0, 1}, {0}, {0}, {0}, {0}, {0}, {0}, {0}};

static const Pose *parent_pose(const Reduced *k, int parent) { return parent < 0 ? &GROUND_POSE : &k->poses[parent]; }

/* Every element's frame (R, p) in ground from the coordinates, parents first; with `rates`
 * also its angular velocity and acceleration and its origin's acceleration. */
static void tree_pass(Reduced *k, int rates)
{
    for (size_t e = 0; e < k->n_elements; ++e) {
        const Element *el = &k->elements[e];
        const Pose *P = parent_pose(k, el->parent);
        Pose *E = &k->poses[e];
        double R0[9], p0[3], a[3];
        if (el->identity) { /* P->R I is P->R, P->R 0 + p is p: the same bits */
            memcpy(R0, P->R, sizeof R0);
            memcpy(p0, P->p, sizeof p0);
        } else {
            mat_mul(P->R, el->R_f, R0);
            mat_vec(P->R, el->p_f, p0);
            for (int i = 0; i < 3; ++i)
                p0[i] += P->p[i];
        }
        mat_vec(R0, el->u, a);
        memcpy(E->axis, a, sizeof a);
        memcpy(E->p, p0, sizeof p0);
        double q = el->row >= 0 ? k->q[el->row] : 0.0;
        if (el->motion == MOTION_ROTATION && el->axis_index >= 0) {
            /* about a coordinate axis e_i: R0 rot(e_i, q) turns R0's other two columns only */
            int i = el->axis_index, j = (i + 1) % 3, l = (i + 2) % 3;
            double c = cos(q), sn = el->axis_sign * sin(q);
            for (int r = 0; r < 3; ++r) {
                double cj = R0[3 * r + j], cl = R0[3 * r + l];
                E->R[3 * r + i] = R0[3 * r + i];
                E->R[3 * r + j] = c * cj + sn * cl;
                E->R[3 * r + l] = c * cl - sn * cj;
            }
        } else if (el->motion == MOTION_ROTATION) {
            double Rq[9];
            rotation_about(el->u, q, Rq);
            mat_mul(R0, Rq, E->R);
        } else {
            memcpy(E->R, R0, sizeof R0);
            if (el->motion == MOTION_TRANSLATION)
                axpy(E->p, q, a);
        }
        if (!rates)
            continue;
        double qd = el->row >= 0 ? k->qd[el->row] : 0.0, qdd = el->row >= 0 ? k->qdd[el->row] : 0.0;
        double r[3] = {E->p[0] - P->p[0], E->p[1] - P->p[1], E->p[2] - P->p[2]}, t[3], wr[3], aqd[3];
        /* acc = acc_P + α_P × r + ω_P × (ω_P × r); with no offset r is 0 and the terms are */
        memcpy(E->acc, P->acc, sizeof E->acc);
        if (!el->identity || el->motion == MOTION_TRANSLATION) {
            cross(P->alpha, r, t);
            axpy(E->acc, 1.0, t);
            cross(P->w, r, wr);
            cross(P->w, wr, t);
            axpy(E->acc, 1.0, t);
        }
        memcpy(E->w, P->w, sizeof E->w);
        memcpy(E->alpha, P->alpha, sizeof E->alpha);
        for (int i = 0; i < 3; ++i)
            aqd[i] = a[i] * qd;
        cross(P->w, aqd, t); /* ω_P × (a q'): the Coriolis term of a moving joint */
        if (el->motion == MOTION_ROTATION) {
            axpy(E->w, 1.0, aqd);
            axpy(E->alpha, qdd, a);
            axpy(E->alpha, 1.0, t);
        } else if (el->motion == MOTION_TRANSLATION) {
            axpy(E->acc, qdd, a);
            axpy(E->acc, 2.0, t);
        }
    }
}

static void ensure_poses(Reduced *k)
{
    if (k->poses_ready)
        return;
    ensure_coordinates(k);
    tree_pass(k, 0);
    k->poses_ready = 1;
}

/* -- outputs ------------------------------------------------------------------------- */

/* as plant.control's variables(): y = offset (0 for a rate), then y + weight * q_row in order */
static double affine_output(const Reduced *k, const Affine *a)
{
    const double *v = a->kind == AFFINE_POSITION ? k->q : k->qd;
    double y = a->kind == AFFINE_POSITION ? a->offset : 0.0;
    for (size_t i = 0; i < a->n_terms; ++i) {
        const Term *t = &k->terms[a->first + i];
        y = y + t->weight * v[t->row];
    }
    return y;
}

/* direction · R_relᵀ (p_point - o_rel); direction · p_point relative to ground */
static double position_output(const Reduced *k, const Position *o)
{
    const Pose *E = &k->poses[o->element];
    double p[3];
    mat_vec(E->R, o->point, p);
    for (int i = 0; i < 3; ++i)
        p[i] += E->p[i];
    if (o->relative >= 0) {
        const Pose *rel = &k->poses[o->relative];
        for (int i = 0; i < 3; ++i)
            p[i] -= rel->p[i];
        mat_t_vec(rel->R, p, p);
    }
    return dot(o->direction, p);
}

/* Each element's inertial-minus-gravity wrench, summed over its subtree: F_e, and N_e about
 * its origin (children come after their parents, so one backward pass accumulates them). */
static void inverse_dynamics(Reduced *k)
{
    for (size_t e = 0; e < k->n_elements; ++e) {
        const Element *el = &k->elements[e];
        Pose *E = &k->poses[e];
        if (el->massless) { /* 0 (acc - g) and 0 I: zeros, summed over its subtree below */
            memset(E->F, 0, sizeof E->F);
            memset(E->N, 0, sizeof E->N);
            continue;
        }
        double rc[3], acc[3], t[3], wb[3], ab[3], Iw[3], Ia[3], Nb[3];
        mat_vec(E->R, el->com, rc); /* c - p_e */
        memcpy(acc, E->acc, sizeof acc);
        cross(E->alpha, rc, t);
        axpy(acc, 1.0, t);
        cross(E->w, rc, t);
        cross(E->w, t, t);
        axpy(acc, 1.0, t);
        for (int i = 0; i < 3; ++i)
            E->F[i] = el->mass * (acc[i] - k->g[i]);
        /* about the centre of mass, in the body's axes: I α_b + ω_b × I ω_b, then back to ground */
        mat_t_vec(E->R, E->w, wb);
        mat_t_vec(E->R, E->alpha, ab);
        mat_vec(el->inertia, ab, Ia);
        mat_vec(el->inertia, wb, Iw);
        cross(wb, Iw, t);
        for (int i = 0; i < 3; ++i)
            Nb[i] = Ia[i] + t[i];
        mat_vec(E->R, Nb, t);
        cross(rc, E->F, E->N);
        for (int i = 0; i < 3; ++i)
            E->N[i] += t[i];
    }
    for (size_t e = k->n_elements; e-- > 0;) {
        int parent = k->elements[e].parent;
        if (parent < 0 || k->elements[e].light_subtree) /* nothing to add: zeros */
            continue;
        Pose *E = &k->poses[e], *P = &k->poses[parent];
        double r[3] = {E->p[0] - P->p[0], E->p[1] - P->p[1], E->p[2] - P->p[2]}, t[3];
        cross(r, E->F, t);
        for (int i = 0; i < 3; ++i) {
            P->F[i] += E->F[i];
            P->N[i] += E->N[i] + t[i];
        }
    }
}

/* Q of COORDS row `row`: the force elements and the applied inputs acting on that coordinate */
static double applied_force(const Reduced *k, int row)
{
    const double *x = k->x;
    double Q = 0.0;
    for (size_t i = 0; i < k->n_forces; ++i) {
        const Force *f = &k->forces[i];
        if (f->row == row)
            Q += force_moment(f, f->c0 + f->s1 * x[0] + f->s2 * x[1], f->s1 * x[2] + f->s2 * x[3]);
    }
    for (size_t i = 0; i < k->n_inputs; ++i)
        if (k->inputs[i].row == row)
            Q += k->inputs[i].applied * k->inputs[i].gain;
    return Q;
}

/* Solve A x = b (6×6, row-major) by Gaussian elimination with partial pivoting; 0 when a
 * pivot is below 1e-12 × the largest |A| entry (the path cannot carry every component). */
static int solve6(double A[36], double b[6], double x[6])
{
    double largest = 0.0;
    for (int i = 0; i < 36; ++i)
        largest = fmax(largest, fabs(A[i]));
    double tiny = 1e-12 * largest;
    for (int c = 0; c < 6; ++c) {
        int p = c;
        for (int r = c + 1; r < 6; ++r)
            if (fabs(A[6 * r + c]) > fabs(A[6 * p + c]))
                p = r;
        if (!(fabs(A[6 * p + c]) > tiny))
            return 0;
        if (p != c) {
            for (int j = 0; j < 6; ++j) {
                double t = A[6 * c + j]; A[6 * c + j] = A[6 * p + j]; A[6 * p + j] = t;
            }
            double t = b[c]; b[c] = b[p]; b[p] = t;
        }
        for (int r = c + 1; r < 6; ++r) {
            double f = A[6 * r + c] / A[6 * c + c];
            for (int j = c; j < 6; ++j)
                A[6 * r + j] -= f * A[6 * c + j];
            b[r] -= f * b[c];
        }
    }
    for (int r = 5; r >= 0; --r) {
        double s = b[r];
        for (int j = r + 1; j < 6; ++j)
            s -= A[6 * r + j] * x[j];
        x[r] = s / A[6 * r + r];
    }
    return 1;
}

/* The weld's force and moment about frame_a's origin on body_a (ground): the six path
 * joints' equations ID_k - Q_k = a_k·((P - p_k) × F + M) (rotation) or a_k·F (translation),
 * at the state with θ'' under the applied loads. */
/* What acts at path element e's joint besides the weld (actuators, force elements, a lock's
 * reaction): its inverse dynamics ID_e minus what the weld's wrench W (force, moment about P)
 * does there, a_e·((P - p_e) × F + M) for a rotation or a_e·F for a translation. */
static double joint_load(const Reduced *k, int e, const double P[3], const double W[6])
{
    const Element *el = &k->elements[e];
    const Pose *E = &k->poses[e];
    double arm[3] = {P[0] - E->p[0], P[1] - E->p[1], P[2] - E->p[2]}, m[3];
    if (el->motion == MOTION_ROTATION) {
        cross(arm, W, m);
        return dot(E->axis, E->N) - (dot(E->axis, m) + dot(E->axis, W + 3));
    }
    return dot(E->axis, E->F) - dot(E->axis, W);
}

/* The weld's force and moment about frame_a's origin on body_a (ground) at the state with
 * reduced accelerations (a1, a2) and the applied inputs: the six path joints' equations
 * ID_k - Q_k = a_k·((P - p_k) × F + M) (rotation) or a_k·F (translation). */
static int wrench_at(Reduced *k, double a1, double a2, double wrench[6], double P[3])
{
    coordinates(k, a1, a2);
    k->coords_ready = 1;
    tree_pass(k, 1);
    k->poses_ready = 1;
    inverse_dynamics(k);
    const Pose *body = &k->poses[k->wrench_element];
    double A[36], rhs[6];
    mat_vec(body->R, k->wrench_origin, P);
    for (int i = 0; i < 3; ++i)
        P[i] += body->p[i];
    for (int r = 0; r < 6; ++r) {
        int e = k->wrench_path[r];
        const Element *el = &k->elements[e];
        const Pose *E = &k->poses[e];
        double *row = &A[6 * r], arm[3] = {P[0] - E->p[0], P[1] - E->p[1], P[2] - E->p[2]};
        if (el->motion == MOTION_ROTATION) {
            cross(E->axis, arm, row);
            memcpy(row + 3, E->axis, 3 * sizeof *row);
            rhs[r] = dot(E->axis, E->N) - applied_force(k, el->row);
        } else {
            memcpy(row, E->axis, 3 * sizeof *row);
            row[3] = row[4] = row[5] = 0.0;
            rhs[r] = dot(E->axis, E->F) - applied_force(k, el->row);
        }
    }
    return solve6(A, rhs, wrench);
}

/* the wrench output at the state, θ'' under the applied loads */
static int compute_wrench(Reduced *k)
{
    double u[2], a1, a2, P[3];
    reduced_loads(k, 1, u);
    acceleration(k, k->x[0], k->x[1], k->x[2], k->x[3], u[0], u[1], &a1, &a2);
    return wrench_at(k, a1, a2, k->wrench, P);
}

size_t reduced_joint_count(const Reduced *k) { return k->has_wrench ? k->n_joints : 0; }

int reduced_inverse(Reduced *k, size_t n, const double *x, const double *a, const double *applied, double *u,
                    double *wrench, double *frame, double *joints)
{
    int solved = 1;
    /* the inputs' applied values are the caller's per sample here: the plant's own come back at the
     * end, or a later call without `applied` (or the FMU's next output) would use the last sample's */
    double *kept = NULL;
    if (applied && k->n_inputs) {
        kept = malloc(k->n_inputs * sizeof *kept);
        if (!kept)
            return 0;
        for (size_t j = 0; j < k->n_inputs; ++j)
            kept[j] = k->inputs[j].applied;
    }
    for (size_t i = 0; i < n; ++i) {
        const double *xi = x + 4 * i, *ai = a + 2 * i;
        memcpy(k->x, xi, sizeof k->x);
        invalidate_outputs(k);
        for (size_t j = 0; applied && j < k->n_inputs; ++j)
            k->inputs[j].applied = applied[i * k->n_inputs + j];
        double f1 = 0.0, f2 = 0.0, ua[2];
        if (k->n_forces)
            reduced_forces(k, xi[0], xi[1], xi[2], xi[3], &f1, &f2);
        reduced_loads(k, 1, ua);
        Terms T = terms(k, xi[0], xi[1], xi[2], xi[3]);
        /* the actuators' reduced load: M̄ θ'' + c - g - forces - the applied inputs' */
        u[2 * i] = T.m11 * ai[0] + T.m12 * ai[1] + T.c1 - T.g1 - f1 - ua[0];
        u[2 * i + 1] = T.m12 * ai[0] + T.m22 * ai[1] + T.c2 - T.g2 - f2 - ua[1];
        if (!k->has_wrench || !(wrench || frame || joints))
            continue;
        double W[6], P[3];
        /* the actuators' loads act on the robot's coordinates: on the arm's path only the applied inputs do */
        if (!wrench_at(k, ai[0], ai[1], W, P)) {
            solved = 0;
            for (int c = 0; c < 6; ++c)
                W[c] = NAN;
        }
        if (wrench)
            memcpy(wrench + 6 * i, W, sizeof W);
        if (frame) {
            double R[9];
            mat_mul(k->poses[k->wrench_element].R, k->wrench_frame, R);
            memcpy(frame + 9 * i, R, sizeof R);
        }
        for (size_t r = 0; joints && r < k->n_joints; ++r)
            joints[i * k->n_joints + r] = joint_load(k, k->joints[r], P, W);
    }
    if (kept) {
        for (size_t j = 0; j < k->n_inputs; ++j)
            k->inputs[j].applied = kept[j];
        free(kept);
    }
    invalidate_outputs(k);
    return solved;
}

static const Slot *find_slot(const Reduced *k, unsigned vr)
{
    size_t lo = 0, hi = k->n_slots;
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (k->slots[mid].vr == vr)
            return &k->slots[mid];
        if (k->slots[mid].vr < vr)
            lo = mid + 1;
        else
            hi = mid;
    }
    return NULL;
}

static int output_value(Reduced *k, const Slot *s, double *value)
{
    switch (s->kind) {
    case SLOT_INPUT: *value = k->inputs[s->index].value; return 1;
    case SLOT_AFFINE: ensure_coordinates(k); *value = affine_output(k, &k->affine[s->index]); return 1;
    case SLOT_POSITION: ensure_poses(k); *value = position_output(k, &k->positions[s->index]); return 1;
    default:
        if (k->wrench_state == WRENCH_UNKNOWN)
            k->wrench_state = compute_wrench(k) ? WRENCH_READY : WRENCH_SINGULAR;
        *value = k->wrench[s->index];
        return k->wrench_state == WRENCH_READY;
    }
}

int reduced_get(Reduced *k, const unsigned *id, size_t n, double *values, unsigned *failed)
{
    /* a read with the weld's wrench in it: its pass over the tree (poses, rates, accelerations) gives the
     * poses the positions need too, so it runs first and the positions' own pass is not needed */
    for (size_t i = 0; k->has_wrench && k->wrench_state == WRENCH_UNKNOWN && i < n; ++i) {
        const Slot *s = find_slot(k, id[i]);
        if (s && s->kind == SLOT_WRENCH)
            k->wrench_state = compute_wrench(k) ? WRENCH_READY : WRENCH_SINGULAR;
    }
    for (size_t i = 0; i < n; ++i) {
        const Slot *s = find_slot(k, id[i]);
        if (!s || !output_value(k, s, &values[i])) {
            *failed = id[i];
            return 0;
        }
    }
    return 1;
}

int reduced_has(const Reduced *k, unsigned id) { return find_slot(k, id) != NULL; }

int reduced_set_inputs(Reduced *k, const unsigned *id, size_t n, const double *values)
{
    for (size_t i = 0; i < n; ++i) { /* all or nothing */
        const Slot *s = find_slot(k, id[i]);
        if (!s || s->kind != SLOT_INPUT || !isfinite(values[i]))
            return 0;
    }
    for (size_t i = 0; i < n; ++i)
        k->inputs[find_slot(k, id[i])->index].value = values[i];
    return 1;
}

void reduced_restore_inputs(Reduced *k)
{
    for (size_t i = 0; i < k->n_inputs; ++i)
        k->inputs[i].value = k->inputs[i].applied;
}

void reduced_set_input_values(Reduced *k, const double *current, const double *applied)
{
    for (size_t i = 0; i < k->n_inputs; ++i) {
        k->inputs[i].value = current[i];
        k->inputs[i].applied = applied[i];
    }
    invalidate_outputs(k); /* the wrench depends on the applied inputs */
}

size_t reduced_input_count(const Reduced *k) { return k->n_inputs; }
unsigned reduced_input_id(const Reduced *k, size_t i) { return k->inputs[i].vr; }
double reduced_input(const Reduced *k, size_t i, int applied) { return applied ? k->inputs[i].applied : k->inputs[i].value; }

double reduced_time(const Reduced *k) { return k->time; }

void reduced_state(const Reduced *k, double x[4]) { memcpy(x, k->x, sizeof k->x); }

void reduced_set_state(Reduced *k, double time, const double x[4])
{
    k->time = time;
    memcpy(k->x, x, sizeof k->x);
    invalidate_outputs(k);
}

size_t reduced_force_count(const Reduced *k) { return k->n_forces; }

int reduced_set_friction(Reduced *k, size_t index, double viscous, double coulomb)
{
    if (index >= k->n_forces || k->forces[index].kind != FORCE_FRICTION)
        return 0;
    k->forces[index].p[0] = viscous;
    k->forces[index].p[1] = coulomb;
    invalidate_outputs(k); /* the wrench depends on the forces */
    return 1;
}

size_t reduced_range_count(const Reduced *k) { return k->n_ranges; }

void reduced_range(const Reduced *k, size_t i, double *c0, double *s1, double *s2, double *low, double *high)
{
    const Range *r = &k->ranges[i];
    *c0 = r->c0, *s1 = r->s1, *s2 = r->s2, *low = r->low, *high = r->high;
}

/* -- parsing the REDUCED blob --------------------------------------------------------- */

/* A cursor over the blob; the first failure is kept and every later read yields 0, so that a
 * section reads straight through and is checked once. */
typedef struct {
    const double *v;
    size_t n, at;
    char *why;
    size_t why_size;
    int failed;
} Reader;

static void fail(Reader *r, const char *format, const char *what, double value)
{
    if (!r->failed)
        snprintf(r->why, r->why_size, format, what, value, r->at);
    r->failed = 1;
}

static double take(Reader *r, const char *what)
{
    if (r->failed)
        return 0.0;
    if (r->at >= r->n) {
        fail(r, "%s: the blob ends early (%g values, at [%zu])", what, (double)r->n);
        return 0.0;
    }
    return r->v[r->at++];
}

static void take_into(Reader *r, double *out, size_t n, const char *what)
{
    for (size_t i = 0; i < n; ++i)
        out[i] = take(r, what);
}

/* An integer stored as a double, within [low, high] */
static long take_index(Reader *r, double low, double high, const char *what)
{
    double v = take(r, what);
    if (!r->failed && !(v >= low && v <= high && v == floor(v)))
        fail(r, "%s = %g is not an allowed integer (at [%zu])", what, v);
    return r->failed ? 0 : (long)v;
}

/* A record count: every record takes at least `record` values, so a count that cannot fit
 * in what remains is refused before anything is allocated for it. */
static size_t take_count(Reader *r, size_t record, const char *what)
{
    long n = take_index(r, 0, (double)(r->n - r->at), what);
    if (!r->failed && (size_t)n * record > r->n - r->at)
        fail(r, "%s: %g records do not fit in the blob (at [%zu])", what, (double)n);
    return r->failed ? 0 : (size_t)n;
}

static void *allocate(Reader *r, size_t n, size_t size)
{
    void *p = calloc(n ? n : 1, size);
    if (!p)
        fail(r, "%s: out of memory (%g items, at [%zu])", "blob", (double)n);
    return p;
}

static void read_coords(Reader *r, Reduced *k)
{
    k->n_coords = take_count(r, 4, "COORDS count");
    k->coords = allocate(r, k->n_coords, sizeof *k->coords);
    for (size_t i = 0; !r->failed && i < k->n_coords; ++i) {
        Coord *c = &k->coords[i];
        c->c0 = take(r, "COORDS c0");
        c->s1 = take(r, "COORDS s1");
        c->s2 = take(r, "COORDS s2");
        c->independent = (int)take_index(r, -1, 1, "COORDS independent");
    }
}

static int take_row(Reader *r, const Reduced *k, int allow_none, const char *what)
{
    return (int)take_index(r, allow_none ? -1 : 0, (double)k->n_coords - 1, what);
}

static void read_forces(Reader *r, Reduced *k)
{
    k->n_forces = take_count(r, 11, "FORCES count");
    k->forces = allocate(r, k->n_forces, sizeof *k->forces);
    for (size_t i = 0; !r->failed && i < k->n_forces; ++i) {
        Force *f = &k->forces[i];
        f->kind = (int)take_index(r, FORCE_FRICTION, FORCE_PASSIVE, "FORCES kind");
        f->row = take_row(r, k, 0, "FORCES coord row");
        f->c0 = take(r, "FORCES c0");
        f->s1 = take(r, "FORCES s1");
        f->s2 = take(r, "FORCES s2");
        take_into(r, f->p, 6, "FORCES parameters");
        if (!r->failed && f->kind == FORCE_FRICTION && f->p[2] == 0.0) /* Python raises on qd / 0 */
            fail(r, "%s: friction smoothing %g (at [%zu])", "FORCES", f->p[2]);
    }
}

static unsigned take_vr(Reader *r, const char *what) { return (unsigned)take_index(r, 0, UINT_MAX, what); }

static void read_inputs(Reader *r, Reduced *k)
{
    k->n_inputs = take_count(r, 7, "INPUTS count");
    k->inputs = allocate(r, k->n_inputs, sizeof *k->inputs);
    for (size_t i = 0; !r->failed && i < k->n_inputs; ++i) {
        Input *in = &k->inputs[i];
        in->vr = take_vr(r, "INPUTS vr");
        in->value = take(r, "INPUTS value");
        in->applied = take(r, "INPUTS applied");
        in->gain = take(r, "INPUTS gain");
        in->row = take_row(r, k, 1, "INPUTS coord row");
        in->s1 = take(r, "INPUTS s1");
        in->s2 = take(r, "INPUTS s2");
    }
}

static void read_ranges(Reader *r, Reduced *k)
{
    k->n_ranges = take_count(r, 5, "RANGES count");
    k->ranges = allocate(r, k->n_ranges, sizeof *k->ranges);
    for (size_t i = 0; !r->failed && i < k->n_ranges; ++i)
        take_into(r, &k->ranges[i].c0, 5, "RANGES record"); /* c0 s1 s2 low high, contiguous doubles */
}

static void read_affine(Reader *r, Reduced *k)
{
    k->n_affine = take_count(r, 4, "AFFINE count");
    k->affine = allocate(r, k->n_affine, sizeof *k->affine);
    /* every term takes two values: what remains of the blob bounds their number, so one
     * allocation holds them all without a counting pass */
    k->terms = allocate(r, (r->n - r->at) / 2, sizeof *k->terms);
    for (size_t i = 0; !r->failed && i < k->n_affine; ++i) {
        Affine *a = &k->affine[i];
        a->vr = take_vr(r, "AFFINE vr");
        a->kind = (int)take_index(r, AFFINE_POSITION, AFFINE_RATE, "AFFINE kind");
        a->offset = take(r, "AFFINE offset");
        a->n_terms = take_count(r, 2, "AFFINE n_terms");
        a->first = k->n_terms;
        for (size_t t = 0; !r->failed && t < a->n_terms; ++t) {
            k->terms[k->n_terms].row = take_row(r, k, 0, "AFFINE term row");
            k->terms[k->n_terms++].weight = take(r, "AFFINE term weight");
        }
    }
}

static void read_tree(Reader *r, Reduced *k)
{
    k->n_elements = take_count(r, 28, "TREE count");
    k->elements = allocate(r, k->n_elements, sizeof *k->elements);
    k->poses = allocate(r, k->n_elements, sizeof *k->poses);
    for (size_t e = 0; !r->failed && e < k->n_elements; ++e) {
        Element *el = &k->elements[e];
        el->parent = (int)take_index(r, -1, (double)e - 1, "TREE parent");
        take_into(r, el->R_f, 9, "TREE R_f");
        take_into(r, el->p_f, 3, "TREE p_f");
        el->motion = (int)take_index(r, MOTION_FIXED, MOTION_TRANSLATION, "TREE motion");
        take_into(r, el->u, 3, "TREE axis");
        el->row = take_row(r, k, 1, "TREE coord row");
        if (!r->failed && (el->row < 0) != (el->motion == MOTION_FIXED))
            fail(r, "%s: coord row %g must be -1 exactly for a fixed element (at [%zu])", "TREE", el->row);
        el->mass = take(r, "TREE mass");
        take_into(r, el->com, 3, "TREE com");
        double I[6];
        take_into(r, I, 6, "TREE inertia");
        double full[9] = {I[0], I[3], I[4], I[3], I[1], I[5], I[4], I[5], I[2]};
        memcpy(el->inertia, full, sizeof full);
    }
}

/* The COORDS rows something reads (the others' q, q', q'' are never computed). */
static void find_used_rows(Reader *r, Reduced *k)
{
    unsigned char *used = allocate(r, k->n_coords, 1);
    k->used = allocate(r, k->n_coords, sizeof *k->used);
    if (r->failed) {
        free(used);
        return;
    }
    for (size_t e = 0; e < k->n_elements; ++e)
        if (k->elements[e].row >= 0)
            used[k->elements[e].row] = 1;
    for (size_t i = 0; i < k->n_inputs; ++i)
        if (k->inputs[i].row >= 0)
            used[k->inputs[i].row] = 1;
    for (size_t i = 0; i < k->n_forces; ++i)
        used[k->forces[i].row] = 1;
    for (size_t i = 0; i < k->n_terms; ++i)
        used[k->terms[i].row] = 1;
    for (size_t i = 0; i < k->n_coords; ++i)
        if (used[i])
            k->used[k->n_used++] = i;
    free(used);
}

/* Each element's flags (Element): what is exactly zero or an identity in it and its subtree. */
static void flag_elements(Reduced *k)
{
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    for (size_t e = 0; e < k->n_elements; ++e) {
        Element *el = &k->elements[e];
        el->identity = memcmp(el->R_f, I, sizeof I) == 0 && el->p_f[0] == 0.0 && el->p_f[1] == 0.0 &&
                       el->p_f[2] == 0.0;
        el->massless = el->mass == 0.0;
        for (int i = 0; i < 9; ++i)
            el->massless = el->massless && el->inertia[i] == 0.0;
        el->light_subtree = el->massless;
        el->axis_index = -1;
        for (int i = 0; i < 3; ++i) /* ±e_i exactly */
            if (fabs(el->u[i]) == 1.0 && el->u[(i + 1) % 3] == 0.0 && el->u[(i + 2) % 3] == 0.0) {
                el->axis_index = i;
                el->axis_sign = el->u[i];
            }
    }
    for (size_t e = k->n_elements; e-- > 0;) { /* children come after their parents */
        int parent = k->elements[e].parent;
        if (parent >= 0 && !k->elements[e].light_subtree)
            k->elements[parent].light_subtree = 0;
    }
}

static int take_element(Reader *r, const Reduced *k, int allow_ground, const char *what)
{
    return (int)take_index(r, allow_ground ? -1 : 0, (double)k->n_elements - 1, what);
}

static void read_positions(Reader *r, Reduced *k)
{
    k->n_positions = take_count(r, 9, "POSITIONS count");
    k->positions = allocate(r, k->n_positions, sizeof *k->positions);
    for (size_t i = 0; !r->failed && i < k->n_positions; ++i) {
        Position *o = &k->positions[i];
        o->vr = take_vr(r, "POSITIONS vr");
        o->element = take_element(r, k, 0, "POSITIONS element");
        take_into(r, o->point, 3, "POSITIONS point");
        take_into(r, o->direction, 3, "POSITIONS direction");
        o->relative = take_element(r, k, 1, "POSITIONS relative element");
    }
}

/* the wrench section; its output vrs (-1: not an output) into `vrs` */
static void read_wrench(Reader *r, Reduced *k, long vrs[6])
{
    k->has_wrench = (int)take_index(r, 0, 1, "WRENCH present");
    for (int i = 0; i < 6; ++i)
        vrs[i] = -1;
    if (r->failed || !k->has_wrench)
        return;
    k->wrench_element = take_element(r, k, 0, "WRENCH element");
    take_into(r, k->wrench_origin, 3, "WRENCH frame_a origin");
    take_into(r, k->wrench_frame, 9, "WRENCH frame_a rotation");
    for (int i = 0; i < 6; ++i)
        vrs[i] = take_index(r, -1, UINT_MAX, "WRENCH vr");
    for (int i = 0; i < 6; ++i) {
        k->wrench_path[i] = take_element(r, k, 0, "WRENCH path element");
        if (!r->failed && k->elements[k->wrench_path[i]].motion == MOTION_FIXED)
            fail(r, "%s: path element %g does not move (at [%zu])", "WRENCH", k->wrench_path[i]);
    }
    k->n_joints = take_count(r, 1, "WRENCH joints count");
    k->joints = allocate(r, k->n_joints, sizeof *k->joints);
    for (size_t i = 0; !r->failed && i < k->n_joints; ++i) {
        k->joints[i] = take_element(r, k, 0, "WRENCH joint element");
        if (!r->failed && k->elements[k->joints[i]].motion == MOTION_FIXED)
            fail(r, "%s: joint element %g does not move (at [%zu])", "WRENCH", k->joints[i]);
    }
}

static int compare_slots(const void *a, const void *b)
{
    unsigned x = ((const Slot *)a)->vr, y = ((const Slot *)b)->vr;
    return (x > y) - (x < y);
}

/* The sorted vr -> value table of every input and output; a vr given twice is refused. */
static void index_slots(Reader *r, Reduced *k, const long wrench_vrs[6])
{
    k->slots = allocate(r, k->n_inputs + k->n_affine + k->n_positions + 6, sizeof *k->slots);
    if (r->failed)
        return;
    for (size_t i = 0; i < k->n_inputs; ++i)
        k->slots[k->n_slots++] = (Slot){k->inputs[i].vr, SLOT_INPUT, i};
    for (size_t i = 0; i < k->n_affine; ++i)
        k->slots[k->n_slots++] = (Slot){k->affine[i].vr, SLOT_AFFINE, i};
    for (size_t i = 0; i < k->n_positions; ++i)
        k->slots[k->n_slots++] = (Slot){k->positions[i].vr, SLOT_POSITION, i};
    for (size_t i = 0; i < 6; ++i)
        if (wrench_vrs[i] >= 0)
            k->slots[k->n_slots++] = (Slot){(unsigned)wrench_vrs[i], SLOT_WRENCH, i};
    qsort(k->slots, k->n_slots, sizeof *k->slots, compare_slots);
    for (size_t i = 1; i < k->n_slots; ++i)
        if (k->slots[i].vr == k->slots[i - 1].vr)
            fail(r, "%s: value reference %g is given twice (at [%zu])", "blob", k->slots[i].vr);
}

static void read_head(Reader *r, Reduced *k)
{
    double version = take(r, "version");
    if (!r->failed && version != 2.0)
        fail(r, "%s %g is not 2 (at [%zu])", "version", version);
    k->time = take(r, "time");
    take_into(r, k->x, 4, "state");
    k->max_step = take(r, "max_step");
    if (!r->failed && !(k->max_step > 0))
        fail(r, "%s = %g must be positive (at [%zu])", "max_step", k->max_step);
    take_into(r, k->sigma, 2, "sigma");
    take_into(r, k->mass, 9, "mass");
    take_into(r, k->gravity, 14, "gravity coefficients");
    take_into(r, k->g, 3, "gravity vector");
}

Reduced *reduced_load(const void *blob, size_t size, char *why, size_t why_size)
{
    Reader r = {blob, size / sizeof(double), 0, why, why_size, 0};
    if (size % sizeof(double)) {
        snprintf(why, why_size, "%zu bytes is not a whole number of float64 values", size);
        return NULL;
    }
    for (size_t i = 0; i < r.n; ++i)
        if (!isfinite(r.v[i])) {
            snprintf(why, why_size, "value [%zu] is not finite", i);
            return NULL;
        }
    Reduced *k = calloc(1, sizeof *k);
    if (!k) {
        snprintf(why, why_size, "out of memory");
        return NULL;
    }
    long wrench_vrs[6];
    read_head(&r, k);
    read_coords(&r, k);
    read_forces(&r, k);
    read_inputs(&r, k);
    read_ranges(&r, k);
    read_affine(&r, k);
    read_tree(&r, k);
    if (!r.failed)
        flag_elements(k);
    read_positions(&r, k);
    read_wrench(&r, k, wrench_vrs);
    if (!r.failed && r.at != r.n)
        fail(&r, "%s: %g values after the last section (at [%zu])", "blob", (double)(r.n - r.at));
    index_slots(&r, k, wrench_vrs);
    find_used_rows(&r, k);
    k->q = allocate(&r, 3 * k->n_coords, sizeof *k->q);
    if (r.failed) {
        reduced_free(k);
        return NULL;
    }
    k->qd = k->q + k->n_coords;
    k->qdd = k->qd + k->n_coords;
    return k;
}

void reduced_free(Reduced *k)
{
    if (!k)
        return;
    free(k->coords);
    free(k->forces);
    free(k->inputs);
    free(k->ranges);
    free(k->affine);
    free(k->terms);
    free(k->elements);
    free(k->poses);
    free(k->positions);
    free(k->slots);
    free(k->joints);
    free(k->used);
    free(k->q);
    free(k);
}
