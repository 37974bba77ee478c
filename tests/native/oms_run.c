/* An FMU run through OMSimulator's C API (libOMSimulator), with no Python in the process:
 * the FMU alone in a weakly coupled system with a fixed step, its parameters set after
 * instantiation, its inputs set before each oms_doStep and every output read after it.
 * Used by tests/test_standalone_importers.py.
 *
 *   oms_run FMU EXPERIMENT TEMP_DIR FMI3
 *
 * Prints "row HEX ..." per step (experiment.h), "time HEX" at the end, "python-mapped 0|1".
 * FMI3 = 1 sets --algLoopSolver=fixedpoint (OMSimulator reads FMI 3's InitialUnknown as FMI 2's
 * InitialUnknowns and reports an algebraic loop otherwise; see ../shared/tools/README.md).
 * Exit status 1 on any status other than oms_status_ok / oms_status_warning. */
#include "OMSimulator/OMSimulator.h"

#include "experiment.h"

#define OK(call)                                                                                    \
    do {                                                                                            \
        oms_status_enu_t s_ = (call);                                                               \
        if (s_ != oms_status_ok && s_ != oms_status_warning) {                                      \
            fprintf(stderr, "%s -> %d\n", #call, (int)s_);                                          \
            return 1;                                                                               \
        }                                                                                           \
    } while (0)

static void log_to_stderr(oms_message_type_enu_t type, const char *message)
{
    fprintf(stderr, "[oms %d] %s\n", (int)type, message);
}

int main(int argc, char **argv)
{
    if (argc != 5) {
        fprintf(stderr, "usage: %s FMU EXPERIMENT TEMP_DIR FMI3\n", argv[0]);
        return 2;
    }
    Experiment e;
    if (!experiment_read(argv[2], &e)) {
        fprintf(stderr, "cannot read the experiment %s\n", argv[2]);
        return 2;
    }
    oms_setLoggingCallback(log_to_stderr);
    OK(oms_setTempDirectory(argv[3]));
    if (atoi(argv[4]))
        OK(oms_setCommandLineOption("--algLoopSolver=fixedpoint"));
    OK(oms_newModel("model"));
    OK(oms_addSystem("model.root", oms_system_wc));
    OK(oms_addSubModel("model.root.plant", argv[1]));
    OK(oms_setResultFile("model", "", 1));
    OK(oms_setFixedStepSize("model.root", e.step));
    OK(oms_setStartTime("model", 0.0));
    OK(oms_setStopTime("model", (e.steps + 1) * e.step));
    OK(oms_instantiate("model"));
    char cref[256];
    for (int i = 0; i < e.n_parameters; ++i) {
        snprintf(cref, sizeof cref, "model.root.plant.%s", e.parameters[i].name);
        if (e.parameters[i].is_bool)
            OK(oms_setBoolean(cref, e.parameters[i].value != 0.0));
        else
            OK(oms_setReal(cref, e.parameters[i].value));
    }
    OK(oms_initialize("model"));
    double values[MAX_ITEMS];
    for (int k = 0; k < e.steps; ++k) {
        for (int i = 0; i < e.n_inputs; ++i) {
            snprintf(cref, sizeof cref, "model.root.plant.%s", e.inputs[i].name);
            OK(oms_setReal(cref, experiment_row(&e, k)[i]));
        }
        OK(oms_doStep("model"));
        for (int i = 0; i < e.n_outputs; ++i) {
            snprintf(cref, sizeof cref, "model.root.plant.%s", e.outputs[i].name);
            OK(oms_getReal(cref, &values[i]));
        }
        print_row(stdout, values, e.n_outputs);
    }
    double time = -1.0;
    OK(oms_getTime("model", &time));
    printf("time %a\npython-mapped %d\n", time, python_mapped());
    OK(oms_terminate("model"));
    OK(oms_delete("model"));
    free(e.table);
    return 0;
}
