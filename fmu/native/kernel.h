/* The reduced plant's native kernel: the reduced equations of a 2-DOF linkage stepped with
 * RK4 in C, and the plant FMU's real inputs and outputs answered from its state, so that a
 * communication step needs no call into Python.
 *
 * Python (armrobot.fmu.kernel) stays the reference: it hands the kernel over as a KERNEL
 * blob (a float64 array, layout in /work/notes/kernel_spec.md and armrobot/fmu/kernel.py)
 * and takes the state back as a SYNC blob. The step mirrors
 * armrobot.plant.reduced_plant.ReducedStepper operation by operation, so that both give the
 * same bits (compile with -ffp-contract=off, no -ffast-math). Nothing allocates after
 * kernel_load.
 */
#ifndef ARMROBOT_KERNEL_H
#define ARMROBOT_KERNEL_H

#include <stddef.h>

typedef struct Kernel Kernel;

/* The kernel of a KERNEL blob of `size` bytes; NULL, with the reason in `why`, if the blob
 * is malformed (short, trailing data, an index out of range, a non-finite number, ...). */
Kernel *kernel_load(const void *blob, size_t size, char *why, size_t why_size);
void kernel_free(Kernel *kernel);

/* Where the last step ended (s). */
double kernel_time(const Kernel *kernel);

/* One communication step from `t` over `h` (s) with the current inputs held. 1 when done
 * (committed), 0 when the step cannot be taken in C (nothing changed): the caller hands it
 * to Python, which takes it or says why not. */
int kernel_step(Kernel *kernel, double t, double h);

/* Store the current input values; 0 (nothing stored) unless every vr is an input and every
 * value finite. */
int kernel_set_inputs(Kernel *kernel, const unsigned *vr, size_t n, const double *values);

/* The values of inputs and outputs; 0 when a vr is none of the kernel's or a value cannot be
 * answered in C (a singular weld system): the caller asks Python. */
int kernel_get(Kernel *kernel, const unsigned *vr, size_t n, double *values);

/* The SYNC blob (time, θ1, θ2, w1, w2, then value and applied of each input), in memory of
 * the kernel valid until the next call; its size in bytes in *size. */
const double *kernel_sync(Kernel *kernel, size_t *size);

#endif
