/*
 * stub_fmu.c - a Python-free FMI 2.0 co-simulation stub used to test fmu_host.c.
 *
 * It implements the ten functions fmu_host uses.  Real variables live at their value
 * reference in a small table; setReal stores, getReal returns, and the outputs are
 * defined so a test can check that the host addressed them by the right references:
 *
 *     vr 20 = last value set at vr 10,  vr 21 = last value set at vr 11,
 *     vr 22 = current time,  vr 23 = number of doStep calls,  vr 24 = 42.
 *
 * Failure injection, from the environment:
 *     FMU_STUB_FAIL=<fmi2 function name>   the function that fails ("fmi2Instantiate"
 *                                          returns NULL)
 *     FMU_STUB_STATUS=<0..4>               the status it returns (default 3, fmi2Error)
 *     FMU_STUB_AT=<n>                      fail at the n-th call (default 1)
 * fmi2Terminate and fmi2FreeInstance print "stub: <name>" on stderr so the test sees the
 * cleanup.  Build with -DSTUB_OMIT_DOSTEP to leave fmi2DoStep out.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define N_VR 32

typedef struct {
    const fmi2CallbackFunctions *cb;
    char name[64];
    double value[N_VR];
    double time;
    int steps;
} Stub;

/* The status to return from `function` at this call. */
static fmi2Status injected(Stub *s, const char *function)
{
    static int calls;
    const char *fail = getenv("FMU_STUB_FAIL");
    if (fail == NULL || strcmp(fail, function) != 0)
        return fmi2OK;
    const char *at = getenv("FMU_STUB_AT"), *status = getenv("FMU_STUB_STATUS");
    if (++calls != (at != NULL ? atoi(at) : 1))
        return fmi2OK;
    fmi2Status st = status != NULL ? (fmi2Status)atoi(status) : fmi2Error;
    if (s != NULL)
        s->cb->logger(s->cb->componentEnvironment, s->name, st, "stub",
                      "injected failure in this function");
    return st;
}

const char *fmi2GetVersion(void) { return "2.0"; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    (void)loggingOn;
    if (type != fmi2CoSimulation || strcmp(guid, "{stub-guid}") != 0 ||
        strncmp(resources, "file:///", 8) != 0 || injected(NULL, "fmi2Instantiate") != fmi2OK)
        return NULL;
    Stub *s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->cb = cb;
    snprintf(s->name, sizeof s->name, "%s", name);
    s->value[24] = 42.0;
    return s;
}

void fmi2FreeInstance(fmi2Component c)
{
    fprintf(stderr, "stub: fmi2FreeInstance\n");
    free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{
    (void)tolDefined;
    (void)tol;
    (void)stopDefined;
    (void)stop;
    ((Stub *)c)->time = start;
    return injected(c, "fmi2SetupExperiment");
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    return injected(c, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    return injected(c, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    fprintf(stderr, "stub: fmi2Terminate\n");
    return injected(c, "fmi2Terminate");
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[])
{
    Stub *s = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR)
            return fmi2Error;
        s->value[vr[i]] = value[i];
    }
    s->value[20] = s->value[10];
    s->value[21] = s->value[11];
    return injected(c, "fmi2SetReal");
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       fmi2Real value[])
{
    Stub *s = c;
    s->value[22] = s->time;
    s->value[23] = s->steps;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_VR)
            return fmi2Error;
        value[i] = s->value[vr[i]];
    }
    return injected(c, "fmi2GetReal");
}

#ifndef STUB_OMIT_DOSTEP
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Stub *s = c;
    (void)noSetPrior;
    fmi2Status st = injected(c, "fmi2DoStep");
    if (st <= fmi2Warning) {
        s->time = t + h;
        s->steps++;
    }
    return st;
}
#endif
