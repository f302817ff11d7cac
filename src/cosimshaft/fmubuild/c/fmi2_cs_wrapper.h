/* Types shared by the generic FMI 2.0 co-simulation wrapper (fmi2_cs_wrapper.c) and
 * the model glue header "fmu_model.h" that cosimshaft.fmubuild.native generates for
 * each native FMU. The glue header defines the variable tables below and names the
 * CasADi-generated model functions; the wrapper contains no model knowledge.
 *
 * Model function convention (all arrays of double, SI units):
 *   MODEL_INIT  : (P[MODEL_N_P])                        -> (S[MODEL_N_STATE], status)
 *   MODEL_OUTPUT: (P, S, U[MODEL_N_INPUTS], t)          -> (Y[MODEL_N_OUTPUTS], status)
 *   MODEL_UPDATE: (P, S, U, t, dt)                      -> (S_next, status)   [optional]
 * P = the Real parameters in value-reference order, then the index of each String
 * parameter's value in its list of allowed values. status 0 = ok, k > 0 = failure with
 * message MODEL_MESSAGES[k-1]. */
#ifndef FMI2_CS_WRAPPER_H
#define FMI2_CS_WRAPPER_H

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
    const char *const *choices; /* NULL-terminated list of allowed values */
} fmu_string_var;

#endif
