/*
 * The book's liquid tank (tank_equations.h) as an FMI 3.0 FMU, for the tests:
 * Model Exchange and Co-Simulation (the exact solution over each step, the
 * inflow held), like tank.c for FMI 2.0.  The functions the plant does not
 * call are stubs in tank3_stubs.c.
 */

#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"
#include "tank_equations.h"

#define TOKEN "{8c4e810f-3df3-4a00-8276-176fa3c9f003}"

typedef struct {
    double r[N_REALS];
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Tank;

static fmi3Status fail(Tank *m, const char *message)
{
    if (m && m->log)
        m->log(m->env, fmi3Error, "logStatusError", message);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[])
{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi3OK;
}

static fmi3Instance create(fmi3String token, fmi3InstanceEnvironment env,
                           fmi3LogMessageCallback log)
{
    if (!token || strcmp(token, TOKEN) != 0) {
        if (log)
            log(env, fmi3Error, "logStatusError", "instantiation token does not match");
        return NULL;
    }
    Tank *m = calloc(1, sizeof(Tank));
    if (!m)
        return NULL;
    m->env = env;
    m->log = log;
    tank_defaults(m->r);
    return m;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token,
                                          fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env,
                                          fmi3LogMessageCallback log)
{
    (void)name; (void)resources; (void)visible; (void)logging;
    return create(token, env, log);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token,
                                         fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventModeUsed,
                                         fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback update)
{
    (void)name; (void)resources; (void)visible; (void)logging; (void)eventModeUsed;
    (void)earlyReturnAllowed; (void)required; (void)nRequired; (void)update;
    return create(token, env, log);
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stopDefined,
                                       fmi3Float64 stop)
{
    (void)c; (void)tolDefined; (void)tol; (void)start; (void)stopDefined; (void)stop;
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    Tank *m = c;
    if (!(m->r[AREA] > 0.0) || !(m->r[RESISTANCE] > 0.0))
        return fail(m, "area and resistance must be > 0");
    m->r[LEVEL] = m->r[INITIAL_LEVEL];
    tank_compute(m->r);
    return fmi3OK;
}

fmi3Status fmi3EnterEventMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3Reset(fmi3Instance c)
{
    tank_defaults(((Tank *)c)->r);
    return fmi3OK;
}

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nv)
{
    Tank *m = c;
    if (n != nv)
        return fail(m, "one value per reference");
    tank_compute(m->r);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS)
            return fail(m, "unknown value reference");
        v[i] = m->r[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nv)
{
    Tank *m = c;
    if (n != nv)
        return fail(m, "one value per reference");
    for (size_t i = 0; i < n; i++) {
        if (!tank_settable(vr[i]))
            return fail(m, "value reference cannot be set");
        m->r[vr[i]] = v[i];
    }
    return fmi3OK;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 seed[], size_t nseed,
                                        fmi3Float64 sens[], size_t nsens)
{
    (void)nseed; (void)nsens;
    for (size_t i = 0; i < nu; i++) {
        sens[i] = 0.0;
        for (size_t j = 0; j < nk; j++)
            sens[i] += tank_partial(((Tank *)c)->r, u[i], k[j]) * seed[j];
    }
    return fmi3OK;
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *update, fmi3Boolean *terminate,
                                    fmi3Boolean *nominals, fmi3Boolean *values,
                                    fmi3Boolean *timed, fmi3Float64 *when)
{
    (void)c;
    *update = *terminate = *nominals = *values = *timed = fmi3False;
    *when = 0.0;
    return fmi3OK;
}

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSet, fmi3Boolean *event,
                                       fmi3Boolean *terminate)
{
    (void)c; (void)noSet;
    *event = *terminate = fmi3False;
    return fmi3OK;
}

fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)c; (void)t; return fmi3OK; }

fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{
    if (n != 1)
        return fail(c, "one state");
    ((Tank *)c)->r[LEVEL] = x[0];
    return fmi3OK;
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n)
{
    Tank *m = c;
    if (n != 1)
        return fail(m, "one state");
    tank_compute(m->r);
    dx[0] = m->r[DER_LEVEL];
    return fmi3OK;
}

fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n)
{
    (void)z;
    return n == 0 ? fmi3OK : fail(c, "no event indicators");
}

fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{
    if (n != 1)
        return fail(c, "one state");
    x[0] = ((Tank *)c)->r[LEVEL];
    return fmi3OK;
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{
    (void)c;
    for (size_t i = 0; i < n; i++)
        x[i] = 1.0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{
    (void)c;
    *n = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{
    (void)c;
    *n = 1;
    return fmi3OK;
}

fmi3Status fmi3EnterStepMode(fmi3Instance c) { (void)c; return fmi3OK; }

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSet,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last)
{
    (void)noSet;
    tank_exact_step(((Tank *)c)->r, h);
    *event = *terminate = *early = fmi3False;
    *last = t + h;
    return fmi3OK;
}
