/*
 * The book's liquid tank (Klee & Allen 1.2, tank_equations.h) as an FMI 2.0
 * FMU, for the tests.
 *
 * One binary serves Model Exchange (the host integrates the level) and
 * Co-Simulation (fmi2DoStep advances the level by the exact solution for an
 * inflow held over the step); the modelDescription.xml says which is offered.
 *
 * Compile-time options (-D):
 *   NEXT_EVENT_TIME=<s>  announce a time event at <s> after initialisation;
 *   STEP_EVENT_LEVEL=<m> ask for event mode after a step that ends above <m>;
 *   SPILL_IS_TIME        report the FMU's time as the spill output (a time-dependent
 *                        output, to see which time the host gives the FMU).
 */

#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "tank_equations.h"

#ifndef MODEL_GUID
#define MODEL_GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f001}"
#endif

typedef struct {
    double r[N_REALS];
    double time;
    fmi2Type type;
    fmi2CallbackFunctions cb;
    char name[64];
} Tank;

static void set_defaults(Tank *m)
{
    tank_defaults(m->r);
    m->time = 0.0;
}

static void compute(Tank *m)
{
    tank_compute(m->r);
#ifdef SPILL_IS_TIME
    m->r[SPILL] = m->time;
#endif
}

static fmi2Status fail(Tank *m, const char *message)
{
    if (m && m->cb.logger)
        m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Error, "logStatusError", message);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    (void)resources; (void)visible; (void)logging;
    if (!guid || strcmp(guid, MODEL_GUID) != 0) {
        if (cb && cb->logger)
            cb->logger(cb->componentEnvironment, name, fmi2Error, "logStatusError",
                       "GUID does not match this binary");
        return NULL;
    }
    Tank *m = calloc(1, sizeof(Tank));
    if (!m)
        return NULL;
    m->type = type;
    if (cb)
        m->cb = *cb;
    strncpy(m->name, name ? name : "tank", sizeof m->name - 1);
    set_defaults(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDefined, fmi2Real stop)
{
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Tank *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Tank *m = c;
    if (!(m->r[AREA] > 0.0) || !(m->r[RESISTANCE] > 0.0))
        return fail(m, "area and resistance must be > 0");
    m->r[LEVEL] = m->r[INITIAL_LEVEL];
    compute(m);
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2Reset(fmi2Component c)
{
    set_defaults(c);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Tank *m = c;
    compute(m);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS)
            return fail(m, "unknown value reference");
        v[i] = m->r[vr[i]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    Tank *m = c;
    for (size_t i = 0; i < n; i++) {
        if (!tank_settable(vr[i]))
            return fail(m, "value reference cannot be set");
        m->r[vr[i]] = v[i];
    }
    return fmi2OK;
}

#define NO_VALUES(T, NAME, CONST)                                                         \
    fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t n, CONST T v[]) \
    {                                                                                     \
        (void)vr; (void)v;                                                                \
        return n == 0 ? fmi2OK : fail(c, "no such variable");                           \
    }
NO_VALUES(fmi2Integer, fmi2GetInteger, )
NO_VALUES(fmi2Boolean, fmi2GetBoolean, )
NO_VALUES(fmi2String, fmi2GetString, )
NO_VALUES(fmi2Integer, fmi2SetInteger, const)
NO_VALUES(fmi2Boolean, fmi2SetBoolean, const)
NO_VALUES(fmi2String, fmi2SetString, const)

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return fail(c, "no"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; return fail(c, "no"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; return fail(c, "no"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    (void)s; (void)n;
    return fail(c, "no");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    (void)s; (void)b; (void)n;
    return fail(c, "no");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{
    (void)b; (void)n; (void)s;
    return fail(c, "no");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                        size_t nu, const fmi2ValueReference k[], size_t nk,
                                        const fmi2Real dk[], fmi2Real du[])
{
    for (size_t i = 0; i < nu; i++) {
        du[i] = 0.0;
        for (size_t j = 0; j < nk; j++)
            du[i] += tank_partial(((Tank *)c)->r, u[i], k[j]) * dk[j];
    }
    return fmi2OK;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{
    (void)c;
    memset(info, 0, sizeof *info);
#ifdef NEXT_EVENT_TIME
    info->nextEventTimeDefined = fmi2True;
    info->nextEventTime = NEXT_EVENT_TIME;
#endif
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminate)
{
    (void)c; (void)noSet;
    *enterEventMode = fmi2False;
    *terminate = fmi2False;
#ifdef STEP_EVENT_LEVEL
    if (((Tank *)c)->r[LEVEL] > STEP_EVENT_LEVEL)
        *enterEventMode = fmi2True;
#endif
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    ((Tank *)c)->time = t;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    if (n != 1)
        return fail(c, "one state");
    ((Tank *)c)->r[LEVEL] = x[0];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real dx[], size_t n)
{
    Tank *m = c;
    if (n != 1)
        return fail(m, "one state");
    compute(m);
    dx[0] = m->r[DER_LEVEL];
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real z[], size_t n)
{
    (void)z;
    return n == 0 ? fmi2OK : fail(c, "no event indicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    if (n != 1)
        return fail(c, "one state");
    x[0] = ((Tank *)c)->r[LEVEL];
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    for (size_t i = 0; i < n; i++)
        x[i] = 1.0;
    (void)c;
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t n, const fmi2Integer order[], const fmi2Real v[])
{
    (void)vr; (void)n; (void)order; (void)v;
    return fail(c, "not supported");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                        size_t n, const fmi2Integer order[], fmi2Real v[])
{
    (void)vr; (void)n; (void)order; (void)v;
    return fail(c, "not supported");
}

/* The exact solution over the step, the inflow held. */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSet)
{
    Tank *m = c;
    (void)noSet;
    tank_exact_step(m->r, h);
    m->time = t + h;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) { return fail(c, "not supported"); }

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{
    (void)k; (void)v;
    return fail(c, "not supported");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    (void)k; (void)v;
    return fail(c, "not supported");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{
    (void)k; (void)v;
    return fail(c, "not supported");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    (void)k; (void)v;
    return fail(c, "not supported");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{
    (void)k; (void)v;
    return fail(c, "not supported");
}
