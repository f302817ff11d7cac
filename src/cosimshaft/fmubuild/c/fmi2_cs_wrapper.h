/* Types shared by the generic FMI 2.0 co-simulation wrapper (fmi2_cs_wrapper.c) and
 * the model glue header "fmu_model.h" that cosimshaft.fmubuild.native generates for
 * each native FMU. The glue header defines the variable tables below and names the
 * CasADi-generated model functions; the wrapper contains no model knowledge.
 *
 * Model function convention (all arrays of double, SI units):
 *   MODEL_INIT  : (P[MODEL_N_P][, U])                   -> (S[MODEL_N_STATE], status)
 *                 (U with MODEL_INIT_INPUTS: a state that starts from the inputs)
 *   MODEL_OUTPUT: (P, S, U[MODEL_N_INPUTS], t)          -> (Y[MODEL_N_OUTPUTS], status)
 *   MODEL_UPDATE: (P, S, U, t, dt)                      -> (S_next, status)   [optional]
 * status < 0 from MODEL_UPDATE: the step cannot be made at this size, fmi2Discard with
 * message MODEL_MESSAGES[-status-1], state and time kept. MODEL_UPDATE may be the model's
 * own C (with the CasADi calling convention and its _work function), e.g. a loop of a
 * variable number of generated substeps.
 * P = the Real parameters in value-reference order, then the index of each String
 * parameter's value in its list of allowed values (0 for a free-text String). status 0 =
 * ok, k > 0 = failure with message MODEL_MESSAGES[k-1]. From MODEL_OUTPUT, status
 * MODEL_WARNING_BASE + k (k >= 1) is no failure but warning k: the wrapper logs
 * MODEL_WARNINGS[k-1] with the value of output MODEL_WARNING_OUTPUT[k-1] the first time,
 * and the largest value reached when the instance terminates.
 *
 * Optional model data (MODEL_N_DATA > 0, e.g. a table read from a file): the model's own C
 * function MODEL_LOAD_DATA fills D[MODEL_N_DATA] once, when initialisation ends, before
 * MODEL_INIT; every model function then takes D as its last argument. The FMU state holds
 * every parameter, free texts included: fmi2SetFMUstate prepares D again when the
 * restored parameters differ from those it was prepared from. */
#ifndef FMI2_CS_WRAPPER_H
#define FMI2_CS_WRAPPER_H

#define MODEL_WARNING_BASE 1000

#include <stddef.h>

typedef enum { FMU_PARAMETER = 0, FMU_INPUT = 1, FMU_OUTPUT = 2 } fmu_causality;

typedef struct {
    const char *name;
    fmu_causality causality;
    int fixed;          /* 1: fixed parameter (settable only before initialisation ends) */
    double start;
    double min, max;    /* -INFINITY / INFINITY when unbounded */
    const char *unit;
    int integer;        /* 1: an FMI Integer (held as a double, set and got as fmi2Integer) */
} fmu_real_var;         /* value reference = index in MODEL_REALS */

typedef struct {
    const char *name;
    unsigned int vr;
    int fixed;
    int start;                  /* index into choices */
    const char *const *choices; /* NULL-terminated list of allowed values; NULL: free text */
    const char *text_start;     /* start value of a free-text String */
} fmu_string_var;

/* MODEL_LOAD_DATA(P, strings, resource_dir, D, err, n_err): 0 on success, else a message in
 * err naming the parameter and, for a file, its line. strings[j] is the value of String j,
 * resource_dir the FMU's resources folder as a path (NULL when the host gave none). */
typedef int (*fmu_load_data)(const double *P, const char *const *strings, const char *resource_dir,
                             double *D, char *err, size_t n_err);

#endif
